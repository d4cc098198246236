"""Files: the input and output policy of every command (private; docs/limits.md).

Inputs
    :func:`read_bytes` reads a file with a size cap (each reader states its
    own, a documented constant): a regular file larger than the cap is
    refused before it is read; a pipe or a device (``/dev/zero``) is read up
    to the cap and refused past it; a socket is refused. :func:`parse_document`
    reads the JSON and TOML documents (axes files, the metadata of an
    ``.npz`` recording) within a nesting depth and an integer range, a UTF-8
    byte-order mark allowed. Every message names the file and the rule.
Outputs
    :func:`check_outputs` checks all the outputs of a command before any
    work: each is a new path or an existing regular file (never a directory,
    a device, a FIFO or a socket, nor a name ending in ``/``), its directory
    exists and is writable, its suffix is one its writer writes, it is not
    one of the command's inputs and no two outputs are one file.
    :func:`write_atomic` checks again and writes a temporary file in the
    target's directory that is renamed over the target, so nothing the user
    had is lost to a half-written or mistaken output; the temporary file is
    removed whatever interrupts the write (an error, Ctrl-C, or the
    command line's SIGTERM/SIGHUP handler).
"""

from __future__ import annotations

import json
import os
import secrets
import stat
import tomllib
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

from ._validate import quote
from .errors import DataError, ParameterError

__all__: list[str] = []

#: Deepest nesting of arrays and tables read from a JSON or TOML document.
MAX_NESTING = 16
#: Largest magnitude of an integer read from a JSON or TOML document (TOML's 64-bit range).
MAX_INTEGER = 2**63 - 1

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


# ------------------------------------------------------------------ inputs
def read_bytes(path: str | Path, *, what: str, max_bytes: int) -> tuple[str, bytes]:
    """``(name for messages, content)`` of a *what* file of at most *max_bytes* bytes (module docstring).

    Raises
    ------
    DataError
        A missing, unreadable or too large file, a directory or a socket;
        the message names the file (and the cap).
    """
    p = Path(path)
    where = str(p)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise DataError(f"{where}: no such {what} file") from None
    except OSError as exc:
        raise DataError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(mode):
        raise DataError(f"{where}: is a directory, not a {what} file")
    if stat.S_ISSOCK(mode):
        raise DataError(f"{where}: cannot read (a socket, not a {what} file)")
    if stat.S_ISREG(mode) and p.stat().st_size > max_bytes:
        raise DataError(_too_big(where, what, max_bytes, f"{p.stat().st_size} bytes"))
    try:
        # a FIFO is opened without waiting for a writer (no writer: an empty file), then read as a stream
        fd = os.open(p, os.O_RDONLY | (os.O_NONBLOCK if stat.S_ISFIFO(mode) else 0))
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise DataError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise DataError(_too_big(where, what, max_bytes, f"more than {max_bytes} bytes"))
    return where, data


def _too_big(where: str, what: str, max_bytes: int, size: str) -> str:
    return f"{where}: {size}; {what} files may have at most {max_bytes} bytes ({max_bytes / 2**20:g} MiB)"


@contextmanager
def open_input(path: str | Path, *, what: str) -> Iterator[BinaryIO]:
    """*path* opened for reading in binary, for readers that stream (the fleet's manifest and hashes).

    A missing or unreadable file, a directory, a device, a FIFO or a socket
    is a DataError naming it as a *what* file (a stream from a device would
    never end).
    """
    p = Path(path)
    where = str(p)
    try:
        mode = p.stat().st_mode
        if not stat.S_ISREG(mode):
            raise DataError(f"{where}: is {_kind(mode)}, not a {what} file")
        with open(p, "rb") as fh:
            yield fh
    except FileNotFoundError:
        raise DataError(f"{where}: no such {what} file") from None
    except OSError as exc:
        raise DataError(f"{where}: cannot read ({exc.strerror or exc})") from None


