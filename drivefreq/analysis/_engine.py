"""The numerical core of the fit (private): data, residuals, optimizer, Jacobian and covariance.

See :mod:`drivefreq.analysis.fitting` for the method.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DataError, FitError, ParameterError
from ..frf import FRF
from ..lti import hold_factor, ss_response
from ._params import Layout
from .stats import usable_lines

__all__: list[str] = []

_NULL_RTOL = 1e-6


def channel_response(model: Any, f: np.ndarray, output: str, input: str) -> np.ndarray:
    """``model.frequency_response(f, output=, input=).h`` without building an FRF (hot loop of the fit).

    Models with closed-form transfer functions are evaluated as polynomials,
    the others through their state-space matrices.
    """
    if model.closed_form:
        return model.rational(output, input).response(f)
    i, j, n = model.channel(output, input)
    s = 2j * np.pi * f
    return ss_response(*model.matrices, s)[i, j, :] * s**n


def _models(base: Any, nonlinear: tuple, frfs: Sequence[FRF]) -> list[Any]:
    """The model each FRF sees: the base, or its RIDF equivalent at the FRF's level (one batch)."""
    if not nonlinear:
        return [base] * len(frfs)
    from .nonlinear import equivalent_models, excitation_level

    idx = [i for i, f in enumerate(frfs) if f.input == "current"]
    out = [base] * len(frfs)
    if idx:
        if getattr(base, "structure", "") != "two-inertia":
            raise ParameterError(f"nonlinear effects need the two-inertia model, not {base.structure!r}")
        models = equivalent_models(base, nonlinear, [excitation_level(frfs[i]) for i in idx])
        for i, m in zip(idx, models):
            out[i] = m
    return out


def command_hold(frf: FRF, index: int = 0) -> float | None:
    """The sample rate of a first-order hold the FRF's test put on its command, or None.

    ``drivefreq measure`` simulates the command as the piecewise-linear
    interpolation of its samples and says so (metadata ``command_hold:
    first-order`` with ``fs_hz``); the FRF of such data is the plant's times
    ``sinc²(f/fs)`` (:func:`drivefreq.measure.hold_factor`), a property of
    the measurement chain that the model is multiplied by, not an effect to
    diagnose. Recordings of real drives carry no such key.

    Raises
    ------
    DataError
        An unknown hold, or a first-order hold without a valid ``fs_hz``.
    """
    hold = frf.metadata.get("command_hold")
    if hold is None:
        return None
    if hold != "first-order":
        raise DataError(f"FRF {index}: command_hold={hold!r} is not known; drivefreq knows 'first-order'")
    raw = frf.metadata.get("fs_hz", "")
    try:
        fs = float(raw)
    except ValueError:
        fs = float("nan")
    if not (math.isfinite(fs) and fs > 0):
        raise DataError(f"FRF {index}: command_hold='first-order' needs the sample rate fs_hz (> 0), got {raw!r}")
    return fs


def _response(model: Any, linear: tuple, frf: FRF, f: np.ndarray) -> np.ndarray:
    h = channel_response(model, f, frf.output, frf.input)
    if frf.input == "current":
        for e in linear:
            h = h * e.factor(f)
    fs = command_hold(frf)
    if fs is not None:
        h = h * hold_factor(f, fs)
    return h


# ----------------------------------------------------------------- the data
@dataclass(frozen=True, kw_only=True, eq=False)
class _Data:
    frf: FRF
    index: int
    f: np.ndarray
    h: np.ndarray
    sigma_log: np.ndarray


def prepare(frfs: Sequence[FRF]) -> list[_Data]:
    if isinstance(frfs, FRF):
        frfs = [frfs]
    frfs = list(frfs)
    if not frfs:
        raise ParameterError("frfs must contain at least one FRF")
    out = []
    for i, frf in enumerate(frfs):
        if not isinstance(frf, FRF):
            raise ParameterError(f"frfs[{i}] must be an FRF, got {type(frf).__name__}")
        mask, std = usable_lines(frf, i)
        command_hold(frf, i)   # a malformed hold is a data error now, not mid-fit
        mask = mask & (frf.f_hz > 0)
        h = frf.h[mask]
        out.append(_Data(frf=frf, index=i, f=frf.f_hz[mask], h=h, sigma_log=std[mask] / np.abs(h)))
    return out


_BAD = 1e6  # residual put on every line where the model cannot be evaluated (far above any real misfit)


def residual(layout: Layout, data: Sequence[_Data], values: dict[str, float]) -> np.ndarray:
    """Unit-variance real residuals ``√2 [Re, Im] log(h_m/ĥ) / σ_log`` of all FRFs."""
    parts = []
    try:
        base, linear, nonlinear = layout.build(values)
        models = _models(base, nonlinear, [d.frf for d in data])
        for d, m in zip(data, models):
            hm = _response(m, linear, d.frf, d.f)
            with np.errstate(all="ignore"):
                lr = np.log(hm / d.h) * (math.sqrt(2.0) / d.sigma_log)
            parts += [lr.real, lr.imag]
    except (ParameterError, FitError, FloatingPointError, np.linalg.LinAlgError):
        return np.full(2 * sum(d.f.size for d in data), _BAD)
    r = np.concatenate(parts)
    r[~np.isfinite(r)] = _BAD
    return r


