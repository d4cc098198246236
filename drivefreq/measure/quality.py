"""Spikes and dropouts in recorded channels: found and reported, never removed.

Definitions (the thresholds are choices, stated here and in the report):

Spike
    A sample far from what its surroundings predict, measured in robust
    standard deviations ``σ̂ = 1.4826 · median|r|`` of the residual ``r``
    (the MAD estimate, insensitive to the outliers themselves). The
    prediction is

    - for periodic records (``period_samples`` given), the median over all
      analysed periods of the sample at the same phase, each period's median
      removed first (so slow drift between periods does not count), then
      each period's median residual removed once more (two sweeps of
      Tukey's median polish: a wrong sample moves its period's median a
      little, which without the second sweep leaves the whole period off
      the pattern of an exactly periodic signal). An acquisition glitch
      does not repeat with the excitation, the response does;
    - otherwise, the cubic through the two samples on each side,
      ``(4 (x[k-1] + x[k+1]) - (x[k-2] + x[k+2])) / 6``, which follows a
      smooth, oversampled signal closely, so that what is left is noise
      (for white noise the residual has 1.39 times its standard deviation).
      A single wrong sample also moves the residuals of its neighbours
      (weights 4/6 and 1/6), so only the largest residual within two
      samples counts.

    A limitation: a signal that starts abruptly (an excitation switched
    on, or a simulated test's delayed command starting from rest) leaves
    nearly the same residuals around its first sample as one wrong sample
    does: the two patterns differ by ``e/6`` at a single residual, too
    little to tell them apart near the threshold. Such an onset is reported
    as a spike at its first sample (or the one before it), which the
    report's sample and time make easy to recognise. Telling the two apart
    needs the wider context (after a spike the signal returns to its old
    path), which this rule does not use.

    The default threshold, 10 σ̂, is a choice: a Gaussian deviation that
    large has a probability of about 1e-23, so noise alone never reaches
    it, while heavy-tailed real sensor noise sometimes passes 5–6 σ̂.
Dropout
    A missing sample (NaN), or a *held* value: ``min_held_samples`` (default
    10) or more consecutive identical samples, what a converter that stops
    updating produces. A channel that is constant throughout (a logged
    setting) is not a dropout.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["ChannelQuality", "QualityReport", "check_quality", "find_spikes", "find_held_runs"]


@dataclass(frozen=True, kw_only=True, eq=False)
class ChannelQuality:
    """Findings for one channel.

    Attributes
    ----------
    name : str
    spikes : ndarray of int
        Sample indices of the spikes.
    missing : ndarray of int
        Sample indices of NaN samples.
    held : tuple of (int, int)
        ``(start, length)`` of each run of held (repeated) samples.
    spike_sigma : float
        The robust residual scale σ̂ used (unit of the channel).
    method : str
        ``"periodic"`` or ``"cubic"`` (module docstring).
    """

    name: str
    spikes: np.ndarray
    missing: np.ndarray
    held: tuple[tuple[int, int], ...]
    spike_sigma: float
    method: str
    spike_threshold: float
    min_value: float
    max_value: float

    @property
    def clean(self) -> bool:
        """True when there is nothing to report."""
        return self.spikes.size == 0 and self.missing.size == 0 and not self.held

    @property
    def n_held_samples(self) -> int:
        """Samples in held runs."""
        return int(sum(n for _, n in self.held))

    @property
    def n_dropout_samples(self) -> int:
        """Missing samples plus samples in held runs."""
        return int(self.missing.size) + self.n_held_samples

    def describe(self, fs_hz: float) -> str:
        """One line for a report, e.g. ``iq_adx: 663 spike samples (>10 σ̂ = 0.29 A ...)``."""
        parts = []
        if self.spikes.size:
            first = int(self.spikes[0])
            parts.append(
                f"{self.spikes.size} spike sample{'s' if self.spikes.size != 1 else ''} "
                f"(> {self.spike_threshold:g} σ̂ from the "
                f"{'periodic pattern' if self.method == 'periodic' else 'cubic through the neighbours'}, "
                f"σ̂ = {self.spike_sigma:.3g}), first at sample {first} (t = {first / fs_hz:.6g} s)"
            )
        if self.missing.size:
            first = int(self.missing[0])
            parts.append(
                f"{self.missing.size} missing sample{'s' if self.missing.size != 1 else ''} (NaN), "
                f"first at sample {first}"
            )
        if self.held:
            start, length = self.held[0]
            parts.append(
                f"{len(self.held)} run{'s' if len(self.held) != 1 else ''} of held values "
                f"({self.n_held_samples} samples), first at sample {start} "
                f"({length} samples)"
            )
        body = "; ".join(parts) if parts else "no spikes or dropouts"
        return f"{self.name}: {body}; range [{self.min_value:.6g}, {self.max_value:.6g}]"

    def brief(self) -> str:
        """The counts only, e.g. ``iq_adx 664 spikes`` or ``q 4 missing, 12 held`` (``clean`` channels: ``name``)."""
        counts = [
            f"{n} {what}"
            for n, what in (
                (self.spikes.size, "spikes" if self.spikes.size != 1 else "spike"),
                (self.missing.size, "missing"),
                (self.n_held_samples, "held"),
            )
            if n
        ]
        return " ".join([self.name] + ([", ".join(counts)] if counts else []))


@dataclass(frozen=True, kw_only=True, eq=False)
class QualityReport:
    """Quality findings per channel (in the order checked)."""

    channels: tuple[ChannelQuality, ...]
    fs_hz: float

    @property
    def clean(self) -> bool:
        return all(c.clean for c in self.channels)

    def __getitem__(self, name: str) -> ChannelQuality:
        for c in self.channels:
            if c.name == name:
                return c
        raise KeyError(name)

    def lines(self, *, only_findings: bool = True) -> list[str]:
        """One description per channel (by default only channels with findings)."""
        return [c.describe(self.fs_hz) for c in self.channels if not (only_findings and c.clean)]


def _robust_sigma(r: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(r)))


def find_spikes(
    x: np.ndarray, *, period_samples: int | None = None, skip_periods: int = 0, threshold: float = 10.0
) -> tuple[np.ndarray, float, str]:
    """Indices of spikes in *x*, the residual scale σ̂ and the method (module docstring).

    NaN samples are ignored here (they are dropouts). With
    ``period_samples``, only the whole periods after ``skip_periods`` are
    checked (a start-up transient is not periodic).
    """
    x = np.asarray(x, dtype=float)
    thr = v.positive("threshold", threshold)
    if period_samples is not None:
        p = v.positive_int("period_samples", period_samples, minimum=2)
        n_per = x.size // p - skip_periods
        if n_per >= 3:
            start = skip_periods * p
            block = x[start : start + n_per * p].reshape(n_per, p)
            with warnings.catch_warnings():  # all-NaN rows or columns: their residual stays NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                block = block - np.nanmedian(block, axis=1, keepdims=True)
                r = block - np.nanmedian(block, axis=0)
                r = r - np.nanmedian(r, axis=1, keepdims=True)  # the polish's second row sweep
            r = r.ravel()
            ok = np.isfinite(r)
            sigma = _robust_sigma(r[ok]) if np.any(ok) else 0.0
            floor = 1e-9 * max(float(np.nanmax(np.abs(block))) if np.any(ok) else 0.0, 1e-300)
            hits = np.flatnonzero(ok & (np.abs(r) > thr * max(sigma, floor))) + start
            return hits, sigma, "periodic"
    if x.size < 5:
        return np.zeros(0, np.int64), 0.0, "cubic"
    with np.errstate(invalid="ignore"):
        r = x[2:-2] - (4.0 * (x[1:-3] + x[3:-1]) - (x[:-4] + x[4:])) / 6.0
    ok = np.isfinite(r)
    sigma = _robust_sigma(r[ok]) if np.any(ok) else 0.0
    scale = float(np.nanmax(np.abs(x))) if np.any(np.isfinite(x)) else 0.0
    floor = 1e-9 * max(scale, 1e-300)
    mag = np.where(ok, np.abs(r), 0.0)
    cand = np.flatnonzero(mag > thr * max(sigma, floor))
    # one wrong sample also moves its neighbours' residuals (weights 4/6 and 1/6): keep the local maxima
    padded = np.pad(mag, 2)
    local = np.max(np.stack([padded[cand + j] for j in range(5)]), axis=0) if cand.size else mag[cand]
    hits = cand[mag[cand] >= local] + 2
    return hits, sigma, "cubic"


def find_held_runs(x: np.ndarray, *, min_samples: int = 10) -> tuple[tuple[int, int], ...]:
    """``(start, length)`` of runs of >= *min_samples* identical finite samples.

    A channel that is constant over the whole record yields no runs.
    """
    x = np.asarray(x, dtype=float)
    m = v.positive_int("min_samples", min_samples, minimum=2)
    if x.size < m:
        return ()
    change = np.flatnonzero((np.diff(x) != 0) | ~np.isfinite(x[1:]) | ~np.isfinite(x[:-1]))
    starts = np.r_[0, change + 1]
    ends = np.r_[change + 1, x.size]
    lengths = ends - starts
    if starts.size == 1:
        return ()
    keep = (lengths >= m) & np.isfinite(x[starts])
    return tuple((int(s), int(n)) for s, n in zip(starts[keep], lengths[keep]))


def check_quality(
    channels: Mapping[str, np.ndarray],
    *,
    fs_hz: float,
    period_samples: int | None = None,
    skip_periods: int = 0,
    spike_threshold: float = 10.0,
    min_held_samples: int = 10,
) -> QualityReport:
    """Spikes, missing samples and held runs of each channel (module docstring).

    Returns
    -------
    QualityReport
    """
    if skip_periods < 0:
        raise ParameterError(f"skip_periods={skip_periods!r} must be >= 0")
    out = []
    for name, x in channels.items():
        x = np.asarray(x, dtype=float)
        spikes, sigma, method = find_spikes(
            x, period_samples=period_samples, skip_periods=skip_periods, threshold=spike_threshold
        )
        finite = x[np.isfinite(x)]
        out.append(
            ChannelQuality(
                name=name,
                spikes=spikes,
                missing=np.flatnonzero(np.isnan(x)),
                held=find_held_runs(x, min_samples=min_held_samples),
                spike_sigma=sigma,
                method=method,
                spike_threshold=float(spike_threshold),
                min_value=float(finite.min()) if finite.size else float("nan"),
                max_value=float(finite.max()) if finite.size else float("nan"),
            )
        )
    return QualityReport(channels=tuple(out), fs_hz=v.positive("fs_hz", fs_hz, unit="Hz"))
