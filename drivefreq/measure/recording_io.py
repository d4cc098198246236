"""Time-series recordings in files: CSV, NumPy ``.npz`` and MATLAB ``.mat``.

CSV
    Optional ``# key: value`` header lines (``format: drivefreq-recording 1``,
    ``fs_hz``, ``quantity.<channel>``, anything else is metadata), then a
    row of channel names, then one row of numbers per sample. An empty
    field or ``nan`` is a missing sample (a dropout: kept as NaN, reported,
    never filled). A ``t_s`` column gives the time stamps; they must be
    uniform: each within 1 % of a sample period of the grid
    ``t_0 + k/fs_hz`` with ``fs_hz = (n-1)/(t_last - t_0)``.
NPZ and MAT
    Every real numeric vector of the record length (the longest vectors;
    ``(n,)``, ``(n, 1)`` or ``(1, n)``) is a channel, except ``t_s``
    (time stamps, as in CSV). Numeric scalars and short texts become
    metadata (``file.<name>``); other variables are listed in
    ``metadata['ignored_variables']``. MAT files must be MATLAB v5/v6/v7
    (``save -v7``; v7.3 is HDF5 and not read); they are read with
    :func:`scipy.io.loadmat`.

UFF (``.uff``, ``.unv``)
    Universal File Format dataset 58/58b time records (function type 1),
    one channel each, read by :mod:`.uff_io` (docs/file-formats.md): the
    channel name is ID line 1 (else ``node<n><direction>``), the quantity
    comes from the record's data type, direction and entity name, and the
    sample rate from the abscissa increment (``abscissa`` in the list
    below). Values must be finite: UFF58 has no marker for a missing sample.

Sample rate, in this order: the ``fs_hz`` argument (``--fs-hz``); a
``# fs_hz:`` line or a scalar ``fs_hz``; a scalar ``fs`` (taken as Hz, the
MATLAB convention of the shared KU Leuven data); the ``t_s`` channel or the UFF
abscissa. When two of them are present they must agree within 0.1 %.

Channel names may not start with ``-``: a leading minus selects a channel
with its sign flipped (``-theta_my``).
"""

from __future__ import annotations

import io
import json
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as v
from .._files import parse_document, read_bytes, write_atomic
from ..errors import DataError, ParameterError
from . import _matcheck
from . import _textfile as tf
from ._matcheck import check_mat_v5
from ._uff_scan import UFF_SUFFIXES
from .recording import Recording

__all__ = ["read_recording", "write_recording", "RECORDING_FORMAT", "RECORDING_SUFFIXES"]

#: The format line our CSV writer puts first (optional when reading).
RECORDING_FORMAT = "# format: drivefreq-recording 1"
#: Largest recording file read (CSV, NPZ, MAT), bytes; UFF files have their own cap (:mod:`._uff_scan`). The
#: members of an NPZ archive and the compressed elements of a MAT file inflate to at most
#: :data:`~drivefreq.measure._matcheck.MAX_INFLATED_BYTES` together.
MAX_RECORDING_BYTES = 512 * 2**20
#: Most variables of an NPZ or MAT recording.
MAX_VARIABLES = 4096
#: The suffixes of the recording files read and written (lower case).
RECORDING_SUFFIXES = (".csv", ".npz", ".mat", *UFF_SUFFIXES)
_META_VAR = "drivefreq_metadata"
_MISSING = ("", "nan", "NaN", "NAN")


