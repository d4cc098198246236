"""The numerical core of the fit (private): data, optimizer, covariance, and the engine's switches.

See :mod:`drivefreq.analysis.fitting` for the method and
:mod:`drivefreq.analysis._kernels` for the compiled residual and Jacobian.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..chain import EstimatorStencil
from ..errors import FitError, ParameterError
from ..frf import FRF
from ._kernels import channel_response
from ._params import Layout
from ._problem import Problem
from .stats import usable_lines

__all__ = ["EstimatorStencil", "NO_STENCIL"]

_NULL_RTOL = 1e-6


def _models(base: Any, nonlinear: tuple, frfs: Sequence[FRF]) -> list[Any]:
    """The model each FRF sees: the base, or its RIDF equivalent at the FRF's level (one batch)."""
    if not nonlinear:
        return [base] * len(frfs)
    from .nonlinear import RelativeEffect, equivalent_models, excitation_level

    idx = [i for i, f in enumerate(frfs) if f.input == "current"]
    out = [base] * len(frfs)
    relative = any(isinstance(e, RelativeEffect) for e in nonlinear)  # levels in units of the current limit
    if idx:
        if getattr(base, "structure", "") != "two-inertia":
            raise ParameterError(f"nonlinear effects need the two-inertia model, not {base.structure!r}")
        models = equivalent_models(base, nonlinear, [excitation_level(frfs[i], relative=relative) for i in idx])
        for i, m in zip(idx, models):
            out[i] = m
    return out


# ------------------------------------------------------ the measurement chain
def chain_factor(frf: FRF, f: np.ndarray, index: int = 0) -> np.ndarray:
    """The known measurement chain between the plant and the FRF's numbers, at ``f`` (Hz; any shape).

    ``frf.chain.factor(f)`` (:meth:`drivefreq.MeasurementChain.factor`: the
    command hold times the sensor chain), 1 without a chain; the model is
    multiplied by it. *index* is kept for the callers' messages.
    """
    f = np.asarray(f, float)
    if frf.chain is None:
        return np.ones(f.shape, complex)
    return frf.chain.factor(f)


def _response(model: Any, linear: tuple, frf: FRF, f: np.ndarray) -> np.ndarray:
    h = channel_response(model, f, frf.output, frf.input)
    if frf.input == "current":
        for e in linear:
            h = h * e.factor(f)
    return h * chain_factor(frf, f)


def measured_response(model: Any, linear: tuple, frf: FRF, f: np.ndarray) -> np.ndarray:
    """What the test of ``frf`` records of the model at the lines ``f`` (Hz): the response through the
    chain, plus the zero-order hold's aliases where the test has one (:func:`_hold_aliases`); the
    estimator's smoothing (the stencil) is left out, being the estimate's, not the drive's."""
    h = _response(model, linear, frf, f)
    offsets, weights = _hold_aliases(frf, f)
    for i, a in enumerate(offsets):
        h = h + weights[:, i] * _response(model, linear, frf, f + a)
    return h


#: ``stencil=NO_STENCIL``: compare the model line by line, whatever the FRFs' chains say.
NO_STENCIL = EstimatorStencil(offsets_hz=(0.0,), weights=(1.0,))


# ----------------------------------------------------------------- the data
@dataclass(frozen=True, kw_only=True, eq=False)
class _Data:
    """One FRF prepared for the fit: its used lines and what the model is evaluated with there.

    ``offsets_hz``, ``weights`` and ``chain`` have one row a line and one
    column a stencil point (one column, offset 0, weight 1, without a stencil).
    """

    frf: FRF
    index: int
    f: np.ndarray
    h: np.ndarray
    sigma_log: np.ndarray
    offsets_hz: np.ndarray
    weights: np.ndarray
    chain: np.ndarray
    stencil: EstimatorStencil | None = None


