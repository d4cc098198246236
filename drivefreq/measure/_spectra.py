"""Welch-averaged auto and cross spectra of two records (private; the arithmetic of ``welch_frf``).

Segments are windowed, transformed and accumulated block by block with
reused buffers (memory bounded by the block, not the record; the buffers are
kept between calls, see ``_arrays.scratch``). Blocks are shared between the
calling thread and a worker of the package's pool (``_threads``), each with
its own buffers; numpy's FFT, ufuncs and ``einsum`` release the GIL, so on a
2-core machine this nearly halves the time. Partial sums are added in block
order, so results do not depend on thread scheduling.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import _threads
from ._arrays import scratch

__all__: list[str] = []

#: Samples transformed per block of segments (bounds the memory of the FFT temporaries).
_BLOCK_SAMPLES = 1 << 17


def averaged_spectra(u: np.ndarray, y: np.ndarray, w: np.ndarray, *, step: int, n_segments: int, detrend: str,
                     progress: Callable[[int, int], None] | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """``(Σ|U|², Σ|Y|², Σ conj(U)·Y, means)`` over the windowed segments (one-sided lines, unscaled).

    The mean (``detrend="mean"``) or the least-squares line (``"linear"``)
    of each segment is removed before windowing; the mean is removed after
    the FFT, at the few lines where the window's own spectrum is not zero
    (exact: the DFT is linear). ``means`` are the segment means of ``u`` and
    ``y`` (None without a detrend), computed block by block while the
    block's samples are in cache; non-finite samples make them non-finite
    (the caller tests them).
    """
    nper = w.size
    n_lines = nper // 2 + 1
    seg_u = np.lib.stride_tricks.sliding_window_view(u, nper)[::step]
    seg_y = np.lib.stride_tricks.sliding_window_view(y, nper)[::step]
    per_block = max(1, min(n_segments, _BLOCK_SAMPLES // nper))
    starts = list(range(0, n_segments, per_block))
    w_spec = np.fft.rfft(w)
    w_lines = np.flatnonzero(np.abs(w_spec) > 1e-12 * np.abs(w_spec[0]))
    tc = np.arange(nper) - (nper - 1) / 2.0
    means = None if detrend == "none" else (np.empty(n_segments), np.empty(n_segments))

    def run(i: int) -> tuple[np.ndarray, ...]:
        with scratch((2, per_block, nper), float) as buf, scratch((2, per_block, n_lines), complex) as spec, \
                np.errstate(invalid="ignore", over="ignore"):
            return block(i, buf, spec)                     # (errstate: bad samples are the caller's to report)

    def block(i: int, buf: np.ndarray, spec: np.ndarray) -> tuple[np.ndarray, ...]:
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
        if means is not None:
            for ch, seg in ((0, seg_u[b0:b1]), (1, seg_y[b0:b1])):
                mu = means[ch][b0:b1]
                np.add.reduce(seg, axis=1, out=mu)
                mu /= nper
                sp[ch][:, w_lines] -= np.outer(mu, w_spec[w_lines])
        # |U|² and |Y|²: one pass over the contiguous (re, im) pairs, then the pairs added
        su = sp[0].view(float)
        sy = sp[1].view(float)
        pu = np.einsum("ij,ij->j", su, su)
        py = np.einsum("ij,ij->j", sy, sy)
        # the cross products go into the window buffer, free after the FFT (a smaller working set)
        c = buf.reshape(-1)[:2 * rows * n_lines].view(complex).reshape(rows, n_lines)
        np.conjugate(sp[0], out=c)
        np.multiply(c, sp[1], out=c)
        suy = c.sum(axis=0)
        return pu[0::2] + pu[1::2], py[0::2] + py[1::2], suy.real, suy.imag

    if progress is None:
        parts = _threads.share(len(starts), run)
    else:
        parts = []
        for i in range(len(starts)):   # with a progress callback: one block at a time, in this thread
            parts.append(run(i))
            progress(min(n_segments, starts[i] + per_block), n_segments)
    total = [np.zeros(n_lines) for _ in range(4)]
    with np.errstate(invalid="ignore", over="ignore"):
        for part in parts:                              # in block order: independent of the scheduling
            for t, p in zip(total, part):
                t += p
        return total[0], total[1], total[2] + 1j * total[3], means
