"""Axis presets that reproduce the paper, and user-defined axes from files.

Presets (``drivefreq axes`` lists them):

``base``
    Base rotation, two-inertia (paper eq. 3, Fig. 2). Parameters from the
    reference sheet, per unit load inertia ``Jl = 1e-3 kg·m²``:
    ``Jm/Jl = 0.985``, ``k/Jl = 1998 s⁻²``, ``c/Jl = 9.0 s⁻¹``,
    ``Bm/Jl = 36.9 s⁻¹``, ``Bl = 0``, ``Kt/Jl = 985``. They give
    ``Wm/Ic = 26.7[0.10,44.7]/((20.5)[0.290,60.4])`` against the paper's
    ``26.7[0.10,44.7]/((20.7)[0.29,60.1])``.
``upper-arm``, ``forearm``
    Resonant like the base axis; the paper gives no transfer function, only
    "resonances 6.5–13 Hz without servo, damping below 0.3". The presets are
    plausible choices inside that range (8.1 Hz, ζ 0.28 and 11.7 Hz, ζ 0.25),
    not paper values.
``wrist-bend``, ``wrist-twist``
    First-order axes (eq. 4). The twist pole is the paper's 74.4 rad/s
    (eq. 5); its gain is garbled in the scan, so the DC gain is a plausible
    choice. The bend axis (chain-rod drive, heavily damped) is a plausible
    first-order lag at 52 rad/s; the paper shows no numbers for it.

Current limits (the paper gives none; amplitudes are in % of them): 10 A on
the base axis (9.85 N·m at the motor, 985 N·m at the base through N = 100),
8 A upper arm, 6 A forearm, 3 A on the wrist axes — plausible for the
motor sizes implied by the inertias.

A parameter file (TOML or JSON) defines more axes::

    [axes.gantry-x]                 # JSON: {"axes": {"gantry-x": {...}}}
    model = "two-inertia"           # or "first-order"
    description = "gantry x axis"   # optional
    current_limit_a = 12.0          # optional, A (default 10)
    inertia_motor = 2.0e-3          # kg·m²  (the paper's symbols Jm, Jl, Bm,
    inertia_load = 1.5e-3           # Bl, k, c, Kt, N are accepted as aliases)
    damping_motor = 0.02
    damping_load = 0.0
    stiffness = 3.0
    shaft_damping = 0.01
    torque_constant = 0.9
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as v
from .._files import parse_document, read_bytes
from ..errors import DataError, ParameterError
from .first_order import FirstOrderAxis
from .two_inertia import PAPER_SYMBOLS, TwoInertiaDrive

__all__ = ["Axis", "AXES", "get_axis", "load_axes", "axis_from_mapping"]

_J = 1e-3  # kg·m², the absolute scale chosen for the base axis load inertia


@dataclass(frozen=True, kw_only=True, eq=False)
class Axis:
    """A named robot axis: its drive model and where the numbers come from.

    Attributes
    ----------
    name : str
        Identifier used by the CLI (``--axis``).
    model : TwoInertiaDrive or FirstOrderAxis
        The linear drive model.
    description : str
        One line for listings.
    source : str
        Provenance of the numbers (paper equation, plausible choice, or file).
    current_limit_a : float
        Current (torque) limit of the servo amplifier in A; excitation levels
        and describing-function amplitudes are given in percent of it
        (paper Fig. 9). Default 10 A.
    """

    name: str
    model: TwoInertiaDrive | FirstOrderAxis
    description: str = ""
    source: str = ""
    current_limit_a: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "current_limit_a", v.positive("current_limit_a", self.current_limit_a, unit="A"))

    @property
    def torque_limit_nm(self) -> float:
        """Motor torque limit ``Kt · current_limit_a`` in N·m."""
        return self.model.torque_constant * self.current_limit_a


def _presets() -> dict[str, Axis]:
    base = TwoInertiaDrive(
        inertia_motor=0.985 * _J,
        inertia_load=_J,
        damping_motor=36.9 * _J,
        damping_load=0.0,
        stiffness=1998.0 * _J,
        shaft_damping=9.0 * _J,
        torque_constant=985.0 * _J,
        gear_ratio=100.0,
    )
    upper = TwoInertiaDrive(
        inertia_motor=1.2e-3,
        inertia_load=1.6e-3,
        damping_motor=30e-3,
        damping_load=2e-3,
        stiffness=1.9,
        shaft_damping=10e-3,
        torque_constant=1.2,
        gear_ratio=120.0,
    )
    fore = TwoInertiaDrive(
        inertia_motor=0.5e-3,
        inertia_load=0.4e-3,
        damping_motor=16e-3,
        damping_load=1e-3,
        stiffness=1.26,
        shaft_damping=5e-3,
        torque_constant=0.5,
        gear_ratio=80.0,
    )
    bend = FirstOrderAxis(
        inertia_motor=4.0e-5,
        inertia_load=0.8e-5,
        damping_motor=1.5e-3,
        damping_load=0.996e-3,
        torque_constant=0.12,
        gear_ratio=80.0,
    )
    twist = FirstOrderAxis(
        inertia_motor=3.0e-5,
        inertia_load=1.0e-5,
        damping_motor=2.976e-3,
        damping_load=0.0,
        torque_constant=0.1,
        gear_ratio=80.0,
    )
    return {
        "base": Axis(
            name="base",
            model=base,
            current_limit_a=10.0,
            description="base rotation, resonant two-inertia drive (paper eq. 3)",
            source="Good, Sweet & Strobel 1985, eq. 3; parameter set of the reference sheet",
        ),
        "upper-arm": Axis(
            name="upper-arm",
            model=upper,
            current_limit_a=8.0,
            description="upper arm, resonant two-inertia drive (~8 Hz)",
            source="plausible values within the paper's 6.5–13 Hz, zeta < 0.3",
        ),
        "forearm": Axis(
            name="forearm",
            model=fore,
            current_limit_a=6.0,
            description="forearm, resonant two-inertia drive (~12 Hz)",
            source="plausible values within the paper's 6.5–13 Hz, zeta < 0.3",
        ),
        "wrist-bend": Axis(
            name="wrist-bend",
            model=bend,
            current_limit_a=3.0,
            description="wrist bend, first-order lag (52 rad/s)",
            source="plausible first-order lag (paper eq. 4; no numbers given)",
        ),
        "wrist-twist": Axis(
            name="wrist-twist",
            model=twist,
            current_limit_a=3.0,
            description="wrist twist, first-order lag (74.4 rad/s, eq. 5)",
            source="Good, Sweet & Strobel 1985, eq. 5 (pole); gain chosen",
        ),
    }


#: The built-in axes, by name.
AXES: dict[str, Axis] = _presets()

_MODELS = {"two-inertia": TwoInertiaDrive, "first-order": FirstOrderAxis}
_ALIASES = {sym: name for name, sym in PAPER_SYMBOLS.items()}


def get_axis(name: str, extra: dict[str, Axis] | None = None) -> Axis:
    """The preset (or user axis from *extra*) called *name*.

    Raises
    ------
    ParameterError
        If there is no such axis; the message lists the known ones.
    """
    table = dict(AXES)
    if extra:
        table.update(extra)
    if name not in table:
        raise ParameterError(f"axis={name!r} is not known; use one of {', '.join(table)}")
    return table[name]


#: Largest axes file read, bytes.
MAX_AXES_FILE_BYTES = 2**20
#: Longest axis name and description in an axes file, characters.
_MAX_NAME, _MAX_DESCRIPTION = 64, 200


def _number(key: str, value: Any, prefix: str, *, rule: str = "a number") -> float:
    """A finite number of an axes file in the physical range (:func:`drivefreq._validate.si_value`), else DataError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        shown = v.quote(value, 40) if isinstance(value, str) else v.quote(repr(value), 40)[1:-1]
        raise DataError(f"{prefix}{key}={shown} must be {rule}")
    try:
        return v.si_value(key, value)
    except ParameterError as exc:
        raise DataError(f"{prefix}{exc}") from None


