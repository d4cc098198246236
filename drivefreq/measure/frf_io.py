"""The FRF CSV file format, version 1 (documented in docs/file-formats.md).

::

    # format: drivefreq-frf 1
    # input: current
    # output: motor-velocity
    # n_averages: 127
    # fs_hz: 2000
    # command_hold: first-order
    # estimator: H1
    # window: hann
    # nperseg: 4096
    # amplitude_pct: 20
    f_hz,re,im,coherence
    0.9765625,23.85,-8.004,0.992

- Line 1 is exactly ``# format: drivefreq-frf 1``.
- Header lines ``# key: value`` follow: ``input`` and ``output`` (quantity
  names, required), ``n_averages`` (integer >= 1, optional), the
  measurement chain's keys (optional, each by its rule:
  :data:`drivefreq.chain.HEADER_KEYS`, docs/file-formats.md; the old
  ``excitation_f_lo_hz``/``excitation_f_hi_hz`` are still read); any other
  key is metadata (provenance). Keys are letters, digits, ``_ . -``; each
  key once; no other lines.
- The column line: ``f_hz,re,im`` then optionally ``coherence``, then
  optionally ``std``, then optionally ``std_distortion``, in that order.
- Data rows: that many plain decimal numbers, comma-separated. ``f_hz``
  strictly increasing and >= 0; ``coherence`` in [0, 1]; ``std`` and
  ``std_distortion`` >= 0; no NaN or infinity; at least one row. Blank lines
  only at the end.

Reading is strict: each violation is a :class:`~drivefreq.errors.DataError`
``<file> line <n>: <what> <rule>``. Writing uses ``repr`` of each float (the
shortest text that reads back to the same double), so writing then reading
gives identical values.

:func:`read_frf` and :func:`write_frf` are also the one entry point for the
other FRF files (docs/file-formats.md), picked by suffix and, for CSV, by
the first line:

- ``.uff``, ``.unv``: Universal File Format dataset 58 (:mod:`.uff_io`).
- any other suffix: CSV text. A first line that starts with ``#`` makes it
  FRF CSV version 1 (above: the line must then be exactly
  ``# format: drivefreq-frf 1``); any other first line must be the column
  header of a magnitude/phase CSV (:mod:`.magphase_io`), which needs the
  ``input_quantity`` and ``output_quantity`` as arguments. Nothing is guessed: a
  first line that is neither is an error naming both layouts.
- Files are at most :data:`MAX_FRF_BYTES` (CSV) or 512 MiB (UFF).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .. import _validate as v
from .. import quantities
from .._files import read_bytes, write_atomic
from ..errors import DataError, ParameterError
from ..frf import FRF
from . import _textfile as tf
from ._frftable import FRF_FORMAT, check_row_coherence, check_row_frequency, header_chain
from ._uff_scan import UFF_SUFFIXES

__all__ = ["read_frf", "write_frf", "format_frf", "parse_frf", "FRF_FORMAT", "MAX_FRF_BYTES"]

#: Largest FRF CSV file read, bytes (about 3 million lines).
MAX_FRF_BYTES = 256 * 2**20

_OPTIONAL = ("coherence", "std", "std_distortion")
_LAYOUTS = tuple(
    ("f_hz", "re", "im", *(c for j, c in enumerate(_OPTIONAL) if mask >> j & 1)) for mask in range(2 ** len(_OPTIONAL))
)
_RESERVED = ("format", "input", "output", "n_averages")


def format_frf(frf: FRF) -> str:
    """The text of *frf* in FRF CSV format version 1.

    The measurement chain's entries (:meth:`~drivefreq.MeasurementChain.header`)
    follow ``n_averages``, then the metadata.

    Raises
    ------
    ParameterError
        If a metadata key or value cannot be written as a header line, or
        metadata uses a reserved key (``format``, ``input``, ``output``,
        ``n_averages``).
    """
    if not isinstance(frf, FRF):
        raise ParameterError(f"format_frf needs an FRF, got {type(frf).__name__}")
    lines = [FRF_FORMAT, f"# input: {frf.input}", f"# output: {frf.output}"]
    if frf.n_averages is not None:
        lines.append(f"# n_averages: {frf.n_averages}")
    for key, value in frf.entries().items():
        if key in _RESERVED:
            raise ParameterError(f"metadata key {key!r} is reserved by the file format")
        key, value = tf.check_meta(key, value)
        lines.append(f"# {key}: {value}")
    cols = [frf.f_hz, frf.h.real, frf.h.imag]
    names = ["f_hz", "re", "im"]
    for name in _OPTIONAL:
        if getattr(frf, name) is not None:
            cols.append(getattr(frf, name))
            names.append(name)
    lines.append(",".join(names))
    table = np.column_stack(cols).tolist()
    lines.extend(",".join(map(repr, row)) for row in table)
    return "\n".join(lines) + "\n"


def write_frf(frf: FRF, path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *frf* to *path* atomically; returns the path.

    ``.uff``/``.unv``: an ASCII universal file (:func:`~drivefreq.measure.uff_io.write_uff_frf`; binary 58b
    from there); any other suffix: FRF CSV version 1 (UTF-8, ``\\n`` line ends). The magnitude/phase layout
    is written by :func:`~drivefreq.measure.magphase_io.write_magphase`.

    Raises
    ------
    ParameterError
        If *path* is a directory, its directory is missing or not writable,
        or it is one of *inputs* (files that must not be overwritten); what
        the UFF writer refuses.
    """
    if Path(path).suffix.lower() in UFF_SUFFIXES:
        from .uff_io import write_uff_frf

        return write_uff_frf(frf, path, inputs=inputs)
    return write_atomic(path, format_frf(frf).encode("utf-8"), inputs=inputs)


