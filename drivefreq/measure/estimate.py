"""FRF estimation from input/output records: Welch H1/H2/Hv and stepped sine.

Conventions
-----------
Spectra follow scipy.signal: the cross spectrum is the conjugate FFT of the
input times the FFT of the output, ``S_uy = E[U* Y]``. Then

- ``H1 = S_uy / S_uu`` (unbiased by output noise; the default),
- ``H2 = S_yy / S_yu`` with ``S_yu = conj(S_uy)`` (unbiased by input noise),
- ``Hv`` the total-least-squares estimate between the two,
  ``(S_yy - S_uu + sqrt((S_uu - S_yy)² + 4|S_uy|²)) / (2 S_yu)``,
- coherence ``γ² = |S_uy|² / (S_uu S_yy)``.

Uncertainty (Bendat & Piersol, *Random Data*, 4th ed., 2010, eq. 9.73 and
§9.2.4): the standard uncertainty of the complex estimate is
``std = |H| sqrt((1-γ²)/(γ² n_d))``, computed for H1 as the equal
``sqrt(S_yy (1-γ²)/(S_uu n_d))``, which stays finite where γ² = 0; for H2
and Hv the same expression in ``|H|`` is used (B&P derive it for H1). With
overlapping segments the averages are not independent; ``n_d`` is the
equivalent number of independent averages of Welch (1967),
``K / (1 + 2 Σ_j (1 - j/K) ρ_j²)`` with ``ρ_j`` the window's overlap
correlation (Hann, 50 %: ``n_d ≈ K/1.06``). ``FRF.n_averages`` holds
``floor(n_d)``, so the file format's coherence → uncertainty route stays
honest for the random error.

Leakage: a windowed estimate is the true FRF smoothed over neighbouring
lines (weights 1/6, 2/3, 1/6 for Hann; derived in :func:`_leakage_kernel`),
a bias near sharp resonances that the random error above does not contain.
For H1 it is a property of the measurement chain, not an error: the FRF's
:attr:`~drivefreq.FRF.chain` says window, segment length and sample rate,
:meth:`~drivefreq.MeasurementChain.stencil` gives the smoothing, and the
comparison applies it to the model (:mod:`drivefreq.analysis`); ``std`` is
the random error alone, and the estimate's expectation is the smoothed true
FRF. The smoothing of H2 and Hv is not a weighted mean of the FRF (they are
ratios of smoothed spectra), so there ``std`` adds an estimate of the bias,
``|b̂|² - c σ²`` (clipped at 0), with ``b̂`` the same smoothing applied to the
estimate and ``c σ²`` its expected value from noise alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from ..chain import WINDOW_COSINES, MeasurementChain, window_taps
from ..errors import DataError, ParameterError
from ..frf import FRF
from ._spectra import averaged_spectra

__all__ = ["welch_frf", "stepped_sine_frf", "make_window", "equivalent_averages"]

Window = Literal["hann", "hamming", "blackman", "boxcar"]
Estimator = Literal["H1", "H2", "Hv"]
Detrend = Literal["none", "mean", "linear"]


def make_window(name: Window, n: int) -> np.ndarray:
    """A periodic (DFT-even) window of *n* samples, as ``scipy.signal.get_window`` builds it.

    The windows are cosine sums (:data:`drivefreq.chain.WINDOW_COSINES`).
    """
    v.choice("window", name, ("hann", "hamming", "blackman", "boxcar"))
    x = 2 * np.pi * np.arange(n) / n
    return sum((c * np.cos(m * x) for m, c in enumerate(WINDOW_COSINES[name])), np.zeros(n))


def equivalent_averages(w: np.ndarray, n_segments: int, step: int) -> float:
    """Welch's equivalent number of independent averages of *n_segments* overlapping segments."""
    n = w.size
    energy = float(np.einsum("i,i->", w, w))
    total = 0.0
    for j in range(1, n_segments):
        shift = j * step
        if shift >= n:
            break
        rho = float(np.einsum("i,i->", w[: n - shift], w[shift:])) / energy
        total += (1.0 - j / n_segments) * rho**2
    return n_segments / (1.0 + 2.0 * total)


