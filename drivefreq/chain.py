"""The measurement chain of an FRF: what lies between the plant and the recorded numbers.

A :class:`MeasurementChain` is everything a test knows about how its numbers
were made: the sample rate, the hold of the command, the excitation (kind,
band, level in % of the current limit and in A), the estimator (H1, H2, Hv,
per-period, three-channel, stepped sine) with its window and segment
length, and the sensor dynamics between the plant's output and the recorded
channel (:class:`LeakyIntegration`, :class:`Lowpass`). It travels on the
FRF (:attr:`drivefreq.FRF.chain`, None when nothing is known) and in the FRF
CSV header (the keys of :data:`HEADER_KEYS`, docs/file-formats.md). Every
field is optional: a file from elsewhere may know none.

What the comparison does with it
--------------------------------
:meth:`MeasurementChain.factor` is what the plant's model must be
multiplied by to be compared with the numbers:

- the command hold (the command the plant sees, relative to its samples):
  ``none`` (a continuous command: 1), ``first-order`` (the piecewise-linear
  interpolation of the samples, as drivefreq's rig simulates it:
  ``sinc²(f/fs)``, no phase) or ``zero-order`` (a staircase:
  ``sinc(f/fs) · exp(-jπ f/fs)``). Relative to the sampled response of a
  plant falling as ``1/f`` the hold's aliases are ``(πf/fs)²/3`` for the
  zero-order hold (0.8 % at fs/20, 5 % at fs/8): the comparison sums them
  (the model at ``f + k fs``, ``|k| <= 6``, each through this factor;
  :func:`drivefreq.analysis._engine` ``HOLD_ALIASES``). The first-order
  hold's, ``≈ (πf/fs)³`` (0.4 % at fs/8), are left out;
- the sensor chain, element by element: a leaky integration records
  ``s/(s + 2πF)`` times the ideal integral of the sensed signal (the
  accelerometer integrated to velocity or angle with drift removal); a
  Butterworth low-pass of order n (an anti-alias filter).

:meth:`MeasurementChain.stencil` is the estimator's own smoothing: a
windowed H1 estimate is the true FRF smoothed over neighbouring lines with
the weights ``|A_m|²/Σ|A|²`` of the window's DFT taps ``A_m`` (Hann:
1/6, 2/3, 1/6; derived in :mod:`drivefreq.measure.estimate`), a bias near
sharp resonances that is a property of the chain, not noise. The
per-period estimate of a periodic excitation over whole periods (boxcar),
a stepped sine and a boxcar H1 do not smooth; nor is the smoothing of H2,
Hv and the three-channel estimate a weighted mean of the FRF (they are
ratios of smoothed spectra), so they have no stencil.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from . import _validate as v
from .errors import ParameterError

__all__ = [
    "MeasurementChain",
    "LeakyIntegration",
    "Lowpass",
    "SensorElement",
    "EstimatorStencil",
    "HOLDS",
    "ESTIMATORS",
    "WINDOWS",
    "EXCITATION_KINDS",
    "HEADER_KEYS",
    "OLD_HEADER_KEYS",
    "WINDOW_COSINES",
    "window_taps",
    "parse_sensor_chain",
    "format_sensor_chain",
    "format_number",
    "DECIMAL_NUMBER",
]

Hold = Literal["none", "zero-order", "first-order"]
Estimator = Literal["H1", "H2", "Hv", "periodic", "three-channel", "stepped-sine"]
WindowName = Literal["hann", "hamming", "blackman", "boxcar"]

#: A plain decimal number, as ``repr(float)`` and spreadsheets write it (no NaN/inf words, no ``_``, ASCII).
DECIMAL_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
#: Holds of the command (module docstring).
HOLDS = ("none", "zero-order", "first-order")
#: FRF estimators.
ESTIMATORS = ("H1", "H2", "Hv", "periodic", "three-channel", "stepped-sine")
#: Windows of a Welch estimate (periodic, DFT-even).
WINDOWS = ("hann", "hamming", "blackman", "boxcar")
#: Excitation signals (those of :mod:`drivefreq.measure.signals`).
EXCITATION_KINDS = ("random", "multisine", "chirp", "stepped-sine", "impact")
#: The windows as cosine sums ``w[n] = Σ_m c_m cos(2π m n/N)``: their coefficients ``c_m``.
WINDOW_COSINES: Mapping[str, tuple[float, ...]] = {
    "hann": (0.5, -0.5),
    "hamming": (0.54, -0.46),
    "blackman": (0.42, -0.5, 0.08),
    "boxcar": (1.0,),
}


def window_taps(window: str) -> np.ndarray:
    """The DFT taps ``A_m``, ``m = -M … M``, of a cosine-sum window (per sample; ``A_0 = c_0``, ``A_±m = c_m/2``)."""
    c = WINDOW_COSINES[v.choice("window", window, WINDOWS)]
    half = np.asarray(c[1:]) / 2.0
    return np.concatenate([half[::-1], [c[0]], half])


def format_number(x: float) -> str:
    """The shortest text that reads back to the same float, without a trailing ``.0`` (``2000``, ``0.2``)."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


