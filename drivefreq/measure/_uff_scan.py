"""The pyuff boundary (private): a universal file's structure, checked before pyuff parses it; one record's
rules; writing datasets through pyuff.

A universal file is a sequence of datasets, each between two ``    -1``
lines (the tag rule is pyuff's: ``    -1`` followed by a line end, the end of
the file, or blanks up to column 80). This module finds them, checks what
pyuff does not (an unclosed dataset, text between datasets, a line longer
than the format's 80 columns, numbers that are not ASCII decimal numbers,
text that is not UTF-8), then lets pyuff parse datasets 58 and 164 one by
one, so that each error names the file, the record and the line. pyuff
raises bare exceptions on bad input; they never escape from here.
"""

from __future__ import annotations

import re
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._files import read_bytes
from ..errors import DataError, ParameterError
from ._uff_codes import End, label_of

__all__: list[str] = []

#: File name suffixes of universal files.
UFF_SUFFIXES = (".uff", ".unv")
#: Largest universal file read, bytes (pyuff parses ASCII in pure Python: ≈ 1 µs a value).
MAX_UFF_BYTES = 512 * 2**20
_TAG = b"    -1"
_BLANK_TO_80 = b" " * 74
_INT = re.compile(r"[+-]?[0-9]+")
_REAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_DATA_CHARS = frozenset(b" 0123456789+-.eE")
_DATASET = re.compile(rb" *[0-9]+ *")
#: Fixed-column numeric fields of records 6–11 (block lines 7–12): (start, stop, pattern, name).
_RECORD_FIELDS: dict[int, tuple[tuple[int, int, re.Pattern[str], str], ...]] = {
    7: (
        (0, 5, _INT, "function type"),
        (5, 15, _INT, "function id"),
        (15, 20, _INT, "version number"),
        (20, 30, _INT, "load case"),
        (41, 51, _INT, "response node"),
        (51, 55, _INT, "response direction"),
        (66, 76, _INT, "reference node"),
        (76, 80, _INT, "reference direction"),
    ),
    8: (
        (0, 10, _INT, "ordinate data type"),
        (10, 20, _INT, "number of values"),
        (20, 30, _INT, "abscissa spacing"),
        (30, 43, _REAL, "abscissa minimum"),
        (43, 56, _REAL, "abscissa increment"),
        (56, 69, _REAL, "z-axis value"),
    ),
    **{
        k: (
            (0, 10, _INT, "specific data type"),
            (10, 15, _INT, "length exponent"),
            (15, 20, _INT, "force exponent"),
            (20, 25, _INT, "temperature exponent"),
        )
        for k in (9, 10, 11, 12)
    },
}
_REQUIRED = {(7, 0), (8, 0), (8, 10), (8, 20)}  # function type; data type, count, spacing
#: Names of dataset 58's function types (record 6 field 1), for messages.
FUNCTION_TYPES = {
    0: "general",
    1: "time response",
    2: "auto spectrum",
    3: "cross spectrum",
    4: "FRF",
    5: "transmissibility",
    6: "coherence",
    9: "PSD",
    12: "spectrum",
}


@dataclass(frozen=True)
class Record:
    """One dataset of the file: its place, its number and (datasets 58 and 164) pyuff's fields (else empty)."""

    number: int  # 1-based position in the file
    line: int  # line of the opening '    -1'
    dataset: int
    binary: bool
    fields: dict[str, Any]

    def at(self, where: str) -> str:
        """``<file> record <n> (line <l>)`` for messages."""
        return f"{where} record {self.number} (line {self.line})"


def quote(raw: bytes | str, n: int = 40) -> str:
    """At most *n* characters of *raw*, quoted, for a message."""
    text = raw.decode("utf-8", "replace") if isinstance(raw, bytes) else raw
    return repr(text[:n]) + ("…" if len(text) > n else "")


def tags(raw: bytes) -> list[int]:
    """Offsets of the ``    -1`` dataset tags (pyuff's rule)."""
    out = []
    n = len(raw)
    pos = raw.find(_TAG)
    while pos != -1:
        end = pos + 6
        if end == n or raw[end] in (10, 13) or (pos + 80 < n and raw[end : pos + 80] == _BLANK_TO_80):
            out.append(pos)
        pos = raw.find(_TAG, pos + 1)
    return out


