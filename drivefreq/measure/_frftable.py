"""The rules of an FRF table that every FRF text reader applies (private): FRF CSV and magnitude/phase CSV."""

from __future__ import annotations

from ..errors import DataError

__all__: list[str] = []

#: The first line of every FRF CSV file of version 1 (re-exported by :mod:`.frf_io`).
FRF_FORMAT = "# format: drivefreq-frf 1"


def check_row_frequency(f: float, prev: float | None, lineno: int, where: str, column: str) -> float:
    """*f* if it is >= 0 and greater than the previous row's *prev*, else a DataError naming the line.

    The rule of every FRF table the readers parse (FRF CSV and magnitude/phase CSV).
    """
    if f < 0:
        raise DataError(f"{where} line {lineno}: {column}={f!r} must be >= 0")
    if prev is not None and not f > prev:
        raise DataError(f"{where} line {lineno}: {column}={f!r} is not greater than the previous {prev!r}; "
                        "frequencies must be strictly increasing")
    return f


def check_row_coherence(value: float, lineno: int, where: str) -> None:
    """A coherence in [0, 1], else a DataError naming the line."""
    if not 0.0 <= value <= 1.0:
        raise DataError(f"{where} line {lineno}: coherence={value!r} must lie in [0, 1]")
