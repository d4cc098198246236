"""Where a fleet run keeps its results: one file per item, keyed by the item's content, written atomically.

The key of an item (:func:`item_key`) is the SHA-256 of what its analysis
depends on: the bytes of its files (and of its user axes file), its settings
(kind, axis, channels, frf options) and the drivefreq version. The ids of the
line — robot, date, the file's name — are not part of it: they label the
result in the table, they do not change it. So a rerun of a manifest finds the
items already analysed (same key, result on disk) and skips them, a file
that changed is analysed again, and a new drivefreq version analyses
everything again.

Layout of a store under its folder ``DIR``::

    DIR/items/ab/ab12….json     one result per key (status, error text, fitted physics)
    DIR/frf/ab/ab12…-0.csv      the FRF estimated from each recording of the item
    DIR/log/attempts.log        one line per analysis started and ended (key, process, time)

Every result and FRF file is written atomically (:func:`drivefreq._files.write_atomic`:
temporary file, fsync, rename), so a result on disk is whole, and an item
whose worker died before it was written has no result and is analysed again.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .._files import open_input, write_atomic
from ..errors import DataError, ParameterError
from .manifest import FleetItem

__all__ = ["ResultStore", "item_key", "file_digest", "KEY_VERSION"]

#: Changes when the meaning of a stored result changes (a rerun then analyses everything again).
KEY_VERSION = "drivefreq-fleet-1"


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (streamed).

    Raises
    ------
    DataError
        If the file is missing, a directory or unreadable (the message names it).
    """
    digest = hashlib.sha256()
    with open_input(path, what="input") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def item_key(item: FleetItem, *, version: str) -> tuple[str, str]:
    """``(key, problem)``: the item's content key, and why it cannot be analysed ('' if it can).

    A line with an error, or a file that cannot be read, still has a key
    (from what could be read and the problem), so that its error row is
    stored and kept like any result; a file that appears or changes gives
    another key and is analysed.
    """
    parts: dict[str, Any] = {"format": KEY_VERSION, "version": version, "settings": item.settings()}
    problem = item.error
    if not problem:
        files = list(item.files) + ([item.axes_file] if item.axes_file is not None else [])
        digests = []
        for path in files:
            try:
                digests.append(file_digest(path))
            except DataError as exc:
                problem = f"{item.where}: {exc}"
                digests.append(f"unreadable {path}")
        parts["files"] = digests
    else:
        parts["line"] = [item.robot, item.axis, item.date, item.file_text, problem]
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest(), problem


def _plain(value: Any) -> Any:
    """Non-finite floats as None, so that the JSON is strict."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


class ResultStore:
    """The results of a fleet run under a folder (module docstring for the layout).

    Parameters
    ----------
    root : str or Path
        The folder; created (with ``items/``, ``frf/`` and ``log/``) if missing,
        its parent must exist.

    Raises
    ------
    ParameterError
        If *root* is a file, its parent is missing, or it cannot be created.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise ParameterError(f"out={str(root)!r} is a file; give a folder for the fleet's results", parameter="out")
        parent = self.root.parent if str(self.root.parent) else Path(".")
        if not parent.is_dir():
            raise ParameterError(f"out={str(root)!r}: folder {parent} does not exist", parameter="out")
        try:
            for sub in ("items", "frf", "log"):
                (self.root / sub).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(
                f"out={str(root)!r}: cannot create the folder ({exc.strerror or exc})", parameter="out"
            ) from None

    def path(self, key: str) -> Path:
        """The result file of *key*."""
        return self.root / "items" / key[:2] / f"{key}.json"

    def frf_path(self, key: str, index: int) -> Path:
        """The FRF file of the *index*-th recording of the item *key*."""
        folder = self.root / "frf" / key[:2]
        folder.mkdir(exist_ok=True)
        return folder / f"{key}-{index}.csv"

    def has(self, key: str) -> bool:
        return self.path(key).is_file()

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored result of *key*, or None if there is none.

        Raises
        ------
        DataError
            If the stored file is not a result (edited or damaged by hand).
        """
        p = self.path(key)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            result = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DataError(
                f"{p} line {exc.lineno}: not a fleet result ({exc.msg}); delete it to analyse the item again"
            ) from None
        if not isinstance(result, dict) or result.get("key") != key:
            raise DataError(f"{p}: not the fleet result of item {key}; delete it to analyse the item again")
        return result

    def put(self, key: str, result: Mapping[str, Any]) -> Path:
        """Write the result of *key* atomically (whole or not at all); returns its path."""
        p = self.path(key)
        p.parent.mkdir(exist_ok=True)
        text = json.dumps(_plain({**result, "key": key}), allow_nan=False, ensure_ascii=False, indent=1)
        return write_atomic(p, text.encode("utf-8"))

    def keys(self) -> Iterable[str]:
        """The keys with a stored result (in no particular order)."""
        for p in (self.root / "items").glob("*/*.json"):
            yield p.stem

    def log(self, event: str, key: str, **fields: Any) -> None:
        """Append one line to ``log/attempts.log`` (one ``write`` in append mode: lines of concurrent processes
        on a local file system never interleave)."""
        extra = "".join(f" {k}={v}" for k, v in fields.items())
        line = f"{time.time():.3f} {event} {key} pid={os.getpid()}{extra}\n"
        with open(self.root / "log" / "attempts.log", "a", encoding="utf-8") as fh:
            fh.write(line)