def read_recording(path: str | Path, *, fs_hz: float | None = None) -> Recording:
    """Read a recording from a ``.csv``, ``.npz``, ``.mat``, ``.uff`` or ``.unv`` file (module docstring).

    Parameters
    ----------
    path : str or Path
        The file; the suffix selects the format.
    fs_hz : float, optional
        Sample rate in Hz, when the file does not carry one (or to confirm it).

    Raises
    ------
    DataError
        Missing or unreadable file, an unknown suffix, a malformed file, no
        sample rate, or contradicting sample rates; the message names the
        file (and the line, for CSV) and the rule.
    """
    given = None if fs_hz is None else v.positive("fs_hz", fs_hz, unit="Hz")
    suffix = Path(path).suffix.lower()
    first_line = None
    if suffix in UFF_SUFFIXES:
        from .uff_io import uff_channels

        where, channels, head, fs_file, t_s, qty, meta = uff_channels(path)
        return _recording(channels, _sample_rate(given, head, fs_file, t_s, where, None), qty, meta, where)
    where, raw = read_bytes(path, what="recording", max_bytes=MAX_RECORDING_BYTES)
    if suffix == ".csv":
        channels, head, fs_file, qty, meta, first_line = _parse_csv(raw, where)
    elif suffix == ".npz":
        channels, head, fs_file, qty, meta = _vectors(_load_npz(raw, where), where)
    elif suffix == ".mat":
        channels, head, fs_file, qty, meta = _vectors(_load_mat(raw, where), where)
    else:
        raise DataError(
            f"{where}: recordings must end in .csv, .npz or .mat (or .uff, .unv: UFF58), not "
            f"{suffix or '(no suffix)'!r}"
        )
    fs = _sample_rate(given, head, fs_file, channels.pop("t_s", None), where, first_line)
    if not channels:
        raise DataError(f"{where}: no channels besides t_s")
    return _recording(channels, fs, qty, meta, where)


def _recording(channels: dict, fs: float, qty: dict, meta: dict, where: str) -> Recording:
    meta.setdefault("source", where)
    try:
        return Recording(channels=channels, fs_hz=fs, quantities=qty, metadata=meta, source=where)
    except ParameterError as exc:
        raise DataError(f"{where}: {exc}") from None


# ------------------------------------------------------------------- CSV
def _parse_csv(raw: bytes, where: str) -> tuple[dict, str, float | None, dict, dict, int]:
    lines = tf.decode(raw, where, hint="; give the file its own suffix (.npz or .mat) to read it as such")
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DataError(f"{where}: empty file; expected a row of channel names")
    meta: dict[str, str] = {}
    qty: dict[str, str] = {}
    fs_head: float | None = None
    i = 0
    while i < len(lines) and lines[i].lstrip().startswith("#"):
        key, value = tf.header(lines[i], i + 1, where)
        if key in meta or (key.startswith("quantity.") and key[9:] in qty) or (key == "fs_hz" and fs_head):
            raise DataError(f"{where} line {i + 1}: header {v.quote(key, 60)} appears twice")
        if key == "format":
            if value != "drivefreq-recording 1":
                raise DataError(
                    f"{where} line {i + 1}: format {value[:40]!r} is not supported; this reader "
                    "reads 'drivefreq-recording 1'"
                )
        elif key == "fs_hz":
            fs_head = tf.number(value, i + 1, where, "fs_hz")
            if fs_head <= 0:
                raise DataError(f"{where} line {i + 1}: fs_hz={v.quote(value, 40)} must be > 0 Hz")
        elif key.startswith("quantity."):
            try:
                Recording.check_quantity(value)
            except ParameterError as exc:
                raise DataError(f"{where} line {i + 1}: {exc}") from None
            qty[key[9:]] = value
        else:
            meta[key] = value
        i += 1
    if i >= len(lines) or not lines[i].strip():
        raise DataError(f"{where} line {i + 1}: expected a row of channel names")
    names = [c.strip() for c in lines[i].split(",")]
    for name in names:
        if not name or name.startswith("-") or tf.NUMBER.fullmatch(name):
            raise DataError(
                f"{where} line {i + 1}: channel name {v.quote(name, 60)} must be non-empty text, not a number, "
                "and not start with '-'"
            )
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise DataError(f"{where} line {i + 1}: channel name {v.quote(dup, 60)} appears twice")
    for name in qty:
        if name not in names:
            raise DataError(f"{where}: header 'quantity.{name}' names no channel of the file")
    cols: list[list[float]] = [[] for _ in names]
    nan = float("nan")
    for idx in range(i + 1, len(lines)):
        ln = idx + 1
        fields = lines[idx].split(",")
        if len(fields) != len(names):
            raise DataError(f"{where} line {ln}: {len(fields)} fields, expected {len(names)} (one per channel)")
        for j, text in enumerate(fields):
            s = text.strip()
            cols[j].append(nan if s in _MISSING else tf.number(s, ln, where, names[j]))
    if len(cols[0]) < 2:
        raise DataError(f"{where}: a recording needs at least 2 data rows, got {len(cols[0])}")
    channels = {name: np.array(c) for name, c in zip(names, cols)}
    for name in qty:
        if name == "t_s":
            raise DataError(f"{where}: t_s holds time stamps; it has no quantity")
    return channels, "fs_hz header", fs_head, qty, meta, i + 2


