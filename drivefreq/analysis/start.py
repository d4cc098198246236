"""Starting values picked from the data (private to the fit).

A local optimizer needs a start near the answer. For a drive measured from
the current command, the *apparent inertia* ``J(f) = Kt / (jω h_v)`` of a
velocity FRF ``h_v`` reads the physics off the plot: ``Jm + Jl`` below the
anti-resonance (the mass line), ``Jm`` above the resonance, a dip of
``|h_v ω|`` at the anti-resonance ``sqrt(k/Jl)``; ``Re(Kt/h_v)`` is the total
viscous damping ``Bm + Bl`` in the rigid-body region (Good, Sweet & Strobel
1985, eq. 2 and 4). Effects get their start from the residual of the fit
without them: the slope of the residual phase (delay), the frequency where the
residual phase lag reaches 45° (current-loop lag), and the extreme of the
residual magnitude (structural mode).

Every function returns a list of candidate starts, best guess first.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import quantities
from ..frf import FRF
from ..models.effects import EffectInterface
from .stats import LineErrors, usable_lines

__all__: list[str] = []


def velocity_view(frf: FRF) -> FRF | None:
    """The FRF converted to the velocity at its location, or None if it has no such view."""
    loc = quantities.location(frf.output)
    if loc is None or quantities.OUTPUT_LOCATIONS[loc] != "rotational" or frf.input != "current":
        return None
    f = frf.f_hz
    keep = f > 0
    if not np.any(keep):
        return None
    return frf.lines(keep).to_output(quantities.with_order(frf.output, 1))


def _smooth(x: np.ndarray, width: int = 5, *, min_size: int | None = None) -> np.ndarray:
    """Moving average over *width* lines, edges padded with the end values.

    Records shorter than *min_size* (default *width*) are returned as they are.
    """
    if x.size < (width if min_size is None else min_size):
        return x
    k = np.ones(width) / width
    pad = width // 2
    xp = np.concatenate([np.full(pad, x[0]), x, np.full(pad, x[-1])])
    return np.convolve(xp, k, mode="valid")


def _clean(frf: FRF) -> tuple[np.ndarray, np.ndarray]:
    mask, _ = usable_lines(frf)
    return frf.f_hz[mask], frf.h[mask]


def _levels(x: np.ndarray, op: Any) -> list[np.ndarray]:
    """``op`` (np.maximum or np.minimum) over every run of ``2**l`` samples: ``levels[l][j] = op(x[j : j + 2**l])``."""
    levels = [x]
    while 2 ** len(levels) <= x.size:
        prev, half = levels[-1], 2 ** (len(levels) - 1)
        levels.append(op(prev[:-half], prev[half:]))
    return levels


def _range_min(lowest: list[np.ndarray], start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """``min(x[start:stop])`` for each pair (``stop > start``), from :func:`_levels` of ``np.minimum``."""
    level = np.floor(np.log2(stop - start)).astype(int)
    out = np.empty(start.size)
    for lv in np.unique(level):
        k = level == lv
        out[k] = np.minimum(lowest[lv][start[k]], lowest[lv][stop[k] - 2**lv])
    return out


def peaks(x: np.ndarray, *, prominence: float) -> list[int]:
    """Indices of local maxima of ``x`` with at least this topographic prominence, most prominent first.

    The prominence of a peak is its height above the higher of the two
    lowest points between it and the nearest higher sample on either side
    (or the end of the data) — scipy.signal's ``peak_prominences`` without
    its 0.5 s import. A local maximum is higher than the sample before and no
    lower than the one after. Whole-array: each peak's reach on either side
    (how far the samples stay at or below it) is found by halving steps over
    the maxima of runs of ``2**l`` samples, and the lowest sample within it
    from the minima of such runs.
    """
    x = np.asarray(x, float)
    n = x.size
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    if not i.size:
        return []
    highest, lowest = _levels(x, np.maximum), _levels(x, np.minimum)
    height = x[i]
    start, stop = i.copy(), i + 1  # x[start:stop] stays at or below the peak; grown by runs of 2**l
    for lv in range(len(highest) - 1, -1, -1):
        run, top = 2**lv, highest[lv]
        left = start - run
        ok = left >= 0
        ok[ok] = top[left[ok]] <= height[ok]
        start[ok] -= run
        ok = stop + run <= n
        ok[ok] = top[stop[ok]] <= height[ok]
        stop[ok] += run
    base = np.maximum(_range_min(lowest, start, i), _range_min(lowest, i + 1, stop))
    prom = height - base
    keep = prom >= prominence
    return [int(j) for _, j in sorted(zip(prom[keep].tolist(), i[keep].tolist()), reverse=True)]


def dips_and_peaks(
    f: np.ndarray, inertance_db: np.ndarray, *, prominence_db: float = 1.5
) -> tuple[list[float], list[float]]:
    """Frequencies of dips and peaks of a (smoothed) inertance curve, most prominent first."""
    s = _smooth(inertance_db)
    return (
        [float(f[i]) for i in peaks(-s, prominence=prominence_db)],
        [float(f[i]) for i in peaks(s, prominence=prominence_db)],
    )


def _median(x: np.ndarray) -> float | None:
    return float(np.median(x)) if x.size else None


def _rigid(f: np.ndarray, z_imp: np.ndarray, f_lo: float, f_hi: float) -> tuple[float | None, float | None]:
    """Median inertia Im(Z)/ω and damping Re(Z) on lines in [f_lo, f_hi)."""
    sel = (f >= f_lo) & (f < f_hi)
    w = 2 * np.pi * f[sel]
    return _median(z_imp[sel].imag / w), _median(z_imp[sel].real)


def two_inertia_starts(frfs: Sequence[FRF], kt: float) -> list[dict[str, float]]:
    """Start values of a two-inertia drive (motor-side FRFs preferred, else load side)."""
    views = [v for v in (velocity_view(fr) for fr in frfs) if v is not None]
    motor = [v for v in views if v.output.startswith("motor-")]
    load = [v for v in views if v.output.startswith("load-")]
    if not views:
        return [_generic_two_inertia(kt, frfs)]
    ref = max(motor or load, key=len)
    f, h = _clean(ref)
    w = 2 * np.pi * f
    z_imp = kt / h  # ≈ J jω + B in the rigid region
    inert_db = 20 * np.log10(np.abs(h) * w)
    dips, peaks = dips_and_peaks(f, inert_db)
    starts: list[dict[str, float]] = []
    f_min, f_max = float(f[0]), float(f[-1])
    if motor:
        cands = dips[:3] or [float(np.sqrt(f_min * f_max)), 2.0 * f_max]
        for fa in cands:
            j_hi, _ = _rigid(f, z_imp, 2.0 * fa, np.inf)
            if j_hi is None or j_hi <= 0:
                j_hi, _ = _rigid(f, z_imp, f[int(0.8 * (f.size - 1))], np.inf)
            j_lo, b_lo = _rigid(f, z_imp, 0.0, 0.5 * fa)
            j_hi = abs(j_hi) if j_hi else abs(float(np.median(z_imp.imag / w)))
            if j_lo is None or j_lo <= 1.05 * j_hi:
                j_lo = 2.0 * j_hi
            jl = j_lo - j_hi
            starts += _two_inertia_from(kt, j_hi, jl, fa, b_lo, j_lo)
    else:
        cands = peaks[:3] or [float(np.sqrt(f_min * f_max))]
        for fr in cands:
            j_lo, b_lo = _rigid(f, z_imp, 0.0, 0.5 * fr)
            if j_lo is None or j_lo <= 0:
                j_lo = abs(float(np.median(z_imp.imag / w)))
            for ratio in (1.0, 0.5, 2.0):
                jm = j_lo / (1 + ratio)
                fa = fr / np.sqrt(1 + ratio)
                starts += _two_inertia_from(kt, jm, ratio * jm, fa, b_lo, j_lo)[:1]
    return starts


def _two_inertia_from(
    kt: float, jm: float, jl: float, fa: float, b_total: float | None, j_total: float
) -> list[dict[str, float]]:
    wa = 2 * np.pi * fa
    k = wa**2 * jl
    if b_total is None or not b_total > 0:
        b_total = 0.1 * j_total * wa  # a plausible rigid-body corner at a tenth of the anti-resonance
    out = []
    for zeta in (0.1, 0.03, 0.3):  # light to heavy anti-resonance damping (chosen grid)
        c = 2 * zeta * np.sqrt(k * jl)
        out.append(
            {
                "inertia_motor": jm,
                "inertia_load": jl,
                "damping_motor": 0.9 * b_total,
                "damping_load": 0.1 * b_total,
                "stiffness": k,
                "shaft_damping": c,
                "torque_constant": kt,
                "gear_ratio": 1.0,
            }
        )
    return out


def _generic_two_inertia(kt: float, frfs: Sequence[FRF]) -> dict[str, float]:
    f = np.concatenate([fr.f_hz for fr in frfs])
    fa = float(np.sqrt(max(f.min(), 1e-3) * f.max()))
    j = 1e-3 * kt
    return _two_inertia_from(kt, j, j, fa, None, 2 * j)[0]


def first_order_starts(frfs: Sequence[FRF], kt: float) -> list[dict[str, float]]:
    """Start of a first-order axis: weighted LS of ``Kt/h_v = J jω + B``."""
    views = [v for v in (velocity_view(fr) for fr in frfs) if v is not None]
    if not views:
        return [
            {
                "inertia_motor": 1e-3 * kt,
                "inertia_load": 0.0,
                "damping_motor": 1e-2 * kt,
                "damping_load": 0.0,
                "torque_constant": kt,
                "gear_ratio": 1.0,
            }
        ]
    f, h = _clean(max(views, key=len))
    w = 2 * np.pi * f
    z_imp = kt / h
    j = abs(float(np.median(z_imp.imag / w)))
    b = float(np.median(z_imp.real))
    if not b > 0:
        b = 0.1 * j * w[0]
    return [
        {
            "inertia_motor": j,
            "inertia_load": 0.0,
            "damping_motor": b,
            "damping_load": 0.0,
            "torque_constant": kt,
            "gear_ratio": 1.0,
        }
    ]


# ------------------------------------------------------------------ effects
def _residuals(lines: Sequence[LineErrors]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Per current-input FRF: (f_hz, extra dB, extra phase rad unwrapped, weight) of data over model."""
    out = []
    for ln in lines:
        if ln.input != "current" or ln.f_hz.size < 3:
            continue
        db = -ln.err_db
        ph = np.unwrap(-np.radians(ln.err_deg))
        weight = np.ones_like(db)
        out.append((ln.f_hz, db, ph, weight))
    return out