def read_frf(
    path: str | Path,
    *,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    record: int | None = None,
) -> FRF:
    """Read an FRF file: FRF CSV version 1, magnitude/phase CSV or UFF58 (module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    input_quantity, output_quantity : str, optional
        The FRF's input and output quantities: required for magnitude/phase
        CSV (the file does not say them); for UFF58 they fill in what the
        file leaves open; for FRF CSV version 1 they must agree with the
        file's header.
    record : int, optional
        For UFF58 files with several FRFs, which record (counted from 1).

    Raises
    ------
    DataError
        Missing, unreadable or too large file, or any rule of its format
        broken; the message names the file, the line (or UFF record) and the rule.
    ParameterError
        *input_quantity*/*output_quantity* missing for magnitude/phase CSV,
        unknown, or contradicting a version-1 header; *record* for a CSV file.
    """
    if Path(path).suffix.lower() in UFF_SUFFIXES:
        from .uff_io import read_uff_frf

        return read_uff_frf(path, input_quantity=input_quantity, output_quantity=output_quantity, record=record)
    if record is not None:
        raise ParameterError(
            f"record={record!r} selects a record of a universal file (.uff, .unv); {path} is read as CSV",
            parameter="record",
        )
    where, raw = read_bytes(path, what="FRF", max_bytes=MAX_FRF_BYTES)
    first = raw.split(b"\n", 1)[0].removeprefix(b"\xef\xbb\xbf").strip()
    if not first.startswith(b"#") and first:
        from .magphase_io import parse_magphase

        return parse_magphase(raw, input_quantity=input_quantity, output_quantity=output_quantity, where=where)
    frf = parse_frf(raw, where=where)
    for name, given, stated in (("input", input_quantity, frf.input), ("output", output_quantity, frf.output)):
        if given is not None and given != stated:
            raise ParameterError(
                f"{name}_quantity={given!r} disagrees with {where}, whose header states {name} {stated}",
                parameter=f"{name}_quantity",
            )
    return frf


