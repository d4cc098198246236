"""The nonlinear distortion of a periodic FRF estimate, from the lines the excitation leaves free.

A multisine that excites only some lines (an odd or odd-odd multisine, a
random-phase multisine with lines left out) shows at the free lines, once
the noise has been averaged over the periods, what the system's
nonlinearity puts there. Under the random-phase multisine the best linear
approximation's stochastic nonlinear contribution at an excited line has
the level of the distortion at the neighbouring free lines of the same
kind (Pintelon & Schoukens, *System Identification*, 2nd ed., 2012, §3.4
and §4.3, the "fast method"): odd nonlinearities fall on odd lines, even
ones on even lines. :func:`distortion_std` turns that into a standard
deviation on the FRF at each excited line,

    σ²_d,Y(k) = max(mean over the M nearest free lines j of the excited
                lines' parity of (|Ȳ_j|² − σ²_Y,j / R), 0),
    σ_d(k)    = σ_d,Y(k) / |Ū_k|,

the noise's share of ``|Ȳ_j|²`` (its variance ``σ²_Y,j/R``, measured from
the spread over the ``R`` periods) taken out, so that without a
nonlinearity ``σ_d`` is zero on average. The excited lines' parity: odd
when every excited line number is odd (only odd distortion lands there),
else all free lines. One realization gives one such estimate per line;
the average over ``M`` (default 8, a choice: a relative spread of about
1/√8 of the variance) neighbours smooths it. Where the excitation leaves no
free line between its lines (a full multisine) the data do not allow the
estimate: :func:`distortion_std` returns None and the result says so.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as v

__all__ = ["distortion_std", "DISTORTION_NEIGHBOURS"]

#: Free lines averaged for each excited line (module docstring).
DISTORTION_NEIGHBOURS = 8


def distortion_std(
    lines: np.ndarray,
    ubar: np.ndarray,
    free: np.ndarray,
    level: np.ndarray,
    noise: np.ndarray,
    *,
    neighbours: int = DISTORTION_NEIGHBOURS,
) -> np.ndarray | None:
    """σ_d of the FRF at the excited *lines* (module docstring), or None when no free line can give it.

    Parameters
    ----------
    lines : ndarray of int
        The excited line numbers.
    ubar : ndarray of complex
        The period-averaged input at those lines.
    free : ndarray of int
        The free line numbers (between the lowest and the highest excited line).
    level, noise : ndarray
        ``|Ȳ|`` and ``σ_Y/√R`` at the free lines.
    neighbours : int
        Free lines averaged per excited line (>= 1).
    """
    m = v.positive_int("neighbours", neighbours, minimum=1)
    lines, free = np.asarray(lines), np.asarray(free)
    if np.all(lines % 2 == 1):
        keep = free % 2 == 1
        free, level, noise = free[keep], np.asarray(level)[keep], np.asarray(noise)[keep]
    if free.size == 0:
        return None
    power = np.asarray(level) ** 2 - np.asarray(noise) ** 2  # unbiased for the distortion's power
    m = min(m, free.size)
    # the m free lines nearest each excited line (sorted distances; ties to the lower line); the mean of the
    # unbiased terms is clipped at 0, not each term (that would bias a distortion-free record upwards)
    nearest = np.argsort(np.abs(free[None, :] - lines[:, None]), axis=1, kind="stable")[:, :m]
    var_y = np.maximum(power[nearest].mean(axis=1), 0.0)
    return np.sqrt(var_y) / np.abs(ubar)