def delay_starts(lines: Sequence[LineErrors]) -> list[dict[str, float]]:
    """Delay from the least-squares slope of the residual phase (through 0 at 0 Hz)."""
    num = den = 0.0
    for f, _, ph, w in _residuals(lines):
        om = 2 * np.pi * f
        ph = ph - 2 * np.pi * np.round(np.median(ph - ph.mean()) / (2 * np.pi))
        num += float(np.sum(w * om * -ph))
        den += float(np.sum(w * om**2))
    tau = num / den if den > 0 else 0.0
    tau = float(np.clip(tau, 1e-5, 0.05))
    return [{"delay_s": tau}, {"delay_s": 0.3 * tau}, {"delay_s": 3.0 * tau}]


def lag_starts(lines: Sequence[LineErrors]) -> list[dict[str, float]]:
    """Bandwidth from ``-φ = atan(f/fc)`` on lines with a clear residual lag."""
    est = []
    f_top = 1.0
    for f, _, ph, _ in _residuals(lines):
        f_top = max(f_top, float(f[-1]))
        lag = -ph
        sel = (lag > 0.05) & (lag < 1.4)
        est += list(f[sel] / np.tan(lag[sel]))
    fc = float(np.median(est)) if est else 2.0 * f_top
    return [{"fc_hz": fc}, {"fc_hz": 3.0 * f_top}, {"fc_hz": 0.5 * fc}]