def parse_frf(content: bytes | str, *, where: str = "<text>") -> FRF:
    """Parse FRF CSV text or bytes; *where* names the source in messages."""
    lines = tf.decode(
        content.encode("utf-8") if isinstance(content, str) else content,
        where,
        hint="; an FRF file is CSV text (from a recording: `drivefreq frf` or frf_from_recording)",
    )
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DataError(f"{where}: empty file; an FRF file starts with {FRF_FORMAT!r}")
    first = lines[0].strip()
    m = tf.HEADER.fullmatch(first)
    if m is None or m.group(1) != "format":
        raise DataError(f"{where} line 1: expected {FRF_FORMAT!r}, got {first[:60]!r}")
    fmt = m.group(2).strip()
    if fmt != "drivefreq-frf 1":
        if fmt.startswith("drivefreq-frf"):
            raise DataError(
                f"{where} line 1: format version {v.quote(fmt[len('drivefreq-frf') :].strip(), 40)} is not "
                "supported; this reader reads version 1"
            )
        raise DataError(f"{where} line 1: format {fmt[:40]!r} is not an FRF file; expected {FRF_FORMAT!r}")
    head: dict[str, tuple[str, int]] = {}
    i = 1
    while i < len(lines) and lines[i].lstrip().startswith("#"):
        key, value = tf.header(lines[i], i + 1, where)
        if key in head or key == "format":
            raise DataError(
                f"{where} line {i + 1}: header {v.quote(key, 60)} appears twice (first on line "
                f"{head.get(key, ('', 1))[1]})"
            )
        head[key] = (value, i + 1)
        i += 1
    if i >= len(lines):
        raise DataError(
            f"{where}: no column line after the header; expected 'f_hz,re,im[,coherence][,std][,std_distortion]'"
        )
    if not lines[i].strip():
        raise DataError(f"{where} line {i + 1}: blank line; the column line must follow the header")
    columns = tuple(c.strip() for c in lines[i].split(","))
    if columns not in _LAYOUTS:
        raise DataError(
            f"{where} line {i + 1}: columns {','.join(columns)[:60]!r} are not "
            f"f_hz,re,im followed by any of {', '.join(_OPTIONAL)} in that order"
        )
    col_line = i + 1
    for name in ("input", "output"):
        if name not in head:
            raise DataError(f"{where}: missing header line '# {name}: ...' (before line {col_line})")
    inp, inp_line = head.pop("input")
    out, out_line = head.pop("output")
    try:
        quantities.check_input(inp)
    except ParameterError as exc:
        raise DataError(f"{where} line {inp_line}: {exc}") from None
    try:
        quantities.check_output(out)
    except ParameterError as exc:
        raise DataError(f"{where} line {out_line}: {exc}") from None
    n_avg = None
    if "n_averages" in head:
        text, ln = head.pop("n_averages")
        if not (text.isascii() and text.isdigit() and len(text) <= 18) or int(text) < 1:
            raise DataError(f"{where} line {ln}: n_averages={text[:40]!r} must be an integer >= 1")
        n_avg = int(text)
    chain, meta = header_chain(head, where)
    rows = _rows(lines, col_line, columns, where)
    data = np.array(rows)
    col = {name: data[:, j] for j, name in enumerate(columns)}
    try:
        return FRF(
            f_hz=col["f_hz"],
            h=col["re"] + 1j * col["im"],
            input=inp,
            output=out,
            coherence=col.get("coherence"),
            std=col.get("std"),
            std_distortion=col.get("std_distortion"),
            n_averages=n_avg,
            metadata=meta,
            chain=chain,
        )
    except ParameterError as exc:  # every rule is checked above; this keeps the reader's promise
        raise DataError(f"{where}: {exc}") from None


def _rows(lines: list[str], col_line: int, columns: tuple[str, ...], where: str) -> list[list[float]]:
    rows: list[list[float]] = []
    ncol = len(columns)
    prev = None
    for idx in range(col_line, len(lines)):
        ln = idx + 1
        text = lines[idx]
        if not text.strip():
            raise DataError(f"{where} line {ln}: blank line inside the data; only trailing blank lines are allowed")
        if text.lstrip().startswith("#"):
            raise DataError(f"{where} line {ln}: header lines must come before the column line")
        fields = text.split(",")
        if len(fields) != ncol:
            raise DataError(f"{where} line {ln}: {len(fields)} fields, expected {ncol} ({','.join(columns)})")
        row = [tf.number(fv, ln, where, name) for fv, name in zip(fields, columns)]
        prev = check_row_frequency(row[0], prev, ln, where, "f_hz")
        for name, val in zip(columns[3:], row[3:]):
            if name == "coherence":
                check_row_coherence(val, ln, where)
            if name in ("std", "std_distortion") and val < 0:
                raise DataError(f"{where} line {ln}: {name}={val!r} must be >= 0")
        rows.append(row)
    if not rows:
        raise DataError(f"{where}: no data rows after the column line (line {col_line})")
    return rows