def axis_from_mapping(name: str, spec: Any, *, where: str = "") -> Axis:
    """Build an :class:`Axis` from one ``[axes.NAME]`` table.

    Every value is checked with the file and key named: its type, a
    finite number in the physical range of :func:`drivefreq._validate.si_value`
    (magnitude 0 or within [1e-12, 1e12] SI), and the model's own rules.
    *where* prefixes error messages (the file name).
    """
    prefix = f"{where}: " if where else ""
    if not isinstance(name, str) or not 0 < len(name) <= _MAX_NAME or not name.isprintable():
        raise DataError(f"{prefix}axis name {v.quote(name, 40)} must be 1 to {_MAX_NAME} printable characters")
    key = f"axes.{name}"
    if not isinstance(spec, dict):
        raise DataError(f"{prefix}{key} must be a table of parameters, got {type(spec).__name__}")
    spec = dict(spec)
    model_name = spec.pop("model", None)
    if model_name is None:
        raise DataError(f"{prefix}{key}.model is missing; set it to one of {', '.join(_MODELS)}")
    if not isinstance(model_name, str) or model_name not in _MODELS:
        shown = (
            v.quote(model_name, 40)
            if isinstance(model_name, str)
            else f"{type(model_name).__name__} {str(model_name)[:40]}"
        )
        raise DataError(f"{prefix}{key}.model={shown} is not a model; use one of {', '.join(_MODELS)} (a string)")
    description = spec.pop("description", "")
    if not isinstance(description, str) or len(description) > _MAX_DESCRIPTION or not description.isprintable():
        raise DataError(
            f"{prefix}{key}.description must be a string of one line, at most {_MAX_DESCRIPTION} characters"
        )
    raw_limit = spec.pop("current_limit_a", 10.0)
    limit = _number(f"{key}.current_limit_a", raw_limit, prefix, rule="a number > 0 (A)")
    if not limit > 0:
        raise DataError(f"{prefix}{key}.current_limit_a={raw_limit!r} must be a number > 0 (A)")
    cls = _MODELS[model_name]
    allowed = [f.name for f in fields(cls)]
    kwargs: dict[str, Any] = {}
    for raw_key, value in spec.items():
        field = _ALIASES.get(raw_key, raw_key)
        if field not in allowed:
            raise DataError(
                f"{prefix}{key}.{v.quote(raw_key, 40)[1:-1]} is not a parameter of model "
                f"{model_name!r}; expected {', '.join(allowed)}"
            )
        if field in kwargs:
            raise DataError(f"{prefix}{key}.{raw_key} sets {field!r}, which is already set")
        kwargs[field] = _number(f"{key}.{raw_key}", value, prefix)
    required = [f.name for f in fields(cls) if f.name not in kwargs and f.default is MISSING]
    if required:
        raise DataError(f"{prefix}{key}: missing parameter(s) {', '.join(required)}")
    try:
        model = cls(**kwargs)
    except ParameterError as exc:
        raise DataError(f"{prefix}{key}: {exc}") from None
    try:  # in range one by one, extreme together: modes no double precision resolves
        with np.errstate(all="raise"):
            model.modes()
    except (ArithmeticError, IndexError, ValueError, np.linalg.LinAlgError) as exc:
        raise DataError(
            f"{prefix}{key}: these parameters give a model whose modes cannot be computed in double "
            f"precision ({type(exc).__name__}); check their values and SI units"
        ) from None
    return Axis(
        name=name,
        model=model,
        description=description or f"user axis ({model_name})",
        current_limit_a=limit,
        source=f"parameter file {where}" if where else "user parameters",
    )