def residual_pairs(lines: Sequence[LineErrors], *, max_pairs: int = 2) -> list[tuple[float, float, float]]:
    """Extra anti-resonance/resonance pairs the model misses: ``(f_anti, f_res, depth_db)``, deepest first.

    In the ranges of the current-input FRFs where the model fails
    (:func:`~drivefreq.analysis.stats.flagged_ranges`), each prominent peak
    of what the data have over the model (dB, three-line average) with the
    nearest dip below it: the shape a mode in the current path adds (a dip,
    then a peak). ``depth_db`` is the peak's height over that dip.
    """
    found = []
    for ln in lines:
        if ln.input != "current" or ln.f_hz.size < 5:
            continue
        db = _smooth(-np.asarray(ln.err_db, float), 3)
        flagged = np.zeros(db.size, bool)
        for i0, i1 in ln.flagged():
            flagged[max(0, i0 - 2) : i1 + 3] = True
        for i in peaks(db, prominence=1.0):
            if not flagged[i]:
                continue
            j = i
            while j > 0 and db[j - 1] <= db[j]:  # down the left flank to the nearest dip
                j -= 1
            if j < i and db[i] - db[j] >= 1.0:
                found.append((float(db[i] - db[j]), float(ln.f_hz[j]), float(ln.f_hz[i])))
    found.sort(reverse=True)
    return [(fa, fr, depth) for depth, fa, fr in found[:max_pairs]]


