"""Harmonic balance: the paper's "equivalent linear terms" model, iterated to self-consistency.

Each element is replaced by its sinusoidal-input describing function at the
amplitude it actually sees (Good, Sweet & Strobel 1985, "Nonlinear Models":
"replacing the stiffening spring and Coulomb friction nonlinearities with
equivalent linear terms (using an SIDF approach)"; here the limiter too).
The linearized drive (the two-inertia drive of eq. 2 with the describing
functions' gains) and the Newton solver on the log-amplitudes, vectorized
over all (frequency, amplitude) cases at once, are those of
:mod:`._linearized`, which the random-input equivalent shares; here the gains
are SIDFs and the sizes are amplitudes ``|E|, |Ωm|, |Ωl|, |ΔΘ|``.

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
from ._linearized import GAIN_NAMES, Linearized, newton_log

__all__ = ["BalanceSolution", "solve_balance"]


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


def solve_balance(
    model: Any, f_hz: Any, amplitude: Any, *, input: str = "current", tol: float = 1e-10, max_iter: int = 60
) -> BalanceSolution:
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
    lin = Linearized(model, 1j * omega, amplitude, input, describing="sidf")
    # friction-free (viscous only) response: start of the iteration and scale of the floors
    y, at_floor, converged, it = newton_log(lin.amplitudes, lin.free_sizes(), tol=tol, max_iter=max_iter)

    # Where the equations have several solutions (the jump of the hardening spring) Newton from the
    # friction-free start can stall between them. Those cases are continued from a converged case
    # (same amplitude, next lower frequency: the branch an upward sine sweep follows), stepping
    # frequency and amplitude geometrically towards the target and re-solving at each step; with no
    # converged case at all, from half the frequency at the same amplitude (again an upward sweep).
    def solve(om: np.ndarray, am: np.ndarray, y_start: np.ndarray | None) -> tuple[np.ndarray, ...]:
        sub = Linearized(model, 1j * om, am, input, describing="sidf")
        return newton_log(sub.amplitudes, sub.free_sizes(), tol=tol, max_iter=max_iter, y0=y_start)[:3]

    for _ in range(2):
        bad = np.flatnonzero(~converged)
        if bad.size == 0:
            break
        src = np.array([_neighbour(int(i), omega, amplitude, converged) for i in bad])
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
    stuck = lin.stuck(at_floor)
    gains = lin.gains(y, np.arange(f.size), stuck=stuck)
    sol = lin.solve(gains)
    stuck_m, stuck_l = lin.stuck_inertias(stuck)
    arrays = dict(
        limiter_input=sol[0],
        motor_velocity=np.where(stuck_m, 0.0, sol[1]),
        load_velocity=np.where(stuck_l, 0.0, sol[2]),
        shaft_twist=sol[3],
        converged=converged,
        stuck_motor=stuck_m,
        stuck_load=stuck_l,
    )
    gains_ro = {name: np.array(g, dtype=float) for name, g in zip(GAIN_NAMES, gains)}
    for arr in (*arrays.values(), *gains_ro.values()):
        arr.setflags(write=False)
    return BalanceSolution(**arrays, iterations=it, gains=MappingProxyType(gains_ro))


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
