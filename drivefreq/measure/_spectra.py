"""Welch-averaged auto and cross spectra of two records (private; the arithmetic of ``welch_frf``).

Segments are detrended, windowed, transformed by ``scipy.fft.rfft`` and
summed block by block, so memory is bounded by the block, not the record.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__: list[str] = []

#: Samples per channel transformed per block of segments: bounds the memory of the temporaries and keeps
#: them in cache (8 segments of 4096 were faster than 32 on the 2-core machine).
_BLOCK_SAMPLES = 1 << 15


def averaged_spectra(
    u: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    *,
    step: int,
    n_segments: int,
    detrend: str,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Σ|U|², Σ|Y|², Σ conj(U)·Y)`` over the windowed segments (one-sided lines, unscaled).

    The mean (``detrend="mean"``) or the least-squares line (``"linear"``)
    of each segment is removed before windowing. *progress* is called as
    ``progress(done, n_segments)`` after each block.
    """
    from scipy.fft import rfft

    nper = w.size
    tc = np.arange(nper) - (nper - 1) / 2.0
    tc_energy = float(np.sum(tc**2))

    def spectra(seg: np.ndarray) -> np.ndarray:
        """The DFTs of the detrended, windowed segments *seg* (segments, nper)."""
        if detrend == "none":
            return rfft(seg * w, axis=1)
        x = seg - seg.mean(axis=1, keepdims=True)
        if detrend == "linear":
            x -= np.outer(np.einsum("ij,j->i", x, tc) / tc_energy, tc)  # einsum: no threaded BLAS
        x *= w
        return rfft(x, axis=1)

    segments_u, segments_y = (np.lib.stride_tricks.sliding_window_view(x, nper)[::step] for x in (u, y))
    per_block = max(1, _BLOCK_SAMPLES // nper)
    s_uu = np.zeros(nper // 2 + 1)
    s_yy = np.zeros(nper // 2 + 1)
    s_uy = np.zeros(nper // 2 + 1, complex)
    for start in range(0, n_segments, per_block):
        stop = min(n_segments, start + per_block)
        spec_u, spec_y = spectra(segments_u[start:stop]), spectra(segments_y[start:stop])
        s_uu += (spec_u.real**2 + spec_u.imag**2).sum(axis=0)
        s_yy += (spec_y.real**2 + spec_y.imag**2).sum(axis=0)
        s_uy += (spec_u.conj() * spec_y).sum(axis=0)
        if progress is not None:
            progress(stop, n_segments)
    return s_uu, s_yy, s_uy