def _stencils(stencil: Any, frfs: Sequence[FRF]) -> list[EstimatorStencil | None]:
    """Each FRF's stencil: the one given (for all, or one each), else (None) what its chain says."""
    n = len(frfs)
    if stencil is None:
        return [None if f.chain is None else f.chain.stencil() for f in frfs]
    if isinstance(stencil, EstimatorStencil):
        out = [stencil] * n
    else:
        out = list(stencil)
        if len(out) != n or not all(s is None or isinstance(s, EstimatorStencil) for s in out):
            raise ParameterError(f"stencil must be an EstimatorStencil, None, or one of them for each of the {n} FRFs")
    return [None if s == NO_STENCIL else s for s in out]


#: Aliases on each side summed for a zero-order hold (module docstring of :mod:`drivefreq.chain`).
HOLD_ALIASES = 6


def _hold_aliases(frf: FRF, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(offsets k·fs, weights)`` of a zero-order-held test's alias sum at the lines *f*; empty without one.

    ``k = ±1 … ±HOLD_ALIASES``; the weights, one row a line and one column
    an alias, are 1 but at the outermost, which carry the tail beyond.

    The sampled response of a plant driven through a zero-order hold is the
    alias sum ``Σ_k ZOH(f + k fs) P(f + k fs)`` (every term through the
    sensor chain); relative to ``P(f)`` of a plant falling as ``1/f`` the
    aliases add ``(π f/fs)²/3`` (2 % at fs/11). The sum runs to
    ``|k| = 6``; the terms beyond fall as ``1/(x + k)²`` (``x = f/fs``: the
    hold's ``1/(x + k)`` times the plant's), and their sum, ``≈ t_K (x +
    K)²/|x + K + 1/2|`` on each side (the midpoint rule of the tail's
    integral), is given to the last term as extra weight; a plant falling faster has aliases smaller by
    another ``x`` and the extra weight is then a small over-count. A
    first-order hold's aliases (``≈ (π f/fs)³``) and a continuous command
    have none.
    """
    chain = frf.chain
    if chain is None or chain.command_hold != "zero-order" or chain.fs_hz is None or HOLD_ALIASES < 1:
        return np.zeros(0), np.zeros((f.size, 0))
    fs = float(chain.fs_hz)
    k = np.arange(1, HOLD_ALIASES + 1)
    k = np.concatenate([-k[::-1], k])
    weights = np.ones((f.size, k.size))
    for col, edge in ((0, -HOLD_ALIASES), (-1, HOLD_ALIASES)):
        u = f / fs + edge  # x + K, at the outermost alias of each side
        weights[:, col] += u**2 / np.abs(u + np.sign(edge) / 2)
    return k * fs, weights


def _prepared(frf: FRF, index: int, mask: np.ndarray, std: np.ndarray, stencil: EstimatorStencil | None) -> _Data:
    f, h = frf.f_hz[mask], frf.h[mask]
    if stencil is None:
        off, w = np.zeros((f.size, 1)), np.ones((f.size, 1))
    else:
        off = np.tile(np.asarray(stencil.offsets_hz), (f.size, 1))
        w = np.tile(np.asarray(stencil.weights), (f.size, 1))
        below = f[:, None] + off <= 0  # points at or below 0 Hz: left out, the others renormalized
        off[below], w[below] = 0.0, 0.0
        w /= w.sum(axis=1, keepdims=True)
    aliases, alias_w = _hold_aliases(frf, f)
    if aliases.size:  # every stencil point's aliases, with its weight (the estimator smooths the sampled FRF)
        off = np.concatenate([off] + [off + a for a in aliases], axis=1)
        w = np.concatenate([w] + [w * alias_w[:, [i]] for i in range(aliases.size)], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # every_line: lines the residual never uses
        sigma_log = std[mask] / np.abs(h)
    return _Data(
        frf=frf,
        index=index,
        f=f,
        h=h,
        sigma_log=sigma_log,
        offsets_hz=off,
        weights=w,
        chain=chain_factor(frf, f[:, None] + off, index),
        stencil=stencil,
    )


def prepare(frfs: Sequence[FRF] | FRF, *, stencil: Any = None) -> list[_Data]:
    """The FRFs' used lines (:func:`~drivefreq.analysis.stats.usable_lines`) with their chain and stencil.

    *stencil*: None (the default) takes each FRF's from its chain
    (:meth:`drivefreq.MeasurementChain.stencil`: a windowed H1 estimate with
    known ``fs_hz`` and ``nperseg``); an :class:`EstimatorStencil` for all,
    or a sequence of one (or None) per FRF, overrides it; :data:`NO_STENCIL`
    switches the smoothing off.
    """
    if isinstance(frfs, FRF):
        frfs = [frfs]
    frfs = list(frfs)
    if not frfs:
        raise ParameterError("frfs must contain at least one FRF")
    for i, frf in enumerate(frfs):
        if not isinstance(frf, FRF):
            raise ParameterError(f"frfs[{i}] must be an FRF, got {type(frf).__name__}")
    stencils = _stencils(stencil, frfs)
    out = []
    for i, frf in enumerate(frfs):
        mask, std = usable_lines(frf, i)
        out.append(_prepared(frf, i, mask & (frf.f_hz > 0), std, stencils[i]))
    return out


def every_line(data: Sequence[_Data]) -> list[_Data]:
    """The same FRFs at every line above 0 Hz (for the model's response there, not for the residual)."""
    out = []
    for d in data:
        std = d.frf.uncertainty()
        std = np.ones(d.frf.f_hz.size) if std is None else np.asarray(std, float)
        out.append(_prepared(d.frf, d.index, d.frf.f_hz > 0, std, d.stencil))
    return out


# ----------------------------------------------------------------- switches
_REFERENCE: contextvars.ContextVar[bool] = contextvars.ContextVar("drivefreq_reference_engine", default=False)


@contextlib.contextmanager
def reference_engine() -> Iterator[None]:
    """Run fits as the engine before issue 14 did (for the benchmark and the tests that compare).

    Inside: ``least_squares`` with scipy's 2-point finite differences, the
    covariance from central differences of the residual, the candidates of a
    diagnosis one after another, and BLAS as it is configured. The residual is
    the same.
    """
    token = _REFERENCE.set(True)
    try:
        yield
    finally:
        _REFERENCE.reset(token)


def using_reference() -> bool:
    return _REFERENCE.get()


@functools.cache
def _blas() -> Any:
    import scipy.linalg  # noqa: F401  (its BLAS must be loaded before the controller looks)
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS on one thread inside (the fit's matrices are small: threads cost more than they give).

    Measured on a 2-core machine: the SVD of a 16000×6 Jacobian takes 16 ms
    with OpenBLAS's threads and 1.4 ms on one. Nested use is fine; the limit
    is the process's, so the outermost caller of a parallel section enters it
    before the worker threads start.
    """
    if using_reference():
        yield
        return
    with _blas().limit(limits=1, user_api="blas"):
        yield


# ------------------------------------------------------------------ optimizer
def _ftol(problem: Problem) -> float:
    """The relative cost tolerance: stop when a step gains less than 0.01 χ² per degree of freedom scale.

    The residuals are unit-variance, so near the optimum ``Δχ² = Σ (δ_i/σ_i)²`` along the covariance's
    axes: a fit stopped within ``0.01·max(1, χ²/dof)`` of its optimum has every parameter within 0.1 of
    its (Birge-scaled) standard error — negligible against the error reported, and against the
    criterion steps of a diagnosis (10). In relative terms that is about ``0.01/dof`` (clipped to
    1e-8 … 1e-3); a flat valley is then not followed for hundreds of evaluations for nothing.
    """
    dof = max(problem.n_rows - problem.n_free, 1)
    return float(np.clip(0.01 / dof, 1e-8, 1e-3))


def _lsq(problem: Problem, u0: np.ndarray, max_nfev: int) -> tuple[float, dict]:
    from scipy.optimize import least_squares

    layout = problem.layout
    if not layout.free:
        r = problem.residual(u0)
        return float(r @ r), dict(layout.values)
    reference = using_reference()
    jac = "2-point" if reference else problem.jacobian
    ftol = 1e-8 if reference else _ftol(problem)
    res = least_squares(
        problem.residual,
        u0,
        jac=jac,
        bounds=(problem.lo, problem.hi),
        method="trf",
        x_scale="jac",
        max_nfev=max_nfev,
        ftol=ftol,
        xtol=1e-8,
        gtol=1e-8,
    )
    return float(2.0 * res.cost), layout.from_internal(res.x)


def optimize(
    layout: Layout,
    data: Sequence[_Data],
    starts: Sequence[dict[str, float]],
    *,
    screen: int = 4,
    keep: int = 2,
    polish: int = 200,
    forced: Sequence[int] = (),
) -> tuple[dict[str, float], int]:
    """Fit from several starts; returns (best values, number of starts).

    The starts are ranked by their initial cost; the ``screen`` best, and the
    starts numbered in ``forced`` whatever their cost, get a short fit, and
    the ``keep`` best of those are polished to convergence. (A start that
    reads the data another way — a pair as the drive's own instead of a
    mode's — may cost much at first and little after a few steps.)
    """
    if not starts:
        raise FitError("no start values to fit from")
    problem = Problem(layout, data)
    p = len(layout.free)
    with one_blas_thread():
        ranked = []
        for i, s in enumerate(starts):
            vals = dict(layout.values)
            vals.update({k: v for k, v in s.items() if k in vals})
            u = layout.to_internal(vals)  # clipped into the bounds
            r = problem.residual(u)
            ranked.append((float(r @ r), i, u))
        ranked.sort(key=lambda cu: cu[:2])
        chosen = ranked[:screen] + [c for c in ranked[screen:] if c[1] in set(forced)]
        short = [_lsq(problem, u, max_nfev=8 * (p + 1)) for _, _, u in chosen]
        short.sort(key=lambda cv: cv[0])
        best = [_lsq(problem, layout.to_internal(vals), max_nfev=polish * (p + 1)) for _, vals in short[:keep]]
        cost, vals = min(best, key=lambda cv: cv[0])
        evaluable = math.isfinite(cost) and _evaluable(problem, layout.to_internal(vals))
    if not evaluable:
        raise FitError(
            f"the {layout.structure_name} fit did not converge from {len(starts)} starts: "
            "no start led to parameters where the model can be evaluated"
        )
    return vals, len(starts)


def _evaluable(problem: Problem, u: np.ndarray) -> bool:
    """True if the model gives a finite, nonzero response at every line."""
    try:
        hs = problem.responses(u)
    except (ParameterError, FitError, FloatingPointError, np.linalg.LinAlgError):
        return False
    return all(np.all(np.isfinite(h)) and not np.any(h == 0) for h in hs)


def responses(layout: Layout, data: Sequence[_Data], values: dict[str, float]) -> list[np.ndarray]:
    """The fitted model's response at every line of each FRF (0 at 0 Hz), with its chain and stencil."""
    full = every_line(data)
    with one_blas_thread():
        hs = Problem(layout, full).responses(layout.to_internal(values))
    out = []
    for d, h in zip(full, hs):
        h_full = np.zeros(d.frf.f_hz.shape, complex)
        h_full[d.frf.f_hz > 0] = h
        out.append(h_full)
    return out


# ----------------------------------------------------------------- covariance
def _fd_jacobian(problem: Problem, u: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of the residual (one-sided next to a bound): the engine before issue 14."""
    layout = problem.layout
    cols = []
    for i, name in enumerate(layout.free):
        scale = 1.0 if layout.log[name] else max(abs(u[i]), layout.typ.get(name, 1.0))
        step = 1e-5 * scale
        up, dn = u.copy(), u.copy()
        up[i] = min(u[i] + step, problem.hi[i])
        dn[i] = max(u[i] - step, problem.lo[i])
        cols.append((problem.residual(up) - problem.residual(dn)) / max(up[i] - dn[i], 1e-300))
    return np.column_stack(cols)


def uncertainties(
    layout: Layout, data: Sequence[_Data], values: dict[str, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(covariance in internal coordinates, identifiable mask, at-bound mask, rank)."""
    p = len(layout.free)
    if p == 0:
        return np.zeros((0, 0)), np.zeros(0, bool), np.zeros(0, bool), 0
    problem = Problem(layout, data)
    u = layout.to_internal(values)
    with one_blas_thread():
        jac = _fd_jacobian(problem, u) if using_reference() else problem.jacobian(u)
        cov, ident, at_bound, rank = _covariance(layout, problem, u, jac)
        if np.any(ident):
            ident &= ~_moves_along_family(problem, u, jac, _relative_scale(layout, u), cov)
        return cov, ident, at_bound, rank


def _relative_scale(layout: Layout, u: np.ndarray) -> np.ndarray:
    """Internal units per relative unit of each free parameter: 1 for a log coordinate, else its own size."""
    return np.array(
        [1.0 if layout.log[n] else max(abs(u[i]), layout.typ.get(n, 1.0)) for i, n in enumerate(layout.free)]
    )


def _covariance(
    layout: Layout, problem: Problem, u: np.ndarray, jac: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    p = len(layout.free)
    scale = _relative_scale(layout, u)
    at_bound = (u - problem.lo <= 1e-7 * scale) | (problem.hi - u <= 1e-7 * scale)
    free_cols = ~at_bound
    ident = np.zeros(p, bool)
    cov = np.full((p, p), np.nan)
    if not np.any(free_cols):
        return cov, ident, at_bound, 0
    # the columns in relative units (a log coordinate already is one; a linear one per its own size), so that
    # the rank and the null directions' loadings compare like with like: a damping of 1e-4 N·m·s/rad in raw
    # units loads a direction by 1e-4 of what it changes relatively, and would pass as determined
    rel = scale[free_cols]
    j = jac[:, free_cols] * rel
    _, s, vt = np.linalg.svd(j, full_matrices=False)
    keep = s > _NULL_RTOL * s[0] if s.size and s[0] > 0 else np.zeros(s.size, bool)
    rank = int(keep.sum())
    v_keep, v_null = vt[keep].T, vt[~keep].T
    c = rel[:, None] * ((v_keep / s[keep] ** 2) @ v_keep.T) * rel[None, :]
    ok = np.ones(j.shape[1], bool)
    if v_null.size:
        ok &= np.max(np.abs(v_null), axis=1) < 1e-2
    idx = np.flatnonzero(free_cols)
    ident[idx[ok]] = True
    sub = np.ix_(idx, idx)
    cov[sub] = c
    return cov, ident, at_bound, rank


#: Distances along a flat direction of the fit at which the family is sampled, in relative units (the
#: parameters' own sizes; a log coordinate's units): from a step where the valley is still straight to one
#: that reaches members far along a family of equal FRFs (a factor e¹⁰ ≈ 2·10⁴ in an inertia the fit took
#: towards 0, where the family's other members lie at the truth's 1e-4 kg·m² against the fit's 6e-8).
_FAMILY_STEPS = (0.05, 0.2, 0.6, 1.5, 3.0, 6.0, 10.0)
#: Gauss-Newton steps that bring a point stepped along a flat direction back to the valley's floor.
_FAMILY_PROJECTIONS = 4


def _moves_along_family(
    problem: Problem, u: np.ndarray, jac: np.ndarray, scale: np.ndarray, cov: np.ndarray
) -> np.ndarray:
    """Which free parameters move by more than their standard error along the fit's flat directions.

    Where the Jacobian (every free column, those on a bound too) has a null direction, the data leave a
    family of parameter sets with equal FRFs (a load-side output with the torque constant held: the
    transfer function has five numbers for six base parameters). The linearized covariance describes the
    family only at the fit: a parameter that does not move along the null direction *there* gets a
    standard error, though the family, which is curved, carries it elsewhere further on (the fit may end
    where the motor inertia turns back along the family, and the truth be a member with a quarter of it);
    and a parameter held on or near its bound makes the others look determined, though moving it off the
    bound moves them along the family. So the family is followed from the fit, both ways where the bounds
    allow, to the distances :data:`_FAMILY_STEPS`: each point is brought back to the valley's floor by
    Gauss-Newton steps in the other directions and the null direction taken again there, as long as χ²
    stays within one (Birge-scaled) unit of the fit's. A parameter that moves by more than its standard
    error on the way is not determined to that standard error (a profile of the criterion along the
    family, coarsely sampled). A parameter without effect (its own column null: a current limit above
    every level) is undetermined, and not followed: nothing else moves with it. Returns a mask over the
    free parameters.
    """
    p = jac.shape[1]
    j = jac * scale
    norms = np.linalg.norm(j, axis=0)
    dead = norms <= _NULL_RTOL * norms.max() if norms.size and norms.max() > 0 else np.ones(p, bool)
    null = _null_directions(j, ~dead)
    if not null.size:
        return dead & np.isfinite(np.diag(cov))
    r0 = problem.residual(u)
    c0 = float(r0 @ r0)
    birge = max(1.0, c0 / max(problem.n_rows - p, 1))
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None) * birge)  # NaN where not determined at the fit
    spread = np.where(dead, np.inf, 0.0)  # a parameter without effect (a current limit above every level)
    for v0 in null:
        for sign in (1.0, -1.0):
            x, v, done = u, sign * v0, 0.0
            for t in _FAMILY_STEPS:
                step = np.clip(x + (t - done) * v * scale, problem.lo, problem.hi)
                if np.allclose(step, x):
                    break  # a bound in this direction
                step, r, jt = _back_to_floor(problem, step, v, scale)
                c = float(r @ r)
                if not math.isfinite(c) or c - c0 > birge:
                    break
                spread = np.maximum(spread, np.abs(step - u))
                here = _null_directions(jt * scale, ~dead)
                if not here.size:
                    break  # the valley ends here
                w = here[np.argmax(np.abs(here @ v))]  # the same direction, taken again here
                x, v, done = step, (w if w @ v >= 0 else -w), t
    return np.isfinite(std) & (spread > std)


def _null_directions(j: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The null directions (rows, unit, relative units) of a Jacobian's chosen columns (the others 0 in
    them): singular values below :data:`_NULL_RTOL` of the largest; none (shape (0, p)) at full rank."""
    _, s, vt = np.linalg.svd(j[:, columns], full_matrices=False)
    out = np.zeros((0, j.shape[1]))
    if s.size and s[0] > 0:
        rows = vt[s <= _NULL_RTOL * s[0]]
        out = np.zeros((rows.shape[0], j.shape[1]))
        out[:, columns] = rows
    return out


def _back_to_floor(
    problem: Problem, x: np.ndarray, v: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Newton steps from ``x`` in the directions orthogonal to ``v`` (relative units), within bounds;
    returns the point and the residual and Jacobian there."""
    for _ in range(_FAMILY_PROJECTIONS):
        r, jt = problem.evaluate(x, True)
        j = jt * scale
        j -= np.outer(j @ v, v)
        d = np.linalg.lstsq(j, -r, rcond=1e-10)[0]
        d -= v * (v @ d)
        x = np.clip(x + d * scale, problem.lo, problem.hi)
    r, jt = problem.evaluate(x, True)
    return x, r, jt
