"""Numbers and labels as the report shows them (used by every section builder)."""

from __future__ import annotations

import math

from ..frf import FRF

__all__ = ["fmt", "measurement_label"]


def fmt(x: float | None, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, ``—`` for None, ``∞`` for inf."""
    if x is None:
        return "—"
    x = float(x)
    if math.isnan(x):
        return "—"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    text = f"{x:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}·10{str(int(exp)).translate(_SUPERSCRIPT)}"
    return text.replace("-", "−")


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def measurement_label(frf: FRF, index: int) -> str:
    """Legend label of a measured FRF: its source/file and amplitude."""
    if frf.metadata.get("label"):
        return str(frf.metadata["label"])
    src = frf.metadata.get("file") or frf.metadata.get("source") or f"FRF {index + 1}"
    amp = frf.entries().get("amplitude_pct")
    return f"{src} ({amp} % of limit)" if amp else str(src)
