"""The job behind ``drivefreq model``: parameters, factored transfer functions, DC gains and modes of an axis.

:func:`model_summary` returns a :class:`ModelSummary`; its
:meth:`~ModelSummary.as_dict` is the JSON document of ``drivefreq model
--json`` and its :meth:`~ModelSummary.lines` the text the command prints.

The document (schema in docs/json.md)::

    {"axis": str, "model": str, "description": str, "source": str,
     "parameters": {name: value}, "units": {name: unit},
     "transfer_functions": {key: {"output": str, "input": str, "factored": str, "dc_gain": float}},
     "modes": [{"name": str, "f_hz": float|null, "zeta": float|null, "tau_s": float|null}],
     ...}

Drive models (two-inertia, first-order) have the channels ``wm/ic``,
``wl/ic``, ``wm/tl``, ``wl/tl`` and, with an anti-resonance,
``antiresonances``. ``four-dof`` adds ``ab/ic``, ``aw/fw``, ``xs/fw``, a
``shape`` and ``strain_energy`` per mode, ``shape_coordinates`` and
``fixed_base_modes``; ``sway-yaw`` has ``yaw/thb``, ``sway/thb``,
``wrist/thb``, ``nondimensional`` and a ``shape`` and ``f_nondimensional``
per mode.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ..models import Axis
from ._json import strict_json
from .axes import Structure, axis_model

__all__ = ["ModelSummary", "model_summary"]

_TF_CHANNELS = {
    "wm/ic": ("motor-velocity", "current"),
    "wl/ic": ("load-velocity", "current"),
    "wm/tl": ("motor-velocity", "load-torque"),
    "wl/tl": ("load-velocity", "load-torque"),
}
_FOUR_DOF_CHANNELS = {
    **_TF_CHANNELS,
    "ab/ic": ("base-acceleration", "current"),
    "aw/fw": ("wrist-acceleration", "wrist-force"),
    "xs/fw": ("sway-displacement", "wrist-force"),
}
_SWAY_YAW_CHANNELS = {
    "yaw/thb": ("yaw-angle", "base-angle"),
    "sway/thb": ("sway-displacement", "base-angle"),
    "wrist/thb": ("wrist-displacement", "base-angle"),
}


def _mode_text(mode: Mapping[str, Any]) -> str:
    """``f 9.607 Hz   zeta 0.290`` or ``tau 0.04868 s``: the values a mode has, the absent ones left out."""
    parts = [(mode.get("f_hz"), "f {:.4g} Hz"), (mode.get("zeta"), "zeta {:.3f}"), (mode.get("tau_s"), "tau {:.4g} s")]
    return "   ".join(spec.format(x) for x, spec in parts if x is not None)


@dataclass(frozen=True, kw_only=True, eq=False)
class ModelSummary:
    """The summary of one model of an axis (module docstring).

    Attributes
    ----------
    document : mapping
        The JSON document, read-only (:meth:`as_dict` gives a copy).
    """

    document: Mapping[str, Any]

    def __post_init__(self) -> None:
        object.__setattr__(self, "document", MappingProxyType(dict(self.document)))

    def json(self) -> str:
        """:meth:`as_dict` as the strict JSON text ``--json`` prints."""
        return strict_json(self.as_dict())

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq model --json`` (a copy)."""
        return copy.deepcopy(dict(self.document))

    def lines(self) -> list[str]:
        """The text ``drivefreq model`` prints."""
        s = self.document
        out = [
            f"axis {s['axis']}: {s['model']} model — {s['description']}",
            f"  source: {s['source']}",
            "  parameters:",
        ]
        out += [f"    {name:<18} {value:<12.6g} {s['units'].get(name, '')}" for name, value in s["parameters"].items()]
        if s.get("nondimensional"):
            out.append("  nondimensional (paper eq. 6–7; omega0 in rad/s):")
            out.append("    " + "  ".join(f"{name} {value:.6g}" for name, value in s["nondimensional"].items()))
        out.append("  transfer functions (paper notation K(a)[z,w], a and w in rad/s):")
        out += [
            f"    {key:<6} = {tf['factored']:<40} DC gain {tf['dc_gain']:.4g}"
            for key, tf in s["transfer_functions"].items()
        ]
        out.append("  modes:")
        for m in s["modes"]:
            shape = ""
            if m.get("shape") is not None:
                shape = "   shape (" + ", ".join(f"{x:.3g}" for x in m["shape"]) + ")"
            out.append(f"    {m['name']:<12} {_mode_text(m)}{shape}")
        if s.get("shape_coordinates"):
            out.append(f"    (mode shapes in {', '.join(s['shape_coordinates'])})")
        for key, note in (("fixed_base_modes", "(base held fixed)"), ("antiresonances", "(zero of wm/ic)")):
            out += [f"    {m['name']:<12} {_mode_text(m)}  {note}" for m in s.get(key, [])]
        return out


