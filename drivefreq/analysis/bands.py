"""Failing bands: where a model misses the data, and what the miss looks like.

A failing band is a contiguous range of lines of one FRF where the
normalized error is significant (the running-window χ² test of
:func:`drivefreq.analysis.stats.flagged_ranges`, with a Bonferroni correction
so honest data produce no false band). Each band gets a *signature* in words
from the shape of what the data have that the model lacks,
``20 log10|ĥ/h_m|`` and ``arg(ĥ/h_m)``:

- "extra anti-resonance/resonance pair near F Hz" — a dip then a peak (what
  a structural mode seen at the motor adds); "extra resonance/anti-resonance
  pair" the other way round; "extra resonance" / "extra anti-resonance" for
  a lone peak or dip;
- "phase lag growing linearly with frequency" — phase falling in proportion
  to frequency at nearly unchanged magnitude (a delay; its size is quoted);
- "extra roll-off above F Hz" — magnitude falling and phase lagging towards
  the top of the band (a lag);
- "gain N dB higher/lower than the model", "phase N° behind/ahead";
- "gain changes with excitation level" / "resonance moves with excitation
  level" — when FRFs of the same channel at several excitation levels
  (``amplitude_pct``) miss the model differently (a nonlinearity).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .start import _smooth as moving_average
from .stats import ALPHA, NOISE_TOLERANCE, LineErrors

__all__ = ["FailingBand", "failing_bands", "signature"]

_DB_SIG = 1.0  # dB: a magnitude feature smaller than this is not described (chosen: a visible step on a Bode plot)
_DEG_SIG = 5.0  # degrees: likewise for phase


@dataclass(frozen=True, kw_only=True, eq=False)
class FailingBand:
    """A frequency range where the model fails.

    Attributes
    ----------
    f_lo_hz, f_hi_hz : float
        First and last line of the band, Hz.
    signature : str
        What the miss looks like, in words.
    outputs : tuple of str
        Output quantities of the FRFs with this band.
    amplitudes_pct : tuple of float
        Excitation levels of those FRFs (empty when unknown).
    max_abs_z : float
        Largest normalized error in the band.
    """

    f_lo_hz: float
    f_hi_hz: float
    signature: str
    outputs: tuple[str, ...]
    amplitudes_pct: tuple[float, ...]
    max_abs_z: float

    def as_dict(self) -> dict[str, float | str]:
        return {"f_lo_hz": self.f_lo_hz, "f_hi_hz": self.f_hi_hz, "signature": self.signature}


def _smooth(x: np.ndarray) -> np.ndarray:
    """Three-line moving average (records under five lines unchanged)."""
    return moving_average(x, 3, min_size=5)


def _refine(raw: np.ndarray, i: int, sign: int) -> int:
    """The raw extreme within two lines of the smoothed one (smoothing shifts a skewed peak)."""
    lo, hi = max(0, i - 2), min(raw.size, i + 3)
    return lo + int(np.argmax(sign * raw[lo:hi]))


def _tail(f: np.ndarray, db: np.ndarray, deg: np.ndarray, f_top_hz: float) -> str | None:
    """Delay or roll-off signature of a band that reaches the top of the data, else None."""
    if f.size < 4 or f[-1] < 0.9 * f_top_hz:
        return None
    tail = f >= f[0] + 0.6 * (f[-1] - f[0])
    if tail.sum() < 3:
        tail = np.zeros(f.size, bool)
        tail[-3:] = True
    ft, dbt, degt = f[tail], db[tail], deg[tail]
    slope, _ = np.polyfit(ft, degt, 1)
    lag_growth = float(degt[0] - degt[-1])
    if not (slope < 0 and lag_growth > _DEG_SIG and -degt[-1] > _DEG_SIG):
        return None
    drop_db = float(np.mean(dbt[-max(1, dbt.size // 4) :]) - np.mean(dbt[: max(1, dbt.size // 4)]))
    if drop_db < -0.5 * _DB_SIG:
        return f"extra roll-off above {ft[0]:.3g} Hz"
    return f"phase lag growing linearly with frequency (about {-slope / 360.0 * 1e3:.2g} ms more) from {ft[0]:.3g} Hz"


def signature(f_hz: np.ndarray, extra_db: np.ndarray, extra_deg: np.ndarray, *, f_top_hz: float) -> str:
    """Describe a miss in words from what the data have over the model (dB, degrees) in a band.

    ``f_top_hz`` is the highest line of the FRF: delay and roll-off are
    judged on bands that reach it.
    """
    f = np.asarray(f_hz, float)
    db = _smooth(np.asarray(extra_db, float))
    deg = np.asarray(extra_deg, float)
    i_max, i_min = (
        _refine(np.asarray(extra_db, float), int(np.argmax(db)), +1),
        _refine(np.asarray(extra_db, float), int(np.argmin(db)), -1),
    )
    hi, lo = float(db[i_max]), float(db[i_min])
    sharp = hi > 2 * _DB_SIG and lo < -2 * _DB_SIG
    tail = _tail(f, db, deg, f_top_hz)
    if tail is not None and not sharp:
        return tail
    if hi > _DB_SIG and lo < -_DB_SIG:
        f_peak = f[i_max]
        if i_min < i_max:
            return f"extra anti-resonance/resonance pair near {f_peak:.3g} Hz"
        return f"extra resonance/anti-resonance pair near {f_peak:.3g} Hz"
    if tail is not None:
        return tail
    if hi - lo > 2 * _DB_SIG and hi > _DB_SIG and 0 < i_max < f.size - 1:
        return f"extra resonance near {f[i_max]:.3g} Hz"
    if hi - lo > 2 * _DB_SIG and lo < -_DB_SIG and 0 < i_min < f.size - 1:
        return f"extra anti-resonance near {f[i_min]:.3g} Hz"
    mean_db, mean_deg = float(np.mean(extra_db)), float(np.mean(deg))
    if abs(mean_db) >= _DB_SIG:
        return (
            f"gain {abs(mean_db):.2g} dB {'higher' if mean_db > 0 else 'lower'} than the model "
            f"from {f[0]:.3g} to {f[-1]:.3g} Hz"
        )
    if abs(mean_deg) >= _DEG_SIG:
        return (
            f"phase {abs(mean_deg):.2g}° {'ahead of' if mean_deg > 0 else 'behind'} the model "
            f"from {f[0]:.3g} to {f[-1]:.3g} Hz"
        )
    return (
        f"magnitude off by up to {max(abs(hi), abs(lo)):.2g} dB and phase by up to "
        f"{float(np.max(np.abs(deg))):.2g}° from {f[0]:.3g} to {f[-1]:.3g} Hz"
    )


def _level_signature(group: list[LineErrors], lo_hz: float, hi_hz: float) -> str | None:
    """Signature of a band seen by FRFs of one channel at several levels, if the miss changes with level.

    Compares what the data have over the model at the highest and the lowest
    level, line by line (the highest level interpolated onto the lowest
    level's lines): a difference of one sign is a gain change, a difference
    that swings both ways a moving resonance.
    """
    per_level = []
    for ln in group:
        sel = (ln.f_hz >= lo_hz) & (ln.f_hz <= hi_hz)
        if ln.amplitude_pct is None or np.count_nonzero(sel) < 2:
            continue
        per_level.append((ln.amplitude_pct, ln.f_hz[sel], -ln.err_db[sel]))
    if len({a for a, _, _ in per_level}) < 2:
        return None
    per_level.sort(key=lambda t: t[0])
    (a0, f0, db0), (a1, f1, db1) = per_level[0], per_level[-1]
    diff = _smooth(np.interp(f0, f1, db1) - db0)
    i_max, i_min = int(np.argmax(diff)), int(np.argmin(diff))
    up, down = float(diff[i_max]), float(diff[i_min])
    if max(up, -down) < _DB_SIG:
        return None
    i = i_max if up >= -down else i_min
    gain = f"gain changes with excitation level ({diff[i]:+.2g} dB at {a1:g} % against {a0:g} % near {f0[i]:.3g} Hz)"
    if up >= _DB_SIG and down <= -_DB_SIG:
        # a moving resonance shifts the data's peak against the model's: the level difference
        # swings fastest (per log frequency) where the resonance is
        slope = np.gradient(diff, np.log(f0)) if f0.size > 2 else np.diff(diff, prepend=diff[0])
        f_k = float(f0[int(np.argmax(np.abs(slope)))])
        moves = f"resonance moves with excitation level near {f_k:.3g} Hz ({a0:g} % to {a1:g} %)"
        # a gain change well away from the resonance is a second finding, said as well
        far = abs(np.log(f0[i] / f_k)) > np.log(1.5) and abs(diff[i]) >= 2 * _DB_SIG
        return f"{moves}; {gain}" if far else moves
    return gain


def failing_bands(
    lines: Sequence[LineErrors], *, noise_tolerance: float = NOISE_TOLERANCE, alpha: float = ALPHA
) -> tuple[FailingBand, ...]:
    """Failing bands of a model over all compared FRFs, sorted by frequency.

    Bands of FRFs that share input and output but differ in excitation level
    are merged where they overlap and described by how the miss changes with
    the level.
    """
    raw: dict[tuple[str, str], list[tuple[LineErrors, int, int]]] = {}
    for ln in lines:
        for i0, i1 in ln.flagged(noise_tolerance=noise_tolerance, alpha=alpha):
            raw.setdefault((ln.input, ln.output), []).append((ln, i0, i1))
    out: list[FailingBand] = []
    for (_, output), items in raw.items():
        levels = {ln.amplitude_pct for ln, _, _ in items if ln.amplitude_pct is not None}
        group_all = [ln for ln in lines if ln.output == output]
        if len(levels) >= 2 or len({ln.amplitude_pct for ln in group_all}) >= 2:
            out += _merge_levels(items, group_all)
            continue
        for ln, i0, i1 in items:
            sl = slice(i0, i1 + 1)
            sig = signature(ln.f_hz[sl], -ln.err_db[sl], -ln.err_deg[sl], f_top_hz=float(ln.f_hz[-1]))
            out.append(
                FailingBand(
                    f_lo_hz=float(ln.f_hz[i0]),
                    f_hi_hz=float(ln.f_hz[i1]),
                    signature=sig,
                    outputs=(ln.output,),
                    amplitudes_pct=tuple([] if ln.amplitude_pct is None else [ln.amplitude_pct]),
                    max_abs_z=float(np.max(ln.abs_z[sl])),
                )
            )
    out.sort(key=lambda b: (b.f_lo_hz, b.f_hi_hz))
    return tuple(out)


def _merge_levels(items: list[tuple[LineErrors, int, int]], group_all: list[LineErrors]) -> list[FailingBand]:
    spans = sorted(
        ((float(ln.f_hz[i0]), float(ln.f_hz[i1]), ln, i0, i1) for ln, i0, i1 in items), key=lambda t: (t[0], t[1])
    )
    merged: list[list] = []
    for lo, hi, ln, i0, i1 in spans:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2].append((ln, i0, i1))
        else:
            merged.append([lo, hi, [(ln, i0, i1)]])
    out = []
    for lo, hi, members in merged:
        sig = _level_signature(group_all, lo, hi)
        worst, i0, i1 = max(members, key=lambda m: float(np.max(m[0].abs_z[m[1] : m[2] + 1])))
        if sig is None:
            sl = slice(i0, i1 + 1)
            sig = signature(worst.f_hz[sl], -worst.err_db[sl], -worst.err_deg[sl], f_top_hz=float(worst.f_hz[-1]))
        amps = tuple(sorted({m[0].amplitude_pct for m in members if m[0].amplitude_pct is not None}))
        out.append(
            FailingBand(
                f_lo_hz=lo,
                f_hi_hz=hi,
                signature=sig,
                outputs=(worst.output,),
                amplitudes_pct=amps,
                max_abs_z=max(float(np.max(m[0].abs_z[m[1] : m[2] + 1])) for m in members),
            )
        )
    return out
