"""System describing function ``G(jω; a)`` of the nonlinear drive (paper Fig. 9).

The paper validates its nonlinear model "by comparison of the magnitude and
phase data measured under constant sinusoidal input testing with model
predictions" (Fig. 9): for a sinusoidal input of amplitude ``a`` (percent of
the torque limit) the describing function is the ratio of the output's first
harmonic to the input, ``G(jω; a) = Y₁/A``.

Inputs and amplitudes
---------------------
- open-loop drive, ``input="current"``: current command ``a/100 · I_limit``;
  ``G`` = motor velocity per current command (rad/s per A);
- servo, ``input="velocity-command"`` (its default, the servo test of
  Fig. 9): velocity reference of amplitude ``a/100 · I_limit / Kp``, the
  reference whose proportional current demand is ``a`` % of the limit (what
  the limiter sees at frequencies where the loop gain is small, so ``a >
  100`` saturates there first); ``G`` is dimensionless (rad/s per rad/s);
- servo, ``input="current"``: current injected ahead of the limiter,
  ``a/100 · I_limit`` (the test rig's closed-loop measurement).

Two methods
-----------
``"balance"``
    Harmonic balance (:mod:`.balance`): every element replaced by its SIDF at
    the amplitude it sees, iterated to self-consistency. Fast (a 200 × 10
    grid in milliseconds); no distortion figure (``thd`` is None).
``"simulate"``
    Sine-dwell simulation (:mod:`.dwell`): all cases integrated together,
    started from the balance solution, settled, then the first harmonic taken
    over a whole number of periods. Also reports the distortion ``thd``: RMS of
    everything in the signal except its mean and fundamental (harmonics, and
    any subharmonic or unsettled rest) relative to the fundamental's RMS, for
    the output and the motor velocity, whichever is larger — where it is
    large, the describing-function hypothesis fails. Where the harmonic
    balance has several solutions (the jump of the hardening spring at large
    amplitude), both methods follow the branch of an upward frequency sweep
    (:mod:`.balance`), so those cases depend on their lower-frequency
    neighbours in the grid; elsewhere every case is independent of the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from .. import quantities
from ..errors import ParameterError
from ..frf import FRF
from .balance import solve_balance
from .dwell import DwellSettings, sine_dwell_batch

__all__ = ["DescribingFunctionMap", "describing_function_map", "input_amplitudes"]

_OUTPUTS = ("motor-velocity", "load-velocity", "shaft-twist")


@dataclass(frozen=True, kw_only=True, eq=False)
class DescribingFunctionMap:
    """``G(jω; a)`` on a grid of amplitudes × frequencies.

    Attributes
    ----------
    amplitudes_pct : ndarray, shape (n_a,)
        Input amplitudes in percent of the current limit (see module notes).
    f_hz : ndarray, shape (n_f,)
        Frequencies in Hz.
    g : ndarray of complex, shape (n_a, n_f)
        Describing function, output first harmonic per input amplitude
        (convention ``exp(+jωt)``, like :class:`~drivefreq.FRF`); 0 where the
        drive is stuck.
    thd : ndarray, shape (n_a, n_f), or None
        Distortion (a ratio, not percent; NaN where the drive is stuck): the
        larger of the output's and the motor velocity's (the signal at the
        friction and in the servo loop; a filtered output such as the load
        velocity can look clean while the hypothesis fails at the motor).
        None for ``method="balance"``.
    method : {"balance", "simulate"}
    closed_loop : bool
        True for the velocity servo.
    input : {"current", "velocity-command"}
    output : str
        ``motor-velocity``, ``load-velocity`` or ``shaft-twist``.
    input_amplitude : ndarray, shape (n_a,)
        The amplitudes in physical units (A or rad/s).
    current_limit_a : float
    converged : ndarray of bool, shape (n_a, n_f)
        Harmonic balance converged (for ``simulate``: of the starting solution).
    """

    amplitudes_pct: np.ndarray
    f_hz: np.ndarray
    g: np.ndarray
    thd: np.ndarray | None
    method: Literal["balance", "simulate"]
    closed_loop: bool
    input: str
    output: str
    input_amplitude: np.ndarray
    current_limit_a: float
    converged: np.ndarray

    def __post_init__(self) -> None:
        a = v.frozen_array("amplitudes_pct", self.amplitudes_pct)
        f = v.frozen_array("f_hz", self.f_hz)
        g = v.frozen_array("g", self.g, dtype=complex, ndim=2)
        if g.shape != (a.size, f.size):
            raise ParameterError(f"g has shape {g.shape}; expected (n_amplitudes, n_f) = {(a.size, f.size)}")
        if self.thd is not None:
            thd = np.array(self.thd, dtype=float)
            if thd.shape != g.shape:
                raise ParameterError(f"thd has shape {thd.shape}; expected {g.shape}")
            thd.setflags(write=False)
            object.__setattr__(self, "thd", thd)
        conv = np.array(self.converged, dtype=bool)
        if conv.shape != g.shape:
            raise ParameterError(f"converged has shape {conv.shape}; expected {g.shape}")
        conv.setflags(write=False)
        v.choice("method", self.method, ("balance", "simulate"))
        quantities.check_input(self.input)
        v.choice("output", self.output, _OUTPUTS)
        for name, arr in (("amplitudes_pct", a), ("f_hz", f), ("g", g)):
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "converged", conv)
        object.__setattr__(self, "input_amplitude", v.frozen_array("input_amplitude", self.input_amplitude))

    @property
    def mag_db(self) -> np.ndarray:
        """``20 log10 |G|`` (``-inf`` where stuck)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.g))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of ``G`` in degrees, unwrapped along frequency (NaN where stuck)."""
        return np.where(self.g == 0, np.nan, np.degrees(np.unwrap(np.angle(self.g), axis=1)))

    @property
    def unit(self) -> str:
        """Unit of ``G`` (output per input)."""
        return quantities.frf_unit(self.output, self.input)

    def to_frf(self, amplitude_pct: float) -> FRF:
        """The describing function at one amplitude as an :class:`~drivefreq.FRF`.

        Raises
        ------
        ParameterError
            If *amplitude_pct* is not one of :attr:`amplitudes_pct`, or the
            frequencies are not strictly increasing.
        """
        hit = np.flatnonzero(np.isclose(self.amplitudes_pct, amplitude_pct, rtol=1e-12, atol=0))
        if hit.size == 0:
            raise ParameterError(
                f"amplitude_pct={amplitude_pct!r} is not in the map; it has "
                f"{', '.join(f'{a:g}' for a in self.amplitudes_pct)}"
            )
        i = int(hit[0])
        return FRF(
            f_hz=self.f_hz,
            h=self.g[i],
            input=self.input,
            output=self.output,
            metadata={
                "source": f"describing-function:{self.method}",
                "amplitude_pct": f"{self.amplitudes_pct[i]:g}",
                "loop": "closed" if self.closed_loop else "open",
            },
        )

    def to_dict(self) -> dict[str, Any]:
        """The CLI's JSON object: one row per amplitude (``thd`` None for balance)."""
        return {
            "amplitudes_pct": self.amplitudes_pct.tolist(),
            "f_hz": self.f_hz.tolist(),
            "mag_db": self.mag_db.tolist(),
            "phase_deg": self.phase_deg.tolist(),
            "thd": None if self.thd is None else self.thd.tolist(),
            "method": self.method,
            "loop": "closed" if self.closed_loop else "open",
            "input": self.input,
            "output": self.output,
            "unit": self.unit,
            "input_amplitude": self.input_amplitude.tolist(),
            "input_unit": quantities.unit(self.input),
            "current_limit_a": self.current_limit_a,
        }


