"""Universal File Format dataset 58 (ASCII) and 58b (binary): FRFs and time records, via pyuff.

Reading
    :func:`read_uff_frf` reads one FRF (function type 4, complex, abscissa
    in Hz) with its coherence (function type 6) and the standard uncertainty
    drivefreq writes (function type 0 marked ``std:``) when they are given
    for the same response and reference. Time records (function type 1,
    real, abscissa in s) are read as a :class:`Recording` by
    :func:`~drivefreq.measure.read_recording`. The quantities come from the
    records' data types, directions and entity names (``_uff_codes``);
    ``input_quantity=``/``output_quantity=`` supply what a file leaves open.
Writing
    :func:`write_uff_frf` and :func:`write_uff_recording` (or
    ``write_frf``/``write_recording`` with a ``.uff``/``.unv`` suffix) write
    through pyuff, ASCII by default, binary 58b with ``binary=True``.
Precision
    ASCII: abscissa values E13.5 (6 significant digits, so frequencies and
    the sample interval to 5e-6 relative), ordinates E20.11 (12 significant
    digits). Binary 58b: float64 ordinates and (uneven abscissa: FRFs)
    frequencies; the sample interval of time records is an ASCII header
    field in both (6 digits).
Metadata
    An FRF record keeps ``n_averages`` and the measurement chain
    (:data:`KEPT_METADATA`, the FRF CSV header keys of
    :class:`~drivefreq.MeasurementChain`) as ``key: value`` pairs in ID
    lines 3–5, continued in the ID lines 3–5 of its companion records
    (coherence, std, std_distortion) where three lines do not hold them;
    every time record the recording's metadata that
    :func:`frf_from_recording` carries into an FRF
    (:data:`KEPT_RECORDING_METADATA`) and its own channel's sensor chain;
    other metadata (provenance) is not written.

Every problem in a file is one :class:`~drivefreq.errors.DataError`
naming the file, the record (counted from 1) and, where there is one, the
line. docs/file-formats.md has the full table of codes.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .. import quantities
from .._files import write_atomic
from ..errors import DataError, ParameterError
from ..frf import FRF
from . import _textfile as tf
from ._frftable import header_chain
from ._uff_codes import (
    KEPT_METADATA,
    KEPT_RECORDING_METADATA,
    MARK,
    channel_quantity,
    check_label,
    codes,
    drivefreq_keys,
    id_parts,
    label_of,
    node,
    pack_pairs,
    read_pairs,
    reference_quantity,
    response_quantity,
    spread_lines,
)
from ._uff_scan import (
    UFF_SUFFIXES,
    Record,
    check_abscissa,
    check_units,
    end_of,
    inventory,
    read_records,
    uff_bytes,
    values,
)
from .recording import Recording

__all__ = [
    "read_uff_frf",
    "write_uff_frf",
    "write_uff_recording",
    "format_uff_frf",
    "format_uff_recording",
    "UFF_SUFFIXES",
    "KEPT_METADATA",
    "KEPT_RECORDING_METADATA",
]

_AXES = {1: "X", 2: "Y", 3: "Z", 4: "RX", 5: "RY", 6: "RZ"}


# ------------------------------------------------------------------ reading
def read_uff_frf(
    path: str | Path,
    *,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    record: int | None = None,
) -> FRF:
    """Read one FRF from a universal file (dataset 58/58b, function type 4).

    Parameters
    ----------
    path : str or Path
        A universal file, whatever its suffix.
    input_quantity, output_quantity : str, optional
        What the codes leave open (an entity name that is no drivefreq
        location, data type 0), checked against what they do say.
    record : int, optional
        The FRF's record (counted from 1) in a file of several FRFs.

    Raises
    ------
    DataError
        A malformed file, no FRF, several FRFs and no *record*, codes that
        are no drivefreq quantity, non-SI units, non-finite values; the
        message names the file and the record.
    ParameterError
        *record* is not the number of an FRF record of the file.
    """
    where, records = read_records(path)
    check_units(records, where)
    fns = [r for r in records if r.dataset == 58]
    frfs = [r for r in fns if r.fields["func_type"] == 4]
    if not frfs:
        raise DataError(f"{where}: no FRF (dataset 58 with function type 4); {inventory(records)}")
    if record is None:
        if len(frfs) > 1:
            listed = ", ".join(str(r.number) for r in frfs[:12]) + (", …" if len(frfs) > 12 else "")
            raise DataError(
                f"{where}: {len(frfs)} FRFs (records {listed}); say which one to read (record=N)", parameter="record"
            )
        rec = frfs[0]
    else:
        chosen = [r for r in frfs if r.number == record]
        if isinstance(record, bool) or not chosen:
            raise ParameterError(
                f"record={record!r}: {where} has no FRF there; its FRF records are "
                f"{', '.join(str(r.number) for r in frfs[:12])}",
                parameter="record",
            )
        rec = chosen[0]
    at = rec.at(where)
    d = rec.fields
    f, h = values(rec, at, complex_data=True)
    check_abscissa(d, at, "frequency")
    rsp, ref = end_of(d, "rsp", "ordinate"), end_of(d, "ref", "orddenom")
    out_q = response_quantity(rsp, output_quantity, at)
    in_q = reference_quantity(ref, input_quantity, at)
    check_label(rsp, out_q, at, "response", ratio_of=quantities.frf_unit(out_q, in_q))
    check_label(ref, in_q, at, "reference")
    parts = id_parts(d, at)
    companions = {}
    for what, func_type, bounds in (
        ("coherence", 6, (0.0, 1.0)),
        ("std", 0, (0.0, np.inf)),
        ("std_distortion", 0, (0.0, np.inf)),
    ):
        found = _companion(fns, rec, f, where, func_type=func_type, what=what, bounds=bounds)
        companions[what] = None if found is None else found[1]
        parts += [] if found is None else id_parts(found[0].fields, found[0].at(where))
    kept = read_pairs(parts)
    meta = {
        "source": where,
        "uff.record": str(rec.number),
        "uff.response": f"{rsp.entity or 'NONE'} node {d['rsp_node']} direction {rsp.direction:+d}",
        "uff.reference": f"{ref.entity or 'NONE'} node {d['ref_node']} direction {ref.direction:+d}",
    }
    if label_of(d.get("id1", "")):
        meta["uff.id1"] = d["id1"].strip()
    n_avg = int(kept.pop("n_averages")) if "n_averages" in kept else None
    chain, rest = header_chain({k: (val, 0) for k, val in kept.items()}, at)
    meta.update(rest)
    try:
        return FRF(
            f_hz=f,
            h=h,
            input=in_q,
            output=out_q,
            coherence=companions["coherence"],
            std=companions["std"],
            std_distortion=companions["std_distortion"],
            n_averages=n_avg,
            metadata=meta,
            chain=chain,
        )
    except ParameterError as exc:
        raise DataError(f"{at}: {exc}") from None


def _dof(d: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(d.get(k) for k in ("rsp_ent_name", "rsp_node", "rsp_dir", "ref_ent_name", "ref_node", "ref_dir"))


def _companion(
    fns: list[Record], rec: Record, f: np.ndarray, where: str, *, func_type: int, what: str, bounds: tuple[float, float]
) -> tuple[Record, np.ndarray] | None:
    """The coherence, std or std_distortion record of the same response and reference and its values, if any."""

    def marked(r: Record) -> bool:
        return func_type != 0 or (
            r.fields.get("id2", "").strip() == MARK and r.fields.get("id1", "").startswith(f"{what}:")
        )

    found = [r for r in fns if r.fields["func_type"] == func_type and _dof(r.fields) == _dof(rec.fields) and marked(r)]
    if not found:
        return None
    if len(found) > 1:
        raise DataError(
            f"{where}: records {found[0].number} and {found[1].number} are both the {what} of the FRF in "
            f"record {rec.number} (same response and reference); keep one"
        )
    other = found[0]
    at = other.at(where)
    x, y = values(other, at, complex_data=False)
    if x.shape != f.shape:
        raise DataError(
            f"{at}: the {what} of the FRF in record {rec.number} has {x.size} values, the FRF {f.size}; "
            "it must have the FRF's frequencies"
        )
    if not np.array_equal(x, f):
        i = int(np.flatnonzero(x != f)[0])
        raise DataError(
            f"{at}: value {i + 1} of the {what} of the FRF in record {rec.number} is at {x[i]:g} Hz, the "
            f"FRF's at {f[i]:g} Hz; it must have the FRF's frequencies"
        )
    out = (y < bounds[0]) | (y > bounds[1])
    if out.any():
        i = int(np.flatnonzero(out)[0])
        rule = "lie in [0, 1]" if what == "coherence" else "be >= 0"
        raise DataError(f"{at}: {what} value {i + 1} = {float(y[i])!r} (at {x[i]:g} Hz) must {rule}")
    return other, y


def uff_channels(
    path: str | Path,
) -> tuple[str, dict[str, np.ndarray], str, float | None, np.ndarray | None, dict[str, str], dict[str, str]]:
    """The time records of a universal file, for :func:`~drivefreq.measure.read_recording`.

    Returns ``(where, channels, how, fs_hz, t_s, quantities, metadata)``: the
    sample rate of evenly spaced records (``1/increment``) or, for unevenly
    spaced ones, their time stamps (the reader's rule decides their rate).
    """
    where, records = read_records(path)
    check_units(records, where)
    times = [r for r in records if r.dataset == 58 and r.fields["func_type"] == 1]
    if not times:
        raise DataError(f"{where}: no time record (dataset 58 with function type 1); {inventory(records)}")
    channels: dict[str, np.ndarray] = {}
    qty: dict[str, str] = {}
    meta: dict[str, str] = {"uff.records": ",".join(str(r.number) for r in times)}
    first: tuple[Record, np.ndarray, bool] | None = None
    for rec, name in zip(times, _channel_names(times, where)):
        at = rec.at(where)
        t, y = values(rec, at, complex_data=False)
        check_abscissa(rec.fields, at, "time")
        even = rec.fields["abscissa_spacing"] == 1
        if even and not (np.isfinite(rec.fields["abscissa_inc"]) and rec.fields["abscissa_inc"] > 0):
            raise DataError(
                f"{at}: abscissa increment {float(rec.fields['abscissa_inc'])!r} s (record 7 field 5) must be > 0"
            )
        if first is None:
            first = (rec, t, even)
        elif not _same_sampling(first, rec, t, even):
            r0, t0, _ = first
            raise DataError(
                f"{at}: {t.size} samples from t = {t[0]:g} s to {t[-1]:g} s, record {r0.number} has "
                f"{t0.size} from {t0[0]:g} s to {t0[-1]:g} s; all time records of a recording must share "
                "their sampling"
            )
        end = end_of(rec.fields, "rsp", "ordinate")
        q = channel_quantity(end, at)
        if q is not None:
            check_label(end, q, at, "channel")
            qty[name] = q
        elif label_of(end.label):
            meta[f"uff.unit.{name}"] = end.label.strip()
        for key, value in drivefreq_keys(rec.fields, at).items():
            if key == "sensor_chain":  # the record's own channel's
                meta[f"sensor_chain.{name}"] = value
            elif meta.setdefault(key, value) != value:
                raise DataError(
                    f"{at}: ID lines give {key}={value[:40]!r}, an earlier record {meta[key][:40]!r}; "
                    "the records of one recording must agree"
                )
        channels[name] = y
    assert first is not None, "times is not empty (checked above)"
    rec0, t0, even0 = first
    if even0:
        return (
            where,
            channels,
            f"abscissa increment of record {rec0.number}",
            1.0 / rec0.fields["abscissa_inc"],
            None,
            qty,
            meta,
        )
    return where, channels, "", None, t0, qty, meta


def _same_sampling(first: tuple[Record, np.ndarray, bool], rec: Record, t: np.ndarray, even: bool) -> bool:
    """Records of one recording: the same count, times within 1 % of a period (increments within 1e-9)."""
    rec0, t0, even0 = first
    if t.size != t0.size:
        return False
    inc0 = rec0.fields["abscissa_inc"]
    if even and even0 and abs(rec.fields["abscissa_inc"] - inc0) > 1e-9 * inc0:
        return False
    period = inc0 if even0 else (t0[-1] - t0[0]) / max(t0.size - 1, 1)
    return bool(np.all(np.abs(t - t0) <= 0.01 * abs(period)))


def _channel_names(times: list[Record], where: str) -> list[str]:
    """ID line 1 when every record has a distinct usable one, else ``node<n><direction>``."""
    ids = [str(r.fields.get("id1", "")).strip() for r in times]
    if len(set(ids)) == len(ids) and all(_usable(n) for n in ids):
        return ids
    names = []
    for r in times:
        direction = r.fields["rsp_dir"]
        sign = "+" if direction > 0 else "-"
        axis = "" if direction == 0 else sign + _AXES.get(abs(direction), str(abs(direction)))
        names.append(f"node{r.fields['rsp_node']}{axis}")
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise DataError(
                f"{where}: records {times[names.index(name)].number} and {times[i].number} are both "
                f"channel {name!r} (ID lines 1 are not distinct names, and node and direction are the "
                "same); a recording needs one name per channel"
            )
    return names


def _usable(name: str) -> bool:
    return (
        bool(name)
        and name.upper() != "NONE"
        and "," not in name
        and not name.startswith("-")
        and name not in ("t_s", "fs_hz", "fs")
        and tf.NUMBER.fullmatch(name) is None
    )


# ------------------------------------------------------------------ writing
def format_uff_frf(frf: FRF, *, binary: bool = False) -> bytes:
    """*frf* as universal-file datasets 58 (or 58b): the FRF, its coherence and its std, if present.

    Raises
    ------
    ParameterError
        Fewer than 2 lines, or (ASCII) frequencies that 6 significant digits
        do not keep apart.
    """
    if not isinstance(frf, FRF):
        raise ParameterError(f"format_uff_frf needs an FRF, got {type(frf).__name__}")
    if len(frf) < 2:
        raise ParameterError("a UFF58 FRF needs at least 2 lines (pyuff takes the spacing from the first two)")
    if not binary:
        _check_ascii_abscissa(frf.f_hz)
    rsp, ref = codes(frf.output), codes(frf.input)
    desc = f"{frf.output} / {frf.input}"
    base = {
        "type": 58,
        "binary": int(bool(binary)),
        "id2": MARK,
        "id3": "NONE",
        "id4": "NONE",
        "id5": "NONE",
        "rsp_ent_name": rsp.entity,
        "rsp_node": node(rsp),
        "rsp_dir": rsp.direction,
        "ref_ent_name": ref.entity,
        "ref_node": node(ref),
        "ref_dir": ref.direction,
        "abscissa_spacing": 0,
        "abscissa_spec_data_type": 18,
        "abscissa_axis_lab": "Frequency",
        "abscissa_axis_units_lab": "Hz",
        "x": np.array(frf.f_hz),
    }
    units = {
        "ordinate_spec_data_type": rsp.data_type,
        "ordinate_axis_lab": frf.output,
        "ordinate_axis_units_lab": rsp.label,
        "orddenom_spec_data_type": ref.data_type,
        "orddenom_axis_lab": frf.input,
        "orddenom_axis_units_lab": ref.label,
    }
    sets = [{**base, **units, "func_type": 4, "id1": desc, "data": np.array(frf.h)}]
    if frf.coherence is not None:
        sets.append(
            {
                **base,
                "func_type": 6,
                "id1": f"coherence: {desc}",
                "ordinate_spec_data_type": 0,
                "orddenom_spec_data_type": 0,
                "ordinate_axis_lab": "coherence",
                "data": np.array(frf.coherence),
            }
        )
    for what in ("std", "std_distortion"):
        if getattr(frf, what) is not None:
            sets.append(
                {**base, **units, "func_type": 0, "id1": f"{what}: {desc}", "data": np.array(getattr(frf, what))}
            )
    pairs = {} if frf.n_averages is None else {"n_averages": str(frf.n_averages)}
    pairs.update({} if frf.chain is None else frf.chain.header())
    ids = spread_lines(
        pack_pairs(pairs),
        [[] for _ in sets],
        what=f"n_averages and the measurement chain ({', '.join(pairs)}) of this FRF",
    )
    for ds, lines in zip(sets, ids):
        ds.update(lines)
    return uff_bytes(sets, binary=binary)


def format_uff_recording(rec: Recording, *, binary: bool = False) -> bytes:
    """*rec* as universal-file datasets 58 (or 58b): one time record per channel, ID line 1 its name.

    Raises
    ------
    ParameterError
        A channel with missing samples (UFF58 has no marker for them), a
        name that is not one line of at most 80 characters, or ``NONE``.
    """
    if not isinstance(rec, Recording):
        raise ParameterError(f"format_uff_recording needs a Recording, got {type(rec).__name__}")
    sets = []
    kept = {k: rec.metadata[k] for k in KEPT_RECORDING_METADATA if k in rec.metadata}
    own = [
        pack_pairs({"sensor_chain": rec.metadata[f"sensor_chain.{n}"]} if f"sensor_chain.{n}" in rec.metadata else {})
        for n in rec.names
    ]
    id_lines = spread_lines(
        pack_pairs(kept), own, what=f"the recording's metadata ({', '.join(kept)}) and the channels' sensor chains"
    )
    for name, ids in zip(rec.names, id_lines):
        if len(name) > 80 or not name.isprintable() or name.upper() == "NONE":
            raise ParameterError(
                f"channel name {name[:40]!r} must be printable, at most 80 characters and not "
                "'NONE' to be a UFF ID line"
            )
        y = rec.channels[name]
        if not np.all(np.isfinite(y)):
            i = int(np.flatnonzero(~np.isfinite(y))[0])
            raise ParameterError(
                f"channel {name!r} has missing samples (first at sample {i}); UFF58 has no marker "
                "for them (pyuff would write 0): write .csv, .npz or .mat to keep them"
            )
        q = rec.quantities.get(name)
        end = codes(q)
        sets.append(
            {
                "type": 58,
                "binary": int(bool(binary)),
                "func_type": 1,
                "id1": name,
                "id2": MARK,
                **ids,
                "rsp_ent_name": end.entity,
                "rsp_node": node(end),
                "rsp_dir": end.direction,
                "ref_ent_name": "NONE",
                "ref_node": 0,
                "ref_dir": 0,
                "abscissa_spacing": 1,
                "abscissa_spec_data_type": 17,
                "abscissa_axis_lab": "Time",
                "abscissa_axis_units_lab": "s",
                "ordinate_spec_data_type": end.data_type,
                "ordinate_axis_lab": q or "NONE",
                "ordinate_axis_units_lab": end.label,
                "orddenom_spec_data_type": 0,
                "x": rec.t_s,
                "data": np.array(y, dtype=float),
            }
        )
    return uff_bytes(sets, binary=binary)


def write_uff_frf(frf: FRF, path: str | Path, *, binary: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """Write *frf* as a universal file (:func:`format_uff_frf`), atomically; returns the path.

    Raises
    ------
    ParameterError
        From :func:`format_uff_frf`, or a bad output path (a directory, a
        missing or unwritable directory, one of *inputs*).
    """
    return write_atomic(path, format_uff_frf(frf, binary=binary), inputs=inputs)


def write_uff_recording(
    rec: Recording, path: str | Path, *, binary: bool = False, inputs: Iterable[str | Path] = ()
) -> Path:
    """Write *rec* as a universal file (:func:`format_uff_recording`), atomically; returns the path."""
    return write_atomic(path, format_uff_recording(rec, binary=binary), inputs=inputs)


def _check_ascii_abscissa(f: np.ndarray) -> None:
    kept = np.array([float(f"{x:.5e}") for x in f])
    if np.any(np.diff(kept) <= 0):
        i = int(np.flatnonzero(np.diff(kept) <= 0)[0]) + 1
        raise ParameterError(
            f"f_hz[{i}]={float(f[i])!r} and f_hz[{i - 1}]={float(f[i - 1])!r} are the same in ASCII "
            "UFF58's 6 significant digits (E13.5); write binary 58b (binary=True) or FRF CSV"
        )
