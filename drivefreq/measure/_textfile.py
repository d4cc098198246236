"""Shared pieces of the strict text readers (private): file access, header lines, numbers.

Every problem becomes a :class:`~drivefreq.errors.DataError` whose message
starts with ``<file> line <n>:`` and states the rule that was broken.
"""

from __future__ import annotations

import re

from .. import _validate as v
from ..chain import DECIMAL_NUMBER
from ..errors import DataError, ParameterError

__all__: list[str] = []

#: A decimal number as written by Python's ``repr(float)`` and by spreadsheets: ASCII digits only (``\d``
#: would match any Unicode digit, which ``float`` reads too), no NaN/inf words.
NUMBER = DECIMAL_NUMBER
#: ``# key: value`` header lines.
HEADER = re.compile(r"#\s*([A-Za-z0-9_.\-]+)\s*:(.*)")
KEY = re.compile(r"[A-Za-z0-9_.\-]+")


#: Leading bytes of binary files that are easily given where CSV text is expected.
_BINARY = (
    (b"PK\x03\x04", "a zip archive (a NumPy .npz file?)"),
    (b"\x93NUMPY", "a NumPy .npy file"),
    (b"MATLAB", "a MATLAB .mat file"),
    (b"\x89HDF\r\n\x1a\n", "an HDF5 file (a MATLAB v7.3 .mat file?)"),
)


def decode(raw: bytes, where: str, *, hint: str = "") -> list[str]:
    """The lines of a UTF-8 text (``\\n`` or ``\\r\\n`` line ends), or a DataError naming the line.

    A known binary format is named instead (*hint* is added to that message).
    """
    for magic, what in _BINARY:
        if raw.startswith(magic):
            raise DataError(f"{where}: {what}, not CSV text{hint}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DataError(f"{where} line {line}: not UTF-8 text (byte {exc.start}); save the file as UTF-8") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\r" in text and "\n" not in text.rstrip("\r\n"):
        raise DataError(
            f"{where}: the lines end in CR only (an old Mac format); save the file with LF or CR LF line ends"
        )
    lines = text.split("\n")
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


def header(line: str, lineno: int, where: str) -> tuple[str, str]:
    """``(key, value)`` of a ``# key: value`` line, stripped."""
    m = HEADER.fullmatch(line.strip())
    if m is None:
        raise DataError(f"{where} line {lineno}: {v.quote(line.strip(), 60)} is not a '# key: value' header line")
    key, value = m.group(1), m.group(2).strip()
    if not value:
        raise DataError(f"{where} line {lineno}: header {v.quote(key, 60)} has an empty value")
    return key, value


def number(field: str, lineno: int, where: str, column: str) -> float:
    """A finite float in plain decimal notation, else a DataError naming line and column."""
    text = field.strip()
    if NUMBER.fullmatch(text) is None:
        low = text.lower()
        if low in ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"):
            raise DataError(f"{where} line {lineno}: {column}={text!r} is not allowed; values must be finite numbers")
        ascii_hint = "" if text.isascii() else " (only the ASCII digits 0-9 are read)"
        raise DataError(f"{where} line {lineno}: {column}={text[:40]!r} is not a number{ascii_hint}")
    value = float(text)
    if value != value or value in (float("inf"), float("-inf")):
        raise DataError(f"{where} line {lineno}: {column}={text[:40]!r} overflows; values must be finite numbers")
    return value


def check_meta(key: object, value: object) -> tuple[str, str]:
    """A metadata entry that survives a ``# key: value`` line unchanged, else ParameterError."""
    if not isinstance(key, str) or KEY.fullmatch(key) is None:
        raise ParameterError(
            f"metadata key {key!r} must consist of letters, digits, '_', '.', '-' to be written to a file"
        )
    text = str(value)
    if not text or text != text.strip() or "\n" in text or "\r" in text:
        raise ParameterError(
            f"metadata {key}={text!r} must be a non-empty single line without surrounding "
            "spaces to be written to a file"
        )
    return key, text
