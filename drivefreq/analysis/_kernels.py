"""The compiled residual and Jacobian of one fit (private).

:class:`Problem` is built once per fit, from the parameter layout
(:mod:`~drivefreq.analysis._params`) and the prepared data
(:func:`~drivefreq.analysis._engine.prepare`), and maps the internal
coordinates ``u`` (``ln θ`` or ``θ``) to the unit-variance residual of
:mod:`~drivefreq.analysis.fitting` and its Jacobian ``∂r/∂u``, as whole-array
numpy.

Precomputed per FRF (:class:`_Grid`): the evaluation points ``s = 2πj f`` (the
used lines, or the estimator stencil's points around them), their powers
``1, s, s², s³``, the output's extra power ``s^n`` (an angle or acceleration
of a native velocity), the measurement chain's factor at every point (today
the command hold), the stencil weights, ``1/ĥ`` and the weights
``√2/σ_log``.

The residual of line ``m`` is ``w_m [Re, Im] log(h_m/ĥ_m)`` with
``h_m = Σ_k a_mk c_mk H(s_mk)`` (stencil weights ``a``, chain ``c``, model
``H``), so ``∂ log h_m/∂θ = Σ_k a_mk c_mk H_mk ∂log H_mk/∂θ / h_m``. ``H`` is a
product of blocks, so ``∂ log H/∂θ`` is a sum of theirs:

- the closed-form drives (two-inertia, paper eq. 2; first-order, eq. 4) and
  the rational effects (structural mode, current-loop lag): ``H = N(s)/D(s)``
  with coefficients that are simple functions of the parameters,
  ``∂ log H/∂θ = N'/N − D'/D``; the coefficients' derivatives by complex step
  (exact to rounding). No model object is built.
- the time delay: ``∂ log H/∂τ = −s``.
- every other structure (four-dof, sway-yaw, registered ones): the model is
  built once per evaluation and gives its own response
  (:func:`~drivefreq.analysis._engine.channel_response`); the derivatives come
  from the resolvent, ``∂H = y (∂A) x + (∂c) x + y (∂b) + ∂d`` with
  ``x = (sI − A)⁻¹ b`` and ``y = c (sI − A)⁻¹`` (batched solves over the
  points) and ``∂A, ∂b, ∂c, ∂d`` by central differences of the model's matrix
  builder (``2p`` small builds).
- any other linear effect (a user's :class:`~drivefreq.models.effects.Effect`
  subclass): central differences of its log factor.
- nonlinear effects: the two-inertia closed form at the RIDF-equivalent
  parameters of each FRF's level (:class:`_Equivalent`); their derivatives by
  implicit differentiation of the self-consistency.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import FitError, ParameterError
from ..models.effects import CurrentLoopLag, StructuralMode, TimeDelay
from ..models.first_order import FirstOrderAxis
from ..models.two_inertia import TwoInertiaDrive
from ._params import Layout

__all__: list[str] = []

#: Residual put on every line where the model cannot be evaluated (far above any real misfit).
BAD = 1e6
#: Relative complex step of the coefficient derivatives (any tiny step is exact to rounding).
_CS = 1e-20
#: Step of the central differences in internal coordinates (relative for linear ones), chosen:
#: truncation ~1e-10 and rounding ~1e-11 relative for the smooth matrix builders.
_FD = 1e-5
#: Errors that mean "the model cannot be evaluated here" (the residual is then BAD).
_UNEVALUABLE = (ParameterError, FitError, FloatingPointError, np.linalg.LinAlgError)


# ------------------------------------------------------------ the points
class _Grid:
    """The invariants of one prepared FRF."""

    def __init__(self, d: Any, channel: tuple[int, int, int]) -> None:
        n_lines, k = d.weights.shape
        self.n_lines, self.k = n_lines, k
        self.f = (d.f[:, None] + d.offsets_hz).ravel()
        self.s = 2j * np.pi * self.f
        self.powers = np.cumprod(np.column_stack([np.ones_like(self.s), *[self.s] * 3]), axis=1)
        self.channel = channel
        self.s_n = self.s ** channel[2] if channel[2] else np.ones_like(self.s)
        self.chain = d.chain.ravel()
        self.weights = None if k == 1 and np.all(d.weights == 1.0) else d.weights
        self.inv_h = 1.0 / d.h
        self.w = math.sqrt(2.0) / d.sigma_log
        self.ones = np.ones(self.s.size)
        self.current = d.frf.input == "current"
        self.output, self.input = d.frf.output, d.frf.input


def _complex_step(fun: Callable[[np.ndarray], tuple[np.ndarray, ...]], q: np.ndarray, jac: bool
                  ) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Value and derivative rows ``∂/∂q_i`` of each array ``fun`` returns (rows of q in, rows out)."""
    if not jac:
        return [(a[0], None) for a in fun(q[None, :])]
    h = _CS * np.where(q != 0, np.abs(q), 1.0)
    rows = np.vstack([q.astype(complex), q + 1j * np.diag(h)])
    return [(a[0].real, a[1:].imag / h[:, None]) for a in fun(rows)]