def _default_input(model: Any, input: str | None) -> str:
    if input is None:
        return "velocity-command" if model.closed_loop else "current"
    v.choice("input", input, ("current", "velocity-command"))
    if input == "velocity-command" and not model.closed_loop:
        raise ParameterError(
            "input='velocity-command' needs a VelocityServo; the open-loop drive is driven by its current command"
        )
    return input


def input_amplitudes(model: Any, amplitudes_pct: Any, *, input: str | None = None) -> np.ndarray:
    """Physical input amplitudes (A or rad/s) for amplitudes in percent of the current limit.

    ``a/100 · I_limit`` for a current input, ``a/100 · I_limit / Kp`` for the
    servo's velocity command (module notes).

    Raises
    ------
    ParameterError
        If an amplitude is not finite and > 0, or the drive has no limiter.
    """
    inp = _default_input(model, input)
    a = v.frozen_array("amplitudes_pct", np.atleast_1d(np.asarray(amplitudes_pct, dtype=float)))
    if np.any(a <= 0):
        raise ParameterError(f"amplitudes_pct={float(a[a <= 0][0])!r} must be > 0 (percent of the current limit)")
    limit = model.current_limit_a
    if not np.isfinite(limit):
        raise ParameterError("the drive has no current limiter, so amplitudes in percent of the limit are undefined")
    scale = limit / 100.0 / (model.proportional_gain if inp == "velocity-command" else 1.0)
    return a * scale


