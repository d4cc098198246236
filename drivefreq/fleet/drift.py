"""Drift of each axis's fitted physics: against its own first measurement and against the fleet of its type.

The rules (``docs/fleet.md``), on the ``ok`` rows of a fleet table:

history
    The rows of one robot's axis measured at one excitation level
    (``level_pct``) form its history, in date order. Every later measurement
    is compared with the first: a parameter *moves* when
    ``|x − x₀| > margin · sqrt(σ² + σ₀²)``, its change beyond the combined
    standard uncertainty of the two fits by the chosen ``margin`` (default
    4). The parameters examined are the fitted physics of
    :data:`DRIFT_PARAMETERS`.
fleet
    The first measurements of all robots' axes of one type (``axis``) at one
    level are the fleet: its reference of a parameter is their median, its
    spread ``s`` the standard deviation of those within 5 median absolute
    deviations of it (a few odd axes do not widen it). The latest
    measurement of each axis moves against the fleet when
    ``|x − median| > m_n · sqrt(σ² + s²)``, where ``m_n`` is the bound of a
    new draw from a normal fleet known by ``n`` axes with the tail
    probability of ``margin`` standard deviations: ``m_n = t_{n−1}(q) ·
    sqrt(1 + 1/n)``, ``q`` the two-sided normal tail of ``margin`` (Student's
    prediction interval; for ``margin`` 4 and 34 axes ``m_n`` = 4.6, for 200
    axes 4.1). A type needs :data:`FLEET_MINIMUM` axes for a reference.
new effect
    At the latest date, every level's measurement suggests the same effect
    (one that earns its place, :mod:`drivefreq.analysis.diagnosis`) and it
    is not the first measurement's suggestion. A new physical effect is seen
    at every level; one seen at one level only is not confirmed (on the
    simulated fleet such single-level suggestions were structural modes at
    the edge of the excitation band).

An axis is *flagged* when any of these holds, and one cause is named:

- ``stiffness-loss`` — the stiffness fell in its history by a similar
  fraction at every level;
- ``backlash`` — the stiffness fell at the smallest level by more than at
  the largest, the difference of the two relative falls beyond
  :data:`CAUSE_MARGIN` times its uncertainty: a clearance, whose equivalent
  stiffness ``k (1 − erf(b/(σ√2)))`` is lowest at small motion and recovers
  at large motion (:class:`drivefreq.analysis.nonlinear.Backlash`); with one
  level a clearance cannot be told from a stiffness loss;
- ``friction-rise`` — the motor damping rose (viscous friction, or Coulomb
  friction, whose equivalent damping ``Bm + sqrt(2/π) Fc/σ_v`` a test at one
  level measures);
- ``new-effect`` — only the diagnosis changed (the effect is named;
  a new ``backlash`` or ``coulomb-friction`` suggestion, from a test at
  several levels, counts as ``backlash`` and ``friction-rise``);
- ``other`` — another parameter moved in its history;
- ``fleet-outlier`` — nothing moved in its history but a parameter stands
  out of the fleet (an axis measured once, as at an end-of-line test).

When several causes move, the one of the largest ``|z|`` is named; every move
is listed.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v

__all__ = [
    "DRIFT_PARAMETERS",
    "DEFAULT_MARGIN",
    "CAUSE_MARGIN",
    "FLEET_MINIMUM",
    "CAUSES",
    "Move",
    "AxisDrift",
    "FleetPoint",
    "FleetDrift",
    "fleet_drift",
]

#: The fitted parameters whose drift is examined (those of the built-in structures that carry physics).
DRIFT_PARAMETERS: tuple[str, ...] = (
    "stiffness",
    "damping_motor",
    "shaft_damping",
    "damping_load",
    "inertia_load",
    "inertia_motor",
)
#: Default margin: a move must exceed this many combined standard uncertainties (chosen: a one-sided normal
#: tail of 3e-5 per comparison, so that the many comparisons of a fleet raise few false flags).
DEFAULT_MARGIN = 4.0
#: Margin of the level contrast that tells a clearance from a stiffness loss (chosen: it decides between two
#: causes of an axis already flagged, not whether to flag; a uniform loss is called backlash with 2 % chance).
CAUSE_MARGIN = 2.0
#: Axes of one type needed for a fleet reference (chosen: the MAD of fewer is too uncertain).
FLEET_MINIMUM = 8
CAUSES: tuple[str, ...] = ("stiffness-loss", "backlash", "friction-rise", "new-effect", "other", "fleet-outlier")
_EFFECT_CAUSE = {"backlash": "backlash", "coulomb-friction": "friction-rise"}
_MAD_TO_STD = 1.4826
#: Axes farther than this many (normal-scaled) MADs from the median are left out of the fleet's spread.
_CORE_MADS = 5.0


@dataclass(frozen=True, kw_only=True)
class Move:
    """A parameter that moved beyond its uncertainty by the margin.

    Attributes
    ----------
    parameter : str
    against : {"history", "fleet"}
        Its own first measurement, or the fleet of its axis type.
    level_pct : str
        The excitation level(s) of the measurements compared ('' unknown).
    date_reference, date : str
        Dates of the reference (the first measurement; '' for the fleet) and of the measurement that moved.
    reference, value : float
        The reference value (first measurement, or fleet median) and the value.
    sigma : float
        The combined standard uncertainty of ``value - reference``.
    unit : str
    """

    parameter: str
    against: str
    level_pct: str
    date_reference: str
    date: str
    reference: float
    value: float
    sigma: float
    unit: str = ""

    @property
    def z(self) -> float:
        """``(value − reference) / sigma``."""
        return (self.value - self.reference) / self.sigma

    @property
    def change_pct(self) -> float:
        """``100 (value/reference − 1)``."""
        return 100.0 * (self.value / self.reference - 1.0) if self.reference else math.inf

    def describe(self) -> str:
        """``stiffness −23 % (2.09 → 1.61 N·m/rad, z −11.2) at 5 %`` (one move in words)."""
        unit = f" {self.unit}" if self.unit else ""
        level = f" at {self.level_pct} %" if self.level_pct else ""
        ref = "the fleet median " if self.against == "fleet" else ""
        return (
            f"{self.parameter} {self.change_pct:+.0f} % ({ref}{self.reference:.4g} → {self.value:.4g}{unit}, "
            f"z {self.z:+.1f}){level}"
        )


@dataclass(frozen=True, kw_only=True)
class AxisDrift:
    """A flagged axis: its cause and what moved.

    Attributes
    ----------
    robot, axis : str
    cause : str
        One of :data:`CAUSES`.
    moves : tuple of Move
        Every move of its latest measurements, largest ``|z|`` first.
    new_effect : str
        The effect the diagnosis newly suggests ('' if none).
    date_first, date_last : str
        Its first and latest measurement.
    """

    robot: str
    axis: str
    cause: str
    moves: tuple[Move, ...]
    new_effect: str
    date_first: str
    date_last: str

    def __post_init__(self) -> None:
        v.choice("cause", self.cause, CAUSES)

    def line(self) -> str:
        """One line: the axis, the cause, what moved and by how much, between which dates."""
        history = [m for m in self.moves if m.against == "history"]
        fleet = [m for m in self.moves if m.against == "fleet"]
        parts = []
        if history:
            parts.append(
                f"since {self.date_first}: "
                + "; ".join(m.describe() for m in history[:3])
                + (f"; {len(history) - 3} more" if len(history) > 3 else "")
            )
        if self.new_effect:
            parts.append(f"new: {self.new_effect} earns its place")
        if fleet:
            parts.append("against the fleet: " + "; ".join(m.describe() for m in fleet[:2]))
        return f"{self.robot} {self.axis} ({self.date_last}): {self.cause.replace('-', ' ')} — " + " · ".join(parts)


@dataclass(frozen=True, kw_only=True)
class FleetPoint:
    """The latest torsional mode of one axis (at its smallest level), for the fleet figures."""

    robot: str
    axis: str
    level_pct: str
    date: str
    torsional_f_hz: float
    torsional_zeta: float
    flagged: bool


@dataclass(frozen=True, kw_only=True)
class FleetDrift:
    """What :func:`fleet_drift` found.

    Attributes
    ----------
    margin : float
    flagged : tuple of AxisDrift
        The flagged axes, by robot and axis.
    points : tuple of FleetPoint
        Every axis with a torsional mode (flagged or not).
    n_axes : int
        Axes (robot × axis) with at least one ``ok`` row.
    n_rows, n_errors : int
        Rows of the table, rows with status ``error``.
    references : dict
        ``(axis, level_pct) → {parameter: (median, spread, axes)}`` of the fleets with a reference.
    """

    margin: float
    flagged: tuple[AxisDrift, ...]
    points: tuple[FleetPoint, ...]
    n_axes: int
    n_rows: int
    n_errors: int
    references: Mapping[tuple[str, str], Mapping[str, tuple[float, float, int]]]

    def lines(self) -> list[str]:
        """One line per flagged axis."""
        return [a.line() for a in self.flagged]

    def causes(self) -> dict[tuple[str, str], str]:
        """``(robot, axis) → cause`` of the flagged axes."""
        return {(a.robot, a.axis): a.cause for a in self.flagged}


def _number(row: Mapping[str, Any], name: str) -> float:
    x = row.get(name)
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else math.nan


def _level_order(level: str) -> float:
    try:
        return float(level.split(";")[0]) if level else math.inf
    except ValueError:
        return math.inf


def _history_moves(
    first: Mapping[str, Any], row: Mapping[str, Any], level: str, margin: float, units: Mapping[str, str]
) -> list[Move]:
    out = []
    for p in DRIFT_PARAMETERS:
        x0, x, s0, s = (_number(first, p), _number(row, p), _number(first, f"{p}_std"), _number(row, f"{p}_std"))
        sigma = math.hypot(s0, s)
        if not (math.isfinite(x0) and math.isfinite(x) and sigma > 0):
            continue
        if abs(x - x0) > margin * sigma:
            out.append(
                Move(
                    parameter=p,
                    against="history",
                    level_pct=level,
                    date_reference=str(first["date"]),
                    date=str(row["date"]),
                    reference=x0,
                    value=x,
                    sigma=sigma,
                    unit=units.get(p, ""),
                )
            )
    return out


def _references(
    firsts: Mapping[tuple[str, str], list[Mapping[str, Any]]],
) -> dict[tuple[str, str], dict[str, tuple[float, float, int]]]:
    """``(axis, level) → {parameter: (median, spread, axes)}`` of the fleets (module docstring)."""
    refs: dict[tuple[str, str], dict[str, tuple[float, float, int]]] = {}
    for group, rows in firsts.items():
        ref = {}
        for p in DRIFT_PARAMETERS:
            x = np.array([_number(r, p) for r in rows])
            x = x[np.isfinite(x)]
            if x.size < FLEET_MINIMUM:
                continue
            med = float(np.median(x))
            mad = _MAD_TO_STD * float(np.median(np.abs(x - med)))
            core = x[np.abs(x - med) <= _CORE_MADS * mad] if mad > 0 else x
            if core.size >= FLEET_MINIMUM:
                ref[p] = (med, float(np.std(core, ddof=1)), int(core.size))
        if ref:
            refs[group] = ref
    return refs


def _fleet_bound(margin: float, n: int) -> float:
    """Student's prediction bound for a new draw from a normal fleet known by *n* axes, same tail as *margin* σ."""
    from scipy import stats

    return float(stats.t.isf(stats.norm.sf(margin), n - 1) * math.sqrt(1.0 + 1.0 / n))


