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

import json
import tomllib
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

from .. import _validate as v
from .._files import read_bytes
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
        inertia_motor=0.985 * _J, inertia_load=_J, damping_motor=36.9 * _J, damping_load=0.0,
        stiffness=1998.0 * _J, shaft_damping=9.0 * _J, torque_constant=985.0 * _J, gear_ratio=100.0)
    upper = TwoInertiaDrive(
        inertia_motor=1.2e-3, inertia_load=1.6e-3, damping_motor=30e-3, damping_load=2e-3,
        stiffness=1.9, shaft_damping=10e-3, torque_constant=1.2, gear_ratio=120.0)
    fore = TwoInertiaDrive(
        inertia_motor=0.5e-3, inertia_load=0.4e-3, damping_motor=16e-3, damping_load=1e-3,
        stiffness=1.26, shaft_damping=5e-3, torque_constant=0.5, gear_ratio=80.0)
    bend = FirstOrderAxis(inertia_motor=4.0e-5, inertia_load=0.8e-5, damping_motor=1.5e-3,
                          damping_load=0.996e-3, torque_constant=0.12, gear_ratio=80.0)
    twist = FirstOrderAxis(inertia_motor=3.0e-5, inertia_load=1.0e-5, damping_motor=2.976e-3,
                           damping_load=0.0, torque_constant=0.1, gear_ratio=80.0)
    return {
        "base": Axis(name="base", model=base, current_limit_a=10.0, description="base rotation, resonant two-inertia drive (paper eq. 3)",
                     source="Good, Sweet & Strobel 1985, eq. 3; parameter set of the reference sheet"),
        "upper-arm": Axis(name="upper-arm", model=upper, current_limit_a=8.0, description="upper arm, resonant two-inertia drive (~8 Hz)",
                          source="plausible values within the paper's 6.5–13 Hz, zeta < 0.3"),
        "forearm": Axis(name="forearm", model=fore, current_limit_a=6.0, description="forearm, resonant two-inertia drive (~12 Hz)",
                        source="plausible values within the paper's 6.5–13 Hz, zeta < 0.3"),
        "wrist-bend": Axis(name="wrist-bend", model=bend, current_limit_a=3.0, description="wrist bend, first-order lag (52 rad/s)",
                           source="plausible first-order lag (paper eq. 4; no numbers given)"),
        "wrist-twist": Axis(name="wrist-twist", model=twist, current_limit_a=3.0, description="wrist twist, first-order lag (74.4 rad/s, eq. 5)",
                            source="Good, Sweet & Strobel 1985, eq. 5 (pole); gain chosen"),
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


def axis_from_mapping(name: str, spec: Any, *, where: str = "") -> Axis:
    """Build an :class:`Axis` from one ``[axes.NAME]`` table.

    *where* prefixes error messages (the file name).
    """
    prefix = f"{where}: " if where else ""
    key = f"axes.{name}"
    if not isinstance(spec, dict):
        raise DataError(f"{prefix}{key} must be a table of parameters, got {type(spec).__name__}")
    spec = dict(spec)
    model_name = spec.pop("model", None)
    if model_name is None:
        raise DataError(f"{prefix}{key}.model is missing; set it to one of {', '.join(_MODELS)}")
    if model_name not in _MODELS:
        raise DataError(f"{prefix}{key}.model={model_name!r} is not a model; use one of {', '.join(_MODELS)}")
    description = spec.pop("description", "")
    if not isinstance(description, str):
        raise DataError(f"{prefix}{key}.description must be a string")
    limit = spec.pop("current_limit_a", 10.0)
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0:
        raise DataError(f"{prefix}{key}.current_limit_a={limit!r} must be a number > 0 (A)")
    cls = _MODELS[model_name]
    allowed = [f.name for f in fields(cls)]
    kwargs: dict[str, Any] = {}
    for raw_key, value in spec.items():
        field = _ALIASES.get(raw_key, raw_key)
        if field not in allowed:
            raise DataError(f"{prefix}{key}.{raw_key} is not a parameter of model {model_name!r}; "
                            f"expected {', '.join(allowed)}")
        if field in kwargs:
            raise DataError(f"{prefix}{key}.{raw_key} sets {field!r}, which is already set")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DataError(f"{prefix}{key}.{raw_key}={value!r} must be a number")
        kwargs[field] = float(value)
    required = [f.name for f in fields(cls) if f.name not in kwargs and f.default is MISSING]
    if required:
        raise DataError(f"{prefix}{key}: missing parameter(s) {', '.join(required)}")
    try:
        model = cls(**kwargs)
    except ParameterError as exc:
        raise DataError(f"{prefix}{key}: {exc}") from None
    return Axis(name=name, model=model, description=description or f"user axis ({model_name})",
                current_limit_a=float(limit),
                source=f"parameter file {where}" if where else "user parameters")


def load_axes(path: str | Path) -> dict[str, Axis]:
    """Read user axes from a TOML (``.toml``) or JSON (``.json``) file.

    Returns
    -------
    dict of str to Axis

    Raises
    ------
    DataError
        If the file is missing or unreadable, not valid TOML/JSON (with line
        and column), has no ``axes`` table, reuses a preset name, or any axis
        has a missing, unknown or invalid parameter (named by its key).
    """
    path = Path(path)
    where, raw = read_bytes(path, what="parameter")
    suffix = path.suffix.lower()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(f"{where}: not UTF-8 text (byte {exc.start})") from None
    if suffix == ".toml":
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DataError(f"{where}: invalid TOML: {exc}") from None
    elif suffix == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DataError(f"{where} line {exc.lineno}: invalid JSON: {exc.msg} (column {exc.colno})") from None
    else:
        raise DataError(f"{where}: parameter files must end in .toml or .json, not {suffix or '(no suffix)'!r}")
    if not isinstance(doc, dict) or "axes" not in doc:
        raise DataError(f"{where}: expected a top-level 'axes' table ([axes.NAME] in TOML)")
    extra_keys = [k for k in doc if k != "axes"]
    if extra_keys:
        raise DataError(f"{where}: unknown top-level key {extra_keys[0]!r}; only 'axes' is allowed")
    axes = doc["axes"]
    if not isinstance(axes, dict) or not axes:
        raise DataError(f"{where}: 'axes' must be a non-empty table of axes")
    out: dict[str, Axis] = {}
    for name, spec in axes.items():
        if name in AXES:
            raise DataError(f"{where}: axes.{name} reuses the name of a built-in preset; choose another name")
        out[name] = axis_from_mapping(name, spec, where=where)
    return out
