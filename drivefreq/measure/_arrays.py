"""Read-only arrays without needless copies (private).

Data objects keep read-only copies of their arrays (STYLE §4). Long records
are large, so an array that is already read-only, float64, contiguous and
owns its memory (nobody else can write to it) is adopted as it is instead of
being copied once more.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError

__all__: list[str] = []


def owned(arr: np.ndarray) -> np.ndarray:
    """Mark an array this package just created as read-only and return it."""
    arr.setflags(write=False)
    return arr


def adopt(name: str, value: Any, *, allow_nan: bool = False) -> np.ndarray:
    """A read-only 1-D float array: *value* itself if it qualifies (module docstring), else a copy.

    With ``allow_nan``, NaN samples (dropouts) are kept; infinities are always rejected.
    """
    if (isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1
            and not value.flags.writeable and value.base is None and value.flags.c_contiguous):
        arr = value
    else:
        try:
            arr = np.array(value, dtype=float, copy=True)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be an array of float values") from None
        if arr.ndim != 1:
            raise ParameterError(f"{name} must be 1-dimensional, got shape {arr.shape}")
        arr.setflags(write=False)
    if arr.size == 0:
        raise ParameterError(f"{name} must not be empty")
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"{name}[{i}]={arr[i]!r} must be finite")
    return arr

