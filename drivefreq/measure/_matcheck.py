"""A structural check of MATLAB v5 files before scipy.io reads them (private).

``scipy.io.loadmat`` trusts the element tags of a file: a damaged tag (an
unknown data type code, found by our fuzz test) crashes the interpreter with
a segmentation fault instead of raising. This walk checks what such a crash
needs: every element tag has a known data type and fits inside its parent,
compressed elements decompress (within a size limit) to well-formed
elements, and every matrix has a known class, non-negative dimensions with a product
the element's size can hold, and exactly the parts its class needs (one or,
if complex, two numeric parts; the nested matrices of a cell or struct).
It reads no data; scipy does that afterwards.

Format: MATLAB "MAT-File Format" (MathWorks, version 7 documentation),
chapter 1: a 128-byte header (endian indicator ``IM``/``MI`` at bytes
126–127), then data elements with an 8-byte tag (type, byte count) or a
4-byte "small element" tag, padded to 8 bytes.
"""

from __future__ import annotations

import struct
import zlib

from ..errors import DataError

__all__: list[str] = []

_MI_MATRIX, _MI_COMPRESSED = 14, 15
_CELL, _STRUCT, _OBJECT, _CHAR, _SPARSE, _OPAQUE = 1, 2, 3, 4, 5, 17
_NUMERIC = set(range(6, 16))  # double, single, int8 ... uint64 (also logical)
_CLASSES = {_CELL, _STRUCT, _OBJECT, _CHAR, _SPARSE, _OPAQUE, 16} | _NUMERIC
_NUMERIC_TYPES = {1, 2, 3, 4, 5, 6, 7, 9, 12, 13}
_TEXT_TYPES = {16, 17, 18}
_VALID_TYPES = {1, 2, 3, 4, 5, 6, 7, 9, 12, 13, 14, 15, 16, 17, 18}
#: Largest decompressed size of the compressed elements of one file together, bytes (a guard against zip
#: bombs: two compressed channels of 2**27 zeros are 2 MB on disk and 2 GiB inflated); also the cap of an
#: ``.npz`` archive's members together (:mod:`.recording_io`).
MAX_INFLATED_BYTES = 512 * 2**20
_MAX_DEPTH = 32


def check_mat_v5(raw: bytes, where: str) -> None:
    """Raise DataError unless *raw* is a structurally sound MATLAB v5 file (module docstring)."""
    if len(raw) < 128:
        raise DataError(f"{where}: not a MATLAB v5 file (shorter than its 128-byte header)")
    order = {b"IM": "<", b"MI": ">"}.get(raw[126:128])
    if order is None:
        raise DataError(f"{where}: not a MATLAB v5 file (no endian indicator 'IM' or 'MI' at byte 126)")
    _walk(raw, 128, len(raw), order, where, depth=0, top=True, budget=[MAX_INFLATED_BYTES])


