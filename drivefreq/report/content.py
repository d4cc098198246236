"""The building blocks of a report: figures, tables, sections, provenance.

A report is data: a title, an ordered tuple of :class:`Section` objects and a
:class:`Provenance`. Each section is built by a function of
:mod:`drivefreq.report.sections` from result objects (models, FRFs,
comparisons, describing functions), and carries only display-ready values —
formatted strings, tables and rendered SVG figures — so that the templates do
no computation. :func:`drivefreq.report.render_html` turns a :class:`Report`
into one self-contained HTML document.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from markupsafe import Markup

from ..errors import DataError, ParameterError

__all__ = ["Figure", "Table", "Section", "InputFile", "Provenance", "Report", "SECTION_IDS"]

#: The reports' sections, in order (the HTML ``id`` of each ``<section>``): the Bode report's, then the fleet
#: report's one section (:mod:`drivefreq.report.fleet`).
SECTION_IDS: tuple[str, ...] = (
    "summary",
    "bode",
    "errors",
    "missing",
    "describing",
    "structural",
    "design",
    "parameters",
    "fleet",
)


@dataclass(frozen=True, kw_only=True, eq=False)
class Figure:
    """A rendered figure: inline SVG and its caption.

    Attributes
    ----------
    key : str
        Unique key in the report; the HTML ``id`` of the ``<figure>`` and the
        prefix of every id inside the SVG.
    caption : str
        Plain text (escaped on output).
    svg : markupsafe.Markup
        The SVG element, produced by :func:`drivefreq.report.figures` functions
        (trusted markup: matplotlib output, cleaned).
    """

    key: str
    caption: str
    svg: Markup

    def __post_init__(self) -> None:
        if not isinstance(self.svg, Markup) or not self.svg.lstrip().startswith("<svg"):
            raise ParameterError(f"figure {self.key!r}: svg must be Markup starting with <svg>")


@dataclass(frozen=True, kw_only=True, eq=False)
class Table:
    """A table of display strings.

    Attributes
    ----------
    columns : tuple of str
        Header cells.
    rows : tuple of tuple of str
        Body cells, each row as long as ``columns``.
    numeric : tuple of bool
        Per column: right-align (numbers).
    caption : str
        Optional caption.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: tuple[bool, ...] = ()
    caption: str = ""

    def __post_init__(self) -> None:
        cols = tuple(str(c) for c in self.columns)
        rows = tuple(tuple(str(c) for c in row) for row in self.rows)
        for i, row in enumerate(rows):
            if len(row) != len(cols):
                raise ParameterError(f"table row {i} has {len(row)} cells but there are {len(cols)} columns")
        numeric = tuple(bool(x) for x in self.numeric) or (False,) * len(cols)
        if len(numeric) != len(cols):
            raise ParameterError(f"numeric has {len(numeric)} flags but there are {len(cols)} columns")
        object.__setattr__(self, "columns", cols)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "numeric", numeric)


@dataclass(frozen=True, kw_only=True, eq=False)
class Section:
    """One numbered section of the report.

    Attributes
    ----------
    id : str
        One of :data:`SECTION_IDS`; selects the template ``section_<id>.html.j2``.
    title : str
        Heading.
    lead : str
        One or two plain-language sentences under the heading.
    context : mapping
        What the section template shows (display strings, :class:`Table`,
        :class:`Figure` objects, lists of them).
    """

    id: str
    title: str
    lead: str
    context: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.id not in SECTION_IDS:
            raise ParameterError(f"section id={self.id!r} must be one of {', '.join(SECTION_IDS)}")
        object.__setattr__(self, "context", MappingProxyType(dict(self.context)))

    def __reduce__(self) -> tuple[Any, ...]:
        # the read-only context view does not pickle; rebuild from a plain dict
        # (sections are built in a worker process by drivefreq.jobs.bode)
        return (_section, (self.id, self.title, self.lead, dict(self.context)))

    @property
    def template(self) -> str:
        return f"section_{self.id}.html.j2"

    @property
    def figures(self) -> tuple[Figure, ...]:
        """Every figure of the section, in context order."""
        out: list[Figure] = []
        for value in self.context.values():
            if isinstance(value, Figure):
                out.append(value)
            elif isinstance(value, (list, tuple)):
                out += [x for x in value if isinstance(x, Figure)]
        return tuple(out)


def _section(id: str, title: str, lead: str, context: dict[str, Any]) -> Section:
    return Section(id=id, title=title, lead=lead, context=context)


@dataclass(frozen=True, kw_only=True, eq=False)
class InputFile:
    """An input file of the report: its name as given and its sha256.

    Use :meth:`from_path` to hash a file.
    """

    name: str
    sha256: str
    size_bytes: int

    @classmethod
    def from_path(cls, path: str | Path) -> InputFile:
        """Hash a file (streamed).

        Raises
        ------
        DataError
            If the file cannot be read.
        """
        p = Path(path)
        digest = hashlib.sha256()
        size = 0
        try:
            with p.open("rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(chunk)
                    size += len(chunk)
        except OSError as exc:
            raise DataError(f"{p}: cannot read input file ({exc.strerror or exc})") from None
        return cls(name=str(path), sha256=digest.hexdigest(), size_bytes=size)


@dataclass(frozen=True, kw_only=True, eq=False)
class Provenance:
    """Where a report comes from (section 7).

    Attributes
    ----------
    version : str
        drivefreq version.
    command : str
        The command line (or the calling function) that made the report.
    seed : int or None
        Seed of the simulated measurement, if any.
    inputs : tuple of InputFile
        Input files with their sha256.
    metadata : tuple of (str, str)
        Metadata of the measurements, as ``(key, value)`` pairs in order.
    notes : tuple of str
        Further plain-text notes (what the default measurement is, ...).
    """

    version: str
    command: str = ""
    seed: int | None = None
    inputs: tuple[InputFile, ...] = ()
    metadata: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "metadata", tuple((str(k), str(v)) for k, v in self.metadata))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))


@dataclass(frozen=True, kw_only=True, eq=False)
class Report:
    """A whole report: title, sections in order, provenance.

    Raises
    ------
    ParameterError
        If sections repeat, are out of the order of :data:`SECTION_IDS`, or two
        figures share a key.
    """

    title: str
    subtitle: str = ""
    sections: tuple[Section, ...] = ()
    provenance: Provenance

    def __post_init__(self) -> None:
        sections = tuple(self.sections)
        ids = [s.id for s in sections]
        if len(set(ids)) != len(ids):
            raise ParameterError(f"sections repeat: {', '.join(ids)}")
        order = [SECTION_IDS.index(i) for i in ids]
        if order != sorted(order):
            raise ParameterError(f"sections {', '.join(ids)} are not in the order {', '.join(SECTION_IDS)}")
        keys = [f.key for s in sections for f in s.figures]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ParameterError(f"figure keys repeat: {', '.join(dup)}")
        object.__setattr__(self, "sections", sections)

    @property
    def figures(self) -> tuple[Figure, ...]:
        return tuple(f for s in self.sections for f in s.figures)

    def section(self, id: str) -> Section:
        for s in self.sections:
            if s.id == id:
                return s
        raise ParameterError(f"the report has no section {id!r}; it has {', '.join(s.id for s in self.sections)}")


def metadata_pairs(items: Sequence[tuple[str, Mapping[str, str]]]) -> tuple[tuple[str, str], ...]:
    """Flatten ``[(label, metadata), ...]`` into ``(label: key, value)`` pairs."""
    out = []
    for label, meta in items:
        for k, v in meta.items():
            out.append((f"{label}: {k}", str(v)))
    return tuple(out)