def _pair_start(fa: float, fr: float, depth_db: float | None) -> list[dict[str, float]]:
    """Mode starts for a pair: strength from the frequencies, ζ from the depth and a lighter guess.

    For a pair of strength ``s`` the factor is about ``s/(2ζ)`` at the
    resonance and ``2ζ(1+s)/s`` at the anti-resonance, so the peak over the
    dip is ``R = s²/(4ζ²(1+s))``: ``ζ = s/(2 sqrt(R (1+s)))``. The residual
    against a compromise fit shows less than the whole pair, so this ζ is
    high; a third of it is tried too.
    """
    strength = float(np.clip((fr / fa) ** 2 - 1.0, 1e-3, 10.0))
    ratio = 10 ** ((depth_db if depth_db is not None else 6.0) / 20)
    zeta = float(np.clip(strength / (2 * np.sqrt(ratio * (1 + strength))), 0.005, 0.5))
    return [
        {"f_hz": fr, "zeta": zeta, "strength": strength},
        {"f_hz": fr, "zeta": max(zeta / 3, 0.005), "strength": strength},
    ]


def swap_starts(base: dict[str, float], pairs: Sequence[tuple[float, float, float]]) -> list[dict[str, float]]:
    """Each pair as the drive's own, the drive's fitted pair as the structural mode (a two-inertia base).

    The drive keeps its total inertia (the mass line) and gets ``Jl/Jm =
    (f_res/f_anti)² − 1`` and ``k = (2π f_anti)² Jl`` from the pair, a light
    shaft damping (ζ 0.05, chosen); the mode starts at the drive's former
    anti-resonance/resonance with its damping.
    """
    need = ("inertia_motor", "inertia_load", "stiffness", "shaft_damping")
    if not all(k in base for k in need):
        return []
    jm, jl, k, c = (base[n] for n in need)
    fa0 = np.sqrt(k / jl) / (2 * np.pi)
    fr0 = fa0 * np.sqrt(1 + jl / jm)
    zeta0 = float(np.clip(c / (2 * np.sqrt(k * jl)), 0.005, 0.5))
    out = []
    for fa, fr, _ in pairs:
        if not fr > fa:
            continue
        ratio = (fr / fa) ** 2 - 1.0
        jm_new = (jm + jl) / (1 + ratio)
        jl_new = jm + jl - jm_new
        k_new = (2 * np.pi * fa) ** 2 * jl_new
        out.append(
            {
                "f_hz": float(fr0),
                "zeta": zeta0,
                "strength": float(np.clip(jl / jm, 1e-3, 10.0)),
                "inertia_motor": float(jm_new),
                "inertia_load": float(jl_new),
                "stiffness": float(k_new),
                "shaft_damping": float(2 * 0.05 * np.sqrt(k_new * jl_new)),
            }
        )
    return out


