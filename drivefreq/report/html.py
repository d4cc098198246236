"""HTML rendering (jinja2, autoescape on) and the atomic report writer.

:func:`render_html` fills ``templates/report.html.j2`` (which extends
``base.html.j2`` and includes one ``section_<id>.html.j2`` per section) with a
:class:`~drivefreq.report.content.Report`. Autoescaping is on for every
template, so every string of a report — file names, metadata values, labels —
is written as text; only the SVG of :class:`~drivefreq.report.content.Figure`
objects (``markupsafe.Markup``, produced by our figure code) is inserted as
markup. Undefined template variables are errors.

:func:`write_html` writes atomically: the text goes to a temporary file in
the target directory, which is flushed, synced and then renamed over the
target (``os.replace``), so a reader never sees half a report and a failed
run leaves any previous report intact.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

import jinja2

from .._files import check_output_path, write_atomic
from .._resources import templates_dir
from ..errors import ParameterError
from .content import Report

__all__ = ["render_html", "write_html", "check_output_path"]


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    return env


def render_html(report: Report) -> str:
    """The report as one self-contained HTML document (a string).

    Parameters
    ----------
    report : Report
        Built by :func:`drivefreq.report.build_report` (or by hand from
        :mod:`drivefreq.report.sections`).
    """
    if not isinstance(report, Report):
        raise ParameterError(f"report must be a drivefreq.report.Report, got {type(report).__name__}")
    template = _environment().get_template("report.html.j2")
    return template.render(
        report=report, sections=report.sections, provenance=report.provenance, version=report.provenance.version
    )


def write_html(path: str | Path, text: str, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *text* to *path* atomically (temporary file + rename).

    Parameters
    ----------
    path : str or Path
        The report file. An existing report is replaced; its directory must exist.
    text : str
        The HTML (written as UTF-8).
    inputs : iterable of paths
        Input files of the report; *path* must not be one of them (compared
        with ``os.path.samefile``, so links and other spellings are caught).

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    ParameterError
        If *path* is a directory, its directory is missing or not writable, or
        it is one of the *inputs* (:func:`check_output_path`).
    """
    return write_atomic(path, text.encode("utf-8"), inputs=inputs)
