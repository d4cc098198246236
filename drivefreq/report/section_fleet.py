"""The fleet section: counts, one line per flagged axis, each axis type's modes over the fleet, the table.

:func:`fleet_section` formats what :func:`drivefreq.jobs.fleet_run` hands
over — the drift (:class:`drivefreq.fleet.FleetDrift`) and the table's rows
— and computes nothing: the flags, their causes and lines, the fleet
references and the points come from the drift; the rows are shown in the
order given, the first :data:`MAX_ROWS` of them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from .content import Provenance, Section, Table
from .figures_fleet import fleet_mode_figure
from .format import fmt

__all__ = ["fleet_section", "MAX_ROWS"]

#: Rows of the table shown in the report (the whole table is in fleet.parquet and fleet.csv).
MAX_ROWS = 400
#: (column, header, with its standard error) of the report's table.
_SHOWN = (
    ("stiffness", "k", True),
    ("damping_motor", "Bm", True),
    ("shaft_damping", "c", True),
    ("inertia_load", "Jl", True),
    ("torsional_f_hz", "f tors (Hz)", False),
    ("torsional_zeta", "ζ tors", False),
    ("chi2_per_line", "χ²/line", False),
)


def _value(row: Mapping[str, Any], column: str, with_std: bool) -> str:
    text = fmt(row.get(column))
    std = row.get(f"{column}_std") if with_std else None
    return f"{text} ± {fmt(std, 2)}" if std is not None else text


def _rows_table(
    rows: Sequence[Mapping[str, Any]], flagged: set[tuple[str, str]], n_rows: int, units: Mapping[str, str]
) -> Table:
    columns = (
        ["robot", "axis", "date", "level %", "status"]
        + [f"{head} ({units[c]})" if c in units else head for c, head, _ in _SHOWN]
        + ["suggestion", "error"]
    )
    body = []
    for row in rows[:MAX_ROWS]:
        mark = " ⚑" if (row["robot"], row["axis"]) in flagged else ""
        body.append(
            [
                f"{row['robot']}{mark}",
                str(row["axis"]),
                str(row["date"]),
                str(row.get("level_pct") or ""),
                str(row["status"]),
            ]
            + [_value(row, c, s) for c, _, s in _SHOWN]
            + [str(row.get("suggestion") or ""), str(row.get("error") or "")]
        )
    caption = (
        f"all {n_rows} rows"
        if n_rows <= MAX_ROWS
        else f"the first {MAX_ROWS} of {n_rows} rows (flagged axes first, then error rows); the whole table is "
        "fleet.parquet / fleet.csv"
    )
    numeric = (False,) * 5 + (True,) * len(_SHOWN) + (False, False)
    return Table(
        columns=tuple(columns),
        rows=tuple(tuple(r) for r in body),
        numeric=numeric,
        caption=f"{caption}; ⚑ marks a flagged axis",
    )


def _references_table(drift: Any, units: Mapping[str, str]) -> Table:
    params = ("stiffness", "damping_motor", "shaft_damping")
    body = []
    for (axis, level), ref in sorted(drift.references.items()):
        body.append([axis, level] + [f"{fmt(ref[p][0])} ± {fmt(ref[p][1], 2)}" if p in ref else "—" for p in params])
    heads = [f"{p} ({units[p]})" if p in units else p for p in params]
    return Table(
        columns=("axis", "level %", *heads),
        rows=tuple(tuple(r) for r in body),
        numeric=(False, False, True, True, True),
        caption="fleet references: median ± spread (standard deviation of the axes within 5 MADs of the "
        "median) of the axes' first measurements",
    )


def fleet_section(
    drift: Any, rows: Sequence[Mapping[str, Any]], *, n_rows: int, units: Mapping[str, str], provenance: Provenance
) -> Section:
    """The fleet section (module docstring).

    Parameters
    ----------
    drift : FleetDrift
        From :func:`drivefreq.fleet.fleet_drift`.
    rows : sequence of mappings
        Rows of the fleet table, in the order to show them.
    n_rows : int
        Rows of the whole table.
    units : mapping
        Units of the parameters.
    provenance : Provenance
        Version, command and the manifest (hashed).
    """
    flagged = {(a.robot, a.axis) for a in drift.flagged}
    causes = Counter(a.cause for a in drift.flagged)
    facts = [
        ("rows (manifest lines)", str(n_rows)),
        ("error rows", str(drift.n_errors)),
        ("axes (robot × axis)", str(drift.n_axes)),
        ("flagged axes", str(len(drift.flagged))),
        ("drift margin", f"{drift.margin:g} combined standard uncertainties"),
        ("drivefreq", provenance.version),
    ]
    if provenance.command:
        facts.append(("command", provenance.command))
    facts += [(f"input {f.name}", f"sha256 {f.sha256}") for f in provenance.inputs]
    by_type: dict[str, list[Any]] = {}
    for p in drift.points:
        by_type.setdefault(p.axis, []).append(p)
    figures = [
        fleet_mode_figure(
            f"fleet-modes-{i + 1}",
            axis,
            points,
            caption=f"{axis}: the latest torsional mode of each of its {len(points)} axes "
            f"(lowest excitation level); red diamonds are flagged axes",
        )
        for i, (axis, points) in enumerate(sorted(by_type.items()))
    ]
    cause_table = Table(
        columns=("cause", "axes"), rows=tuple((c, str(n)) for c, n in sorted(causes.items())), numeric=(False, True)
    )
    return Section(
        id="fleet",
        title="Fleet",
        lead=(
            "Every axis's fitted physics against its own first measurement and against the fleet of its axis type; "
            "an axis is flagged when a parameter moves beyond its combined uncertainty by the margin, or a new "
            "effect earns its place."
        ),
        context={
            "facts": facts,
            "flagged": [a.line() for a in drift.flagged],
            "causes": cause_table,
            "figures": figures,
            "references": _references_table(drift, units),
            "table": _rows_table(rows, flagged, n_rows, units),
        },
    )