def _rational(fun: Callable, q: np.ndarray, powers: np.ndarray, jac: bool, sink: Any = None
              ) -> tuple[np.ndarray, np.ndarray | None]:
    """``N/D`` at the points and, with ``jac``, the coefficients' derivatives ``C`` (coefficients × q).

    The features ``F = [s^i/N, −s^j/D]`` (times the sink's scale), with
    ``∂ log(N/D)/∂q = F @ C``, are written into the sink's view; coefficients
    in rising powers of ``s``.
    """
    (num, dnum), (den, dden) = _complex_step(fun, q, jac)
    pn, pd = powers[:, :num.size], powers[:, :den.size]
    n, d = pn @ num, pd @ den
    if not jac:
        return n / d, None
    view, scale = sink
    np.multiply(pn, (scale / n)[:, None], out=view[:, :num.size])
    np.multiply(pd, (-scale / d)[:, None], out=view[:, num.size:])
    return n / d, np.vstack([dnum.T, dden.T])


# ----------------------------------------------- closed-form coefficients
# Rising powers of s. These are the polynomials of the models' docstrings, written over rows of
# parameters so that a complex step can run through them; tests/analysis/test_engine.py holds them
# against the models' own transfer functions.
_DRIVE = ("inertia_motor", "inertia_load", "damping_motor", "damping_load", "stiffness", "shaft_damping",
          "torque_constant")


