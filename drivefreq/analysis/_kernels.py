"""The building blocks of the fit's compiled residual and Jacobian (private).

A model's response is a product of blocks; each gives its factor at the
evaluation points of every FRF (:class:`Grid`) and the derivatives of its
log with respect to the fit's internal coordinates ``u``, as complex
*features* ``F`` (a few rows × points) and a real matrix ``M`` (rows ×
free parameters) with ``∂ log h/∂u = Fᵀ M`` (:class:`Block`). How each
block gets them:

- closed-form drives (two-inertia, paper eq. 2; first-order, eq. 4) and the
  rational effects (structural mode, current-loop lag): ``h = N(s)/D(s)`` with
  coefficients that are simple functions of the parameters, written here over
  rows of parameters (:func:`two_inertia_coefficients`, ...);
  ``∂ log h/∂θ = N'/N − D'/D``: the features are ``s^i/N`` and ``−s^j/D``, the
  coefficients' derivatives come from a complex step (exact to rounding). No
  model object is built.
- the time delay: ``∂ log h/∂τ = −s``.
- every other structure (four-dof, sway-yaw, registered ones,
  :class:`StateSpace`): the model is built once per evaluation and gives its
  own response; the derivatives come from the resolvent,
  ``∂H = y (∂A) x + (∂c) x + y (∂b) + ∂d`` with ``x = (sI − A)⁻¹ b`` and
  ``y = c (sI − A)⁻¹`` (batched solves over the points) and ``∂A, ∂b, ∂c, ∂d``
  by central differences of the model's matrix builder (``2p`` small builds).
- any other linear effect (a user's :class:`~drivefreq.models.effects.Effect`
  subclass, :class:`FactorEffect`): central differences of its factor.

The nonlinear effects' block is :mod:`drivefreq.analysis._kernel_nonlinear`;
:mod:`drivefreq.analysis._problem` puts the blocks together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import FitError, ParameterError
from ..lti import ss_response
from ..models.effects import CurrentLoopLag, StructuralMode
from ..models.first_order import FirstOrderAxis
from ..models.two_inertia import TwoInertiaDrive

__all__: list[str] = []

#: Residual put on every line where the model cannot be evaluated (far above any real misfit).
BAD = 1e6
#: Relative complex step of the coefficient derivatives (any tiny step is exact to rounding).
CS_STEP = 1e-20
#: Step of the central differences in internal coordinates (relative for linear ones), chosen:
#: truncation ~1e-10 and rounding ~1e-11 relative for the smooth matrix builders.
FD_STEP = 1e-5
#: Errors that mean "the model cannot be evaluated here" (the residual is then BAD).
UNEVALUABLE = (ParameterError, FitError, FloatingPointError, np.linalg.LinAlgError)
#: What a block gives for one FRF: None (it does not act there) or ``(h, M)`` (:class:`Block`).
Part = tuple[np.ndarray, np.ndarray | None] | None


# ------------------------------------------------------------ the points
class Grid:
    """The invariants of one prepared FRF."""

    def __init__(self, d: Any, channel: tuple[int, int, int]) -> None:
        n_lines, k = d.weights.shape
        self.n_lines, self.k = n_lines, k
        self.f = (d.f[:, None] + d.offsets_hz).ravel()
        self.s = 2j * np.pi * self.f
        self.powers = np.cumprod(np.stack([np.ones_like(self.s), *[self.s] * 3]), axis=0)  # rows 1, s, s², s³
        self.channel = channel
        self.s_n = self.s ** channel[2] if channel[2] else np.ones_like(self.s)
        self.chain = d.chain.ravel()
        self.weights = None if k == 1 and np.all(d.weights == 1.0) else d.weights
        with np.errstate(divide="ignore", invalid="ignore"):  # (only on lines kept for the response alone)
            self.inv_h = 1.0 / d.h
            self.w = math.sqrt(2.0) / d.sigma_log
        self.ones = np.ones(self.s.size)
        self.current = d.frf.input == "current"
        self.output, self.input = d.frf.output, d.frf.input


def complex_step(
    fun: Callable[[np.ndarray], tuple[np.ndarray, ...]], q: np.ndarray, jac: bool
) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Value and derivative rows ``∂/∂q_i`` of each array ``fun`` returns (rows of q in, rows out)."""
    if not jac:
        return [(a[0], None) for a in fun(q[None, :])]
    h = CS_STEP * np.where(q != 0, np.abs(q), 1.0)
    rows = np.vstack([q.astype(complex), q + 1j * np.diag(h)])
    return [(a[0].real, a[1:].imag / h[:, None]) for a in fun(rows)]


