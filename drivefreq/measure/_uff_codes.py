"""UFF dataset 58 codes ↔ drivefreq quantities, and drivefreq's keys in ID lines (private; docs/file-formats.md).

One end of a function (the response: record 6 fields 5–7 with record 9;
the reference: record 6 fields 8–10 with record 10) is a :class:`End`: its
specific data type, direction, entity name and axis units label. The
response maps to an output quantity, the reference to an input quantity:

- data type 8 (displacement), 11 (velocity), 12 (acceleration) give the
  derivative order; a rotational direction (±4…±6) or a translational one
  (±1…±3) the family; the entity name the location (``motor``, ``load``,
  ``base``, ``yaw``, ``wrist``, ``sway``, ``station``; ``twist`` for
  ``shaft-twist``).
- data type 13 (excitation force) is ``torque`` (entity ``motor``),
  ``load-torque`` (entity ``load``) or ``wrist-force`` (translational).
- a reference of data type 8 (rotational) is ``base-angle``, of type 11
  ``velocity-command``.
- data type 1 (general) or 0 (unknown) with the units label ``A`` is
  ``current``.

What the file leaves open (an entity that is no location, data type 0) is
supplied by the caller (``input_quantity=``/``output_quantity=``) and checked against what the
file does say. The sign of a direction is kept as provenance; values are
never negated.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .. import quantities
from ..chain import HEADER_KEYS
from ..errors import DataError, ParameterError
from . import _textfile as tf

__all__: list[str] = []

#: ID line 2 of every record drivefreq writes; its ID lines 3–5 then hold ``key: value`` pairs.
MARK = "drivefreq"
#: What an FRF record drivefreq writes keeps in its ID lines 3–5 (and those of its companion records), besides
#: ``n_averages``: the measurement chain (:data:`drivefreq.chain.HEADER_KEYS`).
KEPT_METADATA = HEADER_KEYS
#: Metadata frf_from_recording carries from a recording into its FRF: every time record drivefreq writes keeps
#: them in ID lines 3–5 (and its own channel's ``sensor_chain``).
KEPT_RECORDING_METADATA = (
    "amplitude_pct",
    "excitation.amplitude_pct",
    "excitation.rms_a",
    "excitation.f_lo_hz",
    "excitation.f_hi_hz",
    "excitation.current_limit_a",
    "current_limit_a",
    "command_channel",
    "command_hold",
    "excitation",
)
#: UFF specific data types (record 8–11 field 1), for messages.
DATA_TYPES = {
    0: "unknown",
    1: "general",
    2: "stress",
    3: "strain",
    5: "temperature",
    6: "heat flux",
    8: "displacement",
    9: "reaction force",
    11: "velocity",
    12: "acceleration",
    13: "excitation force",
    15: "pressure",
    16: "mass",
    17: "time",
    18: "frequency",
    19: "rpm",
    20: "order",
}
_ORDER_OF = {8: 0, 11: 1, 12: 2}
_TYPE_OF_ORDER = (8, 11, 12)
#: Node numbers the writer gives each entity (the reader does not use nodes): the location's; the
#: command and the shaft twist are at the motor.
NODES = {"motor": 1, "load": 2, "base": 3, "yaw": 4, "wrist": 5, "sway": 6, "station": 7, "command": 1, "twist": 1}
_ROTATION, _TRANSLATION = 4, 1  # +X rotation, +X translation: the directions the writer uses
#: ASCII spellings the writer puts in units labels.
_ASCII_UNITS = {"N·m": "N*m", "rad/s²": "rad/s^2", "m/s²": "m/s^2"}


@dataclass(frozen=True)
class End:
    """One end (response or reference) of a dataset 58 function, as the file gives it."""

    data_type: int
    direction: int
    entity: str
    label: str

    def describe(self) -> str:
        what = DATA_TYPES.get(self.data_type, "not a UFF data type")
        return f"data type {self.data_type} ({what}), direction {self.direction:+d}, entity {self.entity[:20]!r}"


def family(direction: int, where: str) -> str | None:
    """``rotational``, ``translational`` or None (scalar, direction 0)."""
    if direction == 0:
        return None
    if 1 <= abs(direction) <= 3:
        return "translational"
    if 4 <= abs(direction) <= 6:
        return "rotational"
    raise DataError(f"{where}: direction {direction} is not a UFF direction (rule: -6 … 6)")


def label_of(text: str) -> str | None:
    """A units label, or None when absent (blank or ``NONE``)."""
    t = text.strip()
    return None if not t or t.upper() == "NONE" else t


def norm_unit(text: str) -> str:
    """A unit written the way the comparison needs: no spaces, ``^2``, ``N*m``, no parentheses."""
    t = re.sub(r"\s+", "", text).replace("²", "^2").replace("·", "*").replace("(", "").replace(")", "")
    t = re.sub(r"(?<=s)2(?![0-9])", "^2", t)
    return re.sub(r"N[.\-]?m(?![a-z])", "N*m", t)


def ascii_unit(unit: str) -> str:
    """The ASCII spelling of an SI unit of :mod:`drivefreq.quantities`."""
    for part, text in _ASCII_UNITS.items():
        unit = unit.replace(part, text)
    return unit


def _located(end: End, fam: str | None, order: int) -> str | None:
    """The output at the entity's location with this derivative order, if the entity names one."""
    entity = end.entity.strip().lower()
    if entity == "twist" and order == 0 and fam != "translational":
        return "shaft-twist"
    loc_family = quantities.OUTPUT_LOCATIONS.get(entity)
    if loc_family is None or (fam is not None and fam != loc_family):
        return None
    return quantities.with_order(f"{entity}-acceleration", order)


