"""Reading input files with errors that name the file (private)."""

from __future__ import annotations

from pathlib import Path

from .errors import DataError

__all__: list[str] = []


def read_bytes(path: str | Path, *, what: str) -> tuple[str, bytes]:
    """``(name for messages, content)`` of a *what* file; a missing or unreadable file is a DataError."""
    p = Path(path)
    where = str(p)
    try:
        return where, p.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{where}: no such {what} file") from None
    except IsADirectoryError:
        raise DataError(f"{where}: is a directory, not a {what} file") from None
    except OSError as exc:
        raise DataError(f"{where}: cannot read ({exc.strerror or exc})") from None