def mode_starts(
    lines: Sequence[LineErrors], data_pairs: Sequence[tuple[float, float]] = (), base: dict[str, float] | None = None
) -> list[dict[str, float]]:
    """Structural-mode starts, best guess first: where the failing bands point, the residual's bump, the data.

    The pairs the model misses (:func:`residual_pairs`) each give a mode
    there and — with a two-inertia ``base`` — the swapped reading, the pair
    as the drive's own and the drive's pair as the mode (:func:`swap_starts`);
    then the largest bump of the residual and the dip/peak pairs of the data.
    """
    starts: list[dict[str, float]] = []
    missed = residual_pairs(lines)
    for fa, fr, depth in missed:
        starts += _pair_start(fa, fr, depth)
    if base is not None:
        starts += swap_starts(base, missed)
    res = _residuals(lines)
    if res:
        # the FRF where the model misses most
        f, db, _, _ = max(res, key=lambda r: float(np.max(np.abs(_smooth(r[1], 3)))))
        s = _smooth(db, 3)
        i = int(np.argmax(s))
        fr = float(f[i])
        below = f < fr
        fa = float(f[below][np.argmin(s[below])]) if np.any(below) else fr / 1.05
        strength = float(np.clip((fr / fa) ** 2 - 1.0, 1e-3, 10.0))
        peak = 10 ** (max(s[i], 0.5) / 20)
        zeta = float(np.clip(strength / (2 * peak), 0.005, 0.5))
        starts.append({"f_hz": fr, "zeta": zeta, "strength": strength})
        j = int(np.argmax(np.abs(s)))
        if j != i:
            starts.append({"f_hz": float(f[j]), "zeta": 0.05, "strength": 0.1})
    for fa, fr in data_pairs:
        starts += _pair_start(fa, fr, None)[:1]
    return starts or [{"f_hz": 10.0, "zeta": 0.05, "strength": 0.1}]


def data_pairs(frfs: Sequence[FRF]) -> list[tuple[float, float]]:
    """(anti-resonance, resonance) pairs seen in motor-side inertance: a dip followed by a peak."""
    pairs = []
    for fr in frfs:
        v = velocity_view(fr)
        if v is None or not v.output.startswith("motor-"):
            continue
        f, h = _clean(v)
        dips, peaks = dips_and_peaks(f, 20 * np.log10(np.abs(h) * 2 * np.pi * f), prominence_db=3.0)
        for fa in dips:
            above = [p for p in peaks if p > fa]
            if above:
                pairs.append((fa, min(above)))
        break
    return pairs[:3]


# ------------------------------------------------------------ dispatch
#: Starts of one effect tried at most (chosen: two missed pairs, each at two dampings and swapped, and the
#: residual's bump; the optimizer screens them by their cost before fitting any).
_MAX_STARTS = 8
_LINEAR_STARTS = {"structural-mode": "mode", "time-delay": "delay", "current-loop-lag": "lag"}


def effect_starts(
    cls: type[EffectInterface],
    given: dict[str, float],
    lines: Sequence[Any],
    frfs: Sequence[FRF],
    base_values: dict[str, float],
    structure: str,
) -> list[dict[str, float]]:
    """Candidate start values of one effect: the given values completed from the residual."""
    kind = _LINEAR_STARTS.get(getattr(cls, "name", ""))
    if kind == "mode":
        cands = mode_starts(lines, data_pairs(frfs), base_values if structure == "two-inertia" else None)
    elif kind == "delay":
        cands = delay_starts(lines)
    elif kind == "lag":
        cands = lag_starts(lines)
    else:
        from .nonlinear import NonlinearEffect

        assert issubclass(cls, NonlinearEffect), f"{cls.name}: every linear effect has its kind above"
        cands = cls.starts(lines, frfs, base_values, structure)
    out = []
    for c in cands:
        merged = {**c, **given}
        for key, (lo, hi) in getattr(cls, "bounds", {}).items():
            if key in merged:
                merged[key] = float(np.clip(merged[key], lo, hi))
        if merged not in out:
            out.append(merged)
    return out[:_MAX_STARTS] if not given else out[:2]
