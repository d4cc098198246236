"""The truth of a simulated fleet: per-robot spread of the physics, and axes that degrade in known ways.

:func:`plan_fleet` draws the robots' axes around the presets and picks the
degraded ones; :meth:`SimulatedAxis.plant` is the truth plant of one axis at
a stage of its degradation, for the simulated test rig
(:func:`drivefreq.measure.run_test`; the job is
:func:`drivefreq.jobs.fleet_sim`).

Spread (chosen: the tolerances of a series of one robot model): each
parameter of a robot's axis is its preset's times ``exp(N(0, s))`` with
``s`` = 3 % for the inertias, 5 % for the stiffness, 10 % for the dampings
and 2 % for the torque constant; the gear ratio is the preset's.

Degradations (chosen sizes, reached at the last measurement and growing
linearly in time from zero at the first; the first measurement of every
axis is healthy):

``stiffness-loss``
    The harmonic drive's stiffness ``k`` falls by :data:`STIFFNESS_LOSS` (25 %).
``friction-rise``
    Coulomb friction ``Fc`` appears on the motor (the nonlinear drive of
    :mod:`drivefreq.nonlinear`), at the last measurement large enough to
    double the equivalent motor damping ``Bm + sqrt(2/π) Fc/σ_v`` at the
    smallest test level (σ_v: the motor-velocity RMS of the linear axis
    there); at three times that level it adds a third.
``backlash``
    A clearance of half-width ``b`` in series with the stiffness (a
    dead-zone spring, :class:`drivefreq.nonlinear.PiecewiseLinearSpring`
    with no inner stiffness), at the last measurement ``b`` =
    :data:`BACKLASH_TWIST_FRACTION` (0.5) × the twist RMS σ_x of the linear
    axis at the smallest level: the equivalent stiffness ``k(1 − erf(b/(σ√2)))``
    is then about 62 % of ``k`` there and 87 % at three times that level (the
    simulated drive, whose twist grows as the spring softens, loses less).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..models import Axis, TwoInertiaDrive
from ..nonlinear import CubicSpring, Friction, NonlinearDrive, PiecewiseLinearSpring

__all__ = [
    "DEGRADATIONS",
    "SPREAD",
    "STIFFNESS_LOSS",
    "BACKLASH_TWIST_FRACTION",
    "SimulatedAxis",
    "plan_fleet",
    "band_rms",
]

DEGRADATIONS: tuple[str, ...] = ("stiffness-loss", "friction-rise", "backlash")
#: Relative standard spread of each parameter over the robots (chosen).
SPREAD: dict[str, float] = {
    "inertia_motor": 0.03,
    "inertia_load": 0.03,
    "damping_motor": 0.10,
    "damping_load": 0.10,
    "stiffness": 0.05,
    "shaft_damping": 0.10,
    "torque_constant": 0.02,
}
#: Fraction of the stiffness lost at the last measurement (chosen).
STIFFNESS_LOSS = 0.25
#: Backlash half-width at the last measurement, in twist RMS at the smallest level (chosen).
BACKLASH_TWIST_FRACTION = 0.5


def band_rms(model: TwoInertiaDrive, output: str, *, rms_a: float, f_max_hz: float, n: int = 4000) -> float:
    """RMS of *output* for a white current of RMS *rms_a* over 0–*f_max_hz* (the random test's excitation)."""
    f = np.linspace(f_max_hz / n, f_max_hz, n)
    h = model.frequency_response(f, output=output, input="current").h
    return float(rms_a * math.sqrt(np.mean(np.abs(h) ** 2)))


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulatedAxis:
    """One robot's axis of a simulated fleet.

    Attributes
    ----------
    robot : str
    axis : Axis
        Its type (the preset it is drawn around).
    model : TwoInertiaDrive
        Its healthy physics (the robot's own, after the spread).
    degradation : str
        ``none`` or one of :data:`DEGRADATIONS`.
    size : float
        The degradation at the last measurement: the fraction of stiffness
        lost, the Coulomb torque (N·m) or the backlash half-width (rad);
        0 for a healthy axis.
    """

    robot: str
    axis: Axis
    model: TwoInertiaDrive
    degradation: str = "none"
    size: float = 0.0

    def __post_init__(self) -> None:
        v.choice("degradation", self.degradation, ("none",) + DEGRADATIONS)

    @property
    def size_unit(self) -> str:
        return {"stiffness-loss": "1", "friction-rise": "N·m", "backlash": "rad"}.get(self.degradation, "")

    def plant(self, stage: float) -> Any:
        """The truth plant at *stage* (0 = first measurement, healthy; 1 = last, the full degradation)."""
        m, s = self.model, self.size * v.nonnegative("stage", stage)
        if self.degradation == "none" or s == 0.0:
            return m
        if self.degradation == "stiffness-loss":
            return replace(m, stiffness=m.stiffness * (1.0 - s))
        spring = (
            PiecewiseLinearSpring(inner_stiffness=0.0, outer_stiffness=m.stiffness, breakpoint_twist=s)
            if self.degradation == "backlash"
            else CubicSpring(linear_stiffness=m.stiffness)
        )
        coulomb = s if self.degradation == "friction-rise" else 0.0
        return NonlinearDrive(
            inertia_motor=m.inertia_motor,
            inertia_load=m.inertia_load,
            torque_constant=m.torque_constant,
            spring=spring,
            shaft_damping=m.shaft_damping,
            friction_motor=Friction(viscous_damping=m.damping_motor, coulomb_torque=coulomb),
            friction_load=Friction(viscous_damping=m.damping_load),
            gear_ratio=m.gear_ratio,
        )


def _spread(model: TwoInertiaDrive, rng: np.random.Generator) -> TwoInertiaDrive:
    return replace(model, **{name: getattr(model, name) * math.exp(rng.normal(0.0, s)) for name, s in SPREAD.items()})


def _size(kind: str, axis: Axis, model: TwoInertiaDrive, *, level_pct: float, f_max_hz: float) -> float:
    rms_a = level_pct / 100.0 * axis.current_limit_a
    if kind == "stiffness-loss":
        return STIFFNESS_LOSS
    if kind == "friction-rise":
        sigma_v = band_rms(model, "motor-velocity", rms_a=rms_a, f_max_hz=f_max_hz)
        return model.damping_motor * sigma_v * math.sqrt(math.pi / 2.0)
    return BACKLASH_TWIST_FRACTION * band_rms(model, "shaft-twist", rms_a=rms_a, f_max_hz=f_max_hz)


def plan_fleet(
    axes: Sequence[Axis], *, robots: int, degraded: int, seed: int, level_pct: float, f_max_hz: float
) -> tuple[SimulatedAxis, ...]:
    """The axes of *robots* robots with one axis of each type in *axes*, *degraded* of them degrading.

    The degraded axes are drawn at random; their degradations take
    :data:`DEGRADATIONS` in turn. *level_pct* (the smallest test level, % of
    the current limit) and *f_max_hz* (the excitation band) set the sizes
    of friction and backlash (module docstring).

    Raises
    ------
    ParameterError
        An axis that is not two-inertia, fewer than 1 robot, or more degraded
        axes than there are.
    """
    n = v.positive_int("robots", robots, minimum=1)
    for a in axes:
        if not isinstance(a.model, TwoInertiaDrive):
            raise ParameterError(
                f"axes: {a.name!r} is a {a.model.structure} axis; a simulated fleet needs "
                "two-inertia axes (their stiffness and torsional mode drift)",
                parameter="axes",
            )
    total = n * len(axes)
    k = v.positive_int("degraded", degraded, minimum=0)
    if k > total:
        raise ParameterError(
            f"degraded={k} is more than the {total} axes of {n} robots × {len(axes)} axes", parameter="degraded"
        )
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    width = len(str(n))
    # every a.model is a TwoInertiaDrive: checked at the top
    drawn = [(f"R{i + 1:0{width}d}", a, _spread(cast(TwoInertiaDrive, a.model), rng)) for i in range(n) for a in axes]
    chosen = sorted(int(j) for j in rng.choice(total, size=k, replace=False))
    kinds = {j: DEGRADATIONS[i % len(DEGRADATIONS)] for i, j in enumerate(chosen)}
    out = []
    for j, (robot, axis, model) in enumerate(drawn):
        kind = kinds.get(j, "none")
        size = 0.0 if kind == "none" else _size(kind, axis, model, level_pct=level_pct, f_max_hz=f_max_hz)
        out.append(SimulatedAxis(robot=robot, axis=axis, model=model, degradation=kind, size=size))
    return tuple(out)