# ------------------------------------------------------------ the stencil
@dataclass(frozen=True, kw_only=True)
class EstimatorStencil:
    """How an FRF estimator smooths the true FRF over neighbouring frequencies.

    The estimate at line ``f`` is taken as ``Σ_k weights[k] · H(f + offsets_hz[k])``
    (with the measurement chain applied at each point); the fit then compares
    that with the data. Points that would fall at or below 0 Hz are left out
    and the other weights renormalized: a Welch estimate removes each
    segment's mean, so the DC bin of a segment is zero and the first line's
    estimate is the weighted mean of the lines above it alone.

    Parameters
    ----------
    offsets_hz : sequence of float
        Offsets from each line, Hz, finite.
    weights : sequence of float
        One per offset, finite, summing to 1 (a constant FRF is left alone).

    Raises
    ------
    ParameterError
        Empty or unequal sequences, a non-finite value, or weights that do
        not sum to 1.
    """

    offsets_hz: tuple[float, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        off = tuple(v.real_scalar("offsets_hz", x, unit="Hz") for x in np.atleast_1d(self.offsets_hz))
        w = tuple(v.real_scalar("weights", x) for x in np.atleast_1d(self.weights))
        if not off or len(off) != len(w):
            raise ParameterError(
                f"an estimator stencil needs as many weights as offsets_hz (at least one), got "
                f"{len(off)} offsets and {len(w)} weights"
            )
        if abs(sum(w) - 1.0) > 1e-9:
            raise ParameterError(f"the estimator stencil's weights must sum to 1, got {sum(w):.12g}")
        object.__setattr__(self, "offsets_hz", off)
        object.__setattr__(self, "weights", w)

    @classmethod
    def of_window(cls, window: str, line_spacing_hz: float) -> EstimatorStencil | None:
        """The smoothing of a windowed H1 estimate: weights ``|A_m|²/Σ|A|²`` at ``m·Δf``; None for boxcar."""
        df = v.positive("line_spacing_hz", line_spacing_hz, unit="Hz")
        taps = window_taps(window)
        if taps.size == 1:
            return None
        m = taps.size // 2
        k = taps**2 / np.sum(taps**2)
        return cls(offsets_hz=tuple(float(j * df) for j in range(-m, m + 1)), weights=tuple(map(float, k)))

    @classmethod
    def hann_h1(cls, line_spacing_hz: float) -> EstimatorStencil:
        """The Hann-windowed H1 estimate: weights 1/6, 2/3, 1/6 at ``-Δf, 0, +Δf`` (``|W|²`` at the bins)."""
        df = v.positive("line_spacing_hz", line_spacing_hz, unit="Hz")
        return cls(offsets_hz=(-df, 0.0, df), weights=(1 / 6, 2 / 3, 1 / 6))


# ---------------------------------------------------------- sensor elements
@dataclass(frozen=True, kw_only=True)
class LeakyIntegration:
    """An integration with drift removal: the recorded signal is ``1/(s + 2πF)`` of the sensed one.

    Against the ideal integral ``1/s`` (the quantity the FRF names) that is
    the factor ``s/(s + 2πF)``: a high-pass at ``F`` with a phase lead of
    ``arctan(F/f)`` (45° at ``F``, 2.3° a decade above). The rig's
    accelerometer integrated to velocity or angle (:class:`~drivefreq.measure.Accelerometer`).

    Parameters
    ----------
    f_hz : float
        Corner frequency ``F``, Hz, > 0.
    """

    f_hz: float
    kind: ClassVar[str] = "leaky-integration"

    def __post_init__(self) -> None:
        object.__setattr__(self, "f_hz", v.positive("f_hz", self.f_hz, unit="Hz"))

    def factor(self, f_hz: Any) -> np.ndarray:
        """``s/(s + 2πF)`` at ``s = 2πj f``."""
        s = 2j * np.pi * np.asarray(f_hz, float)
        return s / (s + 2.0 * np.pi * self.f_hz)

    def integrator(self) -> tuple[np.ndarray, np.ndarray]:
        """``(num, den)`` of the integration filter itself, ``1/(s + 2πF)`` (highest power first)."""
        return np.ones(1), np.array([1.0, 2.0 * np.pi * self.f_hz])

    def text(self) -> str:
        """The header form, ``leaky-integration:f_hz=0.2``."""
        return f"{self.kind}:f_hz={format_number(self.f_hz)}"


@dataclass(frozen=True, kw_only=True)
class Lowpass:
    """An analog Butterworth low-pass (an anti-alias filter) of *order* with −3 dB at *f_hz*.

    Parameters
    ----------
    f_hz : float
        Corner frequency, Hz, > 0.
    order : int
        Order, >= 1 (default 4).
    """

    f_hz: float
    order: int = 4
    kind: ClassVar[str] = "lowpass"

    def __post_init__(self) -> None:
        object.__setattr__(self, "f_hz", v.positive("f_hz", self.f_hz, unit="Hz"))
        object.__setattr__(self, "order", v.positive_int("order", self.order))

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """``(num, den)`` (highest power first): poles ``ωc e^{jπ(2k+n-1)/(2n)}``, ``k = 1 … n``, gain 1 at DC."""
        n, wc = self.order, 2.0 * np.pi * self.f_hz
        k = np.arange(1, n + 1)
        poles = wc * np.exp(1j * np.pi * (2 * k + n - 1) / (2 * n))
        return np.array([wc**n]), np.real(np.poly(poles))

    def factor(self, f_hz: Any) -> np.ndarray:
        """The filter's response at ``s = 2πj f``."""
        num, den = self.rational()
        s = 2j * np.pi * np.asarray(f_hz, float)
        return np.polyval(num, s) / np.polyval(den, s)

    def text(self) -> str:
        """The header form, ``lowpass:f_hz=400,order=4``."""
        return f"{self.kind}:f_hz={format_number(self.f_hz)},order={self.order}"


#: Any sensor-chain element.
SensorElement = LeakyIntegration | Lowpass
_ELEMENTS: dict[str, tuple[type, dict[str, Callable[[str], Any]], tuple[str, ...]]] = {
    "leaky-integration": (LeakyIntegration, {"f_hz": float}, ("f_hz",)),
    "lowpass": (Lowpass, {"f_hz": float, "order": int}, ("f_hz",)),
}


def parse_sensor_chain(text: str) -> tuple[SensorElement, ...]:
    """Elements separated by ``;``, each ``NAME:key=value,...`` (``leaky-integration:f_hz=0.2``).

    ``none`` is the empty chain; a low-pass's ``order`` defaults to 4.

    Raises
    ------
    ParameterError
        An unknown element or key, a key missing or given twice, a value that
        is not a number (``order``: an integer) or breaks the element's rule.
    """
    text = text.strip()
    if text == "none":
        return ()
    out = []
    for part in text.split(";"):
        name, sep, args = part.strip().partition(":")
        if name not in _ELEMENTS:
            raise ParameterError(
                f"sensor_chain element {part.strip()[:40]!r}: {name[:40]!r} is not one of "
                f"{', '.join(_ELEMENTS)} (elements are NAME:key=value,... separated by ';')",
                parameter="sensor_chain",
            )
        cls, kinds, required = _ELEMENTS[name]
        kw: dict[str, Any] = {}
        for item in args.split(",") if sep and args.strip() else []:
            key, eq, raw = item.partition("=")
            key, raw = key.strip(), raw.strip()
            if key not in kinds or not eq or key in kw:
                raise ParameterError(
                    f"sensor_chain element {part.strip()[:40]!r}: {item.strip()[:20]!r} must be "
                    f"one of {', '.join(k + '=…' for k in kinds)}, each once",
                    parameter="sensor_chain",
                )
            integer = kinds[key] is int
            if not (raw.isascii() and raw.isdigit() and len(raw) <= 9 if integer else DECIMAL_NUMBER.fullmatch(raw)):
                raise ParameterError(
                    f"sensor_chain element {part.strip()[:40]!r}: {key}={raw[:20]!r} is not "
                    f"{'an integer' if integer else 'a number'}",
                    parameter="sensor_chain",
                )
            kw[key] = kinds[key](raw)
        missing = [k for k in required if k not in kw]
        if missing:
            raise ParameterError(
                f"sensor_chain element {part.strip()[:40]!r} needs {', '.join(missing)}", parameter="sensor_chain"
            )
        try:
            out.append(cls(**kw))
        except ParameterError as exc:
            raise ParameterError(
                f"sensor_chain element {part.strip()[:40]!r}: {exc}", parameter="sensor_chain"
            ) from None
    return tuple(out)


def format_sensor_chain(elements: tuple[SensorElement, ...]) -> str:
    """The header form of a sensor chain (the inverse of :func:`parse_sensor_chain`; ``none`` when empty)."""
    return ";".join(e.text() for e in elements) if elements else "none"


# ---------------------------------------------------------------- the chain
#: The header keys of a chain (FRF CSV v1, UFF58 ID lines), in the order they are written.
HEADER_KEYS = (
    "fs_hz",
    "command_hold",
    "estimator",
    "window",
    "nperseg",
    "excitation.kind",
    "excitation.f_lo_hz",
    "excitation.f_hi_hz",
    "amplitude_pct",
    "excitation_rms_a",
    "current_limit_a",
    "sensor_chain",
)
#: Old spellings still read (never written) → the key they stand for.
OLD_HEADER_KEYS: Mapping[str, str] = {
    "excitation_f_lo_hz": "excitation.f_lo_hz",
    "excitation_f_hi_hz": "excitation.f_hi_hz",
    "excitation.rms_a": "excitation_rms_a",
    "excitation.current_limit_a": "current_limit_a",
}


def _number(key: str, raw: str, *, positive: bool) -> float:
    if DECIMAL_NUMBER.fullmatch(raw) is None:
        raise ParameterError(f"{key}={raw[:40]!r} is not a number", parameter=key)
    x = float(raw)
    ok = math.isfinite(x) and (x > 0 if positive else x >= 0)
    if not ok:
        raise ParameterError(
            f"{key}={raw[:40]!r} must be a finite number {'> 0' if positive else '>= 0'}", parameter=key
        )
    return x


@dataclass(frozen=True, kw_only=True)
class MeasurementChain:
    """What a test knows about how its FRF's numbers were made (module docstring).

    Parameters
    ----------
    fs_hz : float, optional
        Sample rate, Hz, > 0 (needed by a zero- or first-order hold).
    command_hold : {"none", "zero-order", "first-order"}, optional
        How the plant saw the sampled command.
    estimator : {"H1", "H2", "Hv", "periodic", "three-channel", "stepped-sine"}, optional
    window : {"hann", "hamming", "blackman", "boxcar"}, optional
        The estimator's window (a per-period estimate over whole periods: boxcar).
    nperseg : int, optional
        Samples per segment (Welch) or per period (periodic), >= 2; the line
        spacing is ``fs_hz/nperseg``.
    excitation_kind : {"random", "multisine", "chirp", "stepped-sine", "impact"}, optional
    excitation_band_hz : (float, float), optional
        The excited band ``(lo, hi)``, Hz, ``0 <= lo < hi``.
    amplitude_pct : float, optional
        Excitation level, % of the current limit (random: RMS; otherwise
        peak), finite, >= 0.
    excitation_rms_a : float, optional
        RMS of the excitation current, A, > 0.
    current_limit_a : float, optional
        The drive's current limit, A, > 0.
    sensor_chain : tuple of LeakyIntegration or Lowpass
        The dynamics between the plant's output and the recorded channel, in
        order (empty: none known).

    Raises
    ------
    ParameterError
        A value that breaks its rule, or a zero- or first-order hold without ``fs_hz``.

    Examples
    --------
    >>> chain = MeasurementChain(fs_hz=2000.0, command_hold="first-order", estimator="H1", window="hann",
    ...                          nperseg=4096, sensor_chain=(LeakyIntegration(f_hz=0.2),))
    >>> chain.header()["sensor_chain"]
    'leaky-integration:f_hz=0.2'
    >>> chain.stencil().weights
    (0.16666666666666666, 0.6666666666666666, 0.16666666666666666)
    """

    fs_hz: float | None = None
    command_hold: Hold | None = None
    estimator: Estimator | None = None
    window: WindowName | None = None
    nperseg: int | None = None
    excitation_kind: str | None = None
    excitation_band_hz: tuple[float, float] | None = None
    amplitude_pct: float | None = None
    excitation_rms_a: float | None = None
    current_limit_a: float | None = None
    sensor_chain: tuple[SensorElement, ...] = field(default=())

    def __post_init__(self) -> None:
        for name, positive in (
            ("fs_hz", True),
            ("amplitude_pct", False),
            ("excitation_rms_a", True),
            ("current_limit_a", True),
        ):
            value = getattr(self, name)
            if value is not None:
                check = v.positive if positive else v.nonnegative
                object.__setattr__(self, name, check(name, value))
        for name, options in (
            ("command_hold", HOLDS),
            ("estimator", ESTIMATORS),
            ("window", WINDOWS),
            ("excitation_kind", EXCITATION_KINDS),
        ):
            if getattr(self, name) is not None:
                v.choice(name, getattr(self, name), options)
        if self.nperseg is not None:
            object.__setattr__(self, "nperseg", v.positive_int("nperseg", self.nperseg, minimum=2))
        if self.excitation_band_hz is not None:
            try:
                lo, hi = self.excitation_band_hz
            except (TypeError, ValueError):
                raise ParameterError(
                    f"excitation_band_hz={self.excitation_band_hz!r} must be a pair (lo, hi) in Hz",
                    parameter="excitation_band_hz",
                ) from None
            lo = v.nonnegative("excitation.f_lo_hz", lo, unit="Hz")
            hi = v.nonnegative("excitation.f_hi_hz", hi, unit="Hz")
            if not hi > lo:
                raise ParameterError(
                    f"the excitation band excitation.f_lo_hz={lo!r} … excitation.f_hi_hz={hi!r} Hz "
                    "is empty; it needs lo < hi",
                    parameter="excitation_band_hz",
                )
            object.__setattr__(self, "excitation_band_hz", (lo, hi))
        elements = tuple(self.sensor_chain)
        for e in elements:
            if not isinstance(e, (LeakyIntegration, Lowpass)):
                raise ParameterError(
                    f"sensor_chain must hold LeakyIntegration or Lowpass elements, got {type(e).__name__}",
                    parameter="sensor_chain",
                )
        object.__setattr__(self, "sensor_chain", elements)
        if self.command_hold in ("zero-order", "first-order") and self.fs_hz is None:
            raise ParameterError(
                f"command_hold={self.command_hold!r} needs fs_hz, the sample rate of the held command",
                parameter="command_hold",
            )

    # ------------------------------------------------------------ the model's side
    @property
    def line_spacing_hz(self) -> float | None:
        """``fs_hz/nperseg``, or None when either is unknown."""
        if self.fs_hz is None or self.nperseg is None:
            return None
        return self.fs_hz / self.nperseg

    def hold_factor(self, f_hz: Any) -> np.ndarray:
        """The command hold's factor at ``f_hz`` (module docstring); 1 for ``none`` or an unknown hold."""
        f = np.asarray(f_hz, float)
        fs = self.fs_hz  # given with every hold (__post_init__)
        if self.command_hold == "first-order" and fs is not None:
            return (np.sinc(f / fs) ** 2).astype(complex)
        if self.command_hold == "zero-order" and fs is not None:
            return np.sinc(f / fs) * np.exp(-1j * np.pi * f / fs)
        return np.ones(f.shape, complex)

    def factor(self, f_hz: Any) -> np.ndarray:
        """What the plant's model is multiplied by at ``f_hz`` (any shape): the hold times every sensor element."""
        f = np.asarray(f_hz, float)
        out = self.hold_factor(f)
        for e in self.sensor_chain:
            out = out * e.factor(f)
        return out

    def stencil(self, line_spacing_hz: float | None = None) -> EstimatorStencil | None:
        """The estimator's smoothing over neighbouring lines, or None (module docstring).

        A windowed (not boxcar) H1 estimate with a known line spacing
        (*line_spacing_hz*, default ``fs_hz/nperseg``): the window's weights
        (:meth:`EstimatorStencil.of_window`). Anything else: None.
        """
        if self.estimator != "H1" or self.window is None:
            return None
        df = self.line_spacing_hz if line_spacing_hz is None else line_spacing_hz
        return None if df is None else EstimatorStencil.of_window(self.window, df)

    # --------------------------------------------------------------- header
    def replace(self, **changes: Any) -> MeasurementChain:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def header(self) -> dict[str, str]:
        """The header entries of the known fields, in the order of :data:`HEADER_KEYS`."""
        out: dict[str, str] = {}
        band = self.excitation_band_hz
        values = {
            "fs_hz": self.fs_hz,
            "command_hold": self.command_hold,
            "estimator": self.estimator,
            "window": self.window,
            "nperseg": self.nperseg,
            "excitation.kind": self.excitation_kind,
            "excitation.f_lo_hz": None if band is None else band[0],
            "excitation.f_hi_hz": None if band is None else band[1],
            "amplitude_pct": self.amplitude_pct,
            "excitation_rms_a": self.excitation_rms_a,
            "current_limit_a": self.current_limit_a,
            "sensor_chain": format_sensor_chain(self.sensor_chain) if self.sensor_chain else None,
        }
        for key in HEADER_KEYS:
            value = values[key]
            if value is not None:
                out[key] = format_number(value) if isinstance(value, float) else str(value)
        return out

    @classmethod
    def from_header(
        cls, entries: Mapping[str, str], *, base: MeasurementChain | None = None
    ) -> tuple[MeasurementChain | None, dict[str, str]]:
        """``(chain, the other entries)`` from header entries (:data:`HEADER_KEYS`, old spellings too).

        The chain is None when *entries* hold no chain key and there is no
        *base*; keys found update *base*. Values are read strictly (module
        docstring of :mod:`drivefreq.measure.frf_io`).

        Raises
        ------
        ParameterError
            A value that breaks its rule, a key given under both spellings,
            or one end of the excitation band without the other; the error's
            ``parameter`` is the header key at fault.
        """
        found: dict[str, tuple[str, str]] = {}
        rest: dict[str, str] = {}
        for key, raw in entries.items():
            new = OLD_HEADER_KEYS.get(key, key)
            if new not in HEADER_KEYS:
                rest[key] = raw
                continue
            if new in found:
                raise ParameterError(
                    f"{key} and {found[new][0]} are the same header entry; give it once", parameter=key
                )
            found[new] = (key, str(raw).strip())
        if not found:
            return base, rest
        kw: dict[str, Any] = {}
        for new, (key, raw) in found.items():
            try:
                kw[new] = _parse(new, raw)
            except ParameterError as exc:
                raise exc.reworded(str(exc).replace(f"{new}=", f"{key}=", 1)) from None
        lo, hi = kw.pop("excitation.f_lo_hz", None), kw.pop("excitation.f_hi_hz", None)
        old = base.excitation_band_hz if base is not None else None
        if (lo is None) != (hi is None) and old is None:
            have, missing = (
                ("excitation.f_lo_hz", "excitation.f_hi_hz")
                if hi is None
                else ("excitation.f_hi_hz", "excitation.f_lo_hz")
            )
            raise ParameterError(
                f"{found[have][0]} needs {missing}: the excitation band has two ends", parameter=found[have][0]
            )
        if lo is not None or hi is not None:
            old_lo, old_hi = old if old is not None else (lo, hi)  # one end alone takes the other from old
            kw["excitation_band_hz"] = (old_lo if lo is None else lo, old_hi if hi is None else hi)
        names = {"excitation.kind": "excitation_kind"}
        kw = {names.get(k, k): val for k, val in kw.items()}
        chain = cls(**kw) if base is None else dataclasses.replace(base, **kw)
        return chain, rest


def _parse(key: str, raw: str) -> Any:
    """One header value (:data:`HEADER_KEYS`) from its text."""
    if key in ("fs_hz", "excitation_rms_a", "current_limit_a"):
        return _number(key, raw, positive=True)
    if key in ("amplitude_pct", "excitation.f_lo_hz", "excitation.f_hi_hz"):
        return _number(key, raw, positive=False)
    if key == "nperseg":
        if not (raw.isascii() and raw.isdigit() and len(raw) <= 18) or int(raw) < 2:
            raise ParameterError(f"nperseg={raw[:40]!r} must be an integer >= 2", parameter=key)
        return int(raw)
    if key == "sensor_chain":
        return parse_sensor_chain(raw)
    options = {"command_hold": HOLDS, "estimator": ESTIMATORS, "window": WINDOWS, "excitation.kind": EXCITATION_KINDS}
    if raw not in options[key]:
        raise ParameterError(f"{key}={raw[:40]!r} must be one of {', '.join(options[key])}", parameter=key)
    return raw