def _settle(from_file: str | None, given: str | None, fits: bool, where: str, role: str, end: End, hint: str) -> str:
    option = "output_quantity" if role == "response" else "input_quantity"
    if given is None:
        if from_file is None:
            raise DataError(
                f"{where}: the {role} ({end.describe()}) does not say which drivefreq quantity it is; "
                f"give {option} (e.g. {hint})",
                parameter=option,
            )
        return from_file
    if from_file is not None and given != from_file:
        raise DataError(
            f"{where}: {option}={given!r} disagrees with the file, whose {role} is {from_file} ({end.describe()})",
            parameter=option,
        )
    if not fits:
        raise DataError(
            f"{where}: {option}={given!r} does not fit the file's {role} ({end.describe()})", parameter=option
        )
    return given


def response_quantity(end: End, given: str | None, where: str) -> str:
    """The output quantity of a response end (*given* fills in what the file leaves open).

    Raises
    ------
    DataError
        A data type that is no drivefreq output, or a *given* that the file contradicts.
    """
    if given is not None:
        quantities.check_output(given, what="output_quantity")
    fam = family(end.direction, where)
    if end.data_type in _ORDER_OF:
        order = _ORDER_OF[end.data_type]
        from_file = _located(end, fam, order)
        fits = given is not None and _fits(given, fam, order)
        return _settle(
            from_file,
            given,
            fits,
            where,
            "response",
            end,
            quantities.with_order("wrist-acceleration" if fam == "translational" else "motor-acceleration", order),
        )
    if end.data_type in (0, 1):
        from_file = "current" if label_of(end.label) == "A" else None
        return _settle(from_file, given, True, where, "response", end, "motor-velocity")
    raise DataError(
        f"{where}: the response has {end.describe()}; drivefreq outputs are displacement (8), "
        "velocity (11), acceleration (12), or general (1) with units label 'A' for current"
    )


def _fits(given: str, fam: str | None, order: int) -> bool:
    loc = quantities.location(given)
    if loc is None:
        return given == "shaft-twist" and order == 0 and fam != "translational"
    return quantities.derivative_order(given) == order and fam in (None, quantities.OUTPUT_LOCATIONS[loc])


def reference_quantity(end: End, given: str | None, where: str) -> str:
    """The input quantity of a reference end (*given* fills in what the file leaves open).

    Raises
    ------
    DataError
        A data type that is no drivefreq input, or a *given* that the file contradicts.
    """
    if given is not None:
        quantities.check_input(given, what="input_quantity")
    fam = family(end.direction, where)
    entity = end.entity.strip().lower()
    if end.data_type == 13:
        candidates: tuple[str, ...]
        if fam == "translational":
            candidates = ("wrist-force",)
        else:
            candidates = ("torque", "load-torque") + (("wrist-force",) if fam is None else ())
        by_entity = {"motor": "torque", "load": "load-torque", "wrist": "wrist-force"}.get(entity)
        from_file: str | None = (
            candidates[0] if len(candidates) == 1 else (by_entity if by_entity in candidates else None)
        )
        return _settle(from_file, given, given in candidates, where, "reference", end, " or ".join(candidates))
    if end.data_type in (8, 11) and fam != "translational":
        from_file = "base-angle" if end.data_type == 8 else "velocity-command"
        return _settle(from_file, given, given == from_file, where, "reference", end, from_file)
    if end.data_type in (0, 1):
        from_file = "current" if label_of(end.label) == "A" else None
        return _settle(from_file, given, True, where, "reference", end, "current")
    raise DataError(
        f"{where}: the reference has {end.describe()}; drivefreq inputs are excitation force (13: "
        "torque, load-torque, wrist-force), rotational displacement (8: base-angle) or velocity "
        "(11: velocity-command), or general (1) with units label 'A' for current"
    )