def _tag(buf: bytes, pos: int, end: int, order: str, where: str) -> tuple[int, int, int, int]:
    """``(type, nbytes, data start, next element)`` of the tag at *pos*."""
    if pos + 8 > end:
        raise DataError(f"{where}: truncated element tag at byte {pos}")
    word, count = struct.unpack(order + "II", buf[pos : pos + 8])
    if word >> 16:  # small data element: data in the tag's second word
        mtype, nbytes = word & 0xFFFF, word >> 16
        if nbytes > 4:
            raise DataError(f"{where}: bad small element at byte {pos} ({nbytes} bytes > 4)")
        data, nxt = pos + 4, pos + 8
    else:
        mtype, nbytes = word, count
        data = pos + 8
        nxt = data + nbytes if mtype == _MI_COMPRESSED else data + ((nbytes + 7) // 8) * 8
    if mtype not in _VALID_TYPES:
        raise DataError(f"{where}: unknown data type {mtype} in the element at byte {pos}")
    if data + nbytes > end:
        raise DataError(f"{where}: the element at byte {pos} claims {nbytes} bytes; only {end - data} remain")
    return mtype, nbytes, data, min(nxt, end)


def _walk(buf: bytes, pos: int, end: int, order: str, where: str, *, depth: int, top: bool, budget: list[int]) -> None:
    """Check the elements in ``buf[pos:end]``; *budget* holds the bytes the file's compressed elements may still inflate to."""
    while pos < end:
        if top and not any(buf[pos:end]):
            return  # zero padding at the end of a file
        mtype, nbytes, data, nxt = _tag(buf, pos, end, order, where)
        if mtype == _MI_COMPRESSED:
            if not top:
                raise DataError(f"{where}: compressed element inside a matrix at byte {pos}")
            inner = _inflate(buf[data : data + nbytes], where, pos, budget)
            _walk(
                inner,
                0,
                len(inner),
                order,
                f"{where} (compressed element at byte {pos})",
                depth=depth + 1,
                top=False,
                budget=budget,
            )
        elif mtype == _MI_MATRIX:
            _matrix(buf, data, data + nbytes, order, where, depth)
        elif top:
            raise DataError(f"{where}: top-level element at byte {pos} is not a matrix (type {mtype})")
        pos = nxt


def _subelements(buf: bytes, pos: int, end: int, order: str, where: str) -> list[tuple[int, int, int]]:
    """``(type, nbytes, data start)`` of the elements inside a matrix."""
    out = []
    while pos < end:
        mtype, nbytes, data, nxt = _tag(buf, pos, end, order, where)
        if mtype == _MI_COMPRESSED:
            raise DataError(f"{where}: compressed element inside a matrix at byte {pos}")
        out.append((mtype, nbytes, data))
        pos = nxt
    return out


def _matrix(buf: bytes, start: int, end: int, order: str, where: str, depth: int) -> None:
    """Check one matrix element: its class, dimensions and the parts that class needs."""
    if start == end:
        return  # an empty matrix element
    parts = _subelements(buf, start, end, order, where)
    at = f"{where}: matrix at byte {start}"
    if not parts or parts[0][0] != 6 or parts[0][1] != 8:
        raise DataError(f"{at} does not start with its array flags")
    word = struct.unpack(order + "I", buf[parts[0][2] : parts[0][2] + 4])[0]
    cls, complex_ = word & 0xFF, bool((word >> 8) & 0x08)
    if cls not in _CLASSES:
        raise DataError(f"{at} has an unknown class {cls}")
    if cls == _OPAQUE:  # opaque objects (MCOS): names, then nested matrices
        for mtype, nbytes, data in parts[1:]:
            if mtype == _MI_MATRIX:
                _matrix(buf, data, data + nbytes, order, where, depth + 1)
        return
    if len(parts) < 3 or parts[1][0] != 5 or parts[1][1] % 4 or parts[1][1] < 8 or parts[2][0] != 1:
        raise DataError(f"{at} has no valid dimensions and name")
    dims = struct.unpack(order + f"{parts[1][1] // 4}i", buf[parts[1][2] : parts[1][2] + parts[1][1]])
    count = 1
    for d in dims:
        if d < 0:
            raise DataError(f"{at} has a negative dimension {d}")
        count *= d
    if cls != _SPARSE and count > end - start:  # every stored element takes a byte at least
        raise DataError(f"{at} claims {count} elements in {end - start} bytes")
    rest = parts[3:]
    if cls in _NUMERIC or cls == _CHAR:
        allowed = _NUMERIC_TYPES | (_TEXT_TYPES if cls == _CHAR else set())
        if len(rest) != 1 + complex_ or any(t not in allowed for t, _, _ in rest):
            raise DataError(f"{at} (class {cls}) needs {1 + complex_} numeric data part(s)")
        return
    if cls == _SPARSE:
        if len(rest) != 3 + complex_ or any(t not in _NUMERIC_TYPES for t, _, _ in rest):
            raise DataError(f"{at} (sparse) needs row indices, column pointers and {1 + complex_} data part(s)")
        return
    if cls in (_STRUCT, _OBJECT):
        if cls == _OBJECT:
            if not rest or rest[0][0] != 1:
                raise DataError(f"{at} (object) has no class name")
            rest = rest[1:]
        if len(rest) < 2 or rest[0][0] != 5 or rest[0][1] != 4 or rest[1][0] != 1:
            raise DataError(f"{at} (struct) has no field names")
        width = struct.unpack(order + "i", buf[rest[0][2] : rest[0][2] + 4])[0]
        if width <= 0 or rest[1][1] % width:
            raise DataError(f"{at} (struct) has a bad field name length {width}")
        count *= rest[1][1] // width
        rest = rest[2:]
    if len(rest) != count or any(t != _MI_MATRIX for t, _, _ in rest):
        raise DataError(f"{at} (class {cls}) needs {count} nested matrices, has {len(rest)} elements")
    if depth >= _MAX_DEPTH:
        raise DataError(f"{where}: matrices nested deeper than {_MAX_DEPTH}")
    for _, nbytes, data in rest:
        _matrix(buf, data, data + nbytes, order, where, depth + 1)


def _inflate(blob: bytes, where: str, pos: int, budget: list[int]) -> bytes:
    d = zlib.decompressobj()
    try:
        out = d.decompress(blob, budget[0] + 1)
    except zlib.error as exc:
        raise DataError(f"{where}: the compressed element at byte {pos} does not decompress ({exc})") from None
    if d.unconsumed_tail or len(out) > budget[0]:
        raise DataError(
            f"{where}: the compressed element at byte {pos} inflates beyond {MAX_INFLATED_BYTES} bytes "
            "(the limit of all compressed elements of a file together)"
        )
    budget[0] -= len(out)
    return out
