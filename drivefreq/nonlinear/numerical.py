"""Describing functions by brute force: the numerical references.

Any element (or any vectorized callable) gets its describing functions
numerically here, independently of the closed forms in
:mod:`drivefreq.nonlinear.elements`; the tests hold one against the other,
and users can check their own characteristics the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["first_harmonic_gain", "gaussian_gain"]


def first_harmonic_gain(
    func: Callable[[np.ndarray], Any], amplitude: float, *, n_samples: int = 1 << 16, settle_periods: int = 0
) -> complex:
    """First-harmonic gain ``N = (b1 + j a1)/A`` of ``y = func(A sin θ)``.

    Parameters
    ----------
    func : callable
        Maps an array of input samples (in time order) to output samples; an
        element's ``evaluate``. For elements with memory (backlash) set
        ``settle_periods >= 1`` so the first periods bring it to steady state.
    amplitude : float
        ``A > 0``, in the element's input unit.
    n_samples : int
        Samples per period (midpoint rule ``θ_j = 2π(j + ½)/n``, which for
        odd characteristics never samples the zero crossings; spectrally
        accurate for smooth ``f``, O(1/n²) at kinks).
    settle_periods : int
        Periods evaluated before the one that is analysed.

    Returns
    -------
    complex
        Convention of the elements' ``sidf``: output first harmonic
        ``Im(N·A·e^{jθ})``.
    """
    a = v.positive("amplitude", amplitude)
    n = v.positive_int("n_samples", n_samples, minimum=16)
    k = v.positive_int("settle_periods", settle_periods, minimum=0)
    theta = 2.0 * np.pi * (np.arange(n * (k + 1)) + 0.5) / n
    y = np.asarray(func(a * np.sin(theta)), dtype=float)
    if y.shape != theta.shape:
        raise ParameterError(f"func returned shape {y.shape} for {theta.shape} input samples; it must keep the shape")
    y, th = y[k * n :], theta[k * n :]
    b1 = 2.0 / n * float(np.sum(y * np.sin(th)))
    a1 = 2.0 / n * float(np.sum(y * np.cos(th)))
    return complex(b1, a1) / a


def gaussian_gain(func: Callable[[np.ndarray], Any], rms: float, *, breakpoints: Sequence[float] = ()) -> float:
    """Equivalent gain ``E[x f(x)]/σ²`` for ``x ~ N(0, σ²)`` by adaptive quadrature.

    Parameters
    ----------
    func : callable
        A memoryless characteristic (vectorized).
    rms : float
        ``σ > 0``.
    breakpoints : sequence of float
        Inputs where ``func`` has a kink or jump (a saturation's limits); the
        integral is split there (and at 0) so the quadrature stays accurate.

    Returns
    -------
    float
        The random-input describing function; integrates over ``|x| <= 14σ``
        (the rest weighs below 1e-40).
    """
    from scipy.integrate import quad

    s = v.positive("rms", rms)
    edges = sorted({0.0, -14.0 * s, 14.0 * s, *(float(b) for b in breakpoints if abs(b) < 14.0 * s)})
    norm = 1.0 / (s * math.sqrt(2.0 * math.pi))

    def integrand(x: float) -> float:
        return x * float(np.asarray(func(np.array([x])))[0]) * math.exp(-0.5 * (x / s) ** 2) * norm

    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        total += quad(integrand, lo, hi, epsabs=0.0, epsrel=1e-12, limit=400)[0]
    return total / (s * s)
