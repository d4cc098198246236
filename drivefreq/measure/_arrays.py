"""Read-only arrays without needless copies (private).

Data objects keep read-only copies of their arrays (STYLE §4). Long records
are large, so an array that is already read-only, float64, contiguous and
owns its memory (nobody else can write to it) is adopted as it is instead of
being copied once more.
"""

from __future__ import annotations

import math
import platform
import sys
import threading
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__: list[str] = []


def owned(arr: np.ndarray, *, finite: bool = False) -> np.ndarray:
    """Mark an array this package just created as read-only and return it.

    ``finite=True`` says the caller has proved every value finite (e.g. from
    a finite sum of squares); the next :func:`adopt` of this very array then
    skips its own pass over the values. The proof is used once: an array
    adopted again (say, after someone made it writeable in between) is
    tested again.
    """
    arr.setflags(write=False)
    if finite:
        key = id(arr)
        with _proofs_lock:
            _proofs[key] = weakref.ref(arr, lambda _, key=key: _forget(key))
    return arr


#: id → weak reference of arrays proved finite by their creator (see ``owned``).
_proofs: dict[int, weakref.ref] = {}
_proofs_lock = threading.Lock()


def _forget(key: int) -> None:
    with _proofs_lock:
        _proofs.pop(key, None)


def _proved_finite(arr: np.ndarray) -> bool:
    with _proofs_lock:
        ref = _proofs.pop(id(arr), None)
    return ref is not None and ref() is arr and not arr.flags.writeable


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
    if (arr is value and _proved_finite(arr)) or surely_finite(arr):
        return arr
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"{name}[{i}]={float(arr[i])!r} must be finite")
    return arr


def surely_finite(arr: np.ndarray) -> bool:
    """A fast test for long float records: True proves every value finite; False proves nothing.

    A sum of finite numbers is never NaN, and a NaN or infinite value makes
    the sum NaN or infinite; so a finite sum proves every value finite. A
    non-finite sum (a bad value, or an overflow of huge finite values) says
    nothing: the caller then tests each value.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        return math.isfinite(float(np.add.reduce(arr, axis=None)))


# ----------------------------------------------------------------- scratch
#: Most bytes of free scratch arrays kept between calls.
_SCRATCH_BYTES = 64 * 2**20
_scratch_free: list[np.ndarray] = []
_scratch_lock = threading.Lock()


@contextmanager
def scratch(shape: tuple[int, ...], dtype: Any) -> Iterator[np.ndarray]:
    """A temporary array (uninitialised), reused from an earlier call when one of that shape is free.

    Long-record numerics need the same large temporaries test after test.
    Handing them back to the allocator lets the heap shrink and grow again,
    and every fresh page then costs a page fault (about 2 µs on the 2-core
    VM, more than a pass over the page's data; more still while another
    thread of the process runs, which must be interrupted when the memory
    map changes). Kept arrays total at most ``_SCRATCH_BYTES``; the array
    must not be used after the ``with`` block.
    """
    dt = np.dtype(dtype)
    with _scratch_lock:
        i = next((i for i, a in enumerate(_scratch_free) if a.shape == shape and a.dtype == dt), None)
        arr = None if i is None else _scratch_free.pop(i)
    if arr is None:
        arr = np.empty(shape, dt)
    try:
        yield arr
    finally:
        with _scratch_lock:
            _scratch_free.append(arr)
            while sum(a.nbytes for a in _scratch_free) > _SCRATCH_BYTES:
                _scratch_free.pop(0)            # the oldest first


# ----------------------------------------------------------------- records
#: Most bytes of record arrays kept for reuse (in use or free).
_RECORD_BYTES = 64 * 2**20
_records: list[np.ndarray] = []
_records_lock = threading.Lock()


def _calibrate() -> int | None:
    """``sys.getrefcount(_records[i])`` of an array referenced by nothing but the list (None: no reuse).

    Measured, not assumed (the count includes the interpreter's own
    temporary references, which differ between versions). Reuse is off
    where reference counts do not say who holds an array: other
    interpreters than CPython and CPython without the GIL.
    """
    if platform.python_implementation() != "CPython" or not getattr(sys, "_is_gil_enabled", lambda: True)():
        return None
    probe = [np.empty(1)]
    return sys.getrefcount(probe[0])


_FREE_REFS = _calibrate()


def _record_is_free(i: int) -> bool:
    """Whether nothing but the list refers to ``_records[i]`` (the count measured as ``_calibrate`` does)."""
    return sys.getrefcount(_records[i]) <= _FREE_REFS


def record(n: int) -> np.ndarray:
    """A writeable, uninitialised 1-D float64 array of *n* samples for a long record this package returns.

    Records (an excitation's samples, a simulated channel) are megabytes
    each and are made test after test; a new one costs fresh pages from the
    kernel (page faults, zeroing: on the 2-core VM about 2 ms for 8 MB, as
    much as a pass of arithmetic over it). So the arrays handed out are kept
    in a list, and one is handed out again once nothing but the list refers
    to it any more (its CPython reference count; views of an array refer to
    it, so a record is never reused while any view of it lives). The array
    owns its memory (``base`` is None), as ``adopt`` requires. At most
    ``_RECORD_BYTES`` are kept; arrays beyond that are plain new arrays.
    A reused array loses any finiteness proof of its old contents
    (``owned``).
    """
    nbytes = 8 * n
    if _FREE_REFS is None or nbytes < 2**20 or nbytes > _RECORD_BYTES // 4:
        return np.empty(n)
    with _records_lock:
        for i in range(len(_records)):
            if _records[i].size == n and _record_is_free(i):
                arr = _records[i]
                _forget(id(arr))
                arr.setflags(write=True)                # allowed: it owns its memory
                return arr
        used = sum(a.nbytes for a in _records)
        i = 0
        while used + nbytes > _RECORD_BYTES and i < len(_records):
            if _record_is_free(i):
                used -= _records.pop(i).nbytes              # free, of another size: let it go
            else:
                i += 1
        arr = np.empty(n)
        if used + nbytes <= _RECORD_BYTES:
            _records.append(arr)
        return arr