def _two_inertia(channel: tuple[int, int]) -> Callable:
    """Numerator and ``D(s)`` of one channel of paper eq. 2, q = (Jm, Jl, Bm, Bl, k, c, Kt)."""
    def fun(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        jm, jl, bm, bl, k, c, kt = q.T
        den = np.stack([k * (bm + bl), k * (jm + jl) + bm * bl + c * (bm + bl), jm * (bl + c) + jl * (bm + c),
                        jm * jl], axis=1)
        num = {(0, 0): (kt * k, kt * (bl + c), kt * jl),     # Wm/Ic
               (1, 0): (kt * k, kt * c),                     # Wl/Ic
               (2, 0): (kt * bl, kt * jl),                   # Δθ/Ic
               (0, 1): (k, c),                               # Wm/Tl
               (1, 1): (k, bm + c, jm),                      # Wl/Tl
               (2, 1): (-bm, -jm)}[channel]                  # Δθ/Tl
        return np.stack(num, axis=1), den
    return fun


def _first_order(channel: tuple[int, int]) -> Callable:
    """Paper eq. 4, q = (Jm, Jl, Bm, Bl, Kt): ``Kt/((Jm+Jl)s + Bm+Bl)`` (``1/…`` from the load torque)."""
    def fun(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        jm, jl, bm, bl, kt = q.T
        gain = kt if channel[1] == 0 else np.ones_like(kt)
        return gain[:, None], np.stack([bm + bl, jm + jl], axis=1)
    return fun


def _structural_mode(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[(s/wa)² + 2ζ s/wa + 1]/[(s/wr)² + 2ζ s/wr + 1]``, q = (f_hz, zeta, strength)."""
    f, z, strength = q.T
    wr = 2 * np.pi * f
    wa = wr / np.sqrt(1.0 + strength)
    one = np.ones_like(f)
    return np.stack([one, 2 * z / wa, 1 / wa**2], axis=1), np.stack([one, 2 * z / wr, 1 / wr**2], axis=1)


def _lag(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``1/(s/(2π fc) + 1)``, q = (fc_hz,)."""
    (fc,) = q.T
    one = np.ones_like(fc)
    return one[:, None], np.stack([one, 1 / (2 * np.pi * fc)], axis=1)


_DRIVES = {TwoInertiaDrive: (_DRIVE, _two_inertia), FirstOrderAxis: (_DRIVE[:4] + _DRIVE[6:], _first_order)}
_RATIONAL_EFFECTS = {StructuralMode: (("f_hz", "zeta", "strength"), _structural_mode),
                     CurrentLoopLag: (("fc_hz",), _lag)}


# ----------------------------------------------------------------- blocks
class _Block:
    """A factor of the model: its parameters (full names) and where they sit in θ and in u.

    ``evaluate(theta, u, dtheta, jac, sinks)`` gives, per FRF grid, None (the
    block does not act on that FRF) or ``(h, M)``: the factor at the points
    and, with ``jac``, a real matrix ``M`` (features × free parameters) such
    that ``∂ log h/∂u = F @ M``, where the block has written its complex
    features ``F`` (points × :meth:`width`, times the sink's scale) into the
    sink's view.
    """

    def __init__(self, problem: Problem, names: Sequence[str]) -> None:
        self.problem = problem
        self.names = tuple(names)
        self.pos = np.array([problem.index[n] for n in self.names], int)
        col = [problem.free_index.get(n, -1) for n in self.names]
        self.local = np.array([i for i, c in enumerate(col) if c >= 0], int)
        self.cols = np.array([c for c in col if c >= 0], int)

    def width(self, g: _Grid) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def in_u(self, coef: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """Derivatives with respect to this block's parameters (rows × names) → columns of u."""
        out = np.zeros((coef.shape[0], self.problem.n_free))
        out[:, self.cols] = coef[:, self.local] * dtheta[self.cols]
        return out

    def selection(self) -> np.ndarray:
        """``M`` of features that are already derivatives with respect to this block's free columns of u."""
        out = np.zeros((self.cols.size, self.problem.n_free))
        out[np.arange(self.cols.size), self.cols] = 1.0
        return out

    def evaluate(self, theta: np.ndarray, u: np.ndarray, dtheta: np.ndarray, jac: bool, sinks: Sequence[Any]
                 ) -> list[tuple[np.ndarray, np.ndarray | None] | None]:  # pragma: no cover - abstract
        raise NotImplementedError


class _ClosedFormDrive(_Block):
    def __init__(self, problem: Problem, cls: type) -> None:
        names, make = _DRIVES[cls]
        super().__init__(problem, names)
        self.funs = [make(g.channel[:2]) for g in problem.grids]
        self.widths = [fun(np.ones((1, len(names)))) for fun in self.funs]

    def width(self, g):
        num, den = self.widths[self.problem.grids.index(g)]
        return num.shape[1] + den.shape[1]

    def evaluate(self, theta, u, dtheta, jac, sinks):
        q = theta[self.pos]
        out = []
        for g, fun, sink in zip(self.problem.grids, self.funs, sinks):
            h, coef = _rational(fun, q, g.powers, jac, sink)
            out.append((h * g.s_n, None if coef is None else self.in_u(coef, dtheta)))
        return out


class _RationalEffect(_Block):
    def __init__(self, problem: Problem, slot: Any) -> None:
        names, self.fun = _RATIONAL_EFFECTS[slot.cls]
        super().__init__(problem, [slot.full(n) for n in names])
        num, den = self.fun(np.ones((1, len(names))))
        self.n_features = num.shape[1] + den.shape[1]

    def width(self, g):
        return self.n_features if g.current else 0

    def evaluate(self, theta, u, dtheta, jac, sinks):
        q = theta[self.pos]
        out = []
        for g, sink in zip(self.problem.grids, sinks):
            if not g.current:
                out.append(None)
                continue
            h, coef = _rational(self.fun, q, g.powers, jac, sink)
            out.append((h, None if coef is None else self.in_u(coef, dtheta)))
        return out


class _Delay(_Block):
    def __init__(self, problem: Problem, slot: Any) -> None:
        super().__init__(problem, [slot.full("delay_s")])

    def width(self, g):
        return 1 if g.current else 0

    def evaluate(self, theta, u, dtheta, jac, sinks):
        tau = theta[self.pos[0]]
        m = self.in_u(np.ones((1, 1)), dtheta) if jac else None
        out = []
        for g, sink in zip(self.problem.grids, sinks):
            if not g.current:
                out.append(None)
                continue
            if jac:
                np.multiply(g.s, -sink[1], out=sink[0][:, 0])
            out.append((np.exp(-g.s * tau), m))
        return out


def _steps(problem: Problem, u: np.ndarray, cols: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Central-difference points (one-sided at a bound) of the free columns ``cols``: (u+, u−, width)."""
    out = []
    for c in cols:
        name = problem.layout.free[c]
        step = _FD if problem.log[c] else _FD * max(abs(u[c]), problem.layout.typ.get(name, 1.0))
        up, dn = u.copy(), u.copy()
        up[c] = min(u[c] + step, problem.hi[c])
        dn[c] = max(u[c] - step, problem.lo[c])
        out.append((up, dn, up[c] - dn[c]))
    return out


class _FactorEffect(_Block):
    """Any other linear effect: its own ``factor()``, derivatives by central differences of its log."""

    def __init__(self, problem: Problem, slot: Any) -> None:
        super().__init__(problem, [slot.full(n) for n in slot.names])
        self.slot = slot

    def width(self, g):
        return self.cols.size if g.current else 0

    def _factors(self, theta: np.ndarray) -> list[np.ndarray | None]:
        e = self.slot.cls(**{n: float(theta[p]) for n, p in zip(self.slot.names, self.pos)})
        return [np.asarray(e.factor(g.f), complex) if g.current else None for g in self.problem.grids]

    def evaluate(self, theta, u, dtheta, jac, sinks):
        h0 = self._factors(theta)
        if jac:
            for i, (up, dn, width) in enumerate(_steps(self.problem, u, self.cols)):
                hu, hd = self._factors(self.problem.theta(up)), self._factors(self.problem.theta(dn))
                for k, h in enumerate(h0):
                    if h is not None:
                        view, scale = sinks[k]
                        view[:, i] = (hu[k] - hd[k]) * (scale / (width * h))
        m = self.selection() if jac else None
        return [None if h is None else (h, m) for h in h0]


class _StateSpace(_Block):
    """A structure without a closed form here: its model's response, derivatives through the resolvent."""

    def __init__(self, problem: Problem) -> None:
        super().__init__(problem, problem.layout.slots[0].names)
        self.make = problem.layout.structure.make

    def width(self, g):
        return self.cols.size

    def _model(self, theta: np.ndarray) -> Any:
        return self.make({n: float(theta[p]) for n, p in zip(self.names, self.pos)})

    def evaluate(self, theta, u, dtheta, jac, sinks):
        from ._engine import channel_response

        model = self._model(theta)
        hs = [channel_response(model, g.f, g.output, g.input) for g in self.problem.grids]
        if not jac:
            return [(h, None) for h in hs]
        a, b, c, d = model.matrices
        n_c = self.cols.size
        da = np.zeros((n_c,) + a.shape)
        db, dc, dd = (np.zeros((n_c,) + x.shape) for x in (b, c, d))
        for i, (up, dn, width) in enumerate(_steps(self.problem, u, self.cols)):
            mu, md = self._model(self.problem.theta(up)).matrices, self._model(self.problem.theta(dn)).matrices
            da[i], db[i], dc[i], dd[i] = ((x - y) / width for x, y in zip(mu, md))
        eye = np.eye(a.shape[0])
        sel = self.selection()
        for g, (view, scale) in zip(self.problem.grids, sinks):
            i, j, _ = g.channel
            m = g.s[:, None, None] * eye - a
            x = np.linalg.solve(m, np.broadcast_to(b[:, j], (g.s.size, a.shape[0]))[..., None])[..., 0]
            y = np.linalg.solve(np.swapaxes(m, 1, 2),
                                np.broadcast_to(c[i], (g.s.size, a.shape[0]))[..., None])[..., 0]
            h_ss = x @ c[i] + d[i, j]
            dh = np.einsum("gm,pmn,gn->gp", y, da, x) + x @ dc[:, i, :].T + y @ db[:, :, j].T + dd[:, i, j]
            view[:] = dh * (scale / h_ss)[:, None]
        return [(h, sel) for h in hs]


class _Equivalent(_Block):
    """The two-inertia drive seen through the RIDF equivalent at each current-input FRF's level.

    Per evaluation: one self-consistent solve
    (:func:`~drivefreq.analysis.nonlinear.equivalent_models`) gives the RMS
    values ``σ = e^y`` (motor velocity, twist) and the equivalent ``Bm, k, Kt``
    of each level; the responses are the closed form at those parameters.
    Derivatives: ``q(y, θ)`` (the equivalent parameters from the RIDFs at
    fixed σ) is differentiated by differences of the elements' RIDFs, the
    RMS values ``log σ_c = ½ log Σ|H_c|² + const`` on the solve's own band
    points by the closed form, and the self-consistency
    ``g(y, θ) = log σ(q(y, θ)) − y = 0`` gives ``dy/dθ = −g_y⁻¹ g_θ``.
    """

    #: the equivalent's band points; equivalent_models' default (the Jacobian test holds them together)
    N_POINTS = 64

    def __init__(self, problem: Problem) -> None:
        from .nonlinear import excitation_level

        layout = problem.layout
        self.slots = [s for s in layout.slots[1:] if s.kind == "nonlinear"]
        super().__init__(problem, list(_DRIVE) + [s.full(n) for s in self.slots for n in s.names])
        self.gear = float(layout.values["gear_ratio"])
        self.fun = _two_inertia((0, 0)), _two_inertia((2, 0))
        self.grid_funs = [_two_inertia(g.channel[:2]) for g in problem.grids]
        self.levels = []
        self.level_of = []
        for g, d in zip(problem.grids, problem.data):
            if g.current:
                self.level_of.append(len(self.levels))
                self.levels.append(excitation_level(d.frf))
            else:
                self.level_of.append(-1)
        self.rms_i = np.array([lv.rms_a for lv in self.levels])
        n = self.N_POINTS
        mids = np.array([lv.band_hz[0] + (np.arange(n) + 0.5) * (lv.band_hz[1] - lv.band_hz[0]) / n
                         for lv in self.levels]).reshape(len(self.levels), n)
        s = 2j * np.pi * mids
        self.band_powers = np.cumprod(np.stack([np.ones_like(s), s, s, s], axis=-1), axis=-1)
        self._memo: tuple[bytes, Any] | None = None

    # -- the pieces of the self-consistency
    def _objects(self, theta_local: np.ndarray) -> tuple[TwoInertiaDrive, tuple]:
        vals = dict(zip(_DRIVE, map(float, theta_local[:7])))
        base = TwoInertiaDrive(**vals, gear_ratio=self.gear)
        effects, i = [], 7
        for s in self.slots:
            effects.append(s.cls(**{n: float(theta_local[i + k]) for k, n in enumerate(s.names)}))
            i += len(s.names)
        return base, tuple(effects)

    def _q(self, theta_local: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        """Equivalent (Jm, Jl, Bm, Bl, k, c, Kt) per level from the RIDFs at fixed RMS values."""
        from .nonlinear import _elements

        base, effects = self._objects(theta_local)
        friction, spring, limiter = _elements(base, effects)
        gain = np.ones(len(self.levels)) if limiter is None else np.asarray(limiter.ridf(self.rms_i), float)
        q = np.tile(theta_local[:7], (len(self.levels), 1))
        with np.errstate(divide="ignore", over="ignore"):
            q[:, 2] = np.minimum(np.asarray(friction.ridf(sigma[:, 0]), float), 1e300)
        q[:, 4] = np.maximum(np.asarray(spring.ridf(sigma[:, 1]), float), 1e-300)
        q[:, 6] = theta_local[6] * gain
        return q

    def _solve(self, theta_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from .nonlinear import equivalent_models

        key = theta_local.tobytes()
        if self._memo is None or self._memo[0] != key:
            base, effects = self._objects(theta_local)
            _, sigma = equivalent_models(base, effects, self.levels, n_points=self.N_POINTS)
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
                feats = np.empty((powers.shape[0], sum(a.shape[1] for a in fun(q[lv][None, :]))), complex)
                h, coef = _rational(fun, q[lv], powers, True, (feats, np.ones(powers.shape[0])))
                p2 = np.abs(h) ** 2
                lq[lv, c] = (p2 @ feats.real) @ coef / p2.sum()
        # ∂q/∂y by central differences of the RIDFs in log σ
        q_y = np.empty((n_lv, 7, 2))
        for c in range(2):
            up, dn = sigma.copy(), sigma.copy()
            up[:, c] *= math.exp(_FD)
            dn[:, c] *= math.exp(-_FD)
            q_y[:, :, c] = (self._q(theta_local, up) - self._q(theta_local, dn)) / (2 * _FD)
        # ∂q/∂θ: Jm, Jl, Bl and c pass through; Bm, k, Kt and the effects' parameters by differences
        # (central; forward from 0, where q is affine: Bm and k enter the RIDFs additively)
        q_t = np.zeros((n_lv, 7, n_loc))
        for i in (0, 1, 3, 5):
            q_t[:, i, i] = 1.0
        for i in [2, 4, 6, *range(7, n_loc)]:
            x = theta_local[i]
            step = _FD * (abs(x) if x != 0 else 1.0)
            up, dn = theta_local.copy(), theta_local.copy()
            up[i] += step
            if x - step > 0:
                dn[i] -= step
            q_t[:, :, i] = (self._q(up, sigma) - self._q(dn, sigma)) / (up[i] - dn[i])
        g_y = np.einsum("lcq,lqd->lcd", lq, q_y) - np.eye(2)
        g_t = np.einsum("lcq,lqt->lct", lq, q_t)
        dy = -np.linalg.solve(g_y, g_t)
        return q_t + np.einsum("lqd,ldt->lqt", q_y, dy)

    def width(self, g):
        return sum(a.shape[1] for a in self.grid_funs[self.problem.grids.index(g)](np.ones((1, 7))))

    def evaluate(self, theta, u, dtheta, jac, sinks):
        theta_local = theta[self.pos]
        sigma, q = self._solve(theta_local)
        dq = self._sensitivity(theta_local, sigma, q) if jac else None
        out = []
        for g, fun, lv, sink in zip(self.problem.grids, self.grid_funs, self.level_of, sinks):
            h, coef = _rational(fun, theta_local[:7] if lv < 0 else q[lv], g.powers, jac, sink)
            if jac:
                if lv < 0:   # not from the current input: the drive itself
                    local = np.zeros((coef.shape[0], theta_local.size))
                    local[:, :7] = coef
                else:
                    local = coef @ dq[lv]
                coef = self.in_u(local, dtheta)
            out.append((h * g.s_n, coef))
        return out


# ----------------------------------------------------------------- problem
class Problem:
    """Residual and Jacobian of one layout on prepared data (see the module docstring).

    Parameters
    ----------
    layout : Layout
    data : sequence of _Data
        From :func:`~drivefreq.analysis._engine.prepare`.
    """

    def __init__(self, layout: Layout, data: Sequence[Any]) -> None:
        self.layout, self.data = layout, list(data)
        names = list(layout.values)
        self.index = {n: i for i, n in enumerate(names)}
        self.free_index = {n: i for i, n in enumerate(layout.free)}
        self.n_free = len(layout.free)
        self.theta0 = np.array([layout.values[n] for n in names], float)
        self.free_pos = np.array([self.index[n] for n in layout.free], int)
        self.log = np.array([layout.log[n] for n in layout.free], bool)
        self.lo, self.hi = layout.bounds_internal()
        try:
            probe = layout.build(layout.values)[0]
        except _UNEVALUABLE:
            probe = None   # a structure that cannot be built at its start: every residual is BAD
        self.grids = [_Grid(d, probe._channel(d.frf.output, d.frf.input) if probe else (0, 0, 0))
                      for d in self.data]
        self.n_rows = 2 * sum(g.n_lines for g in self.grids)
        self.blocks = self._blocks() if probe else None
        if self.blocks is not None:
            self._layout_features()
            self.line_features: list[np.ndarray | None] = [None] * len(self.grids)

    def _blocks(self) -> list[_Block]:
        info = self.layout.structure
        nonlinear = any(s.kind == "nonlinear" for s in self.layout.slots[1:])
        if nonlinear:
            blocks: list[_Block] = [_Equivalent(self)]
        elif info.build is None and info.cls in _DRIVES:
            blocks = [_ClosedFormDrive(self, info.cls)]
        else:
            blocks = [_StateSpace(self)]
        for slot in self.layout.slots[1:]:
            if slot.kind != "linear":
                continue
            if slot.cls in _RATIONAL_EFFECTS:
                blocks.append(_RationalEffect(self, slot))
            elif slot.cls is TimeDelay:
                blocks.append(_Delay(self, slot))
            else:
                blocks.append(_FactorEffect(self, slot))
        return blocks

    def theta(self, u: np.ndarray) -> np.ndarray:
        """Every parameter's value (layout order) at internal coordinates ``u``."""
        theta = self.theta0.copy()
        theta[self.free_pos] = np.where(self.log, np.exp(np.where(self.log, u, 0.0)), u)
        return theta

    def _layout_features(self) -> None:
        """Per grid: the feature buffer (points × Σ widths), each block's columns, and the matrix buffer."""
        self.features, self.spans, self.both = [], [], []
        for g in self.grids:
            widths = [b.width(g) for b in self.blocks]
            ends = np.cumsum([0, *widths])
            self.spans.append([(int(a), int(z)) for a, z in zip(ends[:-1], ends[1:])])
            self.features.append(np.zeros((g.s.size, int(ends[-1])), complex))
            self.both.append(np.zeros((2 * int(ends[-1]), 2 * self.n_free)))

    def _points(self, u: np.ndarray, jac: bool) -> list[np.ndarray]:
        """Per FRF: the model times the chain at every point; with ``jac`` the features and ``M`` filled in.

        Features of a grid without a stencil carry the line weights ``w`` already.
        """
        theta = self.theta(u)
        dtheta = np.where(self.log, theta[self.free_pos], 1.0)
        hs = [g.chain for g in self.grids]
        for b, block in enumerate(self.blocks):
            sinks = [(f[:, span[b][0]:span[b][1]], g.w if g.weights is None else g.ones)
                     for g, f, span in zip(self.grids, self.features, self.spans)] if jac else [None] * len(hs)
            for k, part in enumerate(block.evaluate(theta, u, dtheta, jac, sinks)):
                if part is None:
                    continue
                hs[k] = hs[k] * part[0]
                if jac:
                    a, z = self.spans[k][b]
                    self.both[k][2 * a:2 * z:2, :self.n_free] = part[1]
                    self.both[k][2 * a + 1:2 * z:2, self.n_free:] = part[1]
        return hs

    def _lines(self, u: np.ndarray, jac: bool) -> list[np.ndarray]:
        """Per FRF: the model at the used lines (stencil applied; with ``jac``, its weighted features too)."""
        out = []
        for k, (g, h) in enumerate(zip(self.grids, self._points(u, jac))):
            if g.weights is not None:
                hk = h.reshape(g.n_lines, g.k) * g.weights
                h = hk.sum(axis=1)
                if jac:
                    f = self.features[k]
                    self.line_features[k] = (np.einsum("lk,lkc->lc", hk, f.reshape(g.n_lines, g.k, -1))
                                             * (g.w / h)[:, None])
            out.append(h)
        return out

    def responses(self, u: np.ndarray) -> list[np.ndarray]:
        """The model (with chain and stencil) at each FRF's lines; raises if it cannot be evaluated."""
        if self.blocks is None:
            raise FitError(f"the {self.layout.structure_name} model cannot be built at its start values")
        with np.errstate(all="ignore"):
            return self._lines(np.asarray(u, float), False)

    def evaluate(self, u: np.ndarray, jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """(residual, Jacobian or None) at ``u``; ``BAD`` (and zero rows) where the model fails.

        The rows are, FRF after FRF, line after line, the line's log-magnitude and phase residual.
        """
        u = np.asarray(u, float)
        r = np.full(self.n_rows, BAD)
        j = np.zeros((self.n_rows, self.n_free)) if jac else None
        if self.blocks is None:
            return r, j
        with np.errstate(all="ignore"):
            try:
                lines = self._lines(u, jac)
            except _UNEVALUABLE:
                return r, j
            row = 0
            for k, (g, h) in enumerate(zip(self.grids, lines)):
                ratio = h * g.inv_h
                n = g.n_lines
                # log|·| and arg (principal value) are the parts of the complex log, at a fraction of its cost
                r[row:row + 2 * n:2] = np.log(np.abs(ratio)) * g.w
                r[row + 1:row + 2 * n:2] = np.angle(ratio) * g.w
                if jac:
                    # (Re, Im) of (w F) @ M in one real product of F viewed as interleaved (re, im) columns
                    f = self.features[k] if g.weights is None else self.line_features[k]
                    np.matmul(f.view(float), self.both[k], out=j[row:row + 2 * n].reshape(n, 2 * self.n_free))
                row += 2 * n
        bad = ~np.isfinite(r)
        r[bad] = BAD
        if jac:
            j[bad] = 0.0
            j[~np.isfinite(j)] = 0.0
        return r, j

    def residual(self, u: np.ndarray) -> np.ndarray:
        """Unit-variance real residuals ``√2 [Re, Im] log(h_m/ĥ)/σ_log`` of all FRFs, in FRF order."""
        return self.evaluate(u, False)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """``∂ residual/∂u`` (rows × free parameters)."""
        return self.evaluate(u, True)[1]
