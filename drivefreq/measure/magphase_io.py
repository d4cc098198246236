"""Magnitude/phase CSV: FRFs as drive tools export them (documented in docs/file-formats.md).

::

    Frequency [Hz],Magnitude [dB],Phase [deg],Coherence
    1.0,27.63,-18.46,0.991
    2.0,21.58,-35.11,0.995

- Line 1 names the columns, in any order, each once: a frequency, a
  magnitude, a phase and optionally a coherence. A column is ``name [unit]``,
  ``name (unit)`` or ``name_unit`` (names and units case-insensitive,
  surrounding double quotes allowed):

  ========== ======================================= ==========================================
  column     names                                   units
  ========== ======================================= ==========================================
  frequency  ``f``, ``freq``, ``frequency``          ``Hz`` (required)
  magnitude  ``mag``, ``magnitude``, ``amplitude``,  ``dB`` (20·log10 of the SI value), or the
             ``amp``, ``gain``                       FRF's SI unit for a linear magnitude, e.g.
                                                     ``rad/s/A`` (required; ``name_unit`` only
                                                     for ``dB``)
  phase      ``phase``, ``phi``, ``arg``             ``deg``, ``degree``, ``degrees``, ``°``, or
                                                     ``rad``, ``radian``, ``radians`` (required)
  coherence  ``coherence``, ``coh``, ``gamma2``      none, ``-`` or ``1``
  ========== ======================================= ==========================================

  So ``f_hz,mag_db,phase_deg``, ``Frequency [Hz];Magnitude [dB];Phase [deg]``
  and ``freq (Hz),gain (rad/s/A),phase (rad),coherence`` are accepted.
- The delimiter is the header's: ``;`` if it has one, else a tab if it has
  one, else ``,``. The decimal separator is ``.`` (no thousands separators).
- Data rows: ASCII decimal numbers; the frequency >= 0 and strictly
  increasing; a linear magnitude >= 0; the coherence in [0, 1]; no NaN or
  infinity; at least one row; blank lines only at the end.
- The file does not say what was measured: the input and output quantities
  are arguments (``input_quantity``, ``output_quantity``). Comment or title lines are not allowed (a first line
  starting with ``#`` is FRF CSV version 1, see :mod:`.frf_io`).

The writer writes ``f_hz,mag_db,phase_deg`` (and ``coherence``) with
``repr`` floats and the phase wrapped to (-180, 180]; reading back gives the
complex values to about 1e-14 relative (the conversion to dB and degrees and
back). The standard uncertainty, ``n_averages``, the quantities and the
metadata are not written: FRF CSV version 1 keeps them.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .. import quantities
from .._files import write_atomic
from ..errors import DataError, ParameterError
from ..frf import FRF
from . import _textfile as tf
from ._frftable import FRF_FORMAT, check_row_coherence, check_row_frequency
from ._uff_codes import norm_unit

__all__ = ["parse_magphase", "format_magphase", "write_magphase", "MAGPHASE_COLUMNS"]

#: The columns the writer writes (then ``coherence`` if the FRF has one).
MAGPHASE_COLUMNS = ("f_hz", "mag_db", "phase_deg")
_NAMES = {
    "f": "frequency",
    "freq": "frequency",
    "frequency": "frequency",
    "mag": "magnitude",
    "magnitude": "magnitude",
    "amplitude": "magnitude",
    "amp": "magnitude",
    "gain": "magnitude",
    "phase": "phase",
    "phi": "phase",
    "arg": "phase",
    "coherence": "coherence",
    "coh": "coherence",
    "gamma2": "coherence",
}
_PHASE_UNITS = {
    "deg": "deg",
    "degree": "deg",
    "degrees": "deg",
    "°": "deg",
    "rad": "rad",
    "radian": "rad",
    "radians": "rad",
}
_SHORT_UNITS = ("hz", "db", "deg", "rad")
_CELL = re.compile(r"(?P<name>[A-Za-z][A-Za-z0-9_ ]*?)\s*(?:\[\s*(?P<b>[^\[\]]*?)\s*\]|\(\s*(?P<p>[^()]*?)\s*\))?")
_EXAMPLE = "e.g. 'f_hz,mag_db,phase_deg' or 'Frequency [Hz],Magnitude [dB],Phase [deg]'"


def _column(cell: str, where: str) -> tuple[str, str]:
    """``(kind, unit)`` of a header cell, or a DataError naming it."""
    text = cell.strip()
    if len(text) >= 2 and text[0] == text[-1] == '"':
        text = text[1:-1].strip()
    m = _CELL.fullmatch(text)
    name, unit = (
        ("", "")
        if m is None
        else (
            " ".join(m.group("name").lower().split()),
            (m.group("b") if m.group("b") is not None else m.group("p")) or "",
        )
    )
    if m is not None and m.group("b") is None and m.group("p") is None and "_" in name:
        base, _, short = name.rpartition("_")
        if short in _SHORT_UNITS:
            name, unit = base, short
    kind = _NAMES.get(name)
    if kind is None:
        raise DataError(
            f"{where} line 1: expected {FRF_FORMAT!r} (FRF CSV version 1) or a magnitude/phase "
            f"header ({_EXAMPLE}); column {text[:40]!r} is no frequency, magnitude, phase or coherence"
        )
    low = unit.strip().lower()
    if kind == "frequency" and low != "hz":
        raise DataError(f"{where} line 1: column {text[:40]!r}: the frequency must be in Hz, e.g. 'Frequency [Hz]'")
    if kind == "phase" and low not in _PHASE_UNITS:
        raise DataError(f"{where} line 1: column {text[:40]!r}: the phase must state deg or rad, e.g. 'Phase [deg]'")
    if kind == "magnitude" and not low:
        raise DataError(
            f"{where} line 1: column {text[:40]!r}: the magnitude must state dB or its linear SI unit, "
            "e.g. 'Magnitude [dB]' or 'Magnitude [rad/s/A]'"
        )
    if kind == "coherence" and low not in ("", "-", "1"):
        raise DataError(f"{where} line 1: column {text[:40]!r}: the coherence has no unit (none, '-' or '1')")
    return kind, (_PHASE_UNITS[low] if kind == "phase" else "dB" if low == "db" else unit.strip())


def _number(field: str, lineno: int, where: str, column: str) -> float:
    if not field.isascii():
        raise DataError(f"{where} line {lineno}: {column}={field.strip()[:40]!r} is not an ASCII decimal number")
    return tf.number(field, lineno, where, column)


def parse_magphase(
    content: bytes | str, *, input_quantity: str | None, output_quantity: str | None, where: str = "<text>"
) -> FRF:
    """Parse magnitude/phase CSV text or bytes (module docstring): an FRF of *output_quantity* per *input_quantity*.

    Raises
    ------
    DataError
        A wrong header, a non-number, non-increasing frequencies, a value out
        of its range, an empty file; the message names the file, the line and the rule.
    ParameterError
        *input_quantity* or *output_quantity* missing or not a known quantity.
    """
    raw = content.encode("utf-8") if isinstance(content, str) else content
    lines = tf.decode(raw, where, hint="; an FRF file is CSV text")
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DataError(f"{where}: empty file; a magnitude/phase CSV starts with its column header, {_EXAMPLE}")
    head = lines[0]
    sep = ";" if ";" in head else "\t" if "\t" in head else ","
    cols = [_column(cell, where) for cell in head.split(sep)]
    kinds = [k for k, _ in cols]
    for kind in set(kinds):
        if kinds.count(kind) > 1:
            raise DataError(f"{where} line 1: two {kind} columns; each column appears once")
    for kind in ("frequency", "magnitude", "phase"):
        if kind not in kinds:
            raise DataError(
                f"{where} line 1: no {kind} column; the header needs frequency, magnitude and phase ({_EXAMPLE})"
            )
    if input_quantity is None or output_quantity is None:
        raise ParameterError(
            f"{where}: a magnitude/phase CSV does not say what was measured; give input_quantity and output_quantity",
            parameter="input_quantity" if input_quantity is None else "output_quantity",
        )
    inp = quantities.check_input(input_quantity, what="input_quantity")
    out = quantities.check_output(output_quantity, what="output_quantity")
    unit = dict(cols)
    if unit["magnitude"] != "dB" and norm_unit(unit["magnitude"]) != norm_unit(quantities.frf_unit(out, inp)):
        raise DataError(
            f"{where} line 1: magnitude unit {unit['magnitude'][:20]!r} is not "
            f"{quantities.frf_unit(out, inp)}, the SI unit of {out} per {inp}; only dB or the "
            "SI unit are read"
        )
    data = _rows(lines, sep, kinds, where, linear=unit["magnitude"] != "dB")
    col = {k: data[:, j] for j, k in enumerate(kinds)}
    phase = np.radians(col["phase"]) if unit["phase"] == "deg" else col["phase"]
    with np.errstate(over="ignore", invalid="ignore"):
        mag = 10.0 ** (col["magnitude"] / 20.0) if unit["magnitude"] == "dB" else col["magnitude"]
        h = mag * np.exp(1j * phase)
    if not np.all(np.isfinite(h)):
        i = int(np.flatnonzero(~np.isfinite(h))[0])
        raise DataError(
            f"{where} line {i + 2}: magnitude {float(col['magnitude'][i])!r} {unit['magnitude']} "
            "overflows; values must be finite"
        )
    return FRF(
        f_hz=col["frequency"], h=h, input=inp, output=out, coherence=col.get("coherence"), metadata={"source": where}
    )


def _rows(lines: list[str], sep: str, kinds: list[str], where: str, *, linear: bool) -> np.ndarray:
    rows: list[list[float]] = []
    prev = None
    for idx in range(1, len(lines)):
        ln = idx + 1
        text = lines[idx]
        if not text.strip():
            raise DataError(f"{where} line {ln}: blank line inside the data; only trailing blank lines are allowed")
        fields = text.split(sep)
        if len(fields) != len(kinds):
            raise DataError(
                f"{where} line {ln}: {len(fields)} fields, expected {len(kinds)} ({', '.join(kinds)}; "
                f"delimiter {sep!r})"
            )
        row = [_number(fv, ln, where, kind) for fv, kind in zip(fields, kinds)]
        val = dict(zip(kinds, row))
        prev = check_row_frequency(val["frequency"], prev, ln, where, "frequency")
        if "coherence" in val:
            check_row_coherence(val["coherence"], ln, where)
        if linear and val["magnitude"] < 0:
            raise DataError(f"{where} line {ln}: magnitude={val['magnitude']!r} must be >= 0 (a linear magnitude)")
        rows.append(row)
    if not rows:
        raise DataError(f"{where}: no data rows after the column header (line 1)")
    return np.array(rows)


def format_magphase(frf: FRF) -> str:
    """The text of *frf* as magnitude/phase CSV: ``f_hz,mag_db,phase_deg[,coherence]``.

    Raises
    ------
    ParameterError
        If a value of the FRF is 0 (its magnitude has no dB value).
    """
    if not isinstance(frf, FRF):
        raise ParameterError(f"format_magphase needs an FRF, got {type(frf).__name__}")
    if np.any(frf.h == 0):
        i = int(np.flatnonzero(frf.h == 0)[0])
        raise ParameterError(f"h is 0 at f_hz={float(frf.f_hz[i])!r}; its magnitude has no dB value")
    cols = [frf.f_hz, frf.mag_db, np.degrees(np.angle(frf.h))]
    names = list(MAGPHASE_COLUMNS)
    if frf.coherence is not None:
        cols.append(frf.coherence)
        names.append("coherence")
    lines = [",".join(names)] + [",".join(map(repr, row)) for row in np.column_stack(cols).tolist()]
    return "\n".join(lines) + "\n"


def write_magphase(frf: FRF, path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *frf* as magnitude/phase CSV (:func:`format_magphase`), atomically; returns the path.

    Raises
    ------
    ParameterError
        From :func:`format_magphase`, or a bad output path (a directory, a
        missing or unwritable directory, one of *inputs*).
    """
    return write_atomic(path, format_magphase(frf).encode("utf-8"), inputs=inputs)
