"""The fleet report: one self-contained HTML file with the fleet section (:mod:`.section_fleet`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from .content import InputFile, Provenance, Report
from .html import render_html, write_html
from .section_fleet import fleet_section

__all__ = ["build_fleet_report", "write_fleet_report"]


def build_fleet_report(
    drift: Any,
    rows: Sequence[Mapping[str, Any]],
    *,
    n_rows: int,
    units: Mapping[str, str],
    command: str = "",
    manifest: str | Path | None = None,
) -> Report:
    """The fleet :class:`Report` of a drift and the table's rows (see :func:`.fleet_section`).

    *manifest*, if given, is hashed (sha256) into the provenance.
    """
    provenance = Provenance(
        version=__version__, command=command, inputs=() if manifest is None else (InputFile.from_path(manifest),)
    )
    section = fleet_section(drift, rows, n_rows=n_rows, units=units, provenance=provenance)
    return Report(
        title="drivefreq fleet report",
        subtitle=f"{drift.n_axes} axes, {n_rows} measurements, {len(drift.flagged)} flagged",
        sections=(section,),
        provenance=provenance,
    )


def write_fleet_report(
    path: str | Path,
    drift: Any,
    rows: Sequence[Mapping[str, Any]],
    *,
    n_rows: int,
    units: Mapping[str, str],
    command: str = "",
    manifest: str | Path | None = None,
) -> Path:
    """:func:`build_fleet_report`, written atomically to *path* (never the manifest); returns the path."""
    report = build_fleet_report(drift, rows, n_rows=n_rows, units=units, command=command, manifest=manifest)
    return write_html(path, render_html(report), inputs=[] if manifest is None else [manifest])
