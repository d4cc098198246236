"""The nonlinear effects' block of the compiled residual (private).

See :class:`Equivalent`; the building blocks are :mod:`drivefreq.analysis._kernels`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FitError
from ..models.two_inertia import TwoInertiaDrive
from ._kernels import (
    DRIVE_PARAMETERS,
    FD_STEP,
    Block,
    complex_step,
    rational,
    two_inertia_coefficients,
)

if TYPE_CHECKING:
    from .nonlinear import ExcitationLevel

__all__: list[str] = []


class Equivalent(Block):
    """The two-inertia drive seen through the RIDF equivalent at each current-input FRF's level.

    Per evaluation: one self-consistent solve of all levels
    (:func:`drivefreq.nonlinear.equivalent_gains` on the excitation prepared
    once, :func:`~drivefreq.analysis.nonlinear.level_excitation`) gives the
    RMS values ``σ = e^y`` (motor velocity, twist) and so the equivalent
    ``Bm, k, Kt`` of each level; the responses are the closed form at those
    parameters.
    Derivatives: ``q(y, θ)`` (the equivalent parameters from the RIDFs at
    fixed σ) is differentiated by differences of the elements' RIDFs, the
    RMS values ``log σ_c = ½ log Σ|H_c|² + const`` on the solve's own band
    points by the closed form, and the self-consistency
    ``g(y, θ) = log σ(q(y, θ)) − y = 0`` gives ``dy/dθ = −g_y⁻¹ g_θ``.
    """

    #: quadrature lines of the RMS integrals: equivalent_models' default, so that predict() agrees
    N_POINTS = 64
    #: convergence of the solve on log σ: equivalent_models' default
    TOL = 1e-9

    def __init__(self, problem: Any) -> None:
        from .nonlinear import RelativeEffect, excitation_level, level_excitation

        layout = problem.layout
        self.slots = [s for s in layout.slots[1:] if s.kind == "nonlinear"]
        # relative effects: the levels in units of the current limit (analysis.nonlinear, relative levels)
        relative = any(issubclass(s.cls, RelativeEffect) for s in self.slots)
        super().__init__(problem, list(DRIVE_PARAMETERS) + [s.full(n) for s in self.slots for n in s.names])
        self.gear = float(layout.values["gear_ratio"])
        self.fun = two_inertia_coefficients((0, 0)), two_inertia_coefficients((2, 0))
        self.grid_funs = [two_inertia_coefficients(g.channel[:2]) for g in problem.grids]
        self.levels: list[ExcitationLevel] = []
        self.level_of: list[int] = []
        for g, d in zip(problem.grids, problem.data):
            if g.current:
                self.level_of.append(len(self.levels))
                self.levels.append(excitation_level(d.frf, relative=relative))
            else:
                self.level_of.append(-1)
        self.rms_i = np.array([lv.rms_a for lv in self.levels])
        if self.levels:
            self.excitation = level_excitation(self.levels, n_points=self.N_POINTS)
            s = 2j * np.pi * self.excitation.f_hz  # the solver's own quadrature lines
            self.band_powers = np.cumprod(np.stack([np.ones_like(s), s, s, s], axis=1), axis=1)  # (level, 4, line)
        self._memo: tuple[bytes, Any] | None = None

    # -- the pieces of the self-consistency
    def _drive(self, theta_local: np.ndarray) -> Any:
        """The nonlinear drive (:class:`drivefreq.nonlinear.NonlinearDrive`) at these parameters."""
        from .nonlinear import _drive

        vals = dict(zip(DRIVE_PARAMETERS, map(float, theta_local[:7])))
        effects, i = [], 7
        for s in self.slots:
            effects.append(s.cls(**{n: float(theta_local[i + k]) for k, n in enumerate(s.names)}))
            i += len(s.names)
        return _drive(TwoInertiaDrive(**vals, gear_ratio=self.gear), effects)

    def _q(self, theta_local: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        """Equivalent (Jm, Jl, Bm, Bl, k, c, Kt) from the RIDFs at fixed RMS values σ (..., levels, 2)."""
        drive = self._drive(theta_local)
        gain = np.ones(len(self.levels)) if drive.limiter is None else np.asarray(drive.limiter.ridf(self.rms_i))
        q = np.broadcast_to(theta_local[:7], sigma.shape[:-1] + (7,)).copy()
        with np.errstate(divide="ignore", over="ignore"):
            q[..., 2] = np.minimum(np.asarray(drive.friction_motor.ridf(sigma[..., 0]), float), 1e300)
        q[..., 4] = np.asarray(drive.spring.ridf(sigma[..., 1]), float)
        q[..., 6] = theta_local[6] * gain
        return q

    def _solve(self, theta_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from ..nonlinear import equivalent_gains

        key = theta_local.tobytes()
        if self._memo is None or self._memo[0] != key:
            sol = equivalent_gains(self._drive(theta_local), self.excitation, tol=self.TOL)
            if not sol.converged.all() or sol.stuck.any():  # no moving equivalent here: the residual is BAD
                raise FitError("no random-input equivalent at these parameters")
            sigma = np.stack([sol.rms["motor-velocity"], sol.rms["shaft-twist"]], axis=1)
            self._memo = key, (sigma, self._q(theta_local, sigma))
        return self._memo[1]

    def _sensitivity(self, theta_local: np.ndarray, sigma: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``dq/dθ_local`` per level (levels × 7 × local), through the self-consistency."""
        n_lv, n_loc = len(self.levels), theta_local.size
        # ∂ log σ_c/∂q at the equivalent parameters, on the band points
        lq = np.empty((n_lv, 2, 7))
        for lv in range(n_lv):
            for c, fun in enumerate(self.fun):
                powers = self.band_powers[lv]
                coefs = complex_step(fun, q[lv], True)
                feats = np.empty((sum(a.size for a, _ in coefs), powers.shape[1]), complex)
                h, coef = rational(coefs, powers, (feats, np.ones(powers.shape[1])))
                p2 = np.abs(h) ** 2
                lq[lv, c] = (feats.real @ p2) @ coef / p2.sum()
        # ∂q/∂y by central differences of the RIDFs in log σ (one evaluation of the elements)
        shifted = np.stack([sigma] * 4)
        for c in range(2):
            shifted[2 * c, :, c] *= math.exp(FD_STEP)
            shifted[2 * c + 1, :, c] *= math.exp(-FD_STEP)
        qs = self._q(theta_local, shifted)
        q_y = np.stack([(qs[2 * c] - qs[2 * c + 1]) / (2 * FD_STEP) for c in range(2)], axis=-1)
        # ∂q/∂θ: Jm, Jl, Bl and c pass through; Bm, k, Kt and the effects' own parameters by central
        # differences (Bm, k and Kt enter q affinely for absolute effects, not for relative ones, whose
        # size is relative to Kt and k)
        q_t = np.zeros((n_lv, 7, n_loc))
        for i in (0, 1, 3, 5):
            q_t[:, i, i] = 1.0
        for i in [2, 4, 6, *range(7, n_loc)]:
            x = theta_local[i]
            step = FD_STEP * (abs(x) if x != 0 else 1.0)
            up, dn = theta_local.copy(), theta_local.copy()
            up[i] += step
            dn[i] -= step
            q_t[:, :, i] = (self._q(up, sigma) - self._q(dn, sigma)) / (2 * step)
        g_y = np.einsum("lcq,lqd->lcd", lq, q_y) - np.eye(2)
        g_t = np.einsum("lcq,lqt->lct", lq, q_t)
        dy = -np.linalg.solve(g_y, g_t)
        return q_t + np.einsum("lqd,ldt->lqt", q_y, dy)

    def width(self, g):
        return sum(a.shape[1] for a in self.grid_funs[self.problem.grids.index(g)](np.ones((1, 7))))

    def evaluate(self, theta, u, dtheta, jac, sinks):
        theta_local = theta[self.pos]
        if self.levels:
            sigma, q = self._solve(theta_local)
            dq = self._sensitivity(theta_local, sigma, q) if jac else None
        else:  # no FRF from the current input: the nonlinear effects do not show (no level, every lv < 0)
            q, dq = np.empty((0, 7)), None
        out = []
        for g, fun, lv, sink in zip(self.problem.grids, self.grid_funs, self.level_of, sinks):
            h, coef = rational(complex_step(fun, theta_local[:7] if lv < 0 else q[lv], jac), g.powers, sink)
            if coef is not None:  # (with jac)
                if lv < 0 or dq is None:  # not from the current input: the drive itself (dq is None: no level)
                    local = np.zeros((coef.shape[0], theta_local.size))
                    local[:, :7] = coef
                else:
                    local = coef @ dq[lv]
                coef = self.in_u(local, dtheta)
            out.append((h * g.s_n, coef))
        return out