def blocks(raw: bytes, where: str) -> list[tuple[int, int, int]]:
    """``(start, stop, line)`` of each dataset: from its opening tag to its closing tag."""
    found = tags(raw)
    if not found:
        raise DataError(f"{where}: not a universal file: no '    -1' line opens a dataset")
    if len(found) % 2:
        line = raw.count(b"\n", 0, found[-1]) + 1
        raise DataError(
            f"{where}: an odd number of '    -1' lines (the last on line {line}): a dataset is not "
            "closed (a truncated file?); every dataset lies between two '    -1' lines"
        )
    out = []
    prev, line = 0, 1  # line: the line at offset prev
    for k in range(0, len(found), 2):
        start, stop = found[k], found[k + 1]
        _outside(raw, prev, start, where, line)
        line += raw.count(b"\n", prev, start)
        out.append((start, stop, line))
        line += raw.count(b"\n", start, stop + 6)
        prev = stop + 6
    _outside(raw, prev, len(raw), where, line)
    return out


def _outside(raw: bytes, lo: int, hi: int, where: str, line_at_lo: int) -> None:
    gap = raw[lo:hi]
    if gap.strip():
        first = lo + len(gap) - len(gap.lstrip())
        line = line_at_lo + raw.count(b"\n", lo, first)
        raise DataError(
            f"{where} line {line}: text outside a dataset ({quote(gap.strip())}); every dataset lies "
            "between two '    -1' lines"
        )


def _at_line(where: str, number: int, line: int) -> str:
    """``<file> line <l> (record <n>)`` for messages about one line."""
    return f"{where} line {line} (record {number})"


def _check_dataset_58(lines: list[bytes], binary: bool, where: str, number: int, line0: int) -> None:
    if len(lines) < 13:
        raise DataError(
            f"{where} record {number} (line {line0}): {max(len(lines) - 2, 0)} header lines; dataset 58 "
            "has 11 (ID lines 1–5, records 6–11)"
        )
    for i in range(2, 13):
        at = _at_line(where, number, line0 + i)
        text = _text_line(lines[i], at)
        for start, stop, pattern, name in _RECORD_FIELDS.get(i, ()):
            field = text[start:stop].strip()
            if not field and (i, start) not in _REQUIRED:
                continue
            if pattern.fullmatch(field) is None:
                kind = "integer" if pattern is _INT else "decimal number"
                raise DataError(
                    f"{at}: {name} {quote(field or '(blank)', 20)} in columns {start + 1}–{stop} is not an ASCII {kind}"
                )
    if binary:
        return
    for i in range(13, len(lines)):
        at = _at_line(where, number, line0 + i)
        row = lines[i].rstrip(b"\r")
        if len(row.rstrip()) > 80:
            raise DataError(f"{at}: {len(row)} characters; dataset 58 lines have at most 80")
        if not set(row) <= _DATA_CHARS:
            low = row.lower()
            what = (
                "a non-finite value (nan/inf); values must be finite numbers"
                if b"nan" in low or b"inf" in low
                else "not a row of ASCII decimal numbers in E format"
            )
            raise DataError(f"{at}: {quote(row.strip())} is {what}")


def _text_line(raw: bytes, at: str) -> str:
    try:
        text = raw.rstrip(b"\r").decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(f"{at}: not UTF-8 text (byte {exc.start + 1} of the line); save the file as UTF-8") from None
    if not text.isprintable():
        raise DataError(f"{at}: a control character in {quote(text)}; header lines are plain text")
    if len(text.rstrip()) > 80:
        raise DataError(f"{at}: {len(text)} characters; dataset 58 lines have at most 80")
    return text