def rational(coefs: list, powers: np.ndarray, sink: Any = None) -> tuple[np.ndarray, np.ndarray | None]:
    """``N/D`` at the points and, with derivatives in ``coefs``, the matrix ``C`` (coefficients × q).

    ``coefs`` is :func:`complex_step` of a coefficient function (rising
    powers of ``s``); ``powers`` the rows ``1, s, s², s³`` of the points. The
    features ``F = [s^i/N; −s^j/D]`` (rows, times the sink's scale), with
    ``∂ log(N/D)/∂q = Fᵀ C``, are written into the sink's view.
    """
    (num, dnum), (den, dden) = coefs
    n, d = num @ powers[: num.size], den @ powers[: den.size]
    if dnum is None:
        return n / d, None
    view, scale = sink
    np.multiply(powers[: num.size], scale / n, out=view[: num.size])
    np.multiply(powers[: den.size], -scale / d, out=view[num.size :])
    return n / d, np.vstack([dnum.T, dden.T])


# ----------------------------------------------- closed-form coefficients
# Rising powers of s. These are the polynomials of the models' docstrings, written over rows of
# parameters so that a complex step can run through them; tests/analysis/test_engine.py holds them
# against the models' own transfer functions.
DRIVE_PARAMETERS = (
    "inertia_motor",
    "inertia_load",
    "damping_motor",
    "damping_load",
    "stiffness",
    "shaft_damping",
    "torque_constant",
)