def _channels(model: Any, channels: Mapping[str, tuple[str, str]]) -> dict[str, Any]:
    return {
        key: {
            "output": out,
            "input": inp,
            "factored": model.factored(out, inp).format(),
            "dc_gain": model.dc_gain(out, inp) + 0.0,
        }
        for key, (out, inp) in channels.items()
    }


def _mode(mode: Any, **extra: Any) -> dict[str, Any]:
    d = mode.as_dict()
    if mode.shape is not None:
        d["shape"] = list(mode.shape)
    d.update(extra)
    return d


def _head(axis: Axis, model: Any, description: str, source: str) -> dict[str, Any]:
    return {
        "axis": axis.name,
        "model": model.structure,
        "description": description,
        "source": source,
        "parameters": model.parameters(),
        "units": dict(model.units),
    }


def _drive_summary(axis: Axis, model: Any) -> dict[str, Any]:
    extra = {"antiresonances": [model.antiresonance().as_dict()]} if hasattr(model, "antiresonance") else {}
    return {
        **_head(axis, model, axis.description, axis.source),
        "transfer_functions": _channels(model, _TF_CHANNELS),
        "modes": [m.as_dict() for m in model.modes()],
        **extra,
    }


def _four_dof_summary(axis: Axis, model: Any) -> dict[str, Any]:
    energy = model.strain_energy_fractions()
    return {
        **_head(
            axis,
            model,
            "motor, base, forearm sway and yaw (paper Fig. 4)",
            "drive: the axis preset; forearm: the reference sheet's sway/yaw set with a chosen scale "
            "(see drivefreq.models.four_dof.base_four_dof)",
        ),
        "transfer_functions": _channels(model, _FOUR_DOF_CHANNELS),
        "modes": [_mode(m, strain_energy=energy.get(m.name)) for m in model.modes()],
        "shape_coordinates": ["motor-angle/N", "base-angle", "sway-displacement/a", "yaw-angle"],
        "fixed_base_modes": [m.as_dict() for m in model.forearm.modes()],
    }


def _sway_yaw_summary(axis: Axis, model: Any) -> dict[str, Any]:
    nd = model.nondimensional()
    f_nd = nd.natural_frequencies()
    return {
        **_head(
            axis,
            model,
            "forearm sway/yaw sub-system, base rotation as input (paper eq. 6–7)",
            "reference sheet's nondimensional set (paper 0.9/2.7, 0.045/0.14) with the scale of the four-dof preset",
        ),
        "nondimensional": nd.symbols(),
        "transfer_functions": _channels(model, _SWAY_YAW_CHANNELS),
        "modes": [_mode(m, f_nondimensional=f_nd[m.name]) for m in model.modes()],
        "shape_coordinates": ["sway-displacement/a / yaw-angle", "1"],
    }


_SUMMARIES = {"four-dof": _four_dof_summary, "sway-yaw": _sway_yaw_summary}


def model_summary(axis: Axis, *, model: Structure | None = None) -> ModelSummary:
    """The summary of *axis*'s model of structure *model* (default: the axis's own; :func:`.axis_model`).

    Raises
    ------
    ParameterError
        If the axis has no model of that structure.
    """
    m = axis_model(axis, model)
    return ModelSummary(document=_SUMMARIES.get(m.structure, _drive_summary)(axis, m))
