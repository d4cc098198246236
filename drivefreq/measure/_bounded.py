"""Reading an input file with a size cap (private), for the FRF and UFF readers.

A regular file larger than the cap is refused before it is read; a pipe or
a device (``/dev/zero``) is read up to the cap and refused past it, so no
reader waits on an endless input or fills the memory with it.
"""

from __future__ import annotations

import stat
from pathlib import Path

from ..errors import DataError
from .._files import read_bytes

__all__: list[str] = []


def read_bounded(path: str | Path, *, what: str, max_bytes: int) -> tuple[str, bytes]:
    """``(name for messages, content)`` of a *what* file of at most *max_bytes* bytes.

    Raises
    ------
    DataError
        Missing or unreadable file (as :func:`drivefreq._files.read_bytes`),
        or more than *max_bytes* bytes; the message names the file and the cap.
    """
    p = Path(path)
    try:
        mode = p.stat()
    except OSError:
        return read_bytes(p, what=what)       # its message names a missing or unreadable file
    if stat.S_ISREG(mode.st_mode):
        if mode.st_size > max_bytes:
            raise DataError(_too_big(p, what, max_bytes, f"{mode.st_size} bytes"))
        return read_bytes(p, what=what)
    if stat.S_ISDIR(mode.st_mode):
        return read_bytes(p, what=what)
    try:
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise DataError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise DataError(_too_big(p, what, max_bytes, f"more than {max_bytes} bytes"))
    return str(p), data


def _too_big(p: Path, what: str, max_bytes: int, size: str) -> str:
    return f"{p}: {size}; {what} files may have at most {max_bytes} bytes ({max_bytes / 2**20:g} MiB)"
