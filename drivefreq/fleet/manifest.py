"""The fleet manifest: one item per line — robot, axis, date, and the measured files with their settings.

A manifest is a CSV file with a header row. Its columns, in any order:

required
    ``robot`` (an id), ``axis`` (a preset name, or an axis of ``axes_file``),
    ``date`` (ISO 8601, ``2025-03-14`` or ``2025-03-14T09:30``), ``file``
    (a recording ``.csv``/``.npz``/``.mat``, or with ``kind=frf`` an FRF
    CSV file; several files of one test — e.g. two excitation levels —
    separated by ``;``). Relative paths are relative to the manifest's folder.
optional
    ``kind`` (``recording``, the default, or ``frf``), ``axes_file`` (TOML or
    JSON user axes), and the options of ``drivefreq frf`` for recordings:
    ``input``, ``output`` (channels; required for recordings),
    ``input_quantity``, ``output_quantity``, ``fs_hz``, ``period_samples``,
    ``drop_periods``, ``nperseg``, ``estimator``, ``f_min_hz``, ``f_max_hz``.
    An empty cell is the option's default.

A header with a missing required column, an unknown or repeated column is a
:class:`~drivefreq.errors.DataError` before any work. A line with a bad value
(an empty robot, a date that is not a date, ``nperseg=abc``) is not: it
becomes an item whose :attr:`FleetItem.error` says what is wrong, naming the
manifest, the line and the column, and so an error row of the table — one
bad line never stops a batch.
"""

from __future__ import annotations

import codecs
import csv
import datetime as dt
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._files import open_input
from ..errors import DataError

__all__ = ["FleetItem", "Manifest", "read_manifest", "REQUIRED_COLUMNS", "OPTIONAL_COLUMNS", "KINDS"]

REQUIRED_COLUMNS: tuple[str, ...] = ("robot", "axis", "date", "file")
#: Optional columns; the frf options are named as the ``drivefreq frf`` options (without the dashes).
OPTIONAL_COLUMNS: tuple[str, ...] = (
    "kind",
    "axes_file",
    "input",
    "output",
    "input_quantity",
    "output_quantity",
    "fs_hz",
    "period_samples",
    "drop_periods",
    "nperseg",
    "estimator",
    "f_min_hz",
    "f_max_hz",
)
KINDS: tuple[str, ...] = ("recording", "frf")

