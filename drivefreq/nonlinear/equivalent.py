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
   density (flat over ``band_hz``);
3. replace each element by its RIDF at its RMS: friction → viscous damping
   ``B + sqrt(2/π)·Fc/σ_v (+ Stribeck term)``, spring → stiffness
   ``k1 + 3 k3 σ_x²``, limiter → gain ``erf(limit/(σ_i √2))``;
4. repeat (Newton on the log-RMS values, the solver the harmonic balance
   uses, :mod:`._linearized`) until the RMS values reproduce themselves to
   ``tol``.

This is the package's one random-input solver. :class:`RandomExcitation`
holds what does not change while a fit varies the drive (the levels, the
bands and their quadrature lines); :func:`equivalent_gains` solves all its
levels at once (one vectorized Newton iteration for all levels, the
Jacobian's columns evaluated in the same pass), which is what the fit's
nonlinear candidates call in every residual. :func:`equivalent_linear` is
the one-level view as a :class:`~drivefreq.TwoInertiaDrive` (the analysis
tools' model) plus the numbers behind it. It answers "what linear model would
a random test at this level identify?", the paper's "linearized frequency
response function for a given (small) signal level" (Fig. 2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models.two_inertia import TwoInertiaDrive
from ._linearized import GAIN_NAMES, SIGNALS, Linearized, newton_log

__all__ = ["RandomExcitation", "EquivalentGains", "equivalent_gains", "EquivalentLinear", "equivalent_linear"]


@dataclass(frozen=True, kw_only=True, eq=False)
class RandomExcitation:
    """Band-limited white random excitations at one or more levels, prepared for :func:`equivalent_gains`.

    Everything here is independent of the drive, so a fit builds it once and
    solves the equivalent of every trial drive against it.

    Parameters
    ----------
    excitation_rms : float or array_like, shape (n_levels,)
        RMS of each excitation (> 0): current (A) for ``input="current"``,
        velocity reference (rad/s) for ``input="velocity-command"``.
    band_hz : (float, float) or array_like, shape (n_levels, 2)
        Band of the flat spectrum, one pair for all levels or one per level, Hz.
    input : {"current", "velocity-command"}
        Where the excitation enters (see :class:`EquivalentLinear`).
    n_points : int
        Spectral lines of the RMS integrals (midpoint rule), >= 16.

    Attributes
    ----------
    f_hz : ndarray, shape (n_levels, n_points)
        The midpoint lines of each band.
    line_amplitude : ndarray, shape (n_levels,)
        Amplitude per line, ``rms/sqrt(n_points)``: the sum of a response's
        ``|H|²`` times its square is the response's variance
        (``∫|H|² S df`` with ``S = rms²/(f_hi − f_lo)``).
    """

    excitation_rms: Any
    band_hz: Any = (0.0, 50.0)
    input: str = "current"
    n_points: int = 4000
    f_hz: np.ndarray = field(init=False, repr=False)
    line_amplitude: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            rms = np.array(self.excitation_rms, dtype=float, ndmin=1)
        except (TypeError, ValueError):
            rms = np.zeros(0)
        if rms.ndim != 1 or rms.size == 0 or not np.all(np.isfinite(rms) & (rms > 0)):
            raise ParameterError(f"excitation_rms={self.excitation_rms!r} must be finite and > 0 (one value per level)")
        v.choice("input", self.input, ("current", "velocity-command"))
        npts = v.positive_int("n_points", self.n_points, minimum=16)
        try:
            band = np.array(self.band_hz, dtype=float)
        except (TypeError, ValueError):
            band = np.zeros(0)
        if band.shape == (2,):
            band = np.tile(band, (rms.size, 1))
        if band.shape != (rms.size, 2):
            raise ParameterError(f"band_hz={self.band_hz!r} must be a pair (f_lo, f_hi) in Hz, or one pair per level")
        lo, hi = band[:, 0], band[:, 1]
        if not (np.all(lo >= 0) and np.all(lo < hi) and np.all(np.isfinite(hi))):
            raise ParameterError(f"band_hz={self.band_hz!r} must satisfy 0 <= f_lo < f_hi < inf")
        f = lo[:, None] + (np.arange(npts) + 0.5) * ((hi - lo) / npts)[:, None]
        for name, arr in (
            ("excitation_rms", rms),
            ("band_hz", band),
            ("f_hz", f),
            ("line_amplitude", rms / np.sqrt(npts)),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "n_points", npts)


@dataclass(frozen=True, kw_only=True, eq=False)
class EquivalentGains:
    """The RIDF gains of a drive's elements at each level of a :class:`RandomExcitation`.

    Attributes
    ----------
    gains : mapping of str to ndarray, shape (n_levels,)
        ``limiter`` (1), ``friction-motor``, ``friction-load`` (equivalent
        viscous dampings, N·m·s/rad; 1e300 where stuck), ``spring`` (N·m/rad).
    rms : mapping of str to ndarray, shape (n_levels,)
        Self-consistent RMS values: ``limiter-input`` (A), ``motor-velocity``,
        ``load-velocity`` (rad/s), ``shaft-twist`` (rad).
    converged : ndarray of bool
        Newton converged at that level.
    stuck : ndarray of bool
        The friction holds the drive at rest at that level (no moving solution).
    iterations : int
        Newton iterations used.
    """

    gains: Mapping[str, np.ndarray]
    rms: Mapping[str, np.ndarray]
    converged: np.ndarray
    stuck: np.ndarray
    iterations: int


def equivalent_gains(
    model: Any,
    excitation: RandomExcitation,
    *,
    start: EquivalentGains | None = None,
    tol: float = 1e-10,
    max_iter: int = 60,
) -> EquivalentGains:
    """Self-consistent RIDF gains of a drive or servo at every level of *excitation* (module notes).

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    excitation : RandomExcitation
    start : EquivalentGains, optional
        The solution for a nearby drive at the same excitation (a fit's
        previous trial), to start Newton's iteration from its RMS values
        instead of the friction-free drive's: the same solution to ``tol``,
        in fewer iterations (for the base axis, 2–3 instead of 4 after a
        change of one parameter by 0.001–5 %).
    tol : float
        Convergence on the log-RMS residual.
    max_iter : int
        Newton iterations.

    Returns
    -------
    EquivalentGains
        Levels that did not converge or are stuck are flagged, not raised
        (:func:`equivalent_linear` raises for them).

    Raises
    ------
    ParameterError
        ``input="velocity-command"`` for the open-loop drive, or a *start*
        for another number of levels.
    """
    s = 2j * np.pi * excitation.f_hz
    lines = np.broadcast_to(excitation.line_amplitude[:, None], s.shape)
    lin = Linearized(model, s, lines, excitation.input, describing="ridf")
    y0 = None
    if start is not None:
        if start.converged.shape != (s.shape[0],):
            raise ParameterError(f"start has {start.converged.size} levels; the excitation has {s.shape[0]}")
        with np.errstate(divide="ignore"):  # a stuck start (RMS 0) starts at the floor
            y0 = np.log([start.rms[SIGNALS[k]] for k in lin.unknown]).reshape(lin.unknown.size, -1)
    # Newton straight from the friction-free drive (no fixed-point sweeps): the random-input gains vary
    # smoothly with the RMS values, so the iteration converges from there in a few steps
    y, at_floor, converged, it = newton_log(
        lin.amplitudes, lin.free_sizes(), tol=tol, max_iter=max_iter, sweeps=0, y0=y0
    )
    stuck = lin.stuck(at_floor)
    gains = lin.gains(y, np.arange(s.shape[0]), stuck=stuck)
    rms = lin.sizes(gains)
    stuck_m, stuck_l = lin.stuck_inertias(stuck)
    rms[1:3] = np.where([stuck_m, stuck_l], 0.0, rms[1:3])
    out = {name: dict(zip(keys, vals)) for name, keys, vals in (("gains", GAIN_NAMES, gains), ("rms", SIGNALS, rms))}
    for arr in (*out["gains"].values(), *out["rms"].values(), converged, stuck_m):
        arr.setflags(write=False)
    return EquivalentGains(
        gains=MappingProxyType(out["gains"]),
        rms=MappingProxyType(out["rms"]),
        converged=converged,
        stuck=stuck_m,
        iterations=it,
    )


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
        h = _closed_loop(self, 2j * np.pi * f)[index[output]]
        return FRF(
            f_hz=f,
            h=h,
            input=self.input,
            output=output,
            metadata={"source": "equivalent-linear (RIDF)", "excitation_rms": repr(self.excitation_rms)},
        )


def _closed_loop(eq: EquivalentLinear, s: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(E, Ωm, Ωl, ΔΘ)`` per unit input of the servo around the equivalent plant (``Kt·n``: ``n P`` in the loop)."""
    from .compliance import CubicSpring
    from .drive import NonlinearDrive, VelocityServo
    from .elements import Friction

    m = eq.model
    plant = NonlinearDrive(
        inertia_motor=m.inertia_motor,
        inertia_load=m.inertia_load,
        torque_constant=m.torque_constant,
        spring=CubicSpring(linear_stiffness=m.stiffness),
        shaft_damping=m.shaft_damping,
        friction_motor=Friction(viscous_damping=m.damping_motor),
        friction_load=Friction(viscous_damping=m.damping_load),
    )
    servo = VelocityServo(
        drive=plant,
        proportional_gain=eq.proportional_gain,  # type: ignore[arg-type]  # the servo: its PI gains are set (checked by the caller)
        integral_gain=eq.integral_gain,  # type: ignore[arg-type]  # as above
    )
    lin = Linearized(servo, s, np.ones(s.shape), eq.input, describing="ridf")
    return lin.solve(list(lin.fixed))


def equivalent_linear(
    model: Any,
    excitation_rms: float,
    *,
    input: str = "current",
    band_hz: tuple[float, float] = (0.0, 50.0),
    n_points: int = 4000,
    tol: float = 1e-10,
    max_iter: int = 60,
) -> EquivalentLinear:
    """Self-consistent RIDF-equivalent linear two-inertia drive at one random-excitation level.

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    excitation_rms : float
        RMS of the excitation (> 0): current (A) for ``input="current"``,
        velocity reference (rad/s) for ``input="velocity-command"``. A
        percentage of the current limit ``a`` is ``a/100·limit`` A.
    input, band_hz, n_points
        The excitation, as for :class:`RandomExcitation` (one level).
    tol, max_iter
        As for :func:`equivalent_gains`.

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
    exc = RandomExcitation(excitation_rms=level, band_hz=band_hz, input=input, n_points=n_points)
    band = (float(exc.band_hz[0, 0]), float(exc.band_hz[0, 1]))
    sol = equivalent_gains(model, exc, tol=tol, max_iter=max_iter)
    if not sol.converged[0]:
        raise FitError(f"equivalent_linear did not converge in {max_iter} iterations at excitation_rms={level:g}")
    if sol.stuck[0]:
        raise FitError(
            f"at excitation_rms={level:g} the friction holds the drive at rest (no moving "
            "equivalent-linear solution); raise the level"
        )
    n, bm, bl, ke = (float(sol.gains[name][0]) for name in GAIN_NAMES)
    d = model.drive
    common = dict(
        inertia_motor=d.inertia_motor,
        inertia_load=d.inertia_load,
        damping_motor=bm,
        damping_load=bl,
        stiffness=ke,
        shaft_damping=d.shaft_damping,
        gear_ratio=d.gear_ratio,
    )
    closed = bool(model.closed_loop)
    return EquivalentLinear(
        model=TwoInertiaDrive(torque_constant=d.torque_constant * n, **common),
        mechanics=TwoInertiaDrive(torque_constant=d.torque_constant, **common),
        limiter_gain=n,
        rms=MappingProxyType({name: float(sol.rms[name][0]) for name in SIGNALS}),
        excitation_rms=level,
        input=input,
        band_hz=band,
        proportional_gain=model.proportional_gain if closed else None,
        integral_gain=model.integral_gain if closed else None,
        iterations=sol.iterations,
    )
