"""fleet.simulate: the spread, the choice of degraded axes and the sizes of their degradations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal

from drivefreq import AXES
from drivefreq.errors import ParameterError
from drivefreq.fleet.simulate import BACKLASH_TWIST_FRACTION, DEGRADATIONS, SPREAD, STIFFNESS_LOSS, band_rms, plan_fleet
from drivefreq.models import TwoInertiaDrive
from drivefreq.nonlinear import Friction, NonlinearDrive, PiecewiseLinearSpring

TWO_INERTIA = [AXES[n] for n in ("base", "upper-arm", "forearm")]


def test_band_rms_is_the_rms_of_the_response_to_band_limited_white_current():
    # eq. 2 written here: Wm/Ic = Kt (Jl s² + (Bl + c) s + k) / D(s), D the characteristic polynomial
    m = AXES["base"].model
    jm, jl, bm, bl, k, c, kt = (
        m.inertia_motor,
        m.inertia_load,
        m.damping_motor,
        m.damping_load,
        m.stiffness,
        m.shaft_damping,
        m.torque_constant,
    )
    den = [jm * jl, jm * (bl + c) + jl * (bm + c), bm * bl + (bm + bl) * c + (jm + jl) * k, (bm + bl) * k]
    num = [kt * jl, kt * (bl + c), kt * k]

    def power(f):
        _, h = signal.freqs(num, den, worN=[2 * math.pi * f])
        return abs(h[0]) ** 2

    # a white current of RMS 0.5 A over 0–100 Hz has the density 0.25/100 A²/Hz
    var, _ = integrate.quad(power, 0.0, 100.0, limit=400, points=[9.0, 9.6, 10.0])
    expected = math.sqrt(0.25 / 100.0 * var)
    assert band_rms(m, "motor-velocity", rms_a=0.5, f_max_hz=100.0) == pytest.approx(expected, rel=1e-3)


def test_the_spread_has_the_stated_relative_sizes_and_leaves_the_gear_ratio():
    plan = plan_fleet([AXES["upper-arm"]], robots=400, degraded=0, seed=5, level_pct=5.0, f_max_hz=100.0)
    base = AXES["upper-arm"].model  # every parameter non-zero
    for name, s in SPREAD.items():
        logs = np.log([getattr(a.model, name) / getattr(base, name) for a in plan])
        # 400 draws: the standard deviation is within 15 % of s (its sampling error is s/√800 ≈ 3.5 %)
        assert np.std(logs) == pytest.approx(s, rel=0.15) and abs(np.mean(logs)) < 4 * s / math.sqrt(400)
    assert {a.model.gear_ratio for a in plan} == {base.gear_ratio}
    assert [a.robot for a in plan[:2]] == ["R001", "R002"]
    zero = plan_fleet([AXES["base"]], robots=3, degraded=0, seed=5, level_pct=5.0, f_max_hz=100.0)
    assert {a.model.damping_load for a in zero} == {0.0}  # the base axis's Bl = 0 stays 0


def test_the_degraded_axes_are_drawn_take_each_degradation_in_turn_and_the_seed_fixes_them():
    plan = plan_fleet(TWO_INERTIA, robots=10, degraded=7, seed=1, level_pct=5.0, f_max_hz=100.0)
    kinds = [a.degradation for a in plan if a.degradation != "none"]
    assert kinds == [DEGRADATIONS[i % 3] for i in range(7)]
    again = plan_fleet(TWO_INERTIA, robots=10, degraded=7, seed=1, level_pct=5.0, f_max_hz=100.0)
    assert [(a.robot, a.axis.name, a.degradation, a.size) for a in plan] == [
        (a.robot, a.axis.name, a.degradation, a.size) for a in again
    ]
    other = plan_fleet(TWO_INERTIA, robots=10, degraded=7, seed=2, level_pct=5.0, f_max_hz=100.0)
    assert [a.degradation for a in other] != [a.degradation for a in plan]


def test_the_sizes_give_the_stated_equivalent_changes_at_the_smallest_level():
    plan = plan_fleet([AXES["upper-arm"]], robots=3, degraded=3, seed=0, level_pct=5.0, f_max_hz=100.0)
    loss, friction, backlash = sorted(plan, key=lambda a: DEGRADATIONS.index(a.degradation))
    rms_a = 0.05 * AXES["upper-arm"].current_limit_a
    assert loss.size == STIFFNESS_LOSS and loss.size_unit == "1"
    assert loss.plant(1.0).stiffness == pytest.approx(loss.model.stiffness * (1 - STIFFNESS_LOSS))
    assert loss.plant(0.5).stiffness == pytest.approx(loss.model.stiffness * (1 - STIFFNESS_LOSS / 2))
    # Coulomb friction that doubles Bm: its RIDF at the linear axis's velocity RMS is Bm + Bm
    sigma_v = band_rms(friction.model, "motor-velocity", rms_a=rms_a, f_max_hz=100.0)
    drive = friction.plant(1.0)
    assert isinstance(drive, NonlinearDrive) and friction.size_unit == "N·m"
    assert float(drive.friction_motor.ridf(sigma_v)) == pytest.approx(2 * friction.model.damping_motor, rel=1e-9)
    assert float(Friction(coulomb_torque=friction.size).ridf(sigma_v)) == pytest.approx(friction.model.damping_motor)
    # the clearance: half-width 0.5 σ_x, a dead-zone spring whose RIDF there is k (1 − erf(0.5/√2)) ≈ 0.62 k
    sigma_x = band_rms(backlash.model, "shaft-twist", rms_a=rms_a, f_max_hz=100.0)
    spring = backlash.plant(1.0).spring
    assert isinstance(spring, PiecewiseLinearSpring) and spring.inner_stiffness == 0.0
    assert spring.breakpoint_twist == pytest.approx(BACKLASH_TWIST_FRACTION * sigma_x)
    assert float(spring.ridf(sigma_x)) / backlash.model.stiffness == pytest.approx(1 - math.erf(0.5 / math.sqrt(2)))
    # the first measurement of every axis is healthy (its own linear drive)
    assert all(a.plant(0.0) is a.model for a in plan) and isinstance(plan[0].model, TwoInertiaDrive)


@pytest.mark.parametrize(
    "options,message",
    [
        ({"robots": 0}, r"^robots=0 must be an integer >= 1"),
        ({"degraded": 4}, r"^degraded=4 is more than the 3 axes of 1 robots × 3 axes"),
        ({"degraded": -1}, r"^degraded=-1 must be an integer >= 0"),
    ],
)
def test_bad_plans_are_parameter_errors(options, message):
    kwargs = {"robots": 1, "degraded": 0, "seed": 0, "level_pct": 5.0, "f_max_hz": 100.0, **options}
    with pytest.raises(ParameterError, match=message):
        plan_fleet(TWO_INERTIA, **kwargs)


def test_a_first_order_axis_cannot_be_in_a_simulated_fleet():
    with pytest.raises(ParameterError, match=r"^axes: 'wrist-twist' is a first-order axis; a simulated fleet needs"):
        plan_fleet([AXES["wrist-twist"]], robots=1, degraded=0, seed=0, level_pct=5.0, f_max_hz=100.0)


def test_a_degradation_must_be_known_and_a_stage_not_negative():
    plan = plan_fleet([AXES["base"]], robots=1, degraded=1, seed=0, level_pct=5.0, f_max_hz=100.0)
    from dataclasses import replace

    with pytest.raises(ParameterError, match=r"^degradation='rust' must be one of"):
        replace(plan[0], degradation="rust")
    with pytest.raises(ParameterError, match=r"^stage=-1.0 must be"):
        plan[0].plant(-1.0)