# ------------------------------------------------------------------ optimizer
def _lsq(layout: Layout, data: Sequence[_Data], values: dict[str, float], max_nfev: int) -> tuple[float, dict]:
    from scipy.optimize import least_squares

    lo, hi = layout.bounds_internal()
    u0 = np.clip(layout.to_internal(values), lo, hi)
    if not layout.free:
        r = residual(layout, data, values)
        return float(r @ r), dict(values)
    u0 = np.minimum(np.maximum(u0, lo), hi)

    def fun(u: np.ndarray) -> np.ndarray:
        return residual(layout, data, layout.from_internal(u))

    res = least_squares(fun, u0, bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_nfev,
                        ftol=1e-8, xtol=1e-8, gtol=1e-8)
    return float(2.0 * res.cost), layout.from_internal(res.x)


def optimize(layout: Layout, data: Sequence[_Data], starts: Sequence[dict[str, float]], *,
             screen: int = 4, keep: int = 2, polish: int = 200) -> tuple[dict[str, float], int]:
    """Fit from several starts; returns (best values, number of starts).

    The starts are ranked by their initial cost; the ``screen`` best get a
    short fit, and the ``keep`` best of those are polished to convergence.
    """
    if not starts:
        raise FitError("no start values to fit from")
    p = len(layout.free)
    ranked = []
    for s in starts:
        vals = dict(layout.values)
        vals.update({k: v for k, v in s.items() if k in vals})
        vals = layout.from_internal(layout.to_internal(vals))  # clipped into the bounds
        r = residual(layout, data, vals)
        ranked.append((float(r @ r), vals))
    ranked.sort(key=lambda cv: cv[0])
    short = [_lsq(layout, data, vals, max_nfev=8 * (p + 1)) for _, vals in ranked[:screen]]
    short.sort(key=lambda cv: cv[0])
    best = [_lsq(layout, data, vals, max_nfev=polish * (p + 1)) for _, vals in short[:keep]]
    cost, vals = min(best, key=lambda cv: cv[0])
    if not math.isfinite(cost) or not _evaluable(layout, data, vals):
        raise FitError(f"the {layout.structure_name} fit did not converge from {len(starts)} starts: "
                       "no start led to parameters where the model can be evaluated")
    return vals, len(starts)


def _evaluable(layout: Layout, data: Sequence[_Data], values: dict[str, float]) -> bool:
    """True if the model builds and gives a finite, nonzero response at every line."""
    try:
        base, linear, nonlinear = layout.build(values)
        for d, m in zip(data, _models(base, nonlinear, [d.frf for d in data])):
            hm = _response(m, linear, d.frf, d.f)
            if not np.all(np.isfinite(hm)) or np.any(hm == 0):
                return False
    except (ParameterError, FitError, FloatingPointError, np.linalg.LinAlgError):
        return False
    return True


def _jacobian(layout: Layout, data: Sequence[_Data], values: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobian in internal coordinates (one-sided next to a bound); and at-bound flags."""
    u = layout.to_internal(values)
    lo, hi = layout.bounds_internal()
    cols = []
    at_bound = np.zeros(u.size, bool)
    for i, name in enumerate(layout.free):
        scale = 1.0 if layout.log[name] else max(abs(u[i]), layout.typ.get(name, 1.0))
        step = 1e-5 * scale
        at_bound[i] = (u[i] - lo[i] <= 1e-7 * scale) or (hi[i] - u[i] <= 1e-7 * scale)
        up, dn = u.copy(), u.copy()
        up[i] = min(u[i] + step, hi[i])
        dn[i] = max(u[i] - step, lo[i])
        r_up = residual(layout, data, layout.from_internal(up))
        r_dn = residual(layout, data, layout.from_internal(dn))
        cols.append((r_up - r_dn) / max(up[i] - dn[i], 1e-300))
    return np.column_stack(cols) if cols else np.zeros((0, 0)), at_bound


def _uncertainties(layout: Layout, data: Sequence[_Data], values: dict[str, float]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(covariance in internal coordinates, identifiable mask, at-bound mask, rank)."""
    p = len(layout.free)
    if p == 0:
        return np.zeros((0, 0)), np.zeros(0, bool), np.zeros(0, bool), 0
    jac, at_bound = _jacobian(layout, data, values)
    free_cols = ~at_bound
    ident = np.zeros(p, bool)
    cov = np.full((p, p), np.nan)
    if not np.any(free_cols):
        return cov, ident, at_bound, 0
    j = jac[:, free_cols]
    _, s, vt = np.linalg.svd(j, full_matrices=False)
    keep = s > _NULL_RTOL * s[0] if s.size and s[0] > 0 else np.zeros(s.size, bool)
    rank = int(keep.sum())
    v_keep, v_null = vt[keep].T, vt[~keep].T
    c = (v_keep / s[keep] ** 2) @ v_keep.T
    ok = np.ones(j.shape[1], bool)
    if v_null.size:
        ok &= np.max(np.abs(v_null), axis=1) < 1e-2
    idx = np.flatnonzero(free_cols)
    ident[idx[ok]] = True
    sub = np.ix_(idx, idx)
    cov[sub] = c
    return cov, ident, at_bound, rank


def _full_response(model: Any, linear: tuple, frf: FRF) -> np.ndarray:
    h = np.zeros(frf.f_hz.shape, complex)
    keep = frf.f_hz > 0
    h[keep] = _response(model, linear, frf, frf.f_hz[keep])
    return h

