"""The vocabulary of input and output quantities, with their SI units.

An FRF is "output per input"; both ends are named by a short string so that
files, models and reports agree on what was measured.

Inputs
    ``current`` [A] (current command of the servo amplifier),
    ``torque`` [N·m] (motor torque), ``load-torque`` [N·m] (external torque
    on the load), ``wrist-force`` [N] (lateral force at the wrist),
    ``base-angle`` [rad] (prescribed base rotation, the input of the sway/yaw
    sub-system), ``velocity-command`` [rad/s] (velocity reference of a
    velocity servo).

Outputs
    ``<location>-<kind>``. Rotational locations ``motor``, ``load``, ``base``
    and ``yaw`` take the kinds ``angle`` [rad], ``velocity`` [rad/s] and
    ``acceleration`` [rad/s²]; translational locations ``wrist`` and ``sway``
    take ``displacement`` [m], ``velocity`` [m/s] and ``acceleration``
    [m/s²]; ``station`` is the lateral motion at a station along the forearm
    (its position is stated in the FRF metadata, ``station_m``). Besides these: ``shaft-twist`` [rad] (motor angle minus load
    angle, motor side) and ``current`` [A] (measured current).

Two outputs at the same location differ by a power of ``jω``: velocity is
``jω`` times angle, acceleration ``(jω)²`` times angle
(:func:`derivative_order`).
"""

from __future__ import annotations

from .errors import ParameterError

__all__ = [
    "INPUTS",
    "OUTPUT_LOCATIONS",
    "check_input",
    "check_output",
    "derivative_order",
    "with_order",
    "unit",
    "frf_unit",
    "location",
]

#: Input quantities and their SI units.
INPUTS: dict[str, str] = {
    "current": "A",
    "torque": "N·m",
    "load-torque": "N·m",
    "wrist-force": "N",
    "base-angle": "rad",
    "velocity-command": "rad/s",
}

_ROT_KINDS = ("angle", "velocity", "acceleration")
_TRANS_KINDS = ("displacement", "velocity", "acceleration")
_ROT_UNITS = ("rad", "rad/s", "rad/s²")
_TRANS_UNITS = ("m", "m/s", "m/s²")

#: Output locations: name -> "rotational" or "translational".
OUTPUT_LOCATIONS: dict[str, str] = {
    "motor": "rotational",
    "load": "rotational",
    "base": "rotational",
    "yaw": "rotational",
    "wrist": "translational",
    "sway": "translational",
    "station": "translational",
}

_SPECIAL_OUTPUTS: dict[str, str] = {"shaft-twist": "rad", "current": "A"}


def _split(name: str) -> tuple[str, str, int] | None:
    """(location, kind, derivative order) of a location output, else None."""
    if not isinstance(name, str) or "-" not in name:
        return None
    location, _, kind = name.rpartition("-")
    family = OUTPUT_LOCATIONS.get(location)
    if family is None:
        return None
    kinds = _ROT_KINDS if family == "rotational" else _TRANS_KINDS
    if kind not in kinds:
        return None
    return location, kind, kinds.index(kind)


def _all_outputs() -> list[str]:
    names = []
    for loc, family in OUTPUT_LOCATIONS.items():
        kinds = _ROT_KINDS if family == "rotational" else _TRANS_KINDS
        names += [f"{loc}-{k}" for k in kinds]
    return names + list(_SPECIAL_OUTPUTS)


def check_input(name: object, *, what: str = "input") -> str:
    """Return *name* if it is a known input quantity, else raise ParameterError."""
    if not isinstance(name, str) or name not in INPUTS:
        raise ParameterError(f"{what}={name!r} is not a known input quantity; use one of {', '.join(INPUTS)}")
    return name


def check_output(name: object, *, what: str = "output") -> str:
    """Return *name* if it is a known output quantity, else raise ParameterError."""
    if isinstance(name, str) and (name in _SPECIAL_OUTPUTS or _split(name) is not None):
        return name
    raise ParameterError(
        f"{what}={name!r} is not a known output quantity; use <location>-<kind> with location in "
        f"{', '.join(OUTPUT_LOCATIONS)} (kinds angle|velocity|acceleration, or "
        f"displacement|velocity|acceleration for wrist, sway and station), or one of {', '.join(_SPECIAL_OUTPUTS)}"
    )


def derivative_order(name: str) -> int | None:
    """0 for an angle or displacement, 1 for a velocity, 2 for an acceleration.

    ``None`` for outputs without a kinematic family (``shaft-twist``, ``current``).
    """
    check_output(name)
    parts = _split(name)
    return None if parts is None else parts[2]


def with_order(name: str, order: int) -> str:
    """The output at the same location with derivative *order* (0, 1 or 2).

    >>> with_order("motor-velocity", 0)
    'motor-angle'
    >>> with_order("wrist-displacement", 2)
    'wrist-acceleration'
    """
    check_output(name)
    parts = _split(name)
    if parts is None:
        raise ParameterError(f"output={name!r} has no angle/velocity/acceleration family to convert within")
    if order not in (0, 1, 2):
        raise ParameterError(f"order={order!r} must be 0 (angle/displacement), 1 (velocity) or 2 (acceleration)")
    location = parts[0]
    kinds = _ROT_KINDS if OUTPUT_LOCATIONS[location] == "rotational" else _TRANS_KINDS
    return f"{location}-{kinds[order]}"


def location(name: str) -> str | None:
    """The location part of an output name (``motor`` for ``motor-angle``), None for special outputs."""
    check_output(name)
    parts = _split(name)
    return None if parts is None else parts[0]


def unit(name: str) -> str:
    """SI unit of an input or output quantity.

    >>> unit("current"), unit("motor-velocity"), unit("wrist-acceleration")
    ('A', 'rad/s', 'm/s²')
    """
    if name in INPUTS:
        return INPUTS[name]
    check_output(name)
    parts = _split(name)
    if name in _SPECIAL_OUTPUTS or parts is None:  # (check_output passed: an output without parts is special)
        return _SPECIAL_OUTPUTS[name]
    loc, _, order = parts
    units = _ROT_UNITS if OUTPUT_LOCATIONS[loc] == "rotational" else _TRANS_UNITS
    return units[order]


def frf_unit(output: str, input: str) -> str:
    """Unit of the ratio output/input, e.g. ``rad/s/A``."""
    return f"{unit(output)}/{unit(input)}"
