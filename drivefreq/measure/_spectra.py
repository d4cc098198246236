"""Welch-averaged auto and cross spectra of two records (private; the arithmetic of ``welch_frf``).

Segments are windowed, transformed and accumulated block by block with
reused buffers (memory bounded by the block, not the record). Blocks are
spread over two threads, each with its own buffers; numpy's FFT and
``einsum`` release the GIL, so on a 2-core machine this nearly halves the
time. Partial sums are added in block order, so results do not depend on
thread scheduling.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__: list[str] = []

#: Samples transformed per block of segments (bounds the memory of the FFT temporaries).
_BLOCK_SAMPLES = 1 << 17
#: Worker threads (the target machine has 2 cores).
_THREADS = 2


def averaged_spectra(u: np.ndarray, y: np.ndarray, w: np.ndarray, *, step: int, n_segments: int, detrend: str,
                     progress: Callable[[int, int], None] | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Σ|U|², Σ|Y|², Σ conj(U)·Y)`` over the windowed segments (one-sided lines, unscaled).

    The mean (``detrend="mean"``) or the least-squares line (``"linear"``)
    of each segment is removed before windowing; the mean is removed after
    the FFT, at the few lines where the window's own spectrum is not zero
    (exact: the DFT is linear).
    """
    nper = w.size
    seg_u = np.lib.stride_tricks.sliding_window_view(u, nper)[::step]
    seg_y = np.lib.stride_tricks.sliding_window_view(y, nper)[::step]
    per_block = max(1, min(n_segments, _BLOCK_SAMPLES // nper))
    starts = list(range(0, n_segments, per_block))
    w_spec = np.fft.rfft(w)
    w_lines = np.flatnonzero(np.abs(w_spec) > 1e-12 * np.abs(w_spec[0]))
    tc = np.arange(nper) - (nper - 1) / 2.0

    def run(block_ids: list[int]) -> list[tuple[np.ndarray, ...]]:
        n_lines = nper // 2 + 1
        buf = np.empty((2, per_block, nper))
        spec = np.empty((2, per_block, n_lines), complex)
        acc = np.empty(n_lines)
        out = []
        for i in block_ids:
            b0, b1 = starts[i], min(n_segments, starts[i] + per_block)
            rows = b1 - b0
            work = buf[:, :rows]
            np.multiply(seg_u[b0:b1], w, out=work[0])
            np.multiply(seg_y[b0:b1], w, out=work[1])
            if detrend == "linear":
                for ch, seg in ((0, seg_u[b0:b1]), (1, seg_y[b0:b1])):
                    slope = np.einsum("ij,j->i", seg, tc) / np.einsum("i,i->", tc, tc)
                    work[ch] -= np.outer(slope, tc * w)
            sp = spec[:, :rows]
            np.fft.rfft(work, axis=2, out=sp)
            if detrend != "none":
                for ch, seg in ((0, seg_u[b0:b1]), (1, seg_y[b0:b1])):
                    sp[ch][:, w_lines] -= np.outer(seg.mean(axis=1), w_spec[w_lines])
            ur, ui, yr, yi = sp[0].real, sp[0].imag, sp[1].real, sp[1].imag
            suu = np.einsum("ij,ij->j", ur, ur) + np.einsum("ij,ij->j", ui, ui, out=acc)
            syy = np.einsum("ij,ij->j", yr, yr) + np.einsum("ij,ij->j", yi, yi, out=acc)
            re = np.einsum("ij,ij->j", ur, yr) + np.einsum("ij,ij->j", ui, yi, out=acc)
            im = np.einsum("ij,ij->j", ur, yi) - np.einsum("ij,ij->j", ui, yr, out=acc)
            out.append((suu, syy, re, im))
        return out

    groups = [list(range(k, len(starts), _THREADS)) for k in range(_THREADS)] if len(starts) > 1 \
        else [list(range(len(starts)))]
    if progress is None and len(groups) > 1:
        from concurrent.futures import ThreadPoolExecutor  # here: a 10 ms import

        with ThreadPoolExecutor(max_workers=len(groups)) as pool:
            parts = list(pool.map(run, groups))
        by_block = {i: r for g, rs in zip(groups, parts) for i, r in zip(g, rs)}
    else:
        by_block = {}
        for i in range(len(starts)):   # with a progress callback: one block at a time, in this thread
            by_block[i] = run([i])[0]
            if progress is not None:
                progress(min(n_segments, starts[i] + per_block), n_segments)
    total = [np.zeros(nper // 2 + 1) for _ in range(4)]
    for i in range(len(starts)):
        for t, part in zip(total, by_block[i]):
            t += part
    return total[0], total[1], total[2] + 1j * total[3]