#: manifest column → (parameter of :func:`drivefreq.jobs.frf_to_file`, type)
_FRF_OPTIONS: dict[str, tuple[str, type]] = {
    "input_quantity": ("input_quantity", str),
    "output_quantity": ("output_quantity", str),
    "fs_hz": ("fs_hz", float),
    "period_samples": ("period_samples", int),
    "drop_periods": ("drop_periods", int),
    "nperseg": ("nperseg", int),
    "estimator": ("estimator", str),
    "f_min_hz": ("f_lo_hz", float),
    "f_max_hz": ("f_hi_hz", float),
}


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetItem:
    """One line of a manifest: what to analyse and how.

    Attributes
    ----------
    manifest : str
        The manifest's name, for messages.
    line : int
        Its line number in the manifest (the header is line 1).
    robot, axis, date : str
        Ids as written (``date`` checked to be ISO 8601 unless :attr:`error`).
    file_text : str
        The ``file`` cell as written.
    files : tuple of Path
        The files, resolved against the manifest's folder.
    kind : {"recording", "frf"}
    axes_file : Path or None
        The user axes file, resolved likewise.
    input, output : str
        The channels of a recording ('' for FRF files).
    options : dict
        The other options of :func:`drivefreq.jobs.frf_to_file`, under its
        parameter names, as typed values (only those given).
    error : str
        What is wrong with the line ('' for a good line); such an item is an
        error row and is not analysed.
    """

    manifest: str
    line: int
    robot: str
    axis: str
    date: str
    file_text: str
    files: tuple[Path, ...]
    kind: str = "recording"
    axes_file: Path | None = None
    input: str = ""
    output: str = ""
    options: Mapping[str, Any] = field(default_factory=dict)
    error: str = ""

    @property
    def where(self) -> str:
        """``manifest.csv line 7``: where the item is written."""
        return f"{self.manifest} line {self.line}"

    def settings(self) -> dict[str, Any]:
        """What the analysis of the item depends on besides the files' bytes (for its key)."""
        return {
            "kind": self.kind,
            "axis": self.axis,
            "input": self.input,
            "output": self.output,
            "options": dict(sorted(self.options.items())),
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class Manifest:
    """A manifest whose header has been checked; iterate it for its items (read line by line).

    Attributes
    ----------
    path : Path
    columns : tuple of str
        The header.
    """

    path: Path
    columns: tuple[str, ...]

    def __iter__(self) -> Iterator[FleetItem]:
        """The items, read from the file line by line (memory independent of its length)."""
        with self.path.open(encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh)
            next(reader)
            for row in reader:
                if any(cell.strip() for cell in row):
                    yield _item(self, reader.line_num, row)


def read_manifest(path: str | Path) -> Manifest:
    """Read a manifest and check its header (module docstring for the format).

    Raises
    ------
    DataError
        If the file cannot be read, is not UTF-8 text, or its header lacks a
        required column or has an unknown or repeated one.
    """
    p = Path(path)
    where = str(p)
    # checked as UTF-8 in chunks: the items are read later, line by line, in bounded memory
    decoder, offset = codecs.getincrementaldecoder("utf-8")(), 0
    try:
        with open_input(p, what="manifest") as fh:
            for chunk in iter(lambda: fh.read(1 << 16), b""):
                decoder.decode(chunk)
                offset += len(chunk)
        decoder.decode(b"", final=True)
    except UnicodeDecodeError as exc:
        raise DataError(f"{where}: not UTF-8 text (near byte {offset + exc.start}); a manifest is a CSV file") from None
    with p.open(encoding="utf-8-sig", newline="") as fh:
        header = next(csv.reader(fh), None)
    if header is None:
        raise DataError(
            f"{where}: empty; a manifest starts with a header of columns {', '.join(REQUIRED_COLUMNS)}, ..."
        )
    columns = tuple(c.strip() for c in header)
    known = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
    for c in columns:
        if c not in known:
            raise DataError(
                f"{where} line 1: column {c!r} is not a manifest column; the columns are {', '.join(known)}"
            )
        if columns.count(c) > 1:
            raise DataError(f"{where} line 1: column {c!r} appears twice")
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing:
        raise DataError(
            f"{where} line 1: required column(s) {', '.join(missing)} missing; the header must name "
            f"{', '.join(REQUIRED_COLUMNS)}"
        )
    return Manifest(path=p, columns=columns)


def _resolve(base: Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else base / p


def _check_date(text: str) -> None:
    try:
        (dt.date.fromisoformat if len(text) == 10 else dt.datetime.fromisoformat)(text)
    except ValueError:
        raise ValueError(f"date={text!r} is not an ISO 8601 date (YYYY-MM-DD or YYYY-MM-DDTHH:MM)") from None


def _item(manifest: Manifest, line: int, row: list[str]) -> FleetItem:
    where = f"{manifest.path} line {line}"
    cells = {c: (row[i].strip() if i < len(row) else "") for i, c in enumerate(manifest.columns)}
    base = manifest.path.parent
    files = tuple(_resolve(base, f.strip()) for f in cells["file"].split(";") if f.strip())
    common: dict[str, Any] = dict(
        manifest=str(manifest.path),
        line=line,
        robot=cells["robot"],
        axis=cells["axis"],
        date=cells["date"],
        file_text=cells["file"],
        files=files,
    )
    try:
        if len(row) > len(manifest.columns):
            raise ValueError(f"{len(row)} cells but the header has {len(manifest.columns)} columns")
        for name in REQUIRED_COLUMNS:
            if not cells[name]:
                raise ValueError(f"{name} is empty")
        _check_date(cells["date"])
        kind = cells.get("kind") or "recording"
        if kind not in KINDS:
            raise ValueError(f"kind={kind!r} must be one of {', '.join(KINDS)}")
        options: dict[str, Any] = {}
        for column, (parameter, typ) in _FRF_OPTIONS.items():
            text = cells.get(column, "")
            if not text:
                continue
            try:
                options[parameter] = typ(text)
            except ValueError:
                raise ValueError(f"{column}={text!r} is not {'an integer' if typ is int else 'a number'}") from None
        channels = (cells.get("input", ""), cells.get("output", ""))
        if kind == "recording" and not all(channels):
            raise ValueError("a recording needs its input and output channels (columns input, output)")
        if kind == "frf" and (any(channels) or options):
            raise ValueError("an FRF file takes no channels or frf options (they are for recordings)")
        axes = cells.get("axes_file", "")
        return FleetItem(
            **common,
            kind=kind,
            axes_file=_resolve(base, axes) if axes else None,
            input=channels[0],
            output=channels[1],
            options=options,
        )
    except ValueError as exc:
        return FleetItem(**common, error=f"{where}: {exc}")