def channel_quantity(end: End, where: str) -> str | None:
    """The quantity of a time record's channel, or None where the file does not say."""
    fam = family(end.direction, where)
    entity = end.entity.strip().lower()
    if end.data_type in _ORDER_OF:
        if end.data_type == 11 and entity == "command":
            return "velocity-command"
        return _located(end, fam, _ORDER_OF[end.data_type])
    if end.data_type == 13:
        if fam == "translational":
            return "wrist-force"
        return {"motor": "torque", "load": "load-torque", "wrist": "wrist-force" if fam is None else None}.get(entity)
    if end.data_type in (0, 1) and label_of(end.label) == "A":
        return "current"
    return None


def check_label(end: End, quantity: str, where: str, role: str, *, ratio_of: str | None = None) -> None:
    """A units label, if the file gives one, must be the SI unit of *quantity* (or of the FRF, *ratio_of*)."""
    label = label_of(end.label)
    if label is None:
        return
    allowed = [quantities.unit(quantity)] + ([ratio_of] if ratio_of else [])
    if norm_unit(label) not in {norm_unit(u) for u in allowed}:
        raise DataError(
            f"{where}: the {role}'s units label {label[:20]!r} is not {' or '.join(allowed)}, the SI "
            f"unit of {quantity}; drivefreq reads SI values only (rule: units labels must be SI)"
        )


def codes(quantity: str | None) -> End:
    """The end the writer gives a quantity (None: unknown, data type 0)."""
    if quantity is None:
        return End(data_type=0, direction=0, entity="NONE", label="NONE")
    if quantity == "current":
        return End(data_type=1, direction=0, entity="motor", label="A")
    if quantity in quantities.INPUTS:
        data_type, entity = {
            "torque": (13, "motor"),
            "load-torque": (13, "load"),
            "wrist-force": (13, "wrist"),
            "base-angle": (8, "base"),
            "velocity-command": (11, "command"),
        }[quantity]
        direction = _TRANSLATION if quantity == "wrist-force" else _ROTATION
        return End(data_type=data_type, direction=direction, entity=entity, label=ascii_unit(quantities.unit(quantity)))
    if quantity == "shaft-twist":
        return End(data_type=8, direction=_ROTATION, entity="twist", label="rad")
    loc, order = quantities.location(quantity), quantities.derivative_order(quantity)
    assert loc is not None and order is not None, "a location's output (the special outputs are handled above)"
    direction = _ROTATION if quantities.OUTPUT_LOCATIONS[loc] == "rotational" else _TRANSLATION
    return End(
        data_type=_TYPE_OF_ORDER[order], direction=direction, entity=loc, label=ascii_unit(quantities.unit(quantity))
    )


def node(end: End) -> int:
    """The node number the writer gives an end (its entity's location; 0 for none)."""
    return NODES.get(end.entity, 0)


# ------------------------------------------- drivefreq's keys in ID lines 3–5
def id_parts(d: dict[str, Any], at: str) -> list[tuple[str, int, str]]:
    """``(record, line number, text)`` of the ID lines 3–5 of a record drivefreq wrote that are not ``NONE``."""
    if d.get("id2", "").strip() != MARK:
        return []
    return [
        (at, line, d.get(f"id{line}", "").strip()) for line in (3, 4, 5) if d.get(f"id{line}", "").strip() != "NONE"
    ]


