"""The self-contained HTML report (the only package that imports matplotlib and jinja2).

Data in, one HTML file out: :func:`build_report` turns result objects into a
:class:`Report` of up to seven sections, :func:`render_html` writes it as one
self-contained document (inline CSS, inline SVG figures, no network access,
deterministic for the same inputs), :func:`write_report` does both and writes
the file atomically.

Not imported by ``import drivefreq``; import it explicitly::

    from drivefreq.report import write_report
"""

from .build import build_report, write_compare_report, write_report
from .content import SECTION_IDS, Figure, InputFile, Provenance, Report, Section, Table
from .fleet import build_fleet_report, write_fleet_report
from .html import render_html, write_html

__all__ = [
    "build_report",
    "write_report",
    "write_compare_report",
    "build_fleet_report",
    "write_fleet_report",
    "render_html",
    "write_html",
    "Report",
    "Section",
    "Figure",
    "Table",
    "Provenance",
    "InputFile",
    "SECTION_IDS",
]
