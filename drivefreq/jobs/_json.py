"""Strict JSON text of a job's document (private): what ``drivefreq … --json`` prints."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__: list[str] = []


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _finite(obj: Any) -> Any:
    """Non-finite floats as None, so that the text is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def strict_json(document: Any) -> str:
    """*document* as indented strict JSON (numpy values as numbers and lists, NaN and ±inf as null)."""
    return json.dumps(
        _finite(json.loads(json.dumps(document, default=_plain))), indent=2, ensure_ascii=False, allow_nan=False
    )