def read_pairs(parts: list[tuple[str, int, str]]) -> dict[str, str]:
    """The ``key: value`` pairs of ID lines (:func:`id_parts`, of one record or of an FRF and its companions).

    Pairs are separated by ``; ``; a line that ends with ``;`` stops inside a
    value (a sensor chain cut after one of its elements) that the next line
    continues (:func:`pack_pairs`).

    Raises
    ------
    DataError
        A line that is not ``NONE`` or pairs separated by ``; ``, a key twice or
        reserved (``source``, ``uff.…``), ``n_averages`` not an integer >= 1.
        (The measurement chain's values are checked where they are read,
        :meth:`drivefreq.MeasurementChain.from_header`.)
    """
    texts: list[tuple[tuple[str, int, str], str]] = []
    cont = False
    for part in parts:
        segs = part[2].split("; ")
        if cont and texts:
            texts[-1] = (texts[-1][0], texts[-1][1] + segs.pop(0))
        texts += [(part, seg) for seg in segs]
        cont = part[2].endswith(";")
    pairs: dict[str, str] = {}
    for (at, line, text), pair in texts:
        key, sep, value = pair.partition(": ")
        if (
            not sep
            or tf.KEY.fullmatch(key) is None
            or not value.strip()
            or key in pairs
            or key == "source"
            or key.startswith("uff.")
        ):
            raise DataError(
                f"{at}: ID line {line} of a drivefreq record must be 'NONE' or 'key: value' pairs "
                f"separated by '; ', each key once (not source or uff.*); got {text[:40]!r}"
            )
        if key == "n_averages" and not (value.isascii() and value.isdigit() and len(value) <= 18 and int(value) >= 1):
            raise DataError(f"{at}: ID line {line}: n_averages={value[:40]!r} must be an integer >= 1")
        pairs[key] = value
    return pairs


def drivefreq_keys(d: dict[str, Any], at: str) -> dict[str, str]:
    """The ``key: value`` pairs of ID lines 3–5 of a record drivefreq wrote (none for other records; :func:`read_pairs`)."""
    return read_pairs(id_parts(d, at))


def pack_pairs(pairs: Mapping[str, str]) -> list[str]:
    """``key: value`` pairs packed into ID lines of at most 80 characters, separated by ``; ``.

    A pair too long for one line is cut after a ``;`` inside its value (a
    sensor chain, element by element); the line then ends with ``;``.

    Raises
    ------
    ParameterError
        A value with ``; `` (the separator) or a line end, or a piece longer than a line.
    """
    lines: list[str] = []
    for key, value in pairs.items():
        _, value = tf.check_meta(key, value)
        if "; " in value or value.endswith(";"):
            raise ParameterError(
                f"metadata {key}={value[:40]!r} must not contain '; ' or end with ';' to be a UFF ID line"
            )
        chunks = f"{key}: {value}".split(";")
        chunks = [c + ";" for c in chunks[:-1]] + chunks[-1:]
        for j, chunk in enumerate(chunks):
            sep = "" if j else "; "
            if len(chunk) > 80:
                raise ParameterError(f"metadata {chunk[:40]!r}… is longer than a UFF ID line (80 characters)")
            if lines and len(lines[-1]) + len(sep) + len(chunk) <= 80 and (j or not lines[-1].endswith(";")):
                lines[-1] += (sep if lines[-1] else "") + chunk
            else:
                lines.append(chunk)
    return lines


def spread_lines(common: list[str], own: list[list[str]], *, what: str) -> list[dict[str, str]]:
    """ID lines 3–5 of each of ``len(own)`` records: a record's *own* lines first, then *common* ones in order.

    The lines of a pair cut inside its value (:func:`pack_pairs`) stay in one record.

    Raises
    ------
    ParameterError
        If the lines do not fit the records' three ID lines each; *what* names them.
    """
    groups: list[list[str]] = []
    for line in common:
        if groups and groups[-1][-1].endswith(";"):
            groups[-1].append(line)
        else:
            groups.append([line])
    out = []
    for lines in own:
        lines = list(lines)
        while groups and len(lines) + len(groups[0]) <= 3:
            lines += groups.pop(0)
        if len(lines) > 3:
            break
        out.append({f"id{3 + k}": lines[k] if k < len(lines) else "NONE" for k in range(3)})
    if groups or len(out) < len(own):
        n = len(common) + sum(map(len, own))
        raise ParameterError(
            f"{what} need {n} ID lines; the {len(own)} record(s) have {3 * len(own)} (ID lines 3–5 "
            "each); write FRF CSV, or a recording as .csv, .npz or .mat"
        )
    return out
