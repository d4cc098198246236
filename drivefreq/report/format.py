"""Numbers and labels as the report shows them (used by every section builder)."""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..frf import FRF

__all__ = ["fmt", "measurement_label", "level_text"]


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


#: How the level of each excitation is measured (``drivefreq measure``: RMS for random, peak otherwise).
_LEVEL_KIND = {"random": "RMS ", "multisine": "peak ", "chirp": "peak ", "impact": "peak "}


def level_text(metadata: Mapping[str, str]) -> str:
    """``5 % RMS of the current limit`` from an FRF's header entries (:meth:`~drivefreq.FRF.entries`: ``amplitude_pct``, ``excitation.kind``); '' without a level.

    RMS for a random excitation, peak for a multisine, chirp or impact; the
    kind is left out when the metadata do not say which excitation it was.
    """
    amp = metadata.get("amplitude_pct")
    if not amp:
        return ""
    try:
        value = f"{float(amp):g}"
    except ValueError:
        value = str(amp)
    kind = metadata.get("excitation.kind") or metadata.get("excitation", "")
    return f"{value} % {_LEVEL_KIND.get(kind, '')}of the current limit"


def measurement_label(frf: FRF, index: int) -> str:
    """Legend label of a measured FRF: its label, file or source, and its level (:func:`level_text`)."""
    name = frf.metadata.get("label") or frf.metadata.get("file") or frf.metadata.get("source") or f"FRF {index + 1}"
    level = level_text(frf.entries())
    return f"{name}, {level}" if level else str(name)
