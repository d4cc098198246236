"""The fleet table: one row per manifest line — ids, date, fitted physics, modes, χ², top suggestion, status.

:func:`result_columns` flattens one item's comparison (a fit and its
diagnosis) into the row's result columns; :func:`write_tables` streams rows
into the Parquet (pyarrow) and CSV tables in batches, so that assembling the
table of any fleet takes memory for one batch.

Columns, in order (``docs/fleet.md``):

ids
    ``robot``, ``axis``, ``date``, ``file`` (as written in the manifest),
    ``line`` (its line in the manifest), ``kind``, ``key`` (the item's content
    key), ``status`` (``ok`` or ``error``), ``error`` (the one-line error of
    a bad item, else empty).
the test
    ``level_pct`` (the excitation level(s) of the FRFs, % of the current
    limit, ``;``-separated, empty if unknown), ``n_frfs``, ``n_lines``.
fitted physics
    ``structure`` and, per parameter of the fitted model, its value in SI
    units under its name (``stiffness``, ``damping_motor``, …) and its standard
    error as ``<name>_std`` (empty for held parameters: ``torque_constant``,
    ``gear_ratio``).
modes
    ``torsional_f_hz``, ``torsional_zeta`` (the drive's oscillatory mode),
    ``antiresonance_f_hz``, ``antiresonance_zeta`` (of ``Wm/Ic``); empty for
    a first-order axis.
the error
    ``chi2_per_line``, ``chi2_threshold``, ``within_noise``, ``rms_db``,
    ``rms_deg``, ``fit_pct``.
the diagnosis
    ``suggestion`` (the top effect that earns its place, else empty),
    ``suggestion_parameters`` (its fitted parameters as JSON),
    ``suggestion_delta_criterion``, ``suggestion_chi2_after``.
the run
    ``seconds`` (time of the item's analysis), ``drivefreq_version``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["ID_COLUMNS", "result_columns", "table_columns", "write_tables", "PARAMETER_ORDER"]

ID_COLUMNS: tuple[str, ...] = ("robot", "axis", "date", "file", "line", "kind", "key", "status", "error")
_HEAD = ("level_pct", "n_frfs", "n_lines", "structure")
_TAIL = (
    "torsional_f_hz",
    "torsional_zeta",
    "antiresonance_f_hz",
    "antiresonance_zeta",
    "chi2_per_line",
    "chi2_threshold",
    "within_noise",
    "rms_db",
    "rms_deg",
    "fit_pct",
    "suggestion",
    "suggestion_parameters",
    "suggestion_delta_criterion",
    "suggestion_chi2_after",
    "seconds",
    "drivefreq_version",
)
#: The parameters of the built-in structures, in the order the table shows them.
PARAMETER_ORDER: tuple[str, ...] = (
    "inertia_motor",
    "inertia_load",
    "damping_motor",
    "damping_load",
    "stiffness",
    "shaft_damping",
    "torque_constant",
    "gear_ratio",
)
_TEXT = {
    "robot",
    "axis",
    "date",
    "file",
    "kind",
    "key",
    "status",
    "error",
    "level_pct",
    "structure",
    "suggestion",
    "suggestion_parameters",
    "drivefreq_version",
}
_INTEGER = {"line", "n_frfs", "n_lines"}
_BOOL = {"within_noise"}


def _level(frfs: Sequence[Any]) -> str:
    levels = sorted({f.amplitude_pct for f in frfs if f.amplitude_pct is not None})
    return ";".join(f"{x:g}" for x in levels)


def result_columns(fit: Any, diagnosis: Any) -> tuple[dict[str, Any], dict[str, str]]:
    """``(columns, units)``: the result columns of one item (module docstring) and the parameters' units.

    Parameters
    ----------
    fit : FitResult
        The fitted model (:attr:`drivefreq.jobs.Comparison.fit`).
    diagnosis : Diagnosis
        Its diagnosis (:attr:`drivefreq.jobs.Comparison.diagnosis`).
    """
    st = fit.statistics
    out: dict[str, Any] = {
        "level_pct": _level(fit.frfs),
        "n_frfs": len(fit.frfs),
        "n_lines": st.n_lines,
        "structure": fit.structure,
    }
    units = {}
    for name, p in fit.parameters.items():
        out[name] = float(p.value)
        out[f"{name}_std"] = None if p.std is None else float(p.std)
        units[name] = p.unit
    base = fit.base
    torsional = [m for m in base.modes() if m.name == "torsional"]
    anti = base.antiresonance() if hasattr(base, "antiresonance") else None
    out.update(
        torsional_f_hz=torsional[0].f_hz if torsional else None,
        torsional_zeta=torsional[0].zeta if torsional else None,
        antiresonance_f_hz=anti.f_hz if anti is not None else None,
        antiresonance_zeta=anti.zeta if anti is not None else None,
        chi2_per_line=st.chi2_per_line,
        chi2_threshold=st.chi2_threshold,
        within_noise=bool(st.within_noise),
        rms_db=st.rms_db,
        rms_deg=st.rms_deg,
        fit_pct=st.fit_pct,
    )
    top = diagnosis.suggestions[0] if diagnosis.suggestions else None
    out.update(
        suggestion=top.effect if top else "",
        suggestion_parameters=json.dumps(dict(top.parameters), sort_keys=True) if top else "",
        suggestion_delta_criterion=top.delta_criterion if top else None,
        suggestion_chi2_after=top.chi2_after if top else None,
    )
    return out, units


def table_columns(parameters: Iterable[str]) -> list[str]:
    """Every column of a table whose rows have the fitted *parameters* (in the module docstring's order)."""
    names = list(dict.fromkeys(parameters))
    ordered = [p for p in PARAMETER_ORDER if p in names] + [p for p in names if p not in PARAMETER_ORDER]
    return list(ID_COLUMNS) + list(_HEAD) + [c for p in ordered for c in (p, f"{p}_std")] + list(_TAIL)


def _arrow_type(pa: Any, column: str) -> Any:
    if column in _TEXT:
        return pa.string()
    if column in _INTEGER:
        return pa.int64()
    if column in _BOOL:
        return pa.bool_()
    return pa.float64()


def _cell(value: Any) -> str:
    """A CSV cell: empty for missing values, numbers in full precision (``repr``)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_tables(
    rows: Callable[[], Iterable[Mapping[str, Any]]],
    *,
    parquet: str | Path,
    csv_path: str | Path,
    units: Mapping[str, str] | None = None,
    batch_rows: int = 2000,
) -> int:
    """Write the rows as a Parquet table and a CSV table (same columns, same order); returns the row count.

    Parameters
    ----------
    rows : callable
        Returns a fresh iterable of row mappings each time it is called; it is
        called twice (the columns, then the rows), so that no more than
        *batch_rows* rows are held at once. A row's ``units`` entry (parameter
        → unit), if any, goes into the schema's metadata, not into a column.
    parquet, csv_path : path
        The files; each is written to a temporary file beside it and renamed
        into place at the end (a table on disk is whole).
    units : mapping, optional
        Units of the parameter columns (besides the rows' own), kept in the
        Parquet schema's metadata (``drivefreq.units``, JSON).
    """
    import os
    import tempfile

    import pyarrow as pa
    import pyarrow.parquet as pq

    names: dict[str, None] = {}
    units = dict(units or {})
    for row in rows():
        for column in row:
            if column == "units":
                units.update(row["units"])
            elif (
                column not in ID_COLUMNS and column not in _HEAD and column not in _TAIL and not column.endswith("_std")
            ):
                names.setdefault(column)
    columns = table_columns(names)
    meta = {b"drivefreq.units": json.dumps(units, sort_keys=True).encode()}
    schema = pa.schema([pa.field(c, _arrow_type(pa, c)) for c in columns], metadata=meta)
    paths = [Path(parquet), Path(csv_path)]
    temps = []
    for p in paths:
        fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".tmp")
        os.close(fd)
        temps.append(tmp)
    count = 0
    try:
        with pq.ParquetWriter(temps[0], schema) as writer, open(temps[1], "w", newline="", encoding="utf-8") as fh:
            out = csv.writer(fh)
            out.writerow(columns)
            chunk: list[Mapping[str, Any]] = []

            def flush() -> None:
                data = {c: [r.get(c) for r in chunk] for c in columns}
                writer.write_table(pa.table(data, schema=schema))
                out.writerows([_cell(r.get(c)) for c in columns] for r in chunk)
                chunk.clear()

            for row in rows():
                chunk.append(row)
                count += 1
                if len(chunk) >= batch_rows:
                    flush()
            if chunk or count == 0:
                flush()
        for tmp, p in zip(temps, paths):
            os.replace(tmp, p)
    finally:
        for tmp in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return count
