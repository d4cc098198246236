"""Axes and their models: the one place that maps an axis and a structure name to a model.

Every job that takes ``--axis NAME [--model STRUCTURE]`` asks here:
:func:`resolve_axis` (presets and a user's axes file), :func:`axis_model`
(the axis's own model, its rigid first-order approximation, its four-DOF
model or that model's forearm sub-system), :func:`nonlinear_model` (the
nonlinear drive or servo of ``drivefreq sidf``), :func:`nonlinear_preset`
and :func:`structural_models` (what the main job's default measurement and
sections 5–6 use), and :func:`linear_effects` (the ``--effect`` /
``--hidden`` specifications).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from .. import _validate as v
from ..errors import ParameterError
from ..models import (
    AXES,
    FOREARM_SWAY_YAW,
    Axis,
    TwoInertiaDrive,
    four_dof_for_axis,
    get_axis,
    load_axes,
    parse_effect,
)
from ..models.effects import Effect
from ..models.four_dof import FOUR_DOF_AXES
from ..nonlinear import NONLINEAR_AXIS_NAMES, get_nonlinear_axis

__all__ = [
    "Structure",
    "STRUCTURES",
    "axis_table",
    "axis_lines",
    "resolve_axis",
    "axis_model",
    "nonlinear_preset",
    "nonlinear_model",
    "structural_models",
    "linear_effects",
]

#: The model structures a job can be asked for.
Structure = Literal["two-inertia", "first-order", "four-dof", "sway-yaw"]
STRUCTURES: tuple[str, ...] = ("two-inertia", "first-order", "four-dof", "sway-yaw")


def axis_table(axes_file: str | Path | None = None) -> dict[str, Axis]:
    """The axis presets, then the user's axes of *axes_file* (TOML or JSON; see :func:`drivefreq.load_axes`)."""
    table = dict(AXES)
    if axes_file is not None:
        table.update(load_axes(axes_file))
    return table


def resolve_axis(name: str, *, axes_file: str | Path | None = None) -> Axis:
    """The axis called *name*: a preset, or one of *axes_file*.

    Raises
    ------
    ParameterError
        If there is no such axis (the message lists the known ones).
    """
    return get_axis(name, axis_table(axes_file) if axes_file is not None else None)


def axis_lines(axes_file: str | Path | None = None) -> list[str]:
    """The axes, one aligned line each (name, model structure, description): what ``drivefreq axes`` prints."""
    table = axis_table(axes_file)
    width = max(len(n) for n in table)
    return [f"{name:<{width}}  {axis.model.structure:<11}  {axis.description}" for name, axis in table.items()]


def axis_model(axis: Axis, structure: Structure | None = None) -> Any:
    """The model of *axis* with the given structure (default: the axis's own).

    ``first-order`` of a two-inertia axis is its rigid-body approximation
    (:meth:`~drivefreq.TwoInertiaDrive.rigid`); ``four-dof`` its four-DOF
    drive + forearm model and ``sway-yaw`` that model's forearm sub-system
    (:func:`~drivefreq.models.four_dof_for_axis`: only ``base`` has one).

    Raises
    ------
    ParameterError
        If *structure* is unknown, ``two-inertia`` is asked of a first-order
        axis, or the axis has no four-DOF preset.
    """
    own = axis.model
    if structure is None or structure == own.structure:
        return own
    v.choice("model", structure, STRUCTURES)
    if structure == "first-order" and isinstance(own, TwoInertiaDrive):  # (a first-order axis returned above)
        return own.rigid()
    if structure == "two-inertia":
        raise ParameterError(
            f"model={structure!r} does not fit axis {axis.name!r}, a {own.structure} axis: it needs a resonant axis",
            parameter="model",
        )
    model = four_dof_for_axis(axis.name)
    return model if structure == "four-dof" else model.forearm


def nonlinear_preset(axis: Axis) -> Any:
    """The nonlinear preset of *axis* (:func:`drivefreq.nonlinear.get_nonlinear_axis`), or None if it has none."""
    return get_nonlinear_axis(axis.name) if axis.name in NONLINEAR_AXIS_NAMES else None


def nonlinear_model(axis: str, *, closed_loop: bool = False) -> Any:
    """The nonlinear drive of the axis called *axis* (current input), or with *closed_loop* its velocity servo.

    Raises
    ------
    ParameterError
        If the axis has no nonlinear preset (the message lists those that do).
    """
    preset = get_nonlinear_axis(axis)
    return preset.servo if closed_loop else preset.drive


def structural_models(axis: Axis) -> tuple[Any, Any]:
    """``(sway/yaw sub-system, four-DOF model)`` of section 6 for *axis*, or ``(None, None)``.

    The sway/yaw sub-system is the paper's nondimensional set
    (:data:`~drivefreq.FOREARM_SWAY_YAW`, eq. 6–7).
    """
    if axis.name not in FOUR_DOF_AXES:
        return None, None
    return FOREARM_SWAY_YAW, four_dof_for_axis(axis.name)


def linear_effects(parameter: str, specs: Sequence[Effect | str]) -> tuple[Effect, ...]:
    """Effects given as objects or ``NAME:key=value,...`` specifications (:func:`~drivefreq.models.parse_effect`).

    A bad specification is a ParameterError naming *parameter* and the
    specification.
    """
    out = []
    for spec in specs:
        if not isinstance(spec, str):
            out.append(spec)
            continue
        try:
            out.append(parse_effect(spec))
        except ParameterError as exc:
            raise ParameterError(f"{parameter}={spec!r}: {exc}", parameter=parameter) from None
    return tuple(out)
