"""The drive with its elements replaced by describing functions, and the self-consistency solver (private).

Both describing-function solvers of the package rest on this module: the
harmonic balance (sinusoidal input, each element's SIDF at the amplitude it
sees, :mod:`.balance`) and the random-input equivalent (Gaussian input, each
element's RIDF at the RMS it sees, :mod:`.equivalent`). With gains ``n``
(limiter), ``bm``, ``bl`` (friction, equivalent viscous), ``ke`` (spring) the
drive at ``s = jω`` is the linear two-inertia drive (Good, Sweet & Strobel
1985, eq. 2, in velocity form)::

    Z  = ke/s + c                     spring + shaft damper, velocity form
    Yl = Jl s + bl + Z,   Ym = Jm s + bm + Z − Z²/Yl
    P  = Kt/Ym                        motor velocity per current after the limiter
    Ωm = P · n · E,   Ωl = Z Ωm / Yl,   ΔΘ = (Ωm − Ωl)/s

where ``E`` is the limiter input: the current command ``U`` (open loop), or
``C (R − Ωm) + U`` in the servo with ``C = Kp + Ki/s``.

The *size* of a signal is what its element's describing function is
evaluated at: the amplitude ``|X|`` at one frequency (harmonic balance; the
cases are one-dimensional), or the RMS ``sqrt(Σ_k |X_k|²)`` over the lines
``k`` of a band whose input amplitudes carry the excitation's spectrum (random
input; the cases have a second axis of lines).

The unknowns of the self-consistency are the sizes of the inputs of those
elements whose describing function changes with size and whose input
depends on the gains: the friction with a Coulomb part, the hardening or
clearance spring, and the limiter inside the servo loop. A viscous friction
or a linear spring has a fixed gain; the open-loop limiter sees the command
itself, so its gain is known before any iteration. They are solved for by
Newton's method on the logarithms of the sizes (:func:`newton_log`),
vectorized over all cases at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = ["Linearized", "newton_log", "SIGNALS", "GAIN_NAMES"]

#: The element inputs, in the order of :meth:`Linearized.solve`'s outputs.
SIGNALS = ("limiter-input", "motor-velocity", "load-velocity", "shaft-twist")
#: The describing-function gains, one per element, in the same order.
GAIN_NAMES = ("limiter", "friction-motor", "friction-load", "spring")

_CAP = 1e300  # a friction's equivalent damping as its input size goes to 0 (stuck), kept finite


class Linearized:
    """The drive of *model* linearized by describing functions, at ``s`` with input amplitudes ``drive``.

    Parameters
    ----------
    model : NonlinearDrive or VelocityServo
    s : ndarray of complex, shape (n,) or (n, n_lines)
        ``jω`` of each case (and line).
    drive : ndarray, shape of ``s``
        Input amplitude of each case (and line), A or rad/s.
    input : {"current", "velocity-command"}
    describing : {"sidf", "ridf"}
        Which describing function of the elements gives the gains.
    """

    def __init__(self, model: Any, s: np.ndarray, drive: np.ndarray, input: str, *, describing: str) -> None:
        d = model.drive
        self.d = d
        self.s = s
        self.closed = bool(model.closed_loop)
        self.ctrl = model.proportional_gain + model.integral_gain / s if self.closed else None
        if input == "velocity-command":
            if not self.closed:
                raise ParameterError(
                    "input='velocity-command' needs a VelocityServo; the open-loop drive has only the current command"
                )
            self.r, self.u = drive.astype(complex), np.zeros(s.shape, complex)
        else:
            self.r, self.u = np.zeros(s.shape, complex), drive.astype(complex)
        self.describing = describing
        self.elements = (d.limiter, d.friction_motor, d.friction_load, d.spring)
        varying = (
            d.limiter is not None and self.closed,
            not d.friction_motor.is_linear,
            not d.friction_load.is_linear,
            not d.spring.is_linear,
        )
        #: indices (into SIGNALS) of the sizes that are unknowns of the self-consistency
        self.unknown = np.flatnonzero(varying)
        # the fixed gains (unused for the unknowns): the open-loop limiter's at the command's own size
        n = s.shape[0]
        self.fixed = np.array(
            [
                np.ones(n) if d.limiter is None else self._gain(0, self.size(self.u)),
                np.full(n, d.friction_motor.viscous_damping),
                np.full(n, d.friction_load.viscous_damping),
                np.full(n, d.spring.linear_stiffness),
            ]
        )

    def size(self, q: np.ndarray) -> np.ndarray:
        """Amplitude (cases only) or RMS over the lines (second axis) of complex amplitudes ``q``."""
        if q.ndim == 1:
            return np.abs(q)
        return np.sqrt((q.real**2 + q.imag**2).sum(axis=-1))

    def _gain(self, k: int | np.integer, size: np.ndarray) -> np.ndarray:
        """Gain of element ``k`` (order of GAIN_NAMES) at input sizes ``size``."""
        el = self.elements[k]
        if el is None:
            return np.ones(size.shape)
        g = np.real(getattr(el, self.describing)(size))
        return np.minimum(g, _CAP) if k in (1, 2) else g

    def gains(self, y: np.ndarray, idx: np.ndarray, *, stuck: np.ndarray | None = None) -> list[np.ndarray]:
        """The four gains of the cases ``idx`` with the unknown sizes at ``exp(y)`` (0 where ``stuck``)."""
        out = list(self.fixed[:, idx])
        for row, k in enumerate(self.unknown):
            size = np.exp(y[row])
            out[k] = self._gain(k, size if stuck is None else np.where(stuck[row], 0.0, size))
        return out

    def solve(self, gains: list[np.ndarray], idx: np.ndarray | slice = slice(None)) -> tuple[np.ndarray, ...]:
        """Complex amplitudes ``(E, Ωm, Ωl, ΔΘ)`` of the cases ``idx`` for per-case gains (module notes)."""
        d, s = self.d, self.s[idx]
        if s.ndim == 2:
            gains = [g[:, None] for g in gains]
        n, bm, bl, ke = gains
        z = ke / s + d.shaft_damping
        yl = d.inertia_load * s + bl + z
        zl = z / yl  # Ωl/Ωm, finite also for bl -> huge
        ym = d.inertia_motor * s + bm + z * (1.0 - zl)
        p = d.torque_constant / ym
        if self.ctrl is not None:  # closed loop
            ctrl = self.ctrl[idx]
            e = (ctrl * self.r[idx] + self.u[idx]) / (1.0 + p * n * ctrl)
        else:
            e = self.u[idx]
        wm = p * n * e
        wl = zl * wm
        return e, wm, wl, (wm - wl) / s

    def sizes(self, gains: list[np.ndarray], idx: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Sizes of all four element inputs, shape (4, n), for per-case gains."""
        return np.array([self.size(q) for q in self.solve(gains, idx)])

    def amplitudes(self, y: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The unknown sizes the linear system produces with its gains at the unknown sizes ``exp(y)``."""
        return self._unknown_sizes(self.solve(self.gains(y, idx), idx))

    def stuck(self, at_floor: np.ndarray) -> np.ndarray:
        """Which unknown sizes (rows of :func:`newton_log`'s result) are stuck frictions: at their floor."""
        return at_floor & ((self.unknown == 1) | (self.unknown == 2))[:, None]

    def stuck_inertias(self, stuck: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(motor, load)`` held at rest, per case; the load moves only through the motor, so a stuck motor holds it."""
        rows = np.zeros((4, stuck.shape[1]), bool)
        rows[self.unknown] = stuck
        return rows[1], rows[2] | rows[1]

    def free_sizes(self) -> np.ndarray:
        """Unknown sizes without the size-dependent parts (limiter slope, viscous friction, ``k1``): the start."""
        if not self.unknown.size:
            return np.empty((0, self.s.shape[0]))
        gains = list(self.fixed)
        if 0 in self.unknown:
            gains[0] = np.full(self.s.shape[0], self.d.limiter.slope)
        return self._unknown_sizes(self.solve(gains))

    def _unknown_sizes(self, q: tuple[np.ndarray, ...]) -> np.ndarray:
        """Sizes of the unknowns' inputs, shape (m, n), from :meth:`solve`'s amplitudes."""
        return np.array([self.size(q[k]) for k in self.unknown])


def newton_log(
    amplitudes: Callable[[np.ndarray, np.ndarray], np.ndarray],
    a0: np.ndarray,
    *,
    tol: float,
    max_iter: int,
    floor_ratio: float = 1e-8,
    y0: np.ndarray | None = None,
    sweeps: int = 4,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Solve ``amplitudes(log a) = a`` for each column by Newton's method in log space.

    ``amplitudes(y, idx)`` maps log-amplitudes ``y`` (shape (m, len(idx)))
    of the cases ``idx`` (indices may repeat) to the amplitudes the linear
    system then produces. ``a0`` (shape (m, n)) is the start (the response
    without the amplitude-dependent terms) and sets the floors
    ``floor_ratio·a0``. Returns ``(y, at_floor, converged, iterations)``; a
    component at its floor with the residual still negative is a stuck
    (zero) amplitude and counts as converged. ``sweeps`` damped fixed-point
    sweeps ``y += (log amplitudes(y) − y)/2`` bring the start near the moving
    solution first; ``y0``, if given, replaces the start ``log a0`` and the
    sweeps.

    The forward-difference Jacobian is evaluated in the same call of
    ``amplitudes`` as the residual (the ``m`` shifted copies stacked as extra
    cases), so an iteration that takes the full step costs one call; the step
    is limited to a factor ``e⁴`` and backtracked (halved up to 7 times)
    until the residual falls.
    """
    m, n = a0.shape
    tiny = np.finfo(float).tiny
    everyone = np.arange(n)
    floor = np.log(np.maximum(a0 * floor_ratio, tiny))
    y = np.log(np.maximum(a0, tiny))
    if m == 0:
        return y, np.zeros((0, n), bool), np.ones(n, bool), 0
    h = 1e-7
    near_floor = floor + 1e-9

    def residual(yv: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(amplitudes(yv, idx), tiny)) - yv

    shifts = np.hstack([np.zeros((m, 1)), h * np.eye(m)])[:, :, None]  # block 0: y; block j + 1: y + h e_j

    def with_jacobian(yv: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = idx.size
        rs = residual((yv[:, None, :] + shifts).reshape(m, -1), np.tile(idx, m + 1)).reshape(m, m + 1, k)
        r = rs[:, 0]
        return r, ((rs[:, 1:] - r[:, None]) / h).transpose(2, 0, 1)  # jac[case, i, j] = ∂r_i/∂y_j

    if y0 is not None:
        y = np.maximum(np.array(y0, dtype=float), floor)
    else:
        for _ in range(sweeps):
            y = np.maximum(y + 0.5 * residual(y, everyone), floor)
    r, jac = with_jacobian(y, everyone)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        at_floor = (y <= near_floor) & (r < 0)
        active = ~((np.abs(r) < tol) | at_floor).all(axis=0)
        if not active.any():
            break
        # the cases still iterating (all of them, as views, until the first ones converge)
        idx = everyone if active.all() else np.flatnonzero(active)
        sel = slice(None) if idx is everyone else idx
        ya, ra, ja = y[:, sel], r[:, sel], jac[sel]
        frozen = at_floor[:, sel]
        if frozen.any():
            # components stuck at their floor keep their value
            ja = np.where(frozen.T[:, :, None], np.eye(m), np.where(frozen.T[:, None, :], 0.0, ja))
            ra = np.where(frozen, 0.0, ra)
        try:
            step = -np.linalg.solve(ja, ra.T[..., None])[..., 0].T
        except np.linalg.LinAlgError:
            step = -ra
        step = np.where(np.isfinite(step), step, 0.0)
        step *= np.minimum(1.0, 4.0 / np.maximum(np.abs(step).max(axis=0), 1e-300))
        norm0 = np.abs(ra).max(axis=0)

        def worse(rt: np.ndarray, sel: Any) -> np.ndarray:
            return np.abs(np.where(frozen[:, sel], 0.0, rt)).max(axis=0) > norm0[sel]  # noqa: B023 - used in this pass

        yt = np.maximum(ya + step, floor[:, sel])
        rt, jt = with_jacobian(yt, idx)  # the full step, which is usually taken
        lam = np.ones(idx.size)
        bad = worse(rt, slice(None))
        for _ in range(7):
            if not bad.any():
                break
            b = np.flatnonzero(bad)
            lam[b] *= 0.5
            yt[:, b] = np.maximum(ya[:, b] + lam[b] * step[:, b], floor[:, idx[b]])
            rt[:, b] = residual(yt[:, b], idx[b])
            bad[b] = worse(rt[:, b], b)
        moved = np.flatnonzero(lam < 1)
        if moved.size:
            rt[:, moved], jt[moved] = with_jacobian(yt[:, moved], idx[moved])
        y[:, sel], r[:, sel], jac[sel] = yt, rt, jt
    at_floor = (y <= near_floor) & (r < 0)
    converged = np.all((np.abs(r) < tol) | at_floor, axis=0)
    return y, at_floor, converged, it