def _leakage_kernel(window: str) -> tuple[np.ndarray, float]:
    """Smoothing kernel of a window over neighbouring lines and the noise factor of its bias estimate.

    A windowed segment's spectrum is ``Σ_m A_m X[k+m]/Σ|A|`` with ``A_m``
    the window's DFT taps (:func:`drivefreq.chain.window_taps`: 3 for Hann
    and Hamming, 5 for Blackman, 1 for boxcar). With uncorrelated spectral
    lines, ``E[U_w* Y_w]/E|U_w|²`` is then ``Σ_m K_m H[k+m]`` with
    ``K_m = |A_m|²/Σ|A|²``: the estimate is the true FRF smoothed over
    neighbouring lines, a bias ``Σ_m K_m H[k+m] - H[k]`` near sharp
    resonances. Returns ``K`` (odd length, centred) and ``c = dᵀ R d`` with
    ``d = K - δ``, ``R_{mn} = ρ(m-n)`` the correlation of the noise between
    lines (``ρ(l) = Σ_m A_m A_{m+l}/Σ|A|²``), so that noise alone gives
    ``E|b̂|² = c σ²``.
    """
    coef = window_taps(window)
    m_max = coef.size // 2
    kernel = coef**2 / np.sum(coef**2)
    d = kernel.copy()
    d[m_max] -= 1.0
    rho = {
        lag: float(
            np.sum(coef[max(0, -lag) : coef.size - max(0, lag)] * coef[max(0, lag) : coef.size - max(0, -lag)])
            / np.sum(coef**2)
        )
        for lag in range(-2 * m_max, 2 * m_max + 1)
    }
    c = float(sum(d[i] * d[j] * rho[i - j] for i in range(d.size) for j in range(d.size)))
    kernel.setflags(write=False)
    return kernel, c


def _with_leakage(h: np.ndarray, std: np.ndarray, window: str) -> np.ndarray:
    """``sqrt(σ² + max(0, |b̂|² - c σ²))``: the random uncertainty plus the estimated window bias b̂."""
    kernel, c = _leakage_kernel(window)
    m = kernel.size // 2
    if m == 0 or h.size <= 2 * m:
        return std
    smooth = np.convolve(h, kernel[::-1], mode="valid")  # Σ_j K_j h[k+j] at interior lines
    bias = np.zeros(h.size)
    with np.errstate(invalid="ignore"):
        b2 = np.abs(smooth - h[m : h.size - m]) ** 2 - c * std[m : h.size - m] ** 2
    bias[m : h.size - m] = np.where(np.isfinite(b2), np.maximum(b2, 0.0), 0.0)
    return np.sqrt(std**2 + bias)


