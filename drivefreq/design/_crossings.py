"""Level crossings of sampled curves and the error of locating them by linear interpolation (private).

The loop analysis works on curves sampled against ``x = ln f``: the log
magnitude ``ln|L|`` (gain crossover at 0), the unwrapped phase (phase
crossover at ``-π + 2πk``), ``ln|T|`` (bandwidth at ``-½ ln 2``). This module
finds the intervals where a curve crosses a level, the crossing by linear
interpolation in ``x``, and an estimate of that interpolation's error from
the curvature of the neighbouring samples.

Error estimate: the linear interpolant of a smooth ``u(x)`` between ``x_i``
and ``x_{i+1} = x_i + h`` is off by ``|u''| h² t(1-t)/2`` at the fraction
``t`` of the interval; ``u''`` is estimated from the second divided
differences of the stencils ``(i-1, i, i+1)`` and ``(i, i+1, i+2)`` (the
larger of the two that exist).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__: list[str] = []


@dataclass(frozen=True)
class Root:
    """A crossing of *level* in the interval ``[x[i], x[i+1]]`` at the fraction *t*."""

    i: int
    t: float
    x: float
    level: float


def _root(x: np.ndarray, y: np.ndarray, i: int, level: float) -> Root:
    yi, yj = y[i] - level, y[i + 1] - level
    t = 0.0 if yi == yj else float(yi / (yi - yj))
    return Root(i=i, t=t, x=float(x[i] + t * (x[i + 1] - x[i])), level=level)


def crossings(x: np.ndarray, y: np.ndarray, level: float = 0.0, *, direction: str = "both") -> list[Root]:
    """Every crossing of ``y = level`` between samples, by linear interpolation.

    A sample exactly at the level belongs to the side below it, so a curve
    touching the level from above and leaving downwards counts once.
    *direction* ``"down"`` keeps only crossings from above to below.
    """
    above = y > level
    idx = np.flatnonzero(above[:-1] != above[1:])
    if direction == "down":
        idx = idx[above[idx]]
    return [_root(x, y, int(i), level) for i in idx]


def phase_crossings(x: np.ndarray, phase_rad: np.ndarray) -> list[Root]:
    """Crossings of the unwrapped phase through ``-π + 2πk`` (any integer k), in order of x."""
    k = np.floor((phase_rad + np.pi) / (2 * np.pi))
    out: list[Root] = []
    for i in np.flatnonzero(k[:-1] != k[1:]):
        lo, hi = sorted((k[i], k[i + 1]))
        for m in np.arange(lo + 1, hi + 1):
            out.append(_root(x, phase_rad, int(i), float(-np.pi + 2 * np.pi * m)))
    return out


def interpolate(u: np.ndarray, root: Root) -> float:
    """*u* linearly interpolated at the root."""
    return float((1.0 - root.t) * u[root.i] + root.t * u[root.i + 1])


def _curvature(x: np.ndarray, u: np.ndarray, i: int) -> float:
    """Largest ``|u''|`` of the stencils around the interval ``[i, i+1]`` (nan if there is none)."""
    out = np.nan
    for j in (i, i + 1):  # centre of the stencil (j-1, j, j+1)
        if 1 <= j <= x.size - 2:
            d1 = (u[j] - u[j - 1]) / (x[j] - x[j - 1])
            d2 = (u[j + 1] - u[j]) / (x[j + 1] - x[j])
            c = abs(2.0 * (d2 - d1) / (x[j + 1] - x[j - 1]))
            out = c if np.isnan(out) else max(out, c)
    return float(out)


def interpolation_error(x: np.ndarray, u: np.ndarray, root: Root) -> float:
    """Estimated error of :func:`interpolate` at the root (nan when there are too few samples)."""
    h = x[root.i + 1] - x[root.i]
    return _curvature(x, u, root.i) * h * h * root.t * (1.0 - root.t) / 2.0


def location_error(x: np.ndarray, y: np.ndarray, root: Root) -> float:
    """Estimated error in x of the crossing: the curve's interpolation error over its slope."""
    h = x[root.i + 1] - x[root.i]
    slope = abs((y[root.i + 1] - y[root.i]) / h)
    err = interpolation_error(x, y, root)
    return float(err / slope) if slope > 0 else np.inf


def value_error(x: np.ndarray, y: np.ndarray, u: np.ndarray, root: Root) -> float:
    """Estimated error of *u* at the crossing of *y*: its own interpolation error plus slope × location error."""
    h = x[root.i + 1] - x[root.i]
    slope = abs((u[root.i + 1] - u[root.i]) / h)
    return interpolation_error(x, u, root) + slope * location_error(x, y, root)


def parabolic_peak(x: np.ndarray, u: np.ndarray, i: int) -> float:
    """Peak value of the parabola through the samples ``i-1, i, i+1`` (``u[i]`` at an end)."""
    if i == 0 or i == x.size - 1:
        return float(u[i])
    coef = np.polyfit(x[i - 1 : i + 2] - x[i], u[i - 1 : i + 2], 2)
    if coef[0] >= 0:
        return float(u[i])
    xp = -coef[1] / (2 * coef[0])
    return float(np.polyval(coef, xp))