def _stiffness_cause(lasts: Mapping[str, Mapping[str, Any]], firsts: Mapping[str, Mapping[str, Any]]) -> str:
    """``backlash`` if the stiffness fell more at the smallest level than at the largest, else ``stiffness-loss``."""
    levels = sorted((lv for lv in lasts if lv in firsts), key=_level_order)
    if len(levels) < 2:
        return "stiffness-loss"

    def drop(level: str) -> tuple[float, float]:
        k0, k = _number(firsts[level], "stiffness"), _number(lasts[level], "stiffness")
        s = math.hypot(_number(firsts[level], "stiffness_std"), _number(lasts[level], "stiffness_std"))
        return (k0 - k) / k0, s / k0

    (d_lo, s_lo), (d_hi, s_hi) = drop(levels[0]), drop(levels[-1])
    sigma = math.hypot(s_lo, s_hi)
    return "backlash" if math.isfinite(sigma) and d_lo - d_hi > CAUSE_MARGIN * sigma else "stiffness-loss"


def _new_effect(levels: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    """The effect every level's latest measurement newly suggests at the axis's latest date, or ''."""
    latest = max(str(s[-1]["date"]) for s in levels.values())
    found = set()
    for series in levels.values():
        first, last = series[0], series[-1]
        if len(series) < 2 or str(last["date"]) != latest:
            continue
        effect = str(last.get("suggestion") or "")
        found.add(effect if effect != str(first.get("suggestion") or "") else "")
    return found.pop() if len(found) == 1 else ""


def _cause(
    moves: Sequence[Move],
    new_effect: str,
    lasts: Mapping[str, Mapping[str, Any]],
    firsts: Mapping[str, Mapping[str, Any]],
) -> str:
    history = [m for m in moves if m.against == "history"]
    candidates = []
    for m in history:
        if m.parameter == "stiffness" and m.z < 0:
            candidates.append((abs(m.z), _stiffness_cause(lasts, firsts)))
        elif m.parameter == "damping_motor" and m.z > 0:
            candidates.append((abs(m.z), "friction-rise"))
    if candidates:
        return max(candidates)[1]
    if new_effect:
        return _EFFECT_CAUSE.get(new_effect, "new-effect")
    return "other" if history else "fleet-outlier"


def fleet_drift(
    rows: Iterable[Mapping[str, Any]], *, margin: float = DEFAULT_MARGIN, units: Mapping[str, str] | None = None
) -> FleetDrift:
    """Drift of every axis of a fleet table (module docstring for the rules).

    Parameters
    ----------
    rows : iterable of mappings
        Rows of the fleet table (:mod:`drivefreq.fleet.table`; at least
        ``robot``, ``axis``, ``date``, ``status``, ``level_pct``, the
        parameters with their ``_std`` columns, ``suggestion``).
    margin : float
        How many combined standard uncertainties a move must exceed (> 0).
    units : mapping, optional
        Units of the parameters, for the lines.

    Returns
    -------
    FleetDrift
    """
    margin = v.positive("margin", margin)
    units = dict(units or {})
    histories: dict[tuple[str, str], dict[str, list[Mapping[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    n_rows = n_errors = 0
    for row in rows:
        n_rows += 1
        if row.get("status") != "ok":
            n_errors += 1
            continue
        histories[(str(row["robot"]), str(row["axis"]))][str(row.get("level_pct") or "")].append(row)
    firsts_by_type: dict[tuple[str, str], list[Mapping[str, Any]]] = defaultdict(list)
    for (_robot, axis), levels in histories.items():
        for level, series in levels.items():
            series.sort(key=lambda r: str(r["date"]))
            firsts_by_type[(axis, level)].append(series[0])
    refs = _references(firsts_by_type)
    flagged, points = [], []
    for (robot, axis), levels in sorted(histories.items()):
        firsts = {lv: s[0] for lv, s in levels.items()}
        lasts = {lv: s[-1] for lv, s in levels.items()}
        moves: list[Move] = []
        for level, series in levels.items():
            first = series[0]
            for row in series[1:]:
                found = _history_moves(first, row, level, margin, units)
                moves = [m for m in moves if not (m.level_pct == level and m.parameter in {f.parameter for f in found})]
                moves += found
            last = series[-1]
            for p, (med, spread, n) in refs.get((axis, level), {}).items():
                x, s = _number(last, p), _number(last, f"{p}_std")
                sigma = math.hypot(s, spread) if math.isfinite(s) else spread
                if math.isfinite(x) and sigma > 0 and abs(x - med) > _fleet_bound(margin, n) * sigma:
                    moves.append(
                        Move(
                            parameter=p,
                            against="fleet",
                            level_pct=level,
                            date_reference="",
                            date=str(last["date"]),
                            reference=med,
                            value=x,
                            sigma=sigma,
                            unit=units.get(p, ""),
                        )
                    )
        new_effect = _new_effect(levels)
        moves.sort(key=lambda m: (m.against != "history", -abs(m.z)))
        is_flagged = bool(moves or new_effect)
        dates = sorted(str(r["date"]) for s in levels.values() for r in s)
        if is_flagged:
            flagged.append(
                AxisDrift(
                    robot=robot,
                    axis=axis,
                    cause=_cause(moves, new_effect, lasts, firsts),
                    moves=tuple(moves),
                    new_effect=new_effect,
                    date_first=dates[0],
                    date_last=dates[-1],
                )
            )
        level = min(lasts, key=_level_order)
        f, zeta = _number(lasts[level], "torsional_f_hz"), _number(lasts[level], "torsional_zeta")
        if math.isfinite(f) and math.isfinite(zeta):
            points.append(
                FleetPoint(
                    robot=robot,
                    axis=axis,
                    level_pct=level,
                    date=str(lasts[level]["date"]),
                    torsional_f_hz=f,
                    torsional_zeta=zeta,
                    flagged=is_flagged,
                )
            )
    return FleetDrift(
        margin=margin,
        flagged=tuple(flagged),
        points=tuple(points),
        n_axes=len(histories),
        n_rows=n_rows,
        n_errors=n_errors,
        references=refs,
    )