# ------------------------------------------------------------- NPZ / MAT
def _load_npz(raw: bytes, where: str) -> dict[str, Any]:
    import io
    import zipfile

    if not raw.startswith(b"PK"):
        raise DataError(f"{where}: not an .npz file (no zip signature)")
    try:
        # a member inflates to at most the size its entry states (zipfile stops there), so their sum bounds it all
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            members = archive.infolist()
        if len(members) > MAX_VARIABLES:
            raise DataError(f"{where}: {len(members)} variables; a recording may have at most {MAX_VARIABLES}")
        inflated = sum(m.file_size for m in members)
        cap = _matcheck.MAX_INFLATED_BYTES
        if inflated > cap:
            raise DataError(
                f"{where}: its variables inflate to {inflated} bytes; an .npz recording may hold at most "
                f"{cap} bytes ({cap / 2**20:g} MiB) uncompressed"
            )
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except DataError:
        raise
    except (Exception, zipfile.BadZipFile) as exc:  # noqa: BLE001 - zip and .npy layers raise many kinds
        raise DataError(f"{where}: not a readable .npz file ({type(exc).__name__}: {str(exc)[:80]})") from None


def _load_mat(raw: bytes, where: str) -> dict[str, Any]:
    import io

    head = raw[:128]
    if head[:10] == b"MATLAB 7.3":
        raise DataError(f"{where}: MATLAB v7.3 (HDF5) files are not supported; save with -v7")
    if not head.startswith(b"MATLAB 5.0 MAT-file") or len(raw) < 128:
        raise DataError(f"{where}: not a MATLAB v5/v6/v7 .mat file (header must start with 'MATLAB 5.0 MAT-file')")
    check_mat_v5(raw, where)  # scipy.io crashes (segfault) on some damaged tags
    from scipy.io import loadmat

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            data = loadmat(io.BytesIO(raw), squeeze_me=False, struct_as_record=True)
        except Exception as exc:  # noqa: BLE001 - scipy.io raises many kinds on a corrupt file; all mean "malformed"
            raise DataError(f"{where}: not a readable .mat file ({type(exc).__name__}: {str(exc)[:80]})") from None
    out = {k: val for k, val in data.items() if not k.startswith("__")}
    if len(out) > MAX_VARIABLES:
        raise DataError(f"{where}: {len(out)} variables; a recording may have at most {MAX_VARIABLES}")
    if caught:
        out["__read_warnings__"] = "; ".join(str(w.message)[:80] for w in caught)
    return out


def _vectors(data: dict[str, Any], where: str) -> tuple[dict, str, float | None, dict, dict]:
    meta: dict[str, str] = {}
    qty: dict[str, str] = {}
    if "__read_warnings__" in data:
        meta["read_warnings"] = data.pop("__read_warnings__")
    if _META_VAR in data:
        qty, stored = _metadata(data.pop(_META_VAR), where)
        meta.update(stored)
    vectors: dict[str, np.ndarray] = {}
    scalars: dict[str, float] = {}
    ignored: dict[str, str] = {}
    for name, value in data.items():
        arr = np.asarray(value) if isinstance(value, np.ndarray) else None
        if arr is not None and arr.dtype.kind in "biuf" and arr.size >= 1:
            if arr.size == 1:
                scalars[name] = float(arr.ravel()[0])
                continue
            if arr.ndim == 1 or (arr.ndim == 2 and 1 in arr.shape):
                with np.errstate(invalid="ignore"):  # a signalling NaN stays a NaN (a dropout), quietly
                    vectors[name] = arr.astype(float).ravel()
                continue
        if arr is not None and arr.dtype.kind == "U" and arr.size == 1 and len(str(arr.ravel()[0])) <= 200:
            meta[f"file.{name}"] = " ".join(str(arr.ravel()[0]).split()) or "''"
            continue
        ignored[name] = _why_not_a_channel(arr)
    if not vectors:
        raise DataError(f"{where}: no numeric vector (channel) in the file")
    length = max(a.size for a in vectors.values())
    channels = {}
    for name, arr in vectors.items():
        if arr.size == length:
            if name.startswith("-"):
                raise DataError(f"{where}: channel name {v.quote(name, 60)} must not start with '-'")
            channels[name] = arr
        else:
            ignored[name] = f"{arr.size} samples, the channels {length}"
    for name, value in scalars.items():
        if name not in ("fs_hz", "fs"):
            meta[f"file.{name}"] = repr(value)
    if ignored:
        meta["ignored_variables"] = ",".join(sorted(ignored))
        reasons = "; ".join(f"{name} ({ignored[name]})" for name in sorted(ignored))
        meta["ignored_variables.reasons"] = v.quote(reasons, 300)[1:-1]
    fs, how = None, ""
    for key in ("fs_hz", "fs"):
        if key in scalars:
            fs, how = scalars[key], f"variable {key}"
            if not (np.isfinite(fs) and fs > 0):
                raise DataError(f"{where}: variable {key}={fs!r} must be a sample rate > 0 Hz")
            break
    return channels, how, fs, qty, meta