def read_records(path: str | Path) -> tuple[str, list[Record]]:
    """``(name for messages, records)`` of a universal file; datasets 58 and 164 parsed by pyuff.

    Raises
    ------
    DataError
        Missing, unreadable or too large file, or a structure or field that
        breaks the format; the message names the file, the record and the line.
    """
    where, raw = read_bytes(path, what="UFF", max_bytes=MAX_UFF_BYTES)
    heads = []
    for number, (start, stop, line) in enumerate(blocks(raw, where), start=1):
        lines = [ln.rstrip(b"\n") for ln in raw[start:stop].splitlines(True)]
        ident = lines[1].rstrip(b"\r") if len(lines) > 1 else b""
        at = _at_line(where, number, line + 1)
        if _DATASET.fullmatch(ident[:6]) is None:
            raise DataError(f"{at}: {quote(ident)} does not give a dataset number in columns 1–6")
        dataset, binary = int(ident[:6]), ident[6:7] == b"b"
        if dataset == 58 and not binary and ident[6:].strip():
            raise DataError(f"{at}: {quote(ident)}: only blanks or 'b' (binary 58b) may follow the dataset number")
        if dataset == 58:
            _check_dataset_58(lines, binary, where, number, line)
        heads.append((number, line, dataset, binary))
    return where, _parse(raw, heads, where)


def _parse(raw: bytes, heads: list[tuple[int, int, int, bool]], where: str) -> list[Record]:
    import pyuff

    records = []
    with tempfile.TemporaryDirectory(prefix="drivefreq-uff-") as tmp:
        copy = Path(tmp) / "read.uff"  # pyuff reads a path; it gets exactly the bytes checked above
        copy.write_bytes(raw)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a warning from pyuff is a record it could not read cleanly
            try:
                uff = pyuff.UFF(str(copy))
                n_sets = uff.get_n_sets()
            except Exception as exc:  # noqa: BLE001 - pyuff raises bare Exception on every kind of bad input
                raise DataError(f"{where}: not a readable universal file (pyuff: {str(exc)[:80]})") from None
            if n_sets != len(heads):
                raise DataError(
                    f"{where}: pyuff finds {n_sets} datasets where the '    -1' lines give {len(heads)}; "
                    "a dataset is damaged"
                )
            for number, line, dataset, binary in heads:
                fields: dict[str, Any] = {}
                if dataset in (58, 164):
                    try:
                        fields = uff.read_sets(number - 1)
                    except Exception:  # noqa: BLE001 - pyuff's messages say only "Error when reading data-set(s)."
                        kind = "58b (binary)" if binary else str(dataset)
                        raise DataError(
                            f"{where} record {number} (line {line}): dataset {kind} does not follow "
                            "its fixed-column layout (a header field or a data value cannot be read, or "
                            "a binary block has a broken length)"
                        ) from None
                records.append(Record(number=number, line=line, dataset=dataset, binary=binary, fields=fields))
    return records


# ------------------------------------------------------- one record's rules
def inventory(records: list[Record], *, hint: bool = True) -> str:
    """What a file holds, for a message: ``the file has 3 × function type 1 (time response), …``."""
    kinds: dict[str, int] = {}
    for r in records:
        if r.dataset == 58:
            ft = r.fields["func_type"]
            key = f"function type {ft} ({FUNCTION_TYPES.get(ft, 'other')})"
        else:
            key = f"dataset {r.dataset}"
        kinds[key] = kinds.get(key, 0) + 1
    listed = ", ".join(f"{n} × {k}" for k, n in kinds.items())
    types = {r.fields["func_type"] for r in records if r.dataset == 58}
    if hint and 1 in types:
        listed += "; time records are read as a recording (read_recording, drivefreq frf)"
    if hint and 4 in types:
        listed += "; FRFs are read with read_frf"
    return f"the file has {listed}"


def check_units(records: list[Record], where: str) -> None:
    for r in records:
        if r.dataset == 164 and r.fields.get("units_code") != 1:
            raise DataError(
                f"{r.at(where)}: dataset 164 declares units code {r.fields.get('units_code')!r} "
                f"({str(r.fields.get('units_description', '')).strip()[:20]!r}); drivefreq reads SI "
                "(units code 1) only"
            )


