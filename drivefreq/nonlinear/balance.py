"""Harmonic balance: the paper's "equivalent linear terms" model, iterated to self-consistency.

Each element is replaced by its sinusoidal-input describing function at the
amplitude it actually sees (Good, Sweet & Strobel 1985, "Nonlinear Models":
"replacing the stiffening spring and Coulomb friction nonlinearities with
equivalent linear terms (using an SIDF approach)"; here the limiter too).
With gains ``n`` (limiter), ``bm``, ``bl`` (friction, equivalent viscous),
``ke`` (spring) the drive at ``s = jω`` is the linear two-inertia drive::

    Z  = ke/s + c                     spring + shaft damper, velocity form
    Yl = Jl s + bl + Z,   Ym = Jm s + bm + Z − Z²/Yl
    P  = Kt/Ym                        motor velocity per current after the limiter
    Ωm = P · n · E,   Ωl = Z Ωm / Yl,   ΔΘ = (Ωm − Ωl)/s

where ``E`` is the limiter input: the current command ``U`` (open loop), or
``C (R − Ωm) + U`` in the servo with ``C = Kp + Ki/s``. The amplitudes
``|E|, |Ωm|, |Ωl|, |ΔΘ|`` decide the gains and the gains decide the
amplitudes; the fixed point is found by Newton's method on the logarithms of
the four amplitudes (finite-difference Jacobian, backtracking), vectorized over
all (frequency, amplitude) cases at once.

A friction whose amplitude falls to the floor (``1e-8`` of the
friction-free response) with the residual still pointing down is *stuck*:
the describing-function equation has no moving solution (for pure Coulomb
friction, ``Kt·n·U < 4 Fc/π`` at any frequency), and the amplitude is set
to 0 (infinite equivalent damping).

Several solutions: at large amplitude the hardening spring bends the
resonance over and the equations have up to three solutions in a band of
frequencies (the jump phenomenon). Newton from the friction-free start may
stall there; such cases are continued from the converged case of the same
amplitude at the next lower frequency, in small geometric steps of frequency
— the branch an upward sine sweep follows (with no converged case, from half
the frequency). The sine-dwell simulation starts from this solution, so both
methods report the same branch when it is stable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["BalanceSolution", "solve_balance", "newton_log"]

_NAMES = ("limiter", "motor-velocity", "load-velocity", "shaft-twist")


@dataclass(frozen=True, kw_only=True, eq=False)
class BalanceSolution:
    """Self-consistent first harmonics of every signal, one entry per case.

    Attributes
    ----------
    limiter_input, motor_velocity, load_velocity, shaft_twist : ndarray of complex
        Complex amplitudes (convention ``Im(X e^{jωt})`` for an input
        ``Im(A e^{jωt})``) of the limiter input (A), the velocities (rad/s) and
        the twist (rad).
    gains : mapping of str to ndarray
        The describing-function gains at the solution: ``limiter`` (1),
        ``friction-motor``, ``friction-load`` (N·m·s/rad), ``spring`` (N·m/rad).
    converged : ndarray of bool
        Newton converged (or the solution is stuck, which is exact).
    stuck_motor, stuck_load : ndarray of bool
        The describing-function equation has no moving solution for that inertia.
    iterations : int
        Newton iterations used.
    """

    limiter_input: np.ndarray
    motor_velocity: np.ndarray
    load_velocity: np.ndarray
    shaft_twist: np.ndarray
    gains: Mapping[str, np.ndarray]
    converged: np.ndarray
    stuck_motor: np.ndarray
    stuck_load: np.ndarray
    iterations: int


class _System:
    """The equivalent linear system of a model at ``omega`` for given input amplitudes."""

    def __init__(self, model: Any, omega: np.ndarray, amplitude: np.ndarray, input: str) -> None:
        d = model.drive
        self.d = d
        self.s = 1j * omega
        self.closed = bool(model.closed_loop)
        if self.closed:
            self.ctrl = model.proportional_gain + model.integral_gain / self.s
        if input == "velocity-command":
            if not self.closed:
                raise ParameterError("input='velocity-command' needs a VelocityServo; the open-loop drive has "
                                     "only the current command")
            self.r, self.u = amplitude.astype(complex), np.zeros_like(amplitude, dtype=complex)
        else:
            self.r, self.u = np.zeros_like(amplitude, dtype=complex), amplitude.astype(complex)

    def gains(self, amp: np.ndarray) -> tuple[np.ndarray, ...]:
        d = self.d
        n = np.ones(amp.shape[1]) if d.limiter is None else d.limiter.sidf(amp[0]).real
        with np.errstate(over="ignore"):
            bm = np.minimum(d.friction_motor.sidf(amp[1]).real, 1e300)
            bl = np.minimum(d.friction_load.sidf(amp[2]).real, 1e300)
        ke = d.spring.sidf(amp[3]).real
        return n, bm, bl, ke

    def solve(self, gains: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        n, bm, bl, ke = gains
        d, s = self.d, self.s
        z = ke / s + d.shaft_damping
        yl = d.inertia_load * s + bl + z
        zl = z / yl                        # Ωl/Ωm, finite also for bl -> huge
        ym = d.inertia_motor * s + bm + z * (1.0 - zl)
        p = d.torque_constant / ym
        if self.closed:
            loop = p * n * self.ctrl
            e = (self.ctrl * self.r + self.u) / (1.0 + loop)
        else:
            e = self.u
        wm = p * n * e
        wl = zl * wm
        return e, wm, wl, (wm - wl) / s

    def amplitudes(self, y: np.ndarray) -> np.ndarray:
        """Amplitudes the linear system produces with the gains at amplitudes ``exp(y)``."""
        return np.array([np.abs(q) for q in self.solve(self.gains(np.exp(y)))])

    def subset(self, idx: np.ndarray) -> _System:
        """The same system restricted to the cases ``idx``."""
        sub = _System.__new__(_System)
        sub.__dict__.update(self.__dict__)
        sub.s, sub.r, sub.u = self.s[idx], self.r[idx], self.u[idx]
        if self.closed:
            sub.ctrl = self.ctrl[idx]
        return sub


def solve_balance(model: Any, f_hz: Any, amplitude: Any, *, input: str = "current",
                  tol: float = 1e-10, max_iter: int = 60) -> BalanceSolution:
    """Solve the harmonic balance for each case ``(f_hz[i], amplitude[i])``.

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    f_hz : array_like, shape (n,)
        Frequencies in Hz (> 0).
    amplitude : ndarray, shape (n,)
        Input amplitude: current command (A) for ``input="current"`` (the
        servo: injected current), velocity reference (rad/s) for
        ``input="velocity-command"``.
    input : {"current", "velocity-command"}
    tol : float
        Convergence on the log-amplitude residual (relative amplitude error).
    max_iter : int
        Newton iterations.

    Returns
    -------
    BalanceSolution
        Read-only arrays, one entry per case.

    Raises
    ------
    ParameterError
        Frequencies not > 0, amplitudes not >= 0, shapes that differ, or
        ``input="velocity-command"`` for the open-loop drive.
    """
    f = v.frozen_array("f_hz", np.atleast_1d(np.asarray(f_hz, dtype=float)))
    amplitude = v.frozen_array("amplitude", np.atleast_1d(np.asarray(amplitude, dtype=float)))
    if f.shape != amplitude.shape:
        raise ParameterError(f"f_hz has shape {f.shape} but amplitude has {amplitude.shape}; they must match")
    if np.any(f <= 0) or np.any(amplitude < 0):
        raise ParameterError("f_hz must be > 0 Hz and amplitude >= 0 for every case")
    v.choice("input", input, ("current", "velocity-command"))
    omega = 2.0 * np.pi * f
    sys = _System(model, omega, amplitude, input)
    d = model.drive
    # friction-free (viscous only) response: start of the iteration and scale of the floors
    a0 = np.array([np.abs(q) for q in sys.solve(_free_gains(d, omega))])

    y, at_floor, converged, it = newton_log(lambda yv, idx: sys.subset(idx).amplitudes(yv), a0, tol=tol,
                                            max_iter=max_iter)
    # Where the equations have several solutions (the jump of the hardening spring) Newton from the
    # friction-free start can stall between them. Those cases are continued from a converged case
    # (same amplitude, next lower frequency: the branch an upward sine sweep follows), stepping
    # frequency and amplitude geometrically towards the target and re-solving at each step; with no
    # converged case at all, from half the frequency at the same amplitude (again an upward sweep).
    def solve(om: np.ndarray, am: np.ndarray, y_start: np.ndarray | None) -> tuple[np.ndarray, ...]:
        sub = _System(model, om, am, input)
        a_free = np.array([np.abs(q) for q in sub.solve(_free_gains(d, om))])
        return newton_log(lambda yv, idx: sub.subset(idx).amplitudes(yv), a_free, tol=tol, max_iter=max_iter,
                          y0=y_start)[:3]

    for _ in range(2):
        bad = np.flatnonzero(~converged)
        if bad.size == 0:
            break
        src = np.array([_neighbour(i, omega, amplitude, converged) for i in bad])
        om0, am0 = omega[src], amplitude[src]
        y_start = y[:, src].copy()
        lone = src < 0
        if lone.any():
            om0[lone], am0[lone] = 0.5 * omega[bad[lone]], amplitude[bad[lone]]
            y_start[:, lone], _, ok = solve(om0[lone], am0[lone], None)
            if not ok.all():
                keep = ~lone
                keep[np.flatnonzero(lone)[ok]] = True
                bad, om0, am0, y_start = bad[keep], om0[keep], am0[keep], y_start[:, keep]
        if bad.size == 0:
            break
        steps = 12
        for k in range(1, steps + 1):
            w = k / steps
            y_start, fb, cb = solve(om0 ** (1 - w) * omega[bad] ** w, am0 ** (1 - w) * amplitude[bad] ** w, y_start)
        y[:, bad], at_floor[:, bad], converged[bad] = y_start, fb, cb
    amp = np.exp(y)
    amp[1:3] = np.where(at_floor[1:3], 0.0, amp[1:3])
    gains = sys.gains(np.where(amp > 0, amp, 0.0))
    sol = sys.solve(gains)
    stuck_m, stuck_l = at_floor[1], at_floor[2]
    arrays = dict(limiter_input=sol[0], motor_velocity=np.where(stuck_m, 0.0, sol[1]),
                  load_velocity=np.where(stuck_l, 0.0, sol[2]), shaft_twist=sol[3], converged=converged,
                  stuck_motor=stuck_m, stuck_load=stuck_l)
    names = ("limiter", "friction-motor", "friction-load", "spring")
    gains_ro = {name: np.array(g, dtype=float) for name, g in zip(names, gains)}
    for arr in (*arrays.values(), *gains_ro.values()):
        arr.setflags(write=False)
    return BalanceSolution(**arrays, iterations=it, gains=MappingProxyType(gains_ro))


def newton_log(amplitudes: Any, a0: np.ndarray, *, tol: float, max_iter: int, floor_ratio: float = 1e-8,
               y0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Solve ``amplitudes(log a) = a`` for each column by Newton's method in log space.

    ``amplitudes(y, idx)`` maps log-amplitudes ``y`` (shape (m, len(idx)))
    of the cases ``idx`` to the amplitudes the linear system then produces.
    ``a0`` (shape (m, n)) is the start (the response without the amplitude-
    dependent terms) and sets the floors ``floor_ratio·a0``. Returns
    ``(y, at_floor, converged, iterations)``; a component at its floor with the
    residual still negative is a stuck (zero) amplitude and counts as converged.
    ``y0``, if given, replaces the start ``log a0`` (and the fixed-point sweeps).
    """
    m = a0.shape[0]
    tiny = np.finfo(float).tiny
    everyone = np.arange(a0.shape[1])
    floor = np.log(np.maximum(a0 * floor_ratio, tiny))
    y = np.log(np.maximum(a0, tiny))

    def residual(yv: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(amplitudes(yv, idx), tiny)) - yv

    if y0 is not None:
        y = np.maximum(np.array(y0, dtype=float), floor)
    else:
        # a few damped fixed-point sweeps bring the start near the moving solution
        for _ in range(4):
            y = np.maximum(y + 0.5 * residual(y, everyone), floor)
    r = residual(y, everyone)
    eye = np.eye(m)
    it = 0
    for it in range(1, max_iter + 1):
        at_floor = (y <= floor + 1e-9) & (r < 0)
        active = ~np.all((np.abs(r) < tol) | at_floor, axis=0)
        if not active.any():
            break
        idx = np.flatnonzero(active)
        ya, ra = y[:, idx], r[:, idx]
        frozen = at_floor[:, idx]
        jac = np.empty((idx.size, m, m))
        h = 1e-7
        for j in range(m):
            yp = ya.copy()
            yp[j] += h
            jac[:, :, j] = ((residual(yp, idx) - ra) / h).T
        # components stuck at their floor keep their value
        jac = np.where(frozen.T[:, :, None], eye[None], np.where(frozen.T[:, None, :], 0.0, jac))
        rhs = np.where(frozen, 0.0, -ra).T
        try:
            step = np.linalg.solve(jac, rhs[..., None])[..., 0].T
        except np.linalg.LinAlgError:
            step = rhs.T.copy()
        step = np.where(np.isfinite(step), step, 0.0)
        step *= np.minimum(1.0, 4.0 / np.maximum(np.max(np.abs(step), axis=0), 1e-300))
        norm0 = np.max(np.abs(np.where(frozen, 0.0, ra)), axis=0)
        lam = np.ones(idx.size)
        for _ in range(8):
            yt = np.maximum(ya + lam * step, floor[:, idx])
            rt = residual(yt, idx)
            bad = np.max(np.abs(np.where(frozen, 0.0, rt)), axis=0) > norm0
            if not bad.any():
                break
            lam = np.where(bad, 0.5 * lam, lam)
        y[:, idx], r[:, idx] = yt, rt
    at_floor = (y <= floor + 1e-9) & (r < 0)
    converged = np.all((np.abs(r) < tol) | at_floor, axis=0)
    return y, at_floor, converged, it