def load_axes(path: str | Path) -> dict[str, Axis]:
    """Read user axes from a TOML (``.toml``) or JSON (``.json``) file.

    The file has at most :data:`MAX_AXES_FILE_BYTES`, tables nested at most
    :data:`drivefreq._files.MAX_NESTING` deep; a UTF-8 byte-order mark is
    allowed (docs/limits.md).

    Returns
    -------
    dict of str to Axis

    Raises
    ------
    DataError
        If the file is missing, unreadable or too large, not valid TOML/JSON
        (with line and column), has no ``axes`` table, reuses a preset name,
        or any axis has a missing, unknown or invalid parameter (named by
        its key).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    where, raw = read_bytes(path, what="parameter", max_bytes=MAX_AXES_FILE_BYTES)
    if suffix not in (".toml", ".json"):
        raise DataError(f"{where}: parameter files must end in .toml or .json, not {suffix or '(no suffix)'!r}")
    doc = parse_document(raw, where, kind=suffix[1:])
    if not isinstance(doc, dict) or "axes" not in doc:
        raise DataError(f"{where}: expected a top-level 'axes' table ([axes.NAME] in TOML)")
    extra_keys = [k for k in doc if k != "axes"]
    if extra_keys:
        raise DataError(f"{where}: unknown top-level key {v.quote(extra_keys[0], 40)}; only 'axes' is allowed")
    axes = doc["axes"]
    if not isinstance(axes, dict) or not axes:
        raise DataError(f"{where}: 'axes' must be a non-empty table of axes")
    out: dict[str, Axis] = {}
    for name, spec in axes.items():
        if name in AXES:
            raise DataError(f"{where}: axes.{name} reuses the name of a built-in preset; choose another name")
        out[name] = axis_from_mapping(name, spec, where=where)
    return out
