"""The frequency response function (FRF) data object.

An :class:`FRF` is a measured or computed frequency response: complex values
``h`` of "output per input" at frequencies ``f_hz``, with optional coherence,
standard uncertainty and metadata. It is immutable; every transformation
returns a new object.

Conventions
-----------
- ``h = Y(jω)/U(jω)`` in SI units of output per input (for example rad/s per A
  for ``current → motor-velocity``); time dependence ``exp(+jωt)``, so a pure
  delay τ is ``exp(-jωτ)``.
- ``std`` is the standard uncertainty of the complex value,
  ``sqrt(E|ĥ - h|²)``; for circular errors the real and the imaginary part
  each carry ``std/√2``.
- Without ``std``, :meth:`FRF.uncertainty` derives it from ``coherence`` and
  ``n_averages`` (Bendat & Piersol, *Random Data*, 4th ed., eq. 9.73):
  the normalized random error of ``|H1|`` and the standard deviation of its
  phase are both ``ε = sqrt(1-γ²)/(|γ| sqrt(2 n_d))``, so
  ``std = |h| · sqrt(2) · ε``.
- ``std`` is the random error. What the measurement chain does to the
  numbers on purpose — the command hold, the sensor dynamics, a windowed
  estimator's smoothing over neighbouring lines — is described by
  :attr:`FRF.chain` (:class:`~drivefreq.MeasurementChain`); the estimate's
  expectation is the plant's response through that chain.
- ``std_distortion`` is the standard deviation of the stochastic nonlinear
  distortion in ``h`` (the best linear approximation of a nonlinear plant
  moves by that much from one realization of a random-phase excitation to
  the next), measured beside the noise where the test allows it
  (:mod:`drivefreq.measure.distortion`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _validate as v
from . import quantities
from ._pickle import reduce_through_init
from .chain import MeasurementChain
from .errors import DataError, ParameterError

__all__ = ["FRF", "metadata_number"]


def metadata_number(key: str, raw: str) -> float:
    """A metadata value that must be a finite number >= 0 (``amplitude_pct``, ``current_limit_a``, ...).

    Raises
    ------
    DataError
        Naming the key, the value and the rule.
    """
    try:
        value = float(raw)
    except ValueError:
        raise DataError(f"metadata {key}={raw!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise DataError(f"metadata {key}={raw!r} must be a finite number >= 0")
    return value


@dataclass(frozen=True, kw_only=True, eq=False)
class FRF:
    """A frequency response function: ``h(f) = output/input``.

    Parameters
    ----------
    f_hz : array_like, shape (n,)
        Frequencies in Hz, finite, >= 0 and strictly increasing.
    h : array_like of complex, shape (n,)
        Response in SI units of output per input (see :func:`frf_unit`).
    input : str
        Input quantity (:data:`drivefreq.quantities.INPUTS`), e.g. ``"current"``.
    output : str
        Output quantity, e.g. ``"motor-velocity"`` (see :mod:`drivefreq.quantities`).
    coherence : array_like, shape (n,), optional
        Ordinary coherence γ² in [0, 1].
    std : array_like, shape (n,), optional
        Standard uncertainty (the random error) of the complex value,
        ``sqrt(E|ĥ-h|²)``, >= 0, same unit as ``h``.
    std_distortion : array_like, shape (n,), optional
        Standard deviation of the stochastic nonlinear distortion in ``h``,
        >= 0, same unit as ``h`` (module docstring).
    n_averages : int, optional
        Number of (independent) averages behind the estimate; with
        ``coherence`` it gives the uncertainty when ``std`` is absent.
    metadata : mapping of str to str, optional
        Provenance (``source``, ``label``, ``seed``, ``axis``, ...). Entries
        under a key of the measurement chain (``amplitude_pct``,
        ``command_hold``, ``fs_hz``, ... :data:`drivefreq.chain.HEADER_KEYS`,
        the way before the chain existed) are moved into ``chain``,
        updating it.
    chain : MeasurementChain, optional
        How the numbers were made (sample rate, hold, excitation, estimator,
        sensor chain); None when nothing is known.

    Raises
    ------
    ParameterError
        If an array has the wrong shape, a value is not finite, frequencies are
        negative or not increasing, coherence is outside [0, 1], std or
        std_distortion < 0, a quantity name is unknown, or a chain entry in
        ``metadata`` breaks its rule.

    Examples
    --------
    >>> frf = FRF(f_hz=[1.0, 2.0], h=[1 + 1j, 0.5j], input="current", output="motor-velocity")
    >>> frf.unit
    'rad/s/A'
    >>> frf.to_output("motor-angle").h.round(4)
    array([0.1592-0.1592j, 0.0398+0.j    ])
    """

    f_hz: np.ndarray
    h: np.ndarray
    input: str = "current"
    output: str = "motor-velocity"
    coherence: np.ndarray | None = None
    std: np.ndarray | None = None
    n_averages: int | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)
    chain: MeasurementChain | None = None
    std_distortion: np.ndarray | None = None

    __reduce__ = reduce_through_init  # picklable although it holds read-only mappings

    def __post_init__(self) -> None:
        f = v.frozen_array("f_hz", self.f_hz)
        if np.any(f < 0):
            i = int(np.flatnonzero(f < 0)[0])
            raise ParameterError(f"f_hz[{i}]={float(f[i])!r} must be >= 0 Hz")
        if f.size > 1 and np.any(np.diff(f) <= 0):
            i = int(np.flatnonzero(np.diff(f) <= 0)[0]) + 1
            raise ParameterError(
                f"f_hz[{i}]={float(f[i])!r} is not greater than the previous {float(f[i - 1])!r}; "
                "frequencies must be strictly increasing"
            )
        h = v.frozen_array("h", self.h, dtype=complex)
        if h.shape != f.shape:
            raise ParameterError(f"h has shape {h.shape} but f_hz has shape {f.shape}; they must match")
        object.__setattr__(self, "f_hz", f)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "input", quantities.check_input(self.input))
        object.__setattr__(self, "output", quantities.check_output(self.output))
        if self.coherence is not None:
            coh = v.frozen_array("coherence", self.coherence)
            if coh.shape != f.shape:
                raise ParameterError(f"coherence has shape {coh.shape} but f_hz has shape {f.shape}; they must match")
            if np.any((coh < 0) | (coh > 1)):
                i = int(np.flatnonzero((coh < 0) | (coh > 1))[0])
                raise ParameterError(f"coherence[{i}]={float(coh[i])!r} must lie in [0, 1]")
            object.__setattr__(self, "coherence", coh)
        for name in ("std", "std_distortion"):
            if getattr(self, name) is not None:
                std = v.frozen_array(name, getattr(self, name))
                if std.shape != f.shape:
                    raise ParameterError(f"{name} has shape {std.shape} but f_hz has shape {f.shape}; they must match")
                if np.any(std < 0):
                    i = int(np.flatnonzero(std < 0)[0])
                    raise ParameterError(f"{name}[{i}]={float(std[i])!r} must be >= 0")
                object.__setattr__(self, name, std)
        if self.n_averages is not None:
            object.__setattr__(self, "n_averages", v.positive_int("n_averages", self.n_averages))
        if self.chain is not None and not isinstance(self.chain, MeasurementChain):
            raise ParameterError(
                f"chain must be a MeasurementChain or None, got {type(self.chain).__name__}", parameter="chain"
            )
        chain, rest = MeasurementChain.from_header(v.frozen_mapping(self.metadata), base=self.chain)
        object.__setattr__(self, "chain", chain)
        object.__setattr__(self, "metadata", v.frozen_mapping(rest))

    # ------------------------------------------------------------------ views
    def __len__(self) -> int:
        return int(self.f_hz.size)

    def __repr__(self) -> str:
        extra = []
        if self.coherence is not None:
            extra.append("coherence")
        if self.std is not None:
            extra.append("std")
        if self.std_distortion is not None:
            extra.append("std_distortion")
        if self.n_averages is not None:
            extra.append(f"n_averages={self.n_averages}")
        span = f"{self.f_hz[0]:g}–{self.f_hz[-1]:g} Hz" if len(self) else "empty"
        more = (", " + ", ".join(extra)) if extra else ""
        return f"FRF({self.input} → {self.output}, {len(self)} lines, {span}{more})"

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies ``2π f_hz`` in rad/s."""
        return 2.0 * np.pi * self.f_hz

    @property
    def unit(self) -> str:
        """Unit of ``h``, output unit per input unit."""
        return quantities.frf_unit(self.output, self.input)

    @property
    def mag_db(self) -> np.ndarray:
        """Magnitude ``20 log10 |h|`` in dB (of the SI value)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.h))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase in degrees, unwrapped along frequency, starting in (-180, 180]."""
        return np.degrees(np.unwrap(np.angle(self.h)))

    def entries(self) -> dict[str, str]:
        """The chain's header entries (:meth:`MeasurementChain.header`), then the metadata: what the FRF CSV
        header says besides the quantities and ``n_averages``."""
        return {**({} if self.chain is None else self.chain.header()), **self.metadata}

    @property
    def amplitude_pct(self) -> float | None:
        """Excitation level in % of the current limit (``chain.amplitude_pct``), or None."""
        return None if self.chain is None else self.chain.amplitude_pct

    # ------------------------------------------------------------ uncertainty
    def uncertainty(self) -> np.ndarray | None:
        """Standard uncertainty of the complex value at each line, or None.

        ``std`` if present; otherwise derived from ``coherence`` and
        ``n_averages`` (module docstring, Bendat & Piersol eq. 9.73):
        ``std = |h| sqrt((1-γ²) / (γ² n_d))``. Lines with zero coherence get
        ``inf``. Returns None when neither route is available.
        """
        if self.std is not None:
            return self.std
        if self.coherence is None or self.n_averages is None:
            return None
        coh = self.coherence
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.sqrt((1.0 - coh) / (coh * self.n_averages))
        rel = np.where(coh > 0, rel, np.inf)
        return np.abs(self.h) * rel

    def confidence_radius(self, *, level: float = 0.95) -> np.ndarray | None:
        """Radius of the circular confidence region around each complex value, or None.

        The error of an averaged FRF estimate is circular complex Gaussian.
        With ``n = n_averages`` averages the region with probability
        *level* is ``|h_true - h| <= r`` with
        ``r² = std² · n/(n-1) · F_{2, 2n-2}(level)``, the F-distribution
        region of Goodman (1965) for H1 as given by Bendat & Piersol,
        *Random Data*, 4th ed., §9.2 (the F quantile accounts for the
        coherence, or the noise variance, being estimated from the same
        data); ``F_{2,d}(p) = (d/2)((1-p)^(-2/d) - 1)``. For a
        periodic estimate, whose ``std`` comes from the spread of ``n``
        periods, the exact radius is ``std · sqrt(F_{2,2n-2})``; the factor
        ``sqrt(n/(n-1))`` then errs on the safe side. Without
        ``n_averages`` the large-sample radius ``std · sqrt(-ln(1-level))``
        is used; with ``n_averages = 1`` the radius is infinite.

        Parameters
        ----------
        level : float
            Probability in (0, 1), default 0.95.
        """
        p = v.in_range("level", level, 0.0, 1.0, lo_open=True, hi_open=True)
        std = self.uncertainty()
        if std is None:
            return None
        n = self.n_averages
        if n is None:
            return std * math.sqrt(-math.log1p(-p))
        if n == 1:
            return np.full(std.shape, np.inf)
        d = 2.0 * n - 2.0
        f_quantile = d / 2.0 * ((1.0 - p) ** (-2.0 / d) - 1.0)
        return std * math.sqrt(f_quantile * n / (n - 1.0))

    def covers(self, reference: Any, *, level: float = 0.95) -> np.ndarray:
        """Per line: does *reference* (an FRF at the same lines, or complex values) lie in the confidence region?

        Raises
        ------
        ParameterError
            If this FRF has no uncertainty, or *reference* has other lines or shape.
        """
        radius = self.confidence_radius(level=level)
        if radius is None:
            raise ParameterError("this FRF has no uncertainty (neither std nor coherence with n_averages)")
        if isinstance(reference, FRF):
            if reference.f_hz.shape != self.f_hz.shape or not np.array_equal(reference.f_hz, self.f_hz):
                raise ParameterError("the reference FRF must have exactly the same lines (f_hz)")
            ref = reference.h
        else:
            ref = np.asarray(reference, dtype=complex)
            if ref.shape != self.h.shape:
                raise ParameterError(f"reference has shape {ref.shape}, the FRF {self.h.shape}")
        return np.abs(ref - self.h) <= radius

    # ---------------------------------------------------------- transforms
    def replace(self, **changes: Any) -> FRF:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def between(self, f_lo_hz: float, f_hi_hz: float) -> FRF:
        """The lines with ``f_lo_hz <= f_hz <= f_hi_hz`` as a new FRF.

        Raises
        ------
        ParameterError
            If the band is empty or inverted.
        """
        lo = v.nonnegative("f_lo_hz", f_lo_hz, unit="Hz")
        hi = v.nonnegative("f_hi_hz", f_hi_hz, unit="Hz")
        if hi < lo:
            raise ParameterError(f"f_hi_hz={hi!r} must be >= f_lo_hz={lo!r}")
        keep = (self.f_hz >= lo) & (self.f_hz <= hi)
        if not np.any(keep):
            raise ParameterError(
                f"no line of this FRF ({self.f_hz[0]:g}–{self.f_hz[-1]:g} Hz) lies in [{lo:g}, {hi:g}] Hz"
            )
        return self.lines(keep)

    def lines(self, keep: np.ndarray) -> FRF:
        """The lines where the boolean mask (or index array) *keep* selects, as a new FRF (chain and metadata kept)."""
        return dataclasses.replace(
            self,
            f_hz=self.f_hz[keep],
            h=self.h[keep],
            coherence=None if self.coherence is None else self.coherence[keep],
            std=None if self.std is None else self.std[keep],
            std_distortion=None if self.std_distortion is None else self.std_distortion[keep],
        )

    def to_output(self, output: str) -> FRF:
        """Convert between angle, velocity and acceleration at the same location.

        Multiplies ``h`` (and ``std``, ``std_distortion``) by ``(jω)^n`` where ``n`` is the change
        of derivative order, e.g. ``motor-velocity → motor-angle`` divides by
        ``jω``. Coherence is unchanged (it is invariant to a deterministic
        filter on the output).

        Raises
        ------
        ParameterError
            If the two outputs are not of the same location, or a division by
            ``jω`` would meet the line at 0 Hz.
        """
        quantities.check_output(output)
        if output == self.output:
            return self
        loc_a, loc_b = quantities.location(self.output), quantities.location(output)
        order_a, order_b = quantities.derivative_order(self.output), quantities.derivative_order(output)
        if loc_a is None or loc_a != loc_b or order_a is None or order_b is None:
            raise ParameterError(
                f"cannot convert output {self.output!r} to {output!r}: only angle, velocity "
                "and acceleration of the same location convert into each other"
            )
        n = order_b - order_a
        if n < 0 and np.any(self.f_hz == 0):
            raise ParameterError(
                f"cannot convert {self.output!r} to {output!r}: it divides by jω and the FRF "
                "has a line at 0 Hz; drop it first with .between()"
            )
        factor = (1j * self.omega) ** n
        return dataclasses.replace(
            self,
            output=output,
            h=self.h * factor,
            std=None if self.std is None else self.std * np.abs(factor),
            std_distortion=None if self.std_distortion is None else self.std_distortion * np.abs(factor),
        )

    def to_control(self) -> Any:
        """This FRF as a :class:`control.FrequencyResponseData` (ω in rad/s).

        The system is named after the FRF and carries the input and output
        quantity names.
        """
        import control  # imported here: python-control imports matplotlib

        return control.frd(self.h, self.omega, inputs=[self.input], outputs=[self.output])

    @classmethod
    def from_control(
        cls,
        frd: Any,
        *,
        input: str | None = None,
        output: str | None = None,
        input_index: int = 0,
        output_index: int = 0,
        metadata: Mapping[str, str] | None = None,
    ) -> FRF:
        """An FRF from a :class:`control.FrequencyResponseData` (the way back from :meth:`to_control`).

        The frequencies are converted from rad/s to Hz here, once.

        Parameters
        ----------
        frd : control.FrequencyResponseData
            Its frequencies must be >= 0 and strictly increasing (python-control
            keeps them in the order given).
        input, output : str, optional
            The quantities; by default the system's signal names, when they
            are quantity names (as :meth:`to_control` writes them).
        input_index, output_index : int
            Which channel of a MIMO system.
        metadata : mapping of str to str, optional
            Provenance; ``source`` defaults to ``python-control``, and a
            discrete-time system's sample time is kept as ``control_dt_s``.

        Raises
        ------
        ParameterError
            *frd* is not a FrequencyResponseData, an index is out of range, a
            quantity is neither given nor a signal name, or the response
            breaks a rule of :class:`FRF` (non-finite, frequencies not increasing).
        """
        import control  # imported here: python-control imports matplotlib

        if not isinstance(frd, control.FrequencyResponseData):
            raise ParameterError(
                f"from_control needs a control.FrequencyResponseData, got {type(frd).__name__} "
                "(evaluate other LTI systems with FRF.from_lti)"
            )
        names = {}
        for role, index, count, labels, given in (
            ("input", input_index, frd.ninputs, frd.input_labels, input),
            ("output", output_index, frd.noutputs, frd.output_labels, output),
        ):
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < count:
                raise ParameterError(
                    f"{role}_index={index!r} must be an integer in [0, {count - 1}] (the system has {count} {role}s)"
                )
            name = labels[index] if given is None else given
            check = quantities.check_input if role == "input" else quantities.check_output
            try:
                names[role] = check(name, what=role)
            except ParameterError as exc:
                if given is not None:
                    raise
                raise ParameterError(
                    f"the system's {role} {name!r} is no quantity name; give {role}= ({exc})"
                ) from None
        meta = {
            "source": "python-control",
            **({} if not frd.dt else {"control_dt_s": repr(float(frd.dt))}),
            **dict(metadata or {}),
        }
        return cls(
            f_hz=np.asarray(frd.frequency, dtype=float) / (2.0 * np.pi),
            h=frd.frdata[output_index, input_index, :],
            input=names["input"],
            output=names["output"],
            metadata=meta,
        )

    @classmethod
    def from_lti(
        cls,
        sys: Any,
        f_hz: Any,
        *,
        input: str,
        output: str,
        input_index: int = 0,
        output_index: int = 0,
        metadata: Mapping[str, str] | None = None,
    ) -> FRF:
        """Evaluate a python-control LTI system (or anything with ``__call__(s)``) at ``f_hz``.

        Parameters
        ----------
        sys : control.LTI
            A continuous-time system; ``sys(s)`` is evaluated at ``s = j 2π f_hz``.
        f_hz : array_like
            Frequencies in Hz.
        input, output : str
            Quantity names of the selected channel.
        input_index, output_index : int
            Which channel of a MIMO system.
        """
        f = v.frequencies_hz("f_hz", f_hz)
        s = 2j * np.pi * f
        try:
            resp = np.asarray(sys(s, squeeze=False))
        except TypeError:
            resp = np.asarray(sys(s))
        if resp.ndim == 3:
            resp = resp[output_index, input_index, :]
        return cls(f_hz=f, h=resp.reshape(f.shape), input=input, output=output, metadata=metadata or {})