def _why_not_a_channel(arr: np.ndarray | None) -> str:
    """Why a variable of an NPZ or MAT file is not a channel: a channel is a real numeric vector."""
    if arr is None:
        return "not an array"
    if arr.dtype.kind == "c":
        return "complex values"
    if arr.dtype.kind not in "biuf":
        return "text" if arr.dtype.kind in "US" else f"not numeric ({arr.dtype.kind!r} data)"
    if arr.size == 0:
        return "empty"
    return f"{arr.ndim}-D, shape {'×'.join(map(str, arr.shape))}, not a vector"


def _metadata(stored: Any, where: str) -> tuple[dict[str, str], dict[str, str]]:
    """``(quantities, metadata)`` of the JSON text variable :data:`_META_VAR` drivefreq writes."""
    at = f"{where}: variable {_META_VAR}"
    arr = np.asarray(stored)
    if arr.dtype.kind != "U" or arr.size != 1:
        raise DataError(f"{at} is not the JSON text drivefreq writes (a {arr.dtype.kind!r} array of shape {arr.shape})")
    doc = parse_document(str(arr.ravel()[0]).encode("utf-8", "surrogatepass"), at, kind="json")
    out = []
    for key in ("quantities", "metadata"):
        table = doc.get(key, {}) if isinstance(doc, dict) else None
        if not isinstance(table, dict) or not all(isinstance(val, (str, int, float)) for val in table.values()):
            raise DataError(f"{at} is not the JSON drivefreq writes: '{key}' must be a table of texts")
        out.append({str(k): str(val) for k, val in table.items()})
    return out[0], out[1]


def _sample_rate(
    given: float | None, how: str, from_file: float | None, t_s: np.ndarray | None, where: str, first_line: int | None
) -> float:
    sources: list[tuple[str, float]] = []
    if given is not None:
        sources.append(("fs_hz argument (--fs-hz)", given))
    if from_file is not None:
        sources.append((how, from_file))
    if t_s is not None:
        sources.append(("t_s column", _rate_from_times(t_s, where, first_line)))
    if not sources:
        raise DataError(f"{where}: no sample rate; add a t_s column, an fs_hz (or fs) value, or pass fs_hz (--fs-hz)")
    name0, fs0 = sources[0]
    for name, fs in sources[1:]:
        if abs(fs - fs0) > 1e-3 * fs0:
            raise DataError(
                f"{where}: the {name} gives fs_hz={fs:.9g} but the {name0} {fs0:.9g}; they must agree within 0.1 %"
            )
    return fs0


def _rate_from_times(t: np.ndarray, where: str, first_line: int | None) -> float:
    def at(k: int) -> str:
        return f"{where} line {first_line + k}" if first_line is not None else f"{where}: sample {k}"

    if not np.all(np.isfinite(t)):
        raise DataError(f"{at(int(np.flatnonzero(~np.isfinite(t))[0]))}: t_s has missing time stamps")
    span = float(t[-1]) - float(t[0])  # Python floats: an overflow is inf, not a warning
    if not span > 0:
        raise DataError(f"{where}: t_s must increase (first {float(t[0])!r}, last {float(t[-1])!r})")
    fs = (t.size - 1) / span
    if not 0 < fs < float("inf") or span == float("inf"):
        raise DataError(f"{where}: t_s spans {span!r} s for {t.size} samples, no sample rate in double precision")
    with np.errstate(over="ignore", invalid="ignore"):
        dev = np.abs(t - (t[0] + np.arange(t.size) / fs)) * fs
    off = ~(dev <= 0.01)
    if np.any(off):
        k = int(np.flatnonzero(off)[0])
        raise DataError(
            f"{at(k)}: t_s={float(t[k])!r} is {dev[k]:.3g} sample periods off the uniform grid of "
            f"{fs:.9g} Hz; t_s is not uniformly sampled (rule: within 1 % of a period)"
        )
    return float(fs)


