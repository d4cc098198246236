"""Welch-averaged auto and cross spectra of two records (private; the arithmetic of ``welch_frf``).

Segments are detrended, windowed, transformed by ``scipy.fft.rfft`` and
summed block by block, so memory is bounded by the block, not the record.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__: list[str] = []

#: Samples per channel transformed per block of segments (bounds the memory of the FFT temporaries).
_BLOCK_SAMPLES = 1 << 15


def averaged_spectra(u: np.ndarray, y: np.ndarray, w: np.ndarray, *, step: int, n_segments: int, detrend: str,
                     progress: Callable[[int, int], None] | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Σ|U|², Σ|Y|², Σ conj(U)·Y)`` over the windowed segments (one-sided lines, unscaled).

    The mean (``detrend="mean"``) or the least-squares line (``"linear"``)
    of each segment is removed before windowing. *progress* is called as
    ``progress(done, n_segments)`` after each block.
    """
    from scipy.fft import rfft

    nper = w.size
    segments = [np.lib.stride_tricks.sliding_window_view(x, nper)[::step] for x in (u, y)]
    per_block = max(1, _BLOCK_SAMPLES // nper)
    tc = np.arange(nper) - (nper - 1) / 2.0
    s_uu = np.zeros(nper // 2 + 1)
    s_yy = np.zeros(nper // 2 + 1)
    s_uy = np.zeros(nper // 2 + 1, complex)
    for start in range(0, n_segments, per_block):
        stop = min(n_segments, start + per_block)
        x = np.stack([seg[start:stop] for seg in segments])            # (2, segments, nper): a copy
        if detrend != "none":
            x -= x.mean(axis=2, keepdims=True)
        if detrend == "linear":
            x -= (x @ tc / (tc @ tc))[..., None] * tc
        x *= w
        spec = rfft(x, axis=2)
        power = (spec.real**2 + spec.imag**2).sum(axis=1)             # (2, lines): Σ|U|², Σ|Y|²
        s_uu += power[0]
        s_yy += power[1]
        s_uy += (spec[0].conj() * spec[1]).sum(axis=0)
        if progress is not None:
            progress(stop, n_segments)
    return s_uu, s_yy, s_uy