def _free_gains(d: Any, omega: np.ndarray) -> tuple[np.ndarray, ...]:
    """Gains of the drive without its amplitude-dependent parts (limiter slope, viscous friction, k1)."""
    return (np.full_like(omega, 1.0 if d.limiter is None else d.limiter.slope),
            np.full_like(omega, d.friction_motor.viscous_damping), np.full_like(omega, d.friction_load.viscous_damping),
            np.full_like(omega, d.spring.linear_stiffness))


def _neighbour(i: int, omega: np.ndarray, amplitude: np.ndarray, converged: np.ndarray) -> int:
    """A converged case to continue case ``i`` from (-1 if none).

    Preferably the same amplitude at the nearest lower frequency, else the same frequency at the
    nearest lower amplitude, else the nearest converged case in log frequency and amplitude.
    """
    ok = np.flatnonzero(converged)
    if ok.size == 0:
        return -1
    for same, key in ((amplitude[ok] == amplitude[i], omega), (omega[ok] == omega[i], amplitude)):
        cand = ok[same & (key[ok] < key[i])]
        if cand.size:
            return int(cand[np.argmax(key[cand])])
    dist = np.abs(np.log(omega[ok] / omega[i])) + np.abs(np.log(amplitude[ok] / amplitude[i]))
    return int(ok[np.argmin(dist)])