# ---------------------------------------------------------------- writing
def write_recording(rec: Recording, path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *rec* as ``.csv``, ``.npz``, ``.mat``, ``.uff`` or ``.unv`` (by suffix) for :func:`read_recording`.

    CSV gets a ``t_s`` column and header lines; NPZ and MAT get ``fs_hz``
    and a JSON text ``drivefreq_metadata`` with quantities and metadata.
    Values are written at full precision (``repr``). UFF gets one ASCII
    dataset 58 time record per channel (:func:`~drivefreq.measure.uff_io.format_uff_recording`:
    12 significant digits, the sample interval to 6, no metadata; binary
    58b from there).

    The file is written atomically (temporary file + rename) and never over
    one of *inputs*.

    Raises
    ------
    ParameterError
        Unknown suffix; a channel named ``t_s``, ``fs_hz``, ``fs`` or
        ``drivefreq_metadata``; for MAT a name that is not a MATLAB
        identifier; metadata that cannot be a header line; a bad output path
        (a directory, a missing or unwritable directory, one of *inputs*).
    """
    if not isinstance(rec, Recording):
        raise ParameterError(f"write_recording needs a Recording, got {type(rec).__name__}")
    p = Path(path)
    suffix = p.suffix.lower()
    for name in rec.names:
        if name in ("t_s", "fs_hz", "fs", _META_VAR):
            raise ParameterError(f"channel name {name!r} is reserved in recording files; rename the channel")
    meta = {k: val for k, val in rec.metadata.items() if k != "source"}
    if suffix == ".csv":
        lines = [RECORDING_FORMAT, f"# fs_hz: {rec.fs_hz!r}"]
        lines += [f"# quantity.{n}: {q}" for n, q in rec.quantities.items()]
        for key, value in meta.items():
            if key == "format" or key == "fs_hz" or key.startswith("quantity."):
                raise ParameterError(f"metadata key {key!r} is reserved in recording CSV files")
            key, value = tf.check_meta(key, value)
            lines.append(f"# {key}: {value}")
        lines.append(",".join(("t_s",) + rec.names))
        table = np.column_stack([rec.t_s] + [rec.channels[n] for n in rec.names]).tolist()
        lines.extend(",".join(map(repr, row)) for row in table)
        return write_atomic(p, ("\n".join(lines) + "\n").encode("utf-8"), inputs=inputs)
    doc = json.dumps({"quantities": dict(rec.quantities), "metadata": meta})
    if suffix == ".npz":
        buf = io.BytesIO()
        # numpy's stub takes any **dict of arrays as possibly naming its bool allow_pickle
        np.savez(buf, fs_hz=np.float64(rec.fs_hz), **{_META_VAR: np.array(doc)}, **dict(rec.channels))  # type: ignore[arg-type]
        return write_atomic(p, buf.getvalue(), inputs=inputs)
    if suffix == ".mat":
        import re

        from scipy.io import savemat

        for name in rec.names:
            if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", name):
                raise ParameterError(
                    f"channel name {name!r} is not a MATLAB variable name (letter, then letters, "
                    "digits, '_'; at most 63)"
                )
        buf = io.BytesIO()
        savemat(
            buf,
            {
                "fs_hz": float(rec.fs_hz),
                _META_VAR: doc,
                **{n: np.asarray(a).reshape(-1, 1) for n, a in rec.channels.items()},
            },
        )
        return write_atomic(p, buf.getvalue(), inputs=inputs)
    if suffix in UFF_SUFFIXES:
        from .uff_io import format_uff_recording

        return write_atomic(p, format_uff_recording(rec), inputs=inputs)
    raise ParameterError(
        f"recordings are written as .csv, .npz or .mat (or .uff, .unv: UFF58), not {suffix or '(no suffix)'!r}"
    )