def parse_document(raw: bytes, where: str, *, kind: str) -> Any:
    """The ``"json"`` or ``"toml"`` document in *raw* (UTF-8, a byte-order mark allowed), checked.

    Raises
    ------
    DataError
        Not UTF-8, invalid JSON/TOML (with line and column), nested deeper
        than :data:`MAX_NESTING`, or an integer beyond :data:`MAX_INTEGER`.
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(f"{where}: not UTF-8 text (byte {exc.start}); save the file as UTF-8") from None
    text = text.removeprefix("\ufeff")
    try:
        if kind == "json":
            doc = json.loads(text)
        else:
            doc = tomllib.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"{where} line {exc.lineno}: invalid JSON: {exc.msg} (column {exc.colno})") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f"{where}: invalid TOML: {quote(str(exc), 120)}") from None
    except RecursionError:
        raise DataError(f"{where}: nested deeper than {MAX_NESTING} levels of arrays and tables") from None
    except ValueError as exc:  # an integer of more digits than Python converts
        raise DataError(f"{where}: invalid {kind.upper()}: {quote(str(exc), 80)}") from None
    _check_tree(doc, where)
    return doc


def _check_tree(doc: Any, where: str) -> None:
    """Nesting depth and integer range of a parsed document, walked without recursion."""
    stack: list[tuple[Any, int, str]] = [(doc, 0, "")]
    while stack:
        node, depth, key = stack.pop()
        if isinstance(node, (dict, list)):
            if depth >= MAX_NESTING:
                raise DataError(
                    f"{where}: {key or 'the document'} is nested deeper than {MAX_NESTING} levels of arrays and tables"
                )
            if isinstance(node, dict):
                stack.extend((val, depth + 1, f"{key}.{k}" if key else str(k)) for k, val in node.items())
            else:
                stack.extend((val, depth + 1, f"{key}[{i}]") for i, val in enumerate(node))
        elif isinstance(node, int) and not isinstance(node, bool) and abs(node) > MAX_INTEGER:
            raise DataError(
                f"{where}: {quote(key, 60)[1:-1] or 'a value'} is an integer beyond ±(2**63 - 1); give a "
                "number in its physical range"
            )


# ----------------------------------------------------------------- outputs
def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(
    path: str | Path,
    *,
    inputs: Iterable[str | Path] = (),
    parameter: str = "path",
    suffixes: Iterable[str] | None = None,
) -> Path:
    """Check that a file can be written to *path* (module docstring), before spending time on it.

    Parameters
    ----------
    path : str or Path
        The output. A ``str`` ending in a path separator names a directory.
    inputs : iterable of paths
        The command's inputs, compared with ``os.path.samefile`` (links and
        other spellings are caught).
    parameter : str
        The option or argument *path* was given as (named in messages).
    suffixes : iterable of str, optional
        The suffixes the writer writes (lower case, with the dot).

    Raises
    ------
    ParameterError
        A name ending in a separator, a directory, a device, FIFO or socket,
        a missing or unwritable directory, an unwritable file, a suffix the
        writer does not write, or one of the *inputs*.
    """
    text = os.fspath(path)
    label = f"output {parameter}={quote(text, 80)!s}"
    if isinstance(text, str) and text.endswith(("/", os.sep)):
        raise ParameterError(
            f"{label} ends with {text[-1]!r}, so it names a directory; give a file name", parameter=parameter
        )
    out = Path(text)
    if out.is_dir():
        raise ParameterError(
            f"{label} is a directory; give a file name, e.g. {out / 'report.html'}", parameter=parameter
        )
    for inp in inputs:
        if _same_file(out, Path(inp)):
            raise ParameterError(
                f"{label} is an input file ({quote(os.fspath(inp), 80)}); refusing to overwrite "
                f"it, choose another {parameter}",
                parameter=parameter,
            )
    try:
        mode = out.stat().st_mode
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        raise ParameterError(
            f"{label} is {_kind(mode)}; drivefreq writes regular files only (the atomic rename "
            "would replace the node), choose a file name",
            parameter=parameter,
        )
    if suffixes is not None:
        allowed = tuple(suffixes)
        if out.suffix.lower() not in allowed:
            raise ParameterError(
                f"{label} must end in {', '.join(allowed)}, not {out.suffix or '(no suffix)'!r}", parameter=parameter
            )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"{label}: directory {parent} does not exist", parameter=parameter)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"{label}: directory {parent} is not writable (permission denied)", parameter=parameter)
    if mode is not None and not os.access(out, os.W_OK):
        raise ParameterError(f"{label} is not writable (permission denied)", parameter=parameter)
    return out


def check_outputs(
    outputs: Mapping[str, str | Path | None],
    *,
    inputs: Iterable[str | Path | None] = (),
    suffixes: Mapping[str, Iterable[str]] | None = None,
) -> dict[str, Path]:
    """Check every output of a command at once, before any work (:func:`check_output_path` each).

    Parameters
    ----------
    outputs : mapping of parameter name to path or None
        The command's outputs by the option they were given as; None: not asked for.
    inputs : iterable of paths or None
        The command's inputs (data files, an axes file); None entries are skipped.
    suffixes : mapping of parameter name to suffixes, optional
        The suffixes the writer of that output writes.

    Returns
    -------
    dict of str to Path
        The outputs asked for.

    Raises
    ------
    ParameterError
        An output that :func:`check_output_path` refuses, or two outputs that
        are one file.
    """
    ins = [p for p in inputs if p is not None]
    checked: dict[str, Path] = {}
    given: dict[str, str | Path] = {}
    for name, path in outputs.items():
        if path is None:
            continue
        given[name] = path
        out = check_output_path(path, inputs=ins, parameter=name, suffixes=(suffixes or {}).get(name))
        for other, seen in checked.items():
            if Path(os.path.abspath(out)) == Path(os.path.abspath(seen)) or _same_file(out, seen):
                raise ParameterError(
                    f"{name}={quote(os.fspath(path), 80)} is the same file as "
                    f"{other}={quote(os.fspath(given[other]), 80)}; give two file names",
                    parameter=name,
                )
        checked[name] = out
    return checked


def write_atomic(
    path: str | Path,
    data: bytes,
    *,
    inputs: Iterable[str | Path] = (),
    parameter: str = "path",
    suffixes: Iterable[str] | None = None,
) -> Path:
    """Write *data* to *path* atomically (temporary file in the same directory, fsync, rename).

    A reader never sees half a file, and a failed or interrupted write
    leaves an existing file as it was and no temporary file behind.

    Parameters
    ----------
    path : str or Path
        The file. An existing regular file is replaced; its directory must exist.
    data : bytes
        The content.
    inputs, parameter, suffixes
        As for :func:`check_output_path`.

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
    out = check_output_path(path, inputs=inputs, parameter=parameter, suffixes=suffixes)
    parent = out.parent if str(out.parent) else Path(".")
    tmp: Path | None = None
    try:
        for _ in range(100):
            # the name is known before the file exists, so an interrupt at any point can remove it
            tmp = parent / f".{out.name}.{secrets.token_hex(4)}.tmp"
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
                break
            except FileExistsError:
                continue
        else:
            raise FileExistsError(f"no free temporary name in {parent}")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, out)
        tmp = None
    except PermissionError:
        raise ParameterError(
            f"output {parameter}={quote(str(out), 80)}: directory {parent} is not writable (permission denied)",
            parameter=parameter,
        ) from None
    except OSError as exc:
        what = "cannot create a file in " + str(parent) if tmp is None or not tmp.exists() else "cannot write"
        raise ParameterError(
            f"output {parameter}={quote(str(out), 80)}: {what} ({exc.strerror or exc})", parameter=parameter
        ) from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return out
