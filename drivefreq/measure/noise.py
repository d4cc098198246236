"""The noise of an FRF estimated from the FRF itself, for files that carry no uncertainty.

An FRF exported by a drive tool often holds only ``f_hz, re, im``: no
``std``, no coherence. Its noise can still be read off the data, because the
true FRF is smooth on the scale of a few lines — a ratio of low-degree
polynomials there, even at a lightly damped resonance — while the noise is
not. :func:`estimate_noise` does it in four steps:

1. **The deleted residual of a local model.** At every line ``k`` the
   ``2 half_width`` nearest lines at a distance of two lines or more (the
   immediate neighbours are skipped: a windowed Welch estimate correlates
   them, 0.44 for Hann, see below) are fitted with ``N(x)/D(x)``,
   ``x = (f - f_k)/Δf``, ``N`` of degree 2 and ``D = 1 + b₁x + b₂x²``, by
   linear least squares on ``h D = N`` (Levy's linearization; the local
   rational method of McKelvey & Guérin, IFAC SYSID 2012, here for an FRF
   alone), in ``Re`` and ``Im`` at once, and evaluated at ``f_k``:
   ``ĥ_k = N(0)``. The denominator is kept only where the neighbours ask
   for it — an F test (1 %) of the rational fit's residual sum of squares
   against that of the local polynomial ``N`` alone (the local polynomial
   method, Pintelon & Schoukens, *System Identification*, 2nd ed., 2012,
   §7.2.3) — because a polynomial cannot follow a resonance far above the
   noise (measured: σ over-estimated 16–25× near resonances of ζ 0.05 to
   0.001 with 1 % noise), while a rational model fits noise with its
   denominator where the FRF is smooth (measured: ``E|e|²/(σ² v)`` 0.93–0.96
   instead of 1). The residual ``e_k = h_k - ĥ_k`` is the noise of line
   ``k`` minus the propagated noise of the others: to first order in the
   noise, ``ĥ_k = Σ_j a_j h_j`` with ``a_j = P_{0j} D(x_j)`` (``P`` the
   least-squares pseudo-inverse; the derivative of the fitted ``D``
   multiplies the fit's residual and is of second order), so
   ``E|e_k|² = σ² v_k`` with ``v_k = cᴴ R c``, ``c = (1, -a)`` — the
   correction of the variance for the model's degrees of freedom — and
   ``R`` the correlation of the noise between the lines: the identity for
   independent lines, and for a Welch estimate whose chain states its
   window, ``ρ(m) = ρ_w(m)²`` at ``m`` lines, ``ρ_w(m) = Σ A_i A_{i+m}/Σ A²``
   of the window's DFT taps (the error ``Σ U*N/Σ|U|²`` of two lines
   correlates as the product of the input's and the noise's spectral
   correlations; Hann: 4/9 and 1/36, measured 0.43–0.46 and 0.01–0.06).
   ``r_k = |e_k|²/v_k`` is then exponentially distributed with mean ``σ²``
   (circular complex Gaussian noise, ``E|e|²`` convention of :class:`~drivefreq.FRF`).
2. **A robust local trend.** A first estimate is the running median of
   ``r`` over ``2 pool + 1`` lines over ``ln 2`` (the median of an
   exponential); lines whose ``r`` exceeds ``-ln(α) = 6.9`` times it
   (``α = 10⁻³``: a noise line with probability 0.1 %) are left out, and
   over the rest of each pool a straight line is fitted to ``ln r`` against
   ``ln f`` (the noise of a Welch estimate changes steeply at the lowest
   lines, where the segments' transients leak). Its value at the line,
   ``â = Σ_j c_j ln r_j``, gives ``σ̂² = exp(â + Σ_j ln Γ(1 - c_j))``: for
   independent exponential ``r_j``, ``E[r^{-c}] = Γ(1 - c) σ^{-2c}``, so
   that ``E[σ²/σ̂²] = 1`` and χ² computed with ``σ̂`` is not biased by the
   estimate's own spread. The trend is held within a factor 2 of the
   running median (a straight line extrapolates at the FRF's ends).
3. **Leakage near sharp resonances.** A Welch estimate of a random test
   leaks where the FRF changes within a line or two: the segments'
   transients add an error whose variance grows with the FRF's slope,
   ``E|e|² ≈ σ_n²(f) + β |dh/dk|²`` (``k`` the line index). Measured on an
   outside simulator's drive with a resonance 1.6 lines wide (16 records):
   that law holds within the records' spread over the whole band, and the
   error at the peak is 60 times the floor, over five lines — too narrow
   for the pool, which left ``E[σ²/σ̂²]`` at 7 there. The slope is the local
   model's, ``(N/D)'(0) = n₁ - n₀ b₁``, its square taken less its own noise
   (``σ̂²`` times the slope's noise gain). Where the chain states a
   Hann-windowed H1 and the FRF its ``n_averages``, ``β`` is the law's,
   :data:`LEAKAGE_HANN` ``/ n_averages`` (a property of the estimator, like
   its smoothing; measured constant within ±6 % over segment lengths,
   record lengths and resonance widths), and the pool of step 2 is taken
   again over the noise's share of each residual alone, so the leakage is
   not counted twice: ``E[σ²/σ̂²]`` at the peak then 1.3–1.6 and over the
   band 1.02–1.16. Otherwise ``β`` is fitted, only for
   Welch-type estimates or FRFs that do not state theirs (a periodic or
   stepped-sine estimate does not leak); ``β >= 0`` is fitted over all lines
   by maximum likelihood of the exponential ``r`` with ``σ̂²`` of step 2
   plus the term, and kept only where a likelihood-ratio test (1 %) asks
   for it (a smooth FRF, or a periodic estimate without leakage, keeps
   ``β = 0``). On the same drive ``E[σ²/σ̂²]`` over the peak's ±6 lines goes
   from 7.2 to 2.5 (the deleted residual itself sees 0.6 of the error at
   the peak) and over the band from 1.37 to 1.00. A noisy FRF's slopes are
   partly its noise, which the residuals share: on a 23-line periodic
   estimate at 20–40 % noise, without its chain, ``β`` is taken from them
   and the noise over-estimated (conservatively) by up to 2.5 times.
4. A line whose own ``r`` exceeds 6.9 times its pooled ``σ̂²`` keeps its
   own ``r``: the pooled noise or the local model does not hold there (the
   first lines of a Welch estimate, a feature narrower than a line), and the
   line is weighted as its residual says. The result is the per-line
   standard deviation ``σ_k`` in the FRF's unit, to be used as ``std``.

What it cannot see: an error that is smooth across lines (a systematic
error; the window's smoothing of a resonance, which the FRF's chain
describes when the file states the window), and noise that changes faster
than the pool follows. Measured (``tests/measure/test_noise.py``): complex
Gaussian noise of known σ on a smooth FRF, on the base axis's FRF and on
resonances of ζ 0.05 to 0.001 (peaks 10–500 times the noise):
``E[σ²/σ̂²]`` 1.02–1.06 over the lines and 0.86–1.36 at every line. On
Welch H1 estimates of the rig (Hann, 2048 samples): within 1 % of the
actual error above the first 10 lines of an FRF cut at 3 Hz, and 1.7×
above it (conservative) at those first lines, where the noise falls
tenfold over 15 lines; on a simulation like the practice cases' (heavier
drive, 5 % tachometer noise, lines from 1 Hz), χ²/line on the estimate is
0.7–1.2 by 10-Hz band above 10 Hz and 2.6 below (the Welch estimate's first
lines, noisier than their neighbours).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ..chain import window_taps
from ..errors import DataError, ParameterError
from ..frf import FRF

__all__ = ["estimate_noise", "NOISE_DEGREES", "NOISE_HALF_WIDTH", "NOISE_POOL", "NOISE_DOF", "LEAKAGE_HANN"]

#: Degrees of the local model's numerator and denominator (chosen: a resonance and an anti-resonance).
NOISE_DEGREES = (2, 2)
#: Lines on each side of the local model's window, beyond the skipped immediate neighbour (chosen: 8 lines
#: for 5 complex unknowns).
NOISE_HALF_WIDTH = 4
#: Lines on each side of the median pool (chosen: 21 lines, a relative spread of σ² of about 30 %).
NOISE_POOL = 10
#: The leakage law's coefficient of a Hann-windowed H1 (half overlap): ``E|e|² = σ_n² + κ |dh/dk|² / n_averages``
#: (measured on an outside simulator's Welch estimates: 0.205–0.233 over segments of 1024–4096 samples, 23–96
#: averages and resonances 0.8–3 lines wide; a first-order expansion of the window's taps gives 1/3).
LEAKAGE_HANN = 0.21
#: Degrees of freedom of a line's estimated σ² (for the statistics' thresholds): the pool's 2·NOISE_POOL + 1
#: exponential residuals (2 each) less the log-linear trend's two parameters.
NOISE_DOF = 2 * (2 * NOISE_POOL + 1) - 4
_ALPHA = 1e-3
#: The Welch-type estimators: their lines correlate through the window, and they leak.
_WELCH = ("H1", "H2", "Hv")
#: χ² with one degree of freedom exceeded with probability 1 % (the leakage term's likelihood-ratio test).
_LR_1PCT = 6.635


def _correlation(frf: FRF, lags: np.ndarray) -> np.ndarray:
    """Correlation of the noise of two lines *lags* DFT lines apart (0 where independent; module docstring)."""
    chain = frf.chain
    if chain is None or chain.estimator not in _WELCH or chain.window is None:
        return (lags == 0).astype(float)
    a = window_taps(chain.window)
    m = a.size - 1
    table = np.array([float(np.sum(a[: a.size - lag] * a[lag:])) for lag in range(m + 1)]) / float(np.sum(a**2))
    mag = np.abs(lags)
    return np.where(mag <= m, table[np.minimum(mag, m)] ** 2, 0.0)


def _neighbours(n: int, count: int) -> np.ndarray:
    """Per line, the *count* lines nearest to it at a distance of 2 or more (ties: the lower line), sorted."""
    half = count // 2
    k = np.arange(n)[:, None]
    offsets = np.r_[np.arange(-half - 1, -1), np.arange(2, half + 2)]
    out = k + offsets
    for i in np.flatnonzero((out < 0).any(axis=1) | (out >= n).any(axis=1)):  # the edges
        cand = np.array([j for j in range(n) if abs(j - i) >= 2])
        out[i] = np.sort(cand[np.lexsort((cand, np.abs(cand - i)))[:count]])
    return out


def estimate_noise(
    frf: FRF, *, degrees: tuple[int, int] = NOISE_DEGREES, half_width: int = NOISE_HALF_WIDTH, pool: int = NOISE_POOL
) -> np.ndarray:
    """Per-line standard deviation of the noise of *frf*, estimated from the FRF itself (module docstring).

    Parameters
    ----------
    frf : FRF
        The measurement (``h`` is used; ``std`` and ``coherence`` are not).
        Its chain, when it states a Welch window, gives the correlation of
        neighbouring lines.
    degrees : (int, int)
        Degrees of the local model's numerator (>= 0) and denominator (>= 0;
        0 is a local polynomial).
    half_width : int
        The local model uses ``2 half_width`` lines, more than its unknowns
        (``sum(degrees) + 1``).
    pool : int
        The median runs over ``2 pool + 1`` lines, >= 1.

    Returns
    -------
    ndarray
        ``σ_k`` in the unit of ``h``, > 0 where the FRF is not exactly a polynomial.

    Raises
    ------
    ParameterError
        *frf* is not an FRF, or an option breaks its rule.
    DataError
        The FRF has too few lines (``2 half_width + 3``) or is exactly smooth
        (every residual 0: no noise to see).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> f = np.arange(1, 401) * 0.5
    >>> h = 1 / (1 + 1j * f / 40) + 0.01 * (rng.standard_normal(400) + 1j * rng.standard_normal(400)) / np.sqrt(2)
    >>> sigma = estimate_noise(FRF(f_hz=f, h=h))
    >>> bool(0.009 < np.median(sigma) < 0.011)
    True
    """
    if not isinstance(frf, FRF):
        raise ParameterError(f"estimate_noise needs an FRF, got {type(frf).__name__}")
    if not isinstance(degrees, tuple) or len(degrees) != 2:
        raise ParameterError(
            f"degrees={degrees!r} must be a pair (numerator, denominator) of integers >= 0", parameter="degrees"
        )
    d = v.positive_int("degrees", degrees[0], minimum=0)
    den = v.positive_int("degrees", degrees[1], minimum=0)
    q = v.positive_int("half_width", half_width, minimum=(d + den + 3) // 2)
    p = v.positive_int("pool", pool)
    n = len(frf)
    if n < 2 * q + 3:
        raise DataError(
            f"the FRF has {n} lines; estimating its noise from the FRF itself needs at least "
            f"{2 * q + 3} (a local model over {2 * q} of them at every line)"
        )
    f, h = frf.f_hz, frf.h
    spacing = float(np.median(np.diff(f)))
    chain = frf.chain
    bin_hz = chain.line_spacing_hz if chain is not None and chain.line_spacing_hz else spacing
    j = _neighbours(n, 2 * q)  # (n, 2q)
    pts = np.concatenate([f[:, None], f[j]], axis=1)
    corr = _correlation(frf, np.rint((pts[:, :, None] - pts[:, None, :]) / bin_hz).astype(int))
    x = (f[j] - f[:, None]) / spacing
    ratio, rss, slope, gain = _deleted(h, j, x, d, den, corr)
    if den:
        from scipy.special import fdtri

        # the local polynomial where the window's data do not ask for the denominator (an F test of the two fits
        # on the neighbours alone, 1 %): a rational model fits noise with its denominator where the FRF is smooth
        ratio0, rss0, slope0, gain0 = _deleted(h, j, x, d, 0, corr)
        dof = 2 * (2 * q - d - 1 - den)
        with np.errstate(divide="ignore", invalid="ignore"):
            stat = ((rss0 - rss) / (2 * den)) / (rss / dof)
        rational = stat > fdtri(2 * den, dof, 0.99)
        ratio = np.where(rational, ratio, ratio0)
        slope = np.where(rational, slope, slope0)
        gain = np.where(rational, gain, gain0)
    if not np.any(ratio > (1e-10 * np.abs(h)) ** 2):  # residuals at the rounding level only
        raise DataError(
            "the FRF is exactly smooth (its local model fits every window): it shows no noise to "
            "estimate; give its std or coherence with n_averages"
        )
    log_f = np.log(np.maximum(f, spacing / 2))
    pooled = _pooled(ratio, log_f, p)
    if chain is None or chain.estimator in _WELCH:  # a periodic or stepped estimate does not leak
        leak = np.maximum(np.abs(slope) ** 2 - pooled * gain, 0.0)  # the slope's square less its noise
        if chain is not None and chain.estimator == "H1" and chain.window == "hann" and frf.n_averages:
            # the law's coefficient for a Hann H1 of n averages: the pool again, of the noise's share alone
            beta = LEAKAGE_HANN / frf.n_averages
            pooled = _pooled(ratio * pooled / (pooled + beta * leak), log_f, p)
        else:
            beta = _leakage(ratio, pooled, leak)
        pooled = pooled + beta * leak
    # a line whose own residual is an outlier keeps it: the pooled noise or the local model does not hold there
    sigma2 = np.where(ratio > -math.log(_ALPHA) * pooled, ratio, pooled)
    return np.sqrt(sigma2)


def _pooled(ratio: np.ndarray, log_f: np.ndarray, p: int) -> np.ndarray:
    """Steps 1–2 of the module docstring: the running median, its outliers left out, the log-linear trend."""
    first = _running_median(ratio, p) / math.log(2.0)
    keep = (ratio <= -math.log(_ALPHA) * first) & (ratio > 0)
    second = _log_trend(log_f, ratio, keep, p)
    # the trend within a factor of 2 of the pool's median (a straight line extrapolates at the FRF's ends)
    return np.where(np.isfinite(second), np.clip(second, first / 2, 2 * first), first)


def _leakage(ratio: np.ndarray, pooled: np.ndarray, leak: np.ndarray) -> float:
    """The leakage term's coefficient ``β`` of ``σ² = pooled + β |h'|²`` (module docstring), 0 unless asked for.

    Maximum likelihood of the exponential residuals ``r_k`` (mean ``σ_k²``) over ``β >= 0``; kept only
    where it beats ``β = 0`` by a likelihood-ratio test at 1 % (``2 ΔL > 6.63``, χ² with one degree of
    freedom): an FRF without a sharp feature, or a periodic estimate without leakage, keeps the pool alone.
    """
    from scipy.optimize import minimize_scalar

    use = (ratio > 0) & (pooled > 0) & (leak > 0)
    if use.sum() < 3:
        return 0.0
    r, s0, g = ratio[use], pooled[use], leak[use]

    def nll(beta: float) -> float:
        s = s0 + beta * g
        return float(np.sum(np.log(s) + r / s))

    scale = float(np.median(s0 / g))
    best = minimize_scalar(lambda u: nll(scale * math.exp(u)), bounds=(-30.0, 15.0), method="bounded")
    beta = scale * math.exp(best.x)
    return beta if 2.0 * (nll(0.0) - nll(beta)) > _LR_1PCT else 0.0


def _deleted(
    h: np.ndarray, j: np.ndarray, x: np.ndarray, d: int, den: int, corr: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per line: ``|e_k|²/v_k`` of the local model ``N/D`` (degrees *d*, *den*) on the lines *j*, the fit's RSS,
    the model's slope at the line, ``(N/D)'(0) = n₁ - n₀ b₁`` per line, and the slope's noise gain
    ``Σ |∂slope/∂h_j|²`` (with the lines' correlation): its noise variance is ``σ²`` times it.

    Levy's linear form ``h_j D(x_j) ≈ N(x_j)``, ``D = 1 + b₁x + …``; ``ĥ_k = N(0)``; to first order in the
    noise ``∂ĥ_k/∂h_j = P_{0j} D(x_j)`` (module docstring), so ``v_k = cᴴ R c`` with ``c = (1, -P_0 D)``.
    """
    hj = h[j]
    m = np.stack([x**i + 0j for i in range(d + 1)] + [-hj * x**i for i in range(1, den + 1)], axis=-1)
    scale = np.linalg.norm(m, axis=1, keepdims=True)
    scale[scale == 0] = 1.0
    pinv = np.linalg.pinv(m / scale, rcond=1e-10) / np.swapaxes(scale, 1, 2)  # (n, unknowns, 2q)
    theta = np.einsum("nuj,nj->nu", pinv, hj)
    rss = np.sum(np.abs(np.einsum("nju,nu->nj", m, theta) - hj) ** 2, axis=1)
    dx = 1.0 + sum(theta[:, d + i, None] * x**i for i in range(1, den + 1))
    c = np.concatenate([np.ones((h.size, 1)), -pinv[:, 0, :] * dx], axis=1)
    var = np.real(np.einsum("ni,nij,nj->n", np.conj(c), corr, c))
    ratio = np.abs(h - theta[:, 0]) ** 2 / var
    if d < 1:
        return ratio, rss, np.zeros(h.shape), np.zeros(h.shape)
    b1 = theta[:, d + 1] if den else np.zeros(h.size)
    slope = theta[:, 1] - theta[:, 0] * b1
    g = (pinv[:, 1, :] - b1[:, None] * pinv[:, 0, :]) * dx  # ∂slope/∂h_j to first order, as for ĥ_k
    gain = np.real(np.einsum("ni,nij,nj->n", np.conj(g), corr[:, 1:, 1:], g))
    return ratio, rss, slope, gain