def two_inertia_coefficients(channel: tuple[int, int]) -> Callable:
    """Numerator and ``D(s)`` of one channel of paper eq. 2, q = (Jm, Jl, Bm, Bl, k, c, Kt)."""

    def fun(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        jm, jl, bm, bl, k, c, kt = q.T
        den = np.stack(
            [k * (bm + bl), k * (jm + jl) + bm * bl + c * (bm + bl), jm * (bl + c) + jl * (bm + c), jm * jl], axis=1
        )
        num = {
            (0, 0): (kt * k, kt * (bl + c), kt * jl),  # Wm/Ic
            (1, 0): (kt * k, kt * c),  # Wl/Ic
            (2, 0): (kt * bl, kt * jl),  # Δθ/Ic
            (0, 1): (k, c),  # Wm/Tl
            (1, 1): (k, bm + c, jm),  # Wl/Tl
            (2, 1): (-bm, -jm),
        }[channel]  # Δθ/Tl
        return np.stack(num, axis=1), den

    return fun


def first_order_coefficients(channel: tuple[int, int]) -> Callable:
    """Paper eq. 4, q = (Jm, Jl, Bm, Bl, Kt): ``Kt/((Jm+Jl)s + Bm+Bl)`` (``1/…`` from the load torque)."""

    def fun(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        jm, jl, bm, bl, kt = q.T
        gain = kt if channel[1] == 0 else np.ones_like(kt)
        return gain[:, None], np.stack([bm + bl, jm + jl], axis=1)

    return fun


def structural_mode_coefficients(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[(s/wa)² + 2ζa s/wa + 1]/[(s/wr)² + 2ζ s/wr + 1]``, q = (f_hz, zeta, strength, zeta_anti)."""
    f, z, strength, za = q.T
    wr = 2 * np.pi * f
    wa = wr / np.sqrt(1.0 + strength)
    one = np.ones_like(f)
    return np.stack([one, 2 * za / wa, 1 / wa**2], axis=1), np.stack([one, 2 * z / wr, 1 / wr**2], axis=1)


def lag_coefficients(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``1/(s/(2π fc) + 1)``, q = (fc_hz,)."""
    (fc,) = q.T
    one = np.ones_like(fc)
    return one[:, None], np.stack([one, 1 / (2 * np.pi * fc)], axis=1)


DRIVES = {
    TwoInertiaDrive: (DRIVE_PARAMETERS, two_inertia_coefficients),
    FirstOrderAxis: (DRIVE_PARAMETERS[:4] + DRIVE_PARAMETERS[6:], first_order_coefficients),
}
RATIONAL_EFFECTS = {
    StructuralMode: (("f_hz", "zeta", "strength", "zeta_anti"), structural_mode_coefficients),
    CurrentLoopLag: (("fc_hz",), lag_coefficients),
}


def channel_response(model: Any, f: np.ndarray, output: str, input: str) -> np.ndarray:
    """``model.frequency_response(f, output=, input=).h`` without building an FRF.

    Models with closed-form transfer functions are evaluated as polynomials,
    the others through their state-space matrices.
    """
    if model.closed_form:
        return model.rational(output, input).response(f)
    i, j, n = model.channel(output, input)
    s = 2j * np.pi * f
    a, b, c, d = model.matrices
    return ss_response(a, b, c, d, s)[i, j, :] * s**n


# ----------------------------------------------------------------- blocks
class Block:
    """A factor of the model: its parameters (full names) and where they sit in θ and in u.

    ``evaluate(theta, u, dtheta, jac, sinks)`` gives, per FRF grid, None (the
    block does not act on that FRF) or ``(h, M)``: the factor at the points
    and, with ``jac``, a real matrix ``M`` (features × free parameters) such
    that ``∂ log h/∂u = Fᵀ M``, where the block has written its complex
    features ``F`` (:meth:`width` rows × points, times the sink's scale) into
    the sink's view.
    """

    def __init__(self, problem: Any, names: Sequence[str]) -> None:
        self.problem = problem
        self.names = tuple(names)
        self.pos = np.array([problem.index[n] for n in self.names], int)
        col = [problem.free_index.get(n, -1) for n in self.names]
        self.local = np.array([i for i, c in enumerate(col) if c >= 0], int)
        self.cols = np.array([c for c in col if c >= 0], int)

    def width(self, g: Grid) -> int:  # pragma: no cover - abstract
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

    def evaluate(
        self, theta: np.ndarray, u: np.ndarray, dtheta: np.ndarray, jac: bool, sinks: Sequence[Any]
    ) -> list[Part]:  # pragma: no cover - abstract
        raise NotImplementedError


class ClosedFormDrive(Block):
    def __init__(self, problem: Any, cls: type) -> None:
        names, make = DRIVES[cls]
        super().__init__(problem, names)
        self.funs = [make(g.channel[:2]) for g in problem.grids]
        self.widths = [fun(np.ones((1, len(names)))) for fun in self.funs]

    def width(self, g):
        num, den = self.widths[self.problem.grids.index(g)]
        return num.shape[1] + den.shape[1]

    def evaluate(self, theta, u, dtheta, jac, sinks):
        q = theta[self.pos]
        coefs = {}
        out = []
        for g, fun, sink in zip(self.problem.grids, self.funs, sinks):
            if g.channel[:2] not in coefs:
                coefs[g.channel[:2]] = complex_step(fun, q, jac)
            h, coef = rational(coefs[g.channel[:2]], g.powers, sink)
            out.append((h * g.s_n, None if coef is None else self.in_u(coef, dtheta)))
        return out


class RationalEffect(Block):
    def __init__(self, problem: Any, slot: Any) -> None:
        names, self.fun = RATIONAL_EFFECTS[slot.cls]
        super().__init__(problem, [slot.full(n) for n in names])
        num, den = self.fun(np.ones((1, len(names))))
        self.n_features = num.shape[1] + den.shape[1]

    def width(self, g):
        return self.n_features if g.current else 0

    def evaluate(self, theta, u, dtheta, jac, sinks):
        coefs = complex_step(self.fun, theta[self.pos], jac)
        m = None
        out: list[Part] = []
        for g, sink in zip(self.problem.grids, sinks):
            if not g.current:
                out.append(None)
                continue
            h, coef = rational(coefs, g.powers, sink)
            if coef is not None and m is None:
                m = self.in_u(coef, dtheta)
            out.append((h, m))
        return out


class Delay(Block):
    def __init__(self, problem: Any, slot: Any) -> None:
        super().__init__(problem, [slot.full("delay_s")])

    def width(self, g):
        return 1 if g.current else 0

    def evaluate(self, theta, u, dtheta, jac, sinks):
        tau = theta[self.pos[0]]
        m = self.in_u(np.ones((1, 1)), dtheta) if jac else None
        out: list[Part] = []
        for g, sink in zip(self.problem.grids, sinks):
            if not g.current:
                out.append(None)
                continue
            if jac:
                np.multiply(g.s, -sink[1], out=sink[0][0])
            out.append((np.exp(-g.s * tau), m))
        return out


def fd_steps(problem: Any, u: np.ndarray, cols: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Central-difference points (one-sided at a bound) of the free columns ``cols``: (u+, u−, width)."""
    out = []
    for c in cols:
        name = problem.layout.free[c]
        step = FD_STEP if problem.log[c] else FD_STEP * max(abs(u[c]), problem.layout.typ.get(name, 1.0))
        up, dn = u.copy(), u.copy()
        up[c] = min(u[c] + step, problem.hi[c])
        dn[c] = max(u[c] - step, problem.lo[c])
        out.append((up, dn, up[c] - dn[c]))
    return out


class FactorEffect(Block):
    """Any other linear effect: its own ``factor()``, derivatives by central differences of its log."""

    def __init__(self, problem: Any, slot: Any) -> None:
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
            for i, (up, dn, width) in enumerate(fd_steps(self.problem, u, self.cols)):
                hu, hd = self._factors(self.problem.theta(up)), self._factors(self.problem.theta(dn))
                for k, (h, h_up, h_dn) in enumerate(zip(h0, hu, hd)):
                    if h is not None and h_up is not None and h_dn is not None:
                        view, scale = sinks[k]
                        view[i] = (h_up - h_dn) * (scale / (width * h))
        m = self.selection() if jac else None
        return [None if h is None else (h, m) for h in h0]


class StateSpace(Block):
    """A structure without a closed form here: its model's response, derivatives through the resolvent."""

    def __init__(self, problem: Any) -> None:
        super().__init__(problem, problem.layout.slots[0].names)
        self.make = problem.layout.structure.make

    def width(self, g):
        return self.cols.size

    def _model(self, theta: np.ndarray) -> Any:
        return self.make({n: float(theta[p]) for n, p in zip(self.names, self.pos)})

    def evaluate(self, theta, u, dtheta, jac, sinks):
        model = self._model(theta)
        hs = [channel_response(model, g.f, g.output, g.input) for g in self.problem.grids]
        if not jac:
            return [(h, None) for h in hs]
        a, b, c, d = model.matrices
        n_c = self.cols.size
        da = np.zeros((n_c,) + a.shape)
        db, dc, dd = (np.zeros((n_c,) + x.shape) for x in (b, c, d))
        for i, (up, dn, width) in enumerate(fd_steps(self.problem, u, self.cols)):
            mu, md = self._model(self.problem.theta(up)).matrices, self._model(self.problem.theta(dn)).matrices
            da[i], db[i], dc[i], dd[i] = ((x - y) / width for x, y in zip(mu, md))
        eye = np.eye(a.shape[0])
        sel = self.selection()
        for g, (view, scale) in zip(self.problem.grids, sinks):
            i, j, _ = g.channel
            m = g.s[:, None, None] * eye - a
            x = np.linalg.solve(m, np.broadcast_to(b[:, j], (g.s.size, a.shape[0]))[..., None])[..., 0]
            y = np.linalg.solve(np.swapaxes(m, 1, 2), np.broadcast_to(c[i], (g.s.size, a.shape[0]))[..., None])[..., 0]
            h_ss = x @ c[i] + d[i, j]
            dh = np.einsum("gm,pmn,gn->pg", y, da, x) + dc[:, i, :] @ x.T + db[:, :, j] @ y.T + dd[:, i, j][:, None]
            view[:] = dh * (scale / h_ss)
        return [(h, sel) for h in hs]
