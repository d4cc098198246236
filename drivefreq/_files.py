"""Files: reading inputs with errors that name the file; writing outputs safely (private).

Every file drivefreq writes (FRF CSV, recordings, HTML reports) goes through
:func:`write_atomic`: checked first (:func:`check_output_path`: not a
directory, its directory exists and is writable, not one of the command's
input files), then written to a temporary file in the target directory and
renamed over the target, so nothing the user had is lost to a half-written
or mistaken output.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from .errors import DataError, ParameterError

__all__: list[str] = []


def read_bytes(path: str | Path, *, what: str) -> tuple[str, bytes]:
    """``(name for messages, content)`` of a *what* file; a missing or unreadable file is a DataError."""
    with open_input(path, what=what) as fh:
        return str(path), fh.read()


@contextmanager
def open_input(path: str | Path, *, what: str) -> Iterator[BinaryIO]:
    """*path* opened for reading in binary; a missing or unreadable file (opening or reading it) is a DataError
    naming it as a *what* file."""
    where = str(Path(path))
    try:
        with open(path, "rb") as fh:
            yield fh
    except FileNotFoundError:
        raise DataError(f"{where}: no such {what} file") from None
    except IsADirectoryError:
        raise DataError(f"{where}: is a directory, not a {what} file") from None
    except OSError as exc:
        raise DataError(f"{where}: cannot read ({exc.strerror or exc})") from None


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Check that a file can be written to *path* (before spending time on it).

    Raises
    ------
    ParameterError
        If *path* is a directory, its directory is missing, it exists and is
        not writable, or it is one of the *inputs*.
    """
    out = Path(path)
    if out.is_dir():
        raise ParameterError(f"output {out} is a directory; give a file name, e.g. {out / 'report.html'}")
    for inp in inputs:
        if _same_file(out, Path(inp)):
            raise ParameterError(f"output {out} is an input file ({inp}); "
                                 "refusing to overwrite it, choose another --out")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"output {out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"output {out}: directory {parent} is not writable (permission denied)")
    if out.exists() and not os.access(out, os.W_OK):
        raise ParameterError(f"output {out} is not writable (permission denied)")
    return out


def write_atomic(path: str | Path, data: bytes, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *data* to *path* atomically (temporary file in the same directory, fsync, rename).

    A reader never sees half a file, and a failed write leaves an existing
    file as it was.

    Parameters
    ----------
    path : str or Path
        The file. An existing file is replaced; its directory must exist.
    data : bytes
        The content.
    inputs : iterable of paths
        Files that must not be overwritten (the command's inputs), compared
        with ``os.path.samefile`` so links and other spellings are caught.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    ParameterError
        From :func:`check_output_path`, or when the file cannot be created or
        written (the old file, if any, is then left as it was).
    """
    out = check_output_path(path, inputs=inputs)
    parent = out.parent if str(out.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{out.name}.", suffix=".tmp")
    except PermissionError:
        raise ParameterError(f"output {out}: directory {parent} is not writable (permission denied)") from None
    except OSError as exc:
        raise ParameterError(f"output {out}: cannot create a file in {parent} ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, out)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise ParameterError(f"output {out}: cannot write ({exc.strerror or exc})") from None
        raise
    return out


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