def describing_function_map(
    model: Any,
    f_hz: Any,
    amplitudes_pct: Any,
    *,
    method: Literal["balance", "simulate"] = "balance",
    input: str | None = None,
    output: str = "motor-velocity",
    settings: DwellSettings | None = None,
    progress: Callable[[float], None] | None = None,
) -> DescribingFunctionMap:
    """``G(jω; a)`` of a nonlinear drive or servo by harmonic balance or sine-dwell simulation.

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    f_hz : array_like
        Frequencies in Hz (> 0).
    amplitudes_pct : array_like
        Amplitudes in percent of the current limit (> 0; above 100 allowed).
    method : {"balance", "simulate"}
    input : {"current", "velocity-command"}, optional
        Default ``"current"`` for the drive, ``"velocity-command"`` for the servo.
    output : {"motor-velocity", "load-velocity", "shaft-twist"}
    settings : DwellSettings, optional
        Sine-dwell options (``method="simulate"``); default
        :meth:`DwellSettings.for_frequencies` of ``f_hz``.
    progress : callable, optional
        Called with the completed fraction (0–1) during a simulation.

    Returns
    -------
    DescribingFunctionMap

    Examples
    --------
    >>> from drivefreq.nonlinear import get_nonlinear_axis
    >>> drive = get_nonlinear_axis("base").drive
    >>> m = describing_function_map(drive, [1.0], [10, 100])
    >>> bool(m.mag_db[1, 0] > m.mag_db[0, 0])    # Coulomb friction fades: DC gain rises
    True
    """
    v.choice("method", method, ("balance", "simulate"))
    v.choice("output", output, _OUTPUTS)
    inp = _default_input(model, input)
    f = v.frozen_array("f_hz", np.atleast_1d(np.asarray(f_hz, dtype=float)))
    if np.any(f <= 0):
        raise ParameterError(f"f_hz={float(f[f <= 0][0])!r} must be > 0 Hz")
    a_pct = v.frozen_array("amplitudes_pct", np.atleast_1d(np.asarray(amplitudes_pct, dtype=float)))
    amp = input_amplitudes(model, a_pct, input=inp)
    ff, aa = np.meshgrid(f, amp)
    omega = 2.0 * np.pi * ff.ravel()
    sol = solve_balance(model, ff.ravel(), aa.ravel(), input=inp)
    thd = None
    if method == "balance":
        y = {"motor-velocity": sol.motor_velocity, "load-velocity": sol.load_velocity, "shaft-twist": sol.shaft_twist}[
            output
        ]
    else:
        init = {
            "motor-velocity": sol.motor_velocity,
            "load-velocity": sol.load_velocity,
            "shaft-twist": sol.shaft_twist,
        }
        if model.closed_loop:
            ref = aa.ravel() if inp == "velocity-command" else 0.0
            init["integrator"] = (ref - sol.motor_velocity) / (1j * omega)
        res = sine_dwell_batch(
            model,
            ff.ravel(),
            aa.ravel(),
            input=inp,
            output=output,
            initial=init,
            settings=settings or DwellSettings.for_frequencies(f),
            progress=progress,
        )
        y, thd = res["h1"], res["thd"].reshape(ff.shape)
    g = (y / aa.ravel()).reshape(ff.shape)
    return DescribingFunctionMap(
        amplitudes_pct=a_pct,
        f_hz=f,
        g=g,
        thd=thd,
        method=method,
        closed_loop=bool(model.closed_loop),
        input=inp,
        output=output,
        input_amplitude=amp,
        current_limit_a=float(model.current_limit_a),
        converged=sol.converged.reshape(ff.shape),
    )