def end_of(d: dict[str, Any], dof: str, axis: str) -> End:
    return End(
        data_type=int(d.get(f"{axis}_spec_data_type", 0)),
        direction=int(d.get(f"{dof}_dir", 0)),
        entity=str(d.get(f"{dof}_ent_name", "")).strip(),
        label=str(d.get(f"{axis}_axis_units_lab", "")),
    )


def values(rec: Record, at: str, *, complex_data: bool) -> tuple[np.ndarray, np.ndarray]:
    d = rec.fields
    odt = d["ord_data_type"]
    if odt not in (2, 4, 5, 6):
        raise DataError(f"{at}: ordinate data type {odt} (record 7 field 1) is not 2, 4 (real) or 5, 6 (complex)")
    if (odt in (5, 6)) != complex_data:
        need = "complex (ordinate data type 5 or 6)" if complex_data else "real (ordinate data type 2 or 4)"
        what = FUNCTION_TYPES.get(d["func_type"], "function")
        raise DataError(f"{at}: {what} records must be {need}; this one has ordinate data type {odt}")
    x = np.asarray(d["x"], dtype=float)
    y = np.asarray(d["data"], dtype=complex if complex_data else float)
    n = d["num_pts"]
    if n < 1 or x.shape != (n,) or y.shape != (n,):
        extra = "" if x.size == y.size else f" and {x.size} abscissa values"
        raise DataError(
            f"{at}: record 7 announces {n} values, the data hold {y.size}{extra}; the counts must agree "
            "(a truncated or padded record?)"
        )
    bad = ~(np.isfinite(x) & np.isfinite(y))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DataError(
            f"{at}: value {i + 1} (abscissa {float(x[i])!r}, ordinate {y[i].item()!r}) is not finite; "
            "values must be finite numbers"
        )
    return x, y


def check_abscissa(d: dict[str, Any], at: str, kind: str) -> None:
    code, unit, units = (18, "Hz", ("hz",)) if kind == "frequency" else (17, "s", ("s", "sec"))
    dtype = d.get("abscissa_spec_data_type", 0)
    if dtype not in (0, code):
        raise DataError(
            f"{at}: the abscissa has data type {dtype}; {FUNCTION_TYPES[d['func_type']]} records "
            f"need {kind} ({code}) in {unit}"
        )
    label = label_of(str(d.get("abscissa_axis_units_lab", "")))
    if label is not None and label.lower() not in units:
        raise DataError(
            f"{at}: the abscissa's units label {label[:20]!r} is not {unit}; drivefreq reads {kind} in {unit} only"
        )


# ------------------------------------------------------------------ writing
def uff_bytes(sets: list[dict[str, Any]], *, binary: bool) -> bytes:
    import pyuff

    with tempfile.TemporaryDirectory(prefix="drivefreq-uff-") as tmp:
        out = Path(tmp) / "write.uff"
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            # pyuff 2.5.8 leaves the handle of a binary dataset's closing line to the garbage collector, which
            # closes (and flushes) it unless its ResourceWarning is made an error
            warnings.simplefilter("ignore", ResourceWarning)
            try:
                # mode "add" into a new file: pyuff 2.5.8's "overwrite" truncates a binary dataset's own header
                pyuff.UFF(str(out)).write_sets(sets, mode="add")
            except Exception as exc:  # noqa: BLE001 - pyuff raises bare Exception
                raise ParameterError(f"pyuff could not write the datasets ({str(exc)[:80]})") from None
        raw = bytearray(out.read_bytes())
    try:
        spans = blocks(bytes(raw), "the written file")
    except DataError:
        spans = []
    if len(spans) != len(sets):
        raise ParameterError("a binary value reads as the '    -1' dataset delimiter; write ASCII (binary=False)")
    if binary:
        for start, stop, _ in spans:
            # pyuff 2.5.8 writes the number of values × 8 as the byte count of the 58b header line (field 6),
            # wrong for complex or unevenly spaced data (3 doubles a value): put the payload's true length there
            lines = bytes(raw[start:stop]).splitlines(True)
            at = start + len(lines[0]) + 31
            raw[at : at + 12] = b"%12d" % len(b"".join(lines[13:]))
    return bytes(raw)