def _pair(u: Any, y: Any, *, names: tuple[str, str] = ("u", "y")) -> tuple[np.ndarray, np.ndarray]:
    """*u* and *y* as equally long 1-D float arrays of finite samples (else ParameterError / DataError).

    *names* are the two records' names in the messages.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    nu, ny = names
    if u.ndim != 1 or y.ndim != 1:
        raise ParameterError(f"{nu} and {ny} must be 1-D, got shapes {u.shape} and {y.shape}")
    if u.size != y.size:
        raise ParameterError(f"{nu} has {u.size} samples and {ny} {y.size}; they must be equally long")
    for name, x in ((nu, u), (ny, y)):
        if not np.isfinite(x).all():
            bad = ~np.isfinite(x)
            raise DataError(
                f"{name} has {int(bad.sum())} missing or non-finite samples (first at sample "
                f"{int(np.flatnonzero(bad)[0])}); drivefreq does not fill gaps: cut the record "
                "(Recording.select) or repair it yourself"
            )
    return u, y


def _segments(
    n: int,
    fs: float,
    *,
    nperseg: int,
    noverlap: int | None,
    window: Window,
    detrend: Detrend,
    f_lo_hz: float | None,
    f_hi_hz: float | None,
) -> tuple:
    """The Welch segmentation of an *n*-sample record and the lines to report (checks the options).

    Returns ``(window samples, nperseg, noverlap, step, segments, unused samples, line frequencies, kept
    lines)``; the rules are those of :func:`welch_frf`.
    """
    nper = v.positive_int("nperseg", nperseg, minimum=8)
    if nper > n:
        raise ParameterError(
            f"nperseg={nper} is longer than the record ({n} samples); give at most nperseg={n} "
            "(drivefreq does not pad)",
            parameter="nperseg",
        )
    nover = nper // 2 if noverlap is None else noverlap
    if isinstance(nover, bool) or not isinstance(nover, (int, np.integer)) or not 0 <= nover < nper:
        raise ParameterError(f"noverlap={nover!r} must be an integer with 0 <= noverlap < nperseg={nper}")
    w = make_window(window, nper)
    step = nper - int(nover)
    k_seg = (n - nper) // step + 1
    unused = n - ((k_seg - 1) * step + nper)
    f_all = np.arange(nper // 2 + 1) * (fs / nper)
    keep = np.ones(f_all.size, bool)
    if detrend != "none":
        keep[0] = False
    if f_lo_hz is not None:
        keep &= f_all >= v.nonnegative("f_lo_hz", f_lo_hz, unit="Hz")
    if f_hi_hz is not None:
        keep &= f_all <= v.nonnegative("f_hi_hz", f_hi_hz, unit="Hz")
    if not np.any(keep):
        lo_txt = "0" if f_lo_hz is None else f"{f_lo_hz:g}"
        hi_txt = f"{fs / 2:g} (Nyquist)" if f_hi_hz is None else f"{f_hi_hz:g}"
        raise ParameterError(
            f"no line of the {nper}-sample segments (spacing {fs / nper:g} Hz) lies in the "
            f"requested band [{lo_txt}, {hi_txt}] Hz"
        )
    return w, nper, int(nover), step, k_seg, unused, f_all, keep


def welch_frf(
    u: Any,
    y: Any,
    *,
    fs_hz: float,
    nperseg: int,
    noverlap: int | None = None,
    window: Window = "hann",
    estimator: Estimator = "H1",
    detrend: Detrend = "mean",
    input: str = "current",
    output: str = "motor-velocity",
    f_lo_hz: float | None = None,
    f_hi_hz: float | None = None,
    metadata: Mapping[str, str] | None = None,
    chain: MeasurementChain | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> FRF:
    """Welch-averaged FRF estimate with coherence and standard uncertainty.

    Parameters
    ----------
    u, y : array_like, shape (n,)
        Input (e.g. commanded current, A) and output samples (SI units).
    fs_hz : float
        Sample rate in Hz.
    nperseg : int
        Segment length in samples, 8 <= nperseg <= n (no padding).
    noverlap : int, optional
        Overlap of consecutive segments in samples, ``0 <= noverlap < nperseg``;
        default ``nperseg // 2``. Samples after the last whole segment are
        not used (their count is in ``metadata['unused_samples']``).
    window : {"hann", "hamming", "blackman", "boxcar"}
        Periodic window (boxcar for impact tests).
    estimator : {"H1", "H2", "Hv"}
        Module docstring.
    detrend : {"none", "mean", "linear"}
        Removed from each segment before windowing. With a detrend the DC
        line carries no information and is not reported.
    input, output : str
        Quantity names of the FRF.
    f_lo_hz, f_hi_hz : float, optional
        Report only the lines in this band (default: all lines from
        ``fs/nperseg`` (or 0 without detrend) to Nyquist).
    metadata : mapping, optional
        Provenance added to the FRF's metadata.
    chain : MeasurementChain, optional
        What the caller knows of the measurement chain (hold, excitation,
        sensors); the estimator fills in its own part (``fs_hz``,
        ``estimator``, ``window``, ``nperseg``).
    progress : callable, optional
        Called as ``progress(done, total)`` (segments) after each block of segments.

    Returns
    -------
    FRF
        ``h``, ``coherence``, ``std``, ``n_averages = floor(n_d)``, ``chain``.

    Raises
    ------
    ParameterError
        Bad sizes or options (``nperseg`` larger than the record, overlap
        out of range, an empty band).
    DataError
        Missing samples, or no input power at a reported line.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(8192)
    >>> y = 2.0 * u                                  # a pure gain
    >>> frf = welch_frf(u, y, fs_hz=1000.0, nperseg=256)
    >>> bool(np.allclose(frf.h, 2.0)), bool(np.allclose(frf.coherence, 1.0))
    (True, True)
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    v.choice("detrend", detrend, ("none", "mean", "linear"))
    u, y = _pair(u, y)
    v.choice("estimator", estimator, ("H1", "H2", "Hv"))
    seg = _segments(
        u.size, fs, nperseg=nperseg, noverlap=noverlap, window=window, detrend=detrend, f_lo_hz=f_lo_hz, f_hi_hz=f_hi_hz
    )
    w, nper, nover, step, k_seg, unused, f_all, keep = seg

    suu, syy, suy = averaged_spectra(u, y, w, step=step, n_segments=k_seg, detrend=detrend, progress=progress)

    sel = np.flatnonzero(keep)
    if np.any(suu[sel] <= 0):
        bad = f_all[sel[np.flatnonzero(suu[sel] <= 0)[0]]]
        raise DataError(
            f"the input has no power at f={bad:g} Hz, so the FRF is undefined there; "
            "restrict the band with f_lo_hz/f_hi_hz"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.where(syy > 0, (suy.real**2 + suy.imag**2) / (suu * syy), 0.0)
        coh = np.clip(coh, 0.0, 1.0)  # rounding can push |S_uy|² a hair above S_uu S_yy
        n_d = equivalent_averages(w, k_seg, step)
        if estimator == "H1":
            h = suy / suu
            std = np.sqrt(syy * (1.0 - coh) / (suu * n_d))
        else:
            if np.any(suy[sel] == 0):
                bad = f_all[sel[np.flatnonzero(suy[sel] == 0)[0]]]
                raise DataError(f"the cross spectrum is zero at f={bad:g} Hz; {estimator} is undefined there (use H1)")
            syu = np.conj(suy)
            if estimator == "H2":
                h = syy / syu
            else:
                h = (syy - suu + np.sqrt((suu - syy) ** 2 + 4 * np.abs(suy) ** 2)) / (2 * syu)
            # S_uy != 0 and S_yy > 0 at the selected lines, so γ² > 0 there
            std = np.abs(h) * np.sqrt(np.where(coh > 0, (1.0 - coh) / np.where(coh > 0, coh, 1.0) / n_d, np.inf))
    own = (chain or MeasurementChain()).replace(fs_hz=fs, estimator=estimator, window=window, nperseg=nper)
    if window != "boxcar" and own.stencil() is None:
        std = _with_leakage(h, std, window)  # H2, Hv: the smoothing cannot be modelled (module docstring)
    f, h, coh, std = f_all[sel], h[sel], coh[sel], std[sel]
    meta = {
        "method": "welch",
        "noverlap": str(int(nover)),
        "n_segments": str(k_seg),
        "n_equivalent": f"{n_d:.6g}",
        "unused_samples": str(unused),
        "detrend": detrend,
    }
    meta.update(metadata or {})
    return FRF(
        f_hz=f,
        h=h,
        input=input,
        output=output,
        coherence=coh,
        std=std,
        n_averages=max(1, math.floor(n_d)),
        metadata=meta,
        chain=own,
    )


def stepped_sine_frf(
    u: Any,
    y: Any,
    steps: Any,
    *,
    fs_hz: float,
    input: str = "current",
    output: str = "motor-velocity",
    metadata: Mapping[str, str] | None = None,
    chain: MeasurementChain | None = None,
) -> FRF:
    """FRF of a stepped-sine test by a least-squares sine fit per step.

    For each step the measured part of input and output is fitted with
    ``a cos ωt + b sin ωt + c`` (the three-parameter sine fit of IEEE Std
    1057), exact for any window length; ``H = (a_y - j b_y)/(a_u - j b_u)``.
    The standard uncertainty comes from the fit residuals (variance
    ``σ²``): ``E|Â - A|² ≈ 4σ²/L`` for ``L`` samples, combined for output
    and input to first order.

    Parameters
    ----------
    u, y : array_like
        Input and output records.
    steps : Excitation or sequence of SineStep
        The steps (``Excitation.steps`` of :func:`stepped_sine`).
    fs_hz : float
        Sample rate in Hz.
    metadata : mapping, optional
        Provenance added to the FRF's metadata.
    chain : MeasurementChain, optional
        The caller's part of the measurement chain; ``fs_hz`` and
        ``estimator = "stepped-sine"`` are filled in.

    Returns
    -------
    FRF
        One line per step, sorted by frequency, with ``std``.

    Raises
    ------
    ParameterError
        A step outside the record, or two steps at the same frequency.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    u, y = _pair(u, y)
    steps = getattr(steps, "steps", steps)
    if not steps:
        raise ParameterError("steps must hold at least one SineStep (Excitation.steps of a stepped sine)")
    rows = []
    for st in steps:
        a = st.start + st.settle_samples
        b = a + st.measure_samples
        if b > u.size or a < 0:
            raise ParameterError(
                f"the step at {st.f_hz:g} Hz covers samples {a}:{b}, outside the record of {u.size} samples"
            )
        t = np.arange(a, b) / fs
        om = 2 * np.pi * st.f_hz
        basis = np.column_stack([np.cos(om * t), np.sin(om * t), np.ones(t.size)])
        coef, *_ = np.linalg.lstsq(basis, np.column_stack([u[a:b], y[a:b]]), rcond=None)
        resid = np.column_stack([u[a:b], y[a:b]]) - basis @ coef
        var = np.sum(resid**2, axis=0) / max(1, t.size - 3)
        cu, cy = coef[0, 0] - 1j * coef[1, 0], coef[0, 1] - 1j * coef[1, 1]
        if cu == 0:
            raise DataError(f"the input has no component at the step frequency {st.f_hz:g} Hz")
        h = cy / cu
        std = math.sqrt(4 * var[1] / t.size + abs(h) ** 2 * 4 * var[0] / t.size) / abs(cu)
        rows.append((st.f_hz, h, std))
    rows.sort(key=lambda r: r[0])
    f = np.array([r[0] for r in rows])
    if np.any(np.diff(f) <= 0):
        raise ParameterError(f"two steps share the frequency {f[np.flatnonzero(np.diff(f) <= 0)[0]]:g} Hz")
    meta = {"method": "stepped-sine", "n_steps": str(len(rows))}
    meta.update(metadata or {})
    own = (chain or MeasurementChain()).replace(fs_hz=fs, estimator="stepped-sine")
    return FRF(
        f_hz=f,
        h=np.array([r[1] for r in rows]),
        std=np.array([r[2] for r in rows]),
        input=input,
        output=output,
        metadata=meta,
        chain=own,
    )
