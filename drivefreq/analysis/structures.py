"""The structural models as fittable structures: ``four-dof`` and ``sway-yaw``.

``four-dof`` (:class:`~drivefreq.models.FourDofDrive`, paper Fig. 4): the
drive parameters (``Jm, Jl, Bm, Bl, k, c`` and ``Kt``) and the forearm
support (``k_x, c_x, k_z, c_z``) are fitted; the forearm geometry (mass
``M``, ``r``, ``c``, ``a``) and the gear ratio ``N`` are held at the start
model's values (by default the base-axis preset,
:func:`~drivefreq.models.base_four_dof`): from current → motor FRFs they only
act through the coupling ratio ``M a²/(N² Jl)`` and the support stiffnesses,
and cannot be told apart. The forearm mass fixes the absolute scale, so
``Kt`` is held at the start model's value (0.985 N·m/A for the preset) unless
the caller fixes a scale parameter. Start: a two-inertia fit of the motor and
load FRFs gives the drive; the forearm starts from the template with its
support stiffnesses scaled so that its sway mode sits at the largest missed
resonance of that fit.

``sway-yaw`` (:class:`~drivefreq.models.SwayYaw`, eq. 6–7): base-angle
inputs; ``r``, ``c``, the stiffnesses and dampings are fitted, the mass ``M``
(unidentifiable: every response depends on stiffness per mass) and the wrist
distance ``a`` are held. Start: the sheet's forearm (``M = 6 kg``,
``a = 1 m``) or the given model, with the stiffnesses scaled by 0.5, 1 and 2.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from ..frf import FRF
from ..models.four_dof import FourDofDrive, base_four_dof
from ..models.sway_yaw import FOREARM_SWAY_YAW, SwayYaw
from ..models.two_inertia import TwoInertiaDrive
from ._params import StructureInfo, register_structure

__all__: list[str] = []

_DRIVE = tuple(f.name for f in dataclasses.fields(TwoInertiaDrive))
_ARM = tuple(f.name for f in dataclasses.fields(SwayYaw))
_GEOMETRY = ("mass", "radius_of_gyration", "offset_cm", "length_wrist")


def _build_four_dof(values: dict[str, float]) -> FourDofDrive:
    return FourDofDrive(
        drive=TwoInertiaDrive(**{n: values[n] for n in _DRIVE}), forearm=SwayYaw(**{n: values[n] for n in _ARM})
    )


def _read_four_dof(model: FourDofDrive) -> dict[str, float]:
    return {**model.drive.parameters(), **model.forearm.parameters()}


def _four_dof_starts(frfs: Sequence[FRF], kt: float, template: FourDofDrive | None = None) -> list[dict[str, float]]:
    from .fitting import fit

    template = template or base_four_dof()
    drive_frfs = [f for f in frfs if f.input == "current" and f.output.split("-")[0] in ("motor", "load")]
    arm = template.forearm
    n = template.drive.gear_ratio
    out = []
    if drive_frfs:
        two = fit(drive_frfs, "two-inertia", fixed={"torque_constant": kt})
        drive = dataclasses.replace(two.base, gear_ratio=n)
        lines = two.statistics.lines
    else:
        drive, lines = template.drive, ()
    # keep room for a base inertia: the forearm may take at most half of N² Jl
    room = 0.5 * drive.inertia_load * n**2
    if arm.inertia_about_axis > room:
        arm = dataclasses.replace(arm, mass=arm.mass * room / arm.inertia_about_axis)
    base = {**drive.parameters(), **arm.parameters()}
    out.append(base)
    f_sway = FourDofDrive(drive=drive, forearm=arm).mode("sway").f_hz
    from .start import mode_starts

    for cand in mode_starts(lines)[:2] if lines else ():
        ratio = (cand["f_hz"] / f_sway) ** 2 if f_sway else 1.0
        out.append(
            {
                **base,
                "stiffness_lateral": arm.stiffness_lateral * ratio,
                "stiffness_torsional": arm.stiffness_torsional * ratio,
            }
        )
    return out


def _sway_yaw_starts(frfs: Sequence[FRF], kt: float) -> list[dict[str, float]]:
    arm = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    base = arm.parameters()
    return [
        {
            **base,
            "stiffness_lateral": base["stiffness_lateral"] * s,
            "stiffness_torsional": base["stiffness_torsional"] * s,
        }
        for s in (1.0, 0.5, 2.0)
    ]


_HELD_ARM = {n: "forearm geometry, held (acts only through the coupling ratio in these FRFs)" for n in _GEOMETRY}

register_structure(
    StructureInfo(
        name="four-dof",
        cls=FourDofDrive,
        names=_DRIVE + _ARM,
        units={**TwoInertiaDrive.units, **SwayYaw.units},
        fitted=(
            "inertia_motor",
            "inertia_load",
            "damping_motor",
            "damping_load",
            "stiffness",
            "shaft_damping",
            "torque_constant",
            "stiffness_lateral",
            "damping_lateral",
            "stiffness_torsional",
            "damping_torsional",
        ),
        may_be_zero=("damping_motor", "damping_load", "shaft_damping", "damping_lateral", "damping_torsional"),
        scale_parameters=("torque_constant", "inertia_motor", "inertia_load", "stiffness"),
        build=_build_four_dof,
        values_of=_read_four_dof,
        starts=_four_dof_starts,
        default_kt=base_four_dof().drive.torque_constant,
        held_reasons={"gear_ratio": "held (sets the coupling with the forearm)", **_HELD_ARM},
        note=(
            "forearm geometry (mass, radius of gyration, offset, wrist distance) and gear ratio are held at the "
            "start model's values; the forearm mass fixes the absolute scale"
        ),
    )
)

register_structure(
    StructureInfo(
        name="sway-yaw",
        cls=SwayYaw,
        fitted=(
            "radius_of_gyration",
            "offset_cm",
            "stiffness_lateral",
            "damping_lateral",
            "stiffness_torsional",
            "damping_torsional",
        ),
        may_be_zero=("damping_lateral", "damping_torsional"),
        signed=("offset_cm",),
        starts=_sway_yaw_starts,
        held_reasons={
            "mass": "held: responses depend only on stiffness and damping per mass",
            "length_wrist": "held: the wrist station defines the outputs",
        },
        note="the mass M is held (every response depends only on stiffness and damping per unit mass)",
    )
)
