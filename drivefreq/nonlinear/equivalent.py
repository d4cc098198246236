"""Equivalent linear drives for random excitation (Gaussian random-input describing functions).

A random-excitation FRF measured at some level sees, to first order, a
*linear* drive whose friction, spring and limiter are replaced by their
Gaussian random-input describing functions (RIDF) at the RMS each element
actually sees (Booton's statistical linearization). The RMS values in turn
follow from that linear drive's response spectrum, so the two are iterated to
self-consistency:

1. start from the friction-free drive (viscous damping only, ``k = k1``,
   limiter gain 1);
2. compute the RMS of the limiter input, of both velocities and of the twist
   by integrating ``|H(f)|²·S(f)`` over the excitation band (midpoint rule on
   ``n_points`` lines), where ``S`` is the excitation's power spectral
   density (flat over ``band_hz`` by default);
3. replace each element by its RIDF at its RMS: friction → viscous damping
   ``B + sqrt(2/π)·Fc/σ_v (+ Stribeck term)``, spring → stiffness
   ``k1 + 3 k3 σ_x²``, limiter → gain ``erf(limit/(σ_i √2))``;
4. repeat (Newton on the log-RMS values, as in :mod:`.balance`) until the RMS
   values reproduce themselves to ``tol``.

The result is a :class:`~drivefreq.TwoInertiaDrive` (the analysis tools'
model) plus the numbers behind it. It answers "what linear model would a
random test at this level identify?", the paper's "linearized frequency
response function for a given (small) signal level" (Fig. 2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models.two_inertia import TwoInertiaDrive
from .balance import _System, newton_log

__all__ = ["EquivalentLinear", "equivalent_linear"]


@dataclass(frozen=True, kw_only=True, eq=False)
class EquivalentLinear:
    """The statistically linearized drive at one excitation level.

    Attributes
    ----------
    model : TwoInertiaDrive
        Linear drive as seen from the current *command*: ``Bm``, ``Bl`` are
        the friction RIDFs (equivalent viscous dampings), ``k`` the spring's
        RIDF and ``Kt`` the true torque constant times the limiter gain.
    mechanics : TwoInertiaDrive
        The same with the true ``Kt`` (the response to the current *after*
        the limiter).
    limiter_gain : float
        RIDF of the current limiter (1 without limiter).
    rms : mapping of str to float
        Self-consistent RMS values: ``limiter-input`` (A), ``motor-velocity``,
        ``load-velocity`` (rad/s), ``shaft-twist`` (rad).
    excitation_rms : float
        The excitation level (A for ``current``, rad/s for ``velocity-command``).
    input : str
        ``"current"`` (open loop: the current command; servo: current injected
        ahead of the limiter) or ``"velocity-command"`` (servo).
    band_hz : tuple of float
        Excitation band.
    proportional_gain, integral_gain : float or None
        The servo's PI gains (None for the open-loop drive).
    iterations : int
        Newton iterations used.
    """

    model: TwoInertiaDrive
    mechanics: TwoInertiaDrive
    limiter_gain: float
    rms: Mapping[str, float]
    excitation_rms: float
    input: str
    band_hz: tuple[float, float]
    proportional_gain: float | None
    integral_gain: float | None
    iterations: int

    def frequency_response(self, f_hz: Any, *, output: str = "motor-velocity") -> FRF:
        """Response of the equivalent linear system to the excitation's input.

        For the open-loop drive this is ``model.frequency_response``; for the
        servo the closed loop ``n P/(1 + n P C)`` (injected current) or
        ``n P C/(1 + n P C)`` (velocity command), ``P`` the equivalent plant.

        Parameters
        ----------
        f_hz : array_like
            Frequencies in Hz (> 0 for the servo with an integrator).
        output : {"motor-velocity", "load-velocity", "shaft-twist"}
        """
        f = v.frequencies_hz("f_hz", f_hz)
        if self.proportional_gain is None:
            return self.model.frequency_response(f, output=output, input="current")
        if np.any(f == 0):
            raise ParameterError("f_hz must be > 0 for the closed-loop response")
        index = {"motor-velocity": 1, "load-velocity": 2, "shaft-twist": 3}
        if output not in index:
            raise ParameterError(f"output={output!r} must be one of {', '.join(index)}")
        sys = _linear_system(self, 2 * np.pi * f)
        m = self.mechanics
        gains = (np.full(f.shape, self.limiter_gain), np.full(f.shape, m.damping_motor),
                 np.full(f.shape, m.damping_load), np.full(f.shape, m.stiffness))
        h = sys.solve(gains)[index[output]]
        return FRF(f_hz=f, h=h, input=self.input, output=output,
                   metadata={"source": "equivalent-linear (RIDF)", "excitation_rms": repr(self.excitation_rms)})


class _Servo:
    closed_loop = True

    def __init__(self, drive: Any, kp: float, ki: float) -> None:
        self.drive, self.proportional_gain, self.integral_gain = drive, kp, ki


def _linear_system(eq: EquivalentLinear, omega: np.ndarray) -> _System:
    from .drive import NonlinearDrive
    from .compliance import CubicSpring
    from .elements import Friction

    m = eq.mechanics
    drive = NonlinearDrive(inertia_motor=m.inertia_motor, inertia_load=m.inertia_load,
                           torque_constant=m.torque_constant, spring=CubicSpring(linear_stiffness=m.stiffness),
                           shaft_damping=m.shaft_damping, friction_motor=Friction(viscous_damping=m.damping_motor),
                           friction_load=Friction(viscous_damping=m.damping_load))
    return _System(_Servo(drive, eq.proportional_gain, eq.integral_gain), omega, np.ones_like(omega), eq.input)


def equivalent_linear(model: Any, excitation_rms: float, *, input: str = "current",
                      band_hz: tuple[float, float] = (0.0, 50.0), n_points: int = 4000, tol: float = 1e-10,
                      max_iter: int = 60) -> EquivalentLinear:
    """Self-consistent RIDF-equivalent linear two-inertia drive at one random-excitation level.

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    excitation_rms : float
        RMS of the excitation (> 0): current (A) for ``input="current"``,
        velocity reference (rad/s) for ``input="velocity-command"``. A
        percentage of the current limit ``a`` is ``a/100·limit`` A.
    input : {"current", "velocity-command"}
        Where the excitation enters (see :class:`EquivalentLinear`).
    band_hz : (float, float)
        Band of the flat (band-limited white) excitation spectrum, Hz.
    n_points : int
        Spectral lines of the RMS integrals (midpoint rule).
    tol : float
        Convergence on the log-RMS residual.
    max_iter : int
        Newton iterations.

    Returns
    -------
    EquivalentLinear

    Raises
    ------
    ParameterError
        Bad level, band or input.
    FitError
        The iteration did not converge.

    Examples
    --------
    >>> from drivefreq.nonlinear import get_nonlinear_axis
    >>> axis = get_nonlinear_axis("base")
    >>> eq = equivalent_linear(axis.drive, 0.05 * axis.drive.current_limit_a)   # 5 % RMS, 0-50 Hz
    >>> round(eq.model.damping_motor / axis.linear.damping_motor, 6)          # the nominal level
    1.0
    """
    level = v.positive("excitation_rms", excitation_rms)
    v.choice("input", input, ("current", "velocity-command"))
    try:
        lo, hi = (float(b) for b in band_hz)
    except (TypeError, ValueError):
        raise ParameterError(f"band_hz={band_hz!r} must be a pair (f_lo, f_hi) in Hz") from None
    if not (0.0 <= lo < hi) or not np.isfinite(hi):
        raise ParameterError(f"band_hz={band_hz!r} must satisfy 0 <= f_lo < f_hi < inf")
    npts = v.positive_int("n_points", n_points, minimum=16)
    df = (hi - lo) / npts
    f = lo + (np.arange(npts) + 0.5) * df
    psd = level**2 / (hi - lo)                 # one-sided PSD of the excitation, unit²/Hz
    omega = 2 * np.pi * f
    sys = _System(model, omega, np.ones_like(omega), input)
    d = model.drive

    def rms_of(gains: tuple[np.ndarray, ...]) -> np.ndarray:
        return np.array([np.sqrt(np.sum(np.abs(q) ** 2, axis=-1) * psd * df) for q in sys.solve(gains)])

    def ridf_gains(sig: np.ndarray) -> tuple[np.ndarray, ...]:
        n = np.ones(sig.shape[1]) if d.limiter is None else d.limiter.ridf(sig[0])
        with np.errstate(over="ignore"):
            bm = np.minimum(d.friction_motor.ridf(sig[1]), 1e300)
            bl = np.minimum(d.friction_load.ridf(sig[2]), 1e300)
        return n, bm, bl, d.spring.ridf(sig[3])

    def amplitudes(y: np.ndarray, idx: np.ndarray) -> np.ndarray:
        out = np.empty_like(y)
        for j, col in enumerate(idx):
            g = ridf_gains(np.exp(y[:, j:j + 1]))
            out[:, j] = rms_of(tuple(np.full(npts, float(q[0])) for q in g))
        return out

    slope = 1.0 if d.limiter is None else d.limiter.slope
    free = (np.full(npts, slope), np.full(npts, d.friction_motor.viscous_damping),
            np.full(npts, d.friction_load.viscous_damping), np.full(npts, d.spring.linear_stiffness))
    a0 = rms_of(free)[:, None]
    y, at_floor, converged, it = newton_log(amplitudes, a0, tol=tol, max_iter=max_iter)
    if not converged[0]:
        raise FitError(f"equivalent_linear did not converge in {max_iter} iterations at excitation_rms={level:g}")
    sig = np.where(at_floor, 0.0, np.exp(y))[:, 0]
    n, bm, bl, ke = (float(q[0]) for q in ridf_gains(sig[:, None]))
    if not (np.isfinite(bm) and np.isfinite(bl)) or bm >= 1e300 or bl >= 1e300:
        raise FitError(f"at excitation_rms={level:g} the friction holds the drive at rest (no moving "
                       "equivalent-linear solution); raise the level")
    common = dict(inertia_motor=d.inertia_motor, inertia_load=d.inertia_load, damping_motor=bm, damping_load=bl,
                  stiffness=ke, shaft_damping=d.shaft_damping, gear_ratio=d.gear_ratio)
    closed = bool(model.closed_loop)
    return EquivalentLinear(
        model=TwoInertiaDrive(torque_constant=d.torque_constant * n, **common),
        mechanics=TwoInertiaDrive(torque_constant=d.torque_constant, **common),
        limiter_gain=n, rms=MappingProxyType(dict(zip(("limiter-input", "motor-velocity", "load-velocity",
                                                       "shaft-twist"), (float(s) for s in sig)))),
        excitation_rms=level, input=input, band_hz=(lo, hi),
        proportional_gain=model.proportional_gain if closed else None,
        integral_gain=model.integral_gain if closed else None, iterations=it)
