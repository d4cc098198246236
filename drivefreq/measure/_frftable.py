"""The rules of an FRF table that every FRF reader applies (private): FRF CSV, magnitude/phase CSV, UFF58."""

from __future__ import annotations

from ..chain import OLD_HEADER_KEYS, MeasurementChain
from ..errors import DataError, ParameterError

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
        raise DataError(
            f"{where} line {lineno}: {column}={f!r} is not greater than the previous {prev!r}; "
            "frequencies must be strictly increasing"
        )
    return f


def check_row_coherence(value: float, lineno: int, where: str) -> None:
    """A coherence in [0, 1], else a DataError naming the line."""
    if not 0.0 <= value <= 1.0:
        raise DataError(f"{where} line {lineno}: coherence={value!r} must lie in [0, 1]")


#: A chain field whose rule is checked over several header keys → the key whose line an error names.
_FIELD_KEYS = {"excitation_band_hz": "excitation.f_lo_hz", "excitation_kind": "excitation.kind"}


def header_chain(head: dict[str, tuple[str, int]], where: str) -> tuple[MeasurementChain | None, dict[str, str]]:
    """The measurement chain and the metadata of header entries ``key → (value, line)``, or a DataError.

    The error names the file, the line of the entry at fault and the rule
    (:meth:`drivefreq.MeasurementChain.from_header`); *where* may also name
    a UFF record (the line is then left out).
    """
    try:
        return MeasurementChain.from_header({k: val for k, (val, _) in head.items()})
    except ParameterError as exc:
        key = _FIELD_KEYS.get(exc.parameter or "", exc.parameter or "")
        line = next((ln for k, (_, ln) in head.items() if k == key or OLD_HEADER_KEYS.get(k) == key), None)
        at = f"{where} line {line}" if line else where
        raise DataError(f"{at}: {exc}") from None