def _log_trend(x: np.ndarray, ratio: np.ndarray, keep: np.ndarray, half: int) -> np.ndarray:
    """``σ²`` at each line from a straight line fitted to ``ln ratio`` against *x* over the kept lines of its pool.

    The fitted intercept at the line is ``â = Σ_j c_j ln r_j`` (``Σ c_j = 1``, ``Σ c_j x_j = 0``). For
    ``r_j = σ² E_j`` with ``E_j`` independent and exponential of mean 1, ``E[E^{-c}] = Γ(1 - c)``, so
    ``σ̂² = exp(â + Σ_j ln Γ(1 - c_j))`` makes ``E[σ²/σ̂²] = 1`` exactly: χ² computed with it is not biased
    by the estimate's own spread. Lines whose pool keeps fewer than 4 lines get NaN.
    """
    from scipy.special import gammaln

    n = x.size
    width = min(n, 2 * half + 1)
    start = np.clip(np.arange(n) - half, 0, n - width)
    idx = start[:, None] + np.arange(width)  # (n, width)
    w = keep[idx].astype(float)
    xs = x[idx] - x[:, None]  # centred at the line
    ys = np.where(keep[idx], np.log(np.where(ratio[idx] > 0, ratio[idx], 1.0)), 0.0)
    s0, s1, s2 = w.sum(1), (w * xs).sum(1), (w * xs**2).sum(1)
    det = s0 * s2 - s1**2
    ok = (s0 >= 4) & (det > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = w * (s2[:, None] - s1[:, None] * xs) / det[:, None]  # the intercept's weights
    ok &= np.all(c < 0.9, axis=1)
    c = np.where(ok[:, None], c, 0.0)
    out = np.exp(np.sum(c * ys, axis=1) + np.sum(np.where(w > 0, gammaln(1.0 - c), 0.0), axis=1))
    return np.where(ok, out, np.nan)


def _running_median(x: np.ndarray, half: int) -> np.ndarray:
    """Median of *x* over ``[k - half, k + half]``, shifted to stay inside the array."""
    n = x.size
    width = min(n, 2 * half + 1)
    windows = np.lib.stride_tricks.sliding_window_view(x, width)  # (n - width + 1, width)
    return np.median(windows, axis=1)[np.clip(np.arange(n) - half, 0, n - width)]
