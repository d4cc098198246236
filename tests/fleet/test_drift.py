"""fleet.drift: the rules on rows with known numbers, and the acceptance figures on a fleet of 240 axes.

The large fleet's rows are what the fits of its tests would report, drawn from
the physics, not from a fit: each measurement's parameters are the
statistically linearized drive at its excitation level
(:func:`drivefreq.nonlinear.equivalent_linear`, the self-consistent random-input
describing functions of the friction and the dead-zone spring; linear axes are
their own), plus Gaussian scatter of the size the fits report as their
standard errors (measured on repeated simulated tests: the reported errors are
1.0–2× the scatter, so equal scatter is the hard case). The end-to-end check —
recordings, FRFs, fits on the cluster, drift — is tests/jobs/test_fleet.py
(40 items) and tests/bench/bench_fleet.py (408 items).
"""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from drivefreq import AXES
from drivefreq.errors import ParameterError
from drivefreq.fleet import AxisDrift, Move, fleet_drift
from drivefreq.fleet.drift import CAUSE_MARGIN, DEFAULT_MARGIN, FLEET_MINIMUM
from drivefreq.fleet.simulate import plan_fleet
from drivefreq.models import TwoInertiaDrive
from drivefreq.nonlinear import NonlinearDrive, equivalent_linear

#: Relative scatter of each fitted parameter of one test (8 s at 500 Hz, random excitation; the median
#: reported standard error of 30 simulated tests of the base and upper-arm presets at 5 %).
SCATTER = {
    "inertia_motor": 5e-4,
    "inertia_load": 0.025,
    "damping_motor": 0.015,
    "damping_load": 0.5,
    "stiffness": 0.013,
    "shaft_damping": 0.05,
}
LEVELS = (5.0, 15.0)
PARAMS = tuple(SCATTER)


def _row(robot, axis, date, level, values, stds, **extra):
    row = {"robot": robot, "axis": axis, "date": date, "status": "ok", "level_pct": level, "suggestion": ""}
    for p, x in values.items():
        row[p], row[f"{p}_std"] = x, stds[p]
    return {**row, **extra}


# ---------------------------------------------------------------- the rules on known numbers
def _history(values_by_date, *, robot="R1", axis="base", level="5", stds=None):
    stds = stds or {p: 0.01 for p in PARAMS}
    return [_row(robot, axis, date, level, values, stds) for date, values in values_by_date]


BASE = {p: 1.0 for p in PARAMS}


def test_a_move_beyond_the_margin_is_flagged_with_its_numbers_and_a_smaller_one_is_not():
    # combined σ = hypot(0.01, 0.01) = 0.01414: 0.06 is 4.24σ (> 4), 0.05 is 3.54σ (< 4)
    rows = _history(
        [("2025-01-01", BASE), ("2025-03-01", {**BASE, "stiffness": 0.95}), ("2025-05-01", {**BASE, "stiffness": 0.94})]
    )
    d = fleet_drift(rows, units={"stiffness": "N·m/rad"})
    (a,) = d.flagged
    (m,) = a.moves
    assert (a.robot, a.axis, a.cause, a.date_first, a.date_last) == (
        "R1",
        "base",
        "stiffness-loss",
        "2025-01-01",
        "2025-05-01",
    )
    assert (m.parameter, m.against, m.date_reference, m.date, m.reference, m.value) == (
        "stiffness",
        "history",
        "2025-01-01",
        "2025-05-01",
        1.0,
        0.94,
    )
    assert m.sigma == pytest.approx(math.sqrt(2) * 0.01) and m.z == pytest.approx(-0.06 / (math.sqrt(2) * 0.01))
    assert m.change_pct == pytest.approx(-6.0)
    assert m.describe() == "stiffness -6 % (1 → 0.94 N·m/rad, z -4.2) at 5 %"
    assert a.line() == (
        "R1 base (2025-05-01): stiffness loss — since 2025-01-01: stiffness -6 % (1 → 0.94 N·m/rad, z -4.2) at 5 %"
    )
    assert fleet_drift(rows[:2]).flagged == ()
    assert fleet_drift(rows, margin=5.0).flagged == ()


def test_a_fall_of_stiffness_at_the_small_level_only_is_a_clearance_and_at_both_levels_a_loss():
    s = {p: 0.01 for p in PARAMS}

    def axis(robot, k_small, k_large):
        return _history(
            [("2025-01-01", BASE), ("2025-06-01", {**BASE, "stiffness": k_small})], robot=robot, level="5", stds=s
        ) + _history(
            [("2025-01-01", BASE), ("2025-06-01", {**BASE, "stiffness": k_large})], robot=robot, level="15", stds=s
        )

    # relative falls 0.30 and 0.10: their difference 0.20 against σ = hypot(0.01414, 0.01414) = 0.02 is 10σ
    assert fleet_drift(axis("R1", 0.70, 0.90)).causes() == {("R1", "base"): "backlash"}
    # 0.30 and 0.27: 1.5σ < CAUSE_MARGIN
    assert CAUSE_MARGIN > 0.03 / 0.02
    assert fleet_drift(axis("R1", 0.70, 0.73)).causes() == {("R1", "base"): "stiffness-loss"}
    # one level cannot tell a clearance from a loss
    assert fleet_drift(axis("R1", 0.70, 0.90)[:2]).causes() == {("R1", "base"): "stiffness-loss"}


@pytest.mark.parametrize(
    "change,cause",
    [
        ({"damping_motor": 1.3}, "friction-rise"),
        ({"inertia_load": 1.2}, "other"),
        ({"damping_motor": 1.3, "stiffness": 0.5}, "stiffness-loss"),  # the larger |z| names the cause
        ({"damping_motor": 0.7}, "other"),  # a damping that fell is no friction rise
    ],
)
def test_the_cause_is_the_largest_move_of_its_kind(change, cause):
    rows = _history([("2025-01-01", BASE), ("2025-06-01", {**BASE, **change})])
    assert fleet_drift(rows).causes() == {("R1", "base"): cause}


@pytest.mark.parametrize(
    "effect,cause", [("structural-mode", "new-effect"), ("backlash", "backlash"), ("coulomb-friction", "friction-rise")]
)
def test_a_new_effect_that_earns_its_place_flags_the_axis(effect, cause):
    rows = _history([("2025-01-01", BASE), ("2025-06-01", BASE)])
    rows[1] = {**rows[1], "suggestion": effect}
    (a,) = fleet_drift(rows).flagged
    assert (a.cause, a.new_effect, a.moves) == (cause, effect, ())
    assert a.line().endswith(f"— new: {effect} earns its place")
    rows[0] = {**rows[0], "suggestion": effect}  # there from the start: not new
    assert fleet_drift(rows).flagged == ()


def test_an_axis_out_of_the_fleet_is_flagged_against_the_fleet_median_and_spread():
    rng = np.random.default_rng(4)
    rows = [
        _row(
            f"R{i}",
            "base",
            "2025-01-01",
            "5",
            {"stiffness": 2.0 * (1 + 0.05 * rng.standard_normal())},
            {"stiffness": 0.02},
        )
        for i in range(20)
    ]
    rows.append(_row("R99", "base", "2025-01-01", "5", {"stiffness": 1.2}, {"stiffness": 0.02}))
    d = fleet_drift(rows)
    ks = np.array([r["stiffness"] for r in rows])
    med = float(np.median(ks))
    mad = 1.4826 * float(np.median(np.abs(ks - med)))
    core = ks[np.abs(ks - med) <= 5 * mad]
    assert core.size == 20  # R99 is out of the spread's core
    assert d.references[("base", "5")]["stiffness"] == pytest.approx((med, float(np.std(core, ddof=1)), 20))
    (a,) = d.flagged
    assert (a.robot, a.cause) == ("R99", "fleet-outlier") and a.moves[0].against == "fleet"
    assert "against the fleet: stiffness" in a.line() and "the fleet median" in a.line()
    assert fleet_drift(rows[-FLEET_MINIMUM + 1 :]).references == {}  # too few axes for a reference


def test_the_fleet_bound_is_students_prediction_bound_of_the_margins_tail():
    from scipy import stats

    from drivefreq.fleet.drift import _fleet_bound

    # a normal tail of 4σ (6.3e-5 two-sided) for a fleet known by n axes: t_{n-1} quantile × sqrt(1 + 1/n)
    assert _fleet_bound(4.0, 34) == pytest.approx(stats.t.isf(stats.norm.sf(4.0), 33) * math.sqrt(1 + 1 / 34))
    assert 4.6 < _fleet_bound(4.0, 34) < 4.7 and 4.05 < _fleet_bound(4.0, 200) < 4.15  # the docstring's
    assert _fleet_bound(4.0, 10**6) == pytest.approx(4.0, abs=1e-3)  # a fleet known exactly: the margin


def test_a_point_just_inside_the_fleet_bound_is_not_flagged_and_just_outside_is():
    from drivefreq.fleet.drift import _fleet_bound

    rng = np.random.default_rng(0)
    k = 2.0 + 0.1 * rng.standard_normal(30)
    rows = [_row(f"R{i}", "base", "2025-01-01", "5", {"stiffness": x}, {"stiffness": 1e-9}) for i, x in enumerate(k)]
    # R99's first measurement sits at the median with a large error (its own history then never moves) ...
    rows.append(_row("R99", "base", "2025-01-01", "5", {"stiffness": float(np.median(k))}, {"stiffness": 1.0}))
    med, spread, n = fleet_drift(rows).references[("base", "5")]["stiffness"]
    bound = _fleet_bound(DEFAULT_MARGIN, n) * math.hypot(1e-9, spread)
    # ... and its latest, precise one is compared with the fleet, which its first measurement is part of
    for offset, flagged in ((0.99, False), (1.01, True)):
        probe = _row("R99", "base", "2025-06-01", "5", {"stiffness": med + offset * bound}, {"stiffness": 1e-9})
        causes = fleet_drift(rows + [probe]).causes()
        assert causes == ({("R99", "base"): "fleet-outlier"} if flagged else {})


def test_a_new_effect_must_be_seen_at_every_level_of_the_latest_date():
    two = _history([("2025-01-01", BASE), ("2025-06-01", BASE)], level="5") + _history(
        [("2025-01-01", BASE), ("2025-06-01", BASE)], level="15"
    )
    one = [dict(r) for r in two]
    one[1]["suggestion"] = "structural-mode"  # at 5 % only
    assert fleet_drift(one).flagged == ()
    both = [dict(r) for r in one]
    both[3]["suggestion"] = "structural-mode"  # and at 15 %
    assert fleet_drift(both).causes() == {("R1", "base"): "new-effect"}
    other = [dict(r) for r in one]
    other[3]["suggestion"] = "time-delay"  # two different effects: not confirmed
    assert fleet_drift(other).flagged == ()


def test_error_rows_are_counted_not_analysed_and_the_points_are_the_latest_modes():
    rows = _history([("2025-01-01", BASE), ("2025-06-01", BASE)])
    rows[1] = {**rows[1], "torsional_f_hz": 9.5, "torsional_zeta": 0.3}
    rows.append({"robot": "R1", "axis": "base", "date": "2025-07-01", "status": "error", "error": "bad file"})
    d = fleet_drift(rows)
    assert (d.n_rows, d.n_errors, d.n_axes, d.flagged) == (3, 1, 1, ())
    (p,) = d.points
    assert (p.robot, p.date, p.torsional_f_hz, p.torsional_zeta, p.flagged) == ("R1", "2025-06-01", 9.5, 0.3, False)


def test_bad_margin_and_cause_are_parameter_errors():
    with pytest.raises(ParameterError, match=r"^margin=0.0 must be"):
        fleet_drift([], margin=0.0)
    with pytest.raises(ParameterError, match=r"^cause='rust' must be one of"):
        AxisDrift(robot="R1", axis="base", cause="rust", moves=(), new_effect="", date_first="", date_last="")
    assert (
        Move(
            parameter="k",
            against="history",
            level_pct="",
            date_reference="",
            date="",
            reference=0.0,
            value=1.0,
            sigma=1.0,
        ).change_pct
        == math.inf
    )


# ---------------------------------------------------------------- the acceptance figures
def _equivalent(sim, stage, level_pct):
    """What a fit at *level_pct* sees of *sim* at *stage*: the linear drive, or its RIDF-equivalent."""
    plant = sim.plant(stage)
    if not isinstance(plant, NonlinearDrive):
        return plant
    eq = equivalent_linear(plant, level_pct / 100.0 * sim.axis.current_limit_a, band_hz=(0.0, 100.0))
    return eq.mechanics


def test_on_240_axes_with_24_degraded_90_percent_are_flagged_with_their_cause_and_under_2_percent_of_the_rest():
    axes = [AXES[n] for n in ("base", "upper-arm", "forearm")]
    plan = plan_fleet(axes, robots=80, degraded=24, seed=11, level_pct=LEVELS[0], f_max_hz=100.0)
    rng = np.random.default_rng(12)
    dates = [(dt.date(2025, 1, 6) + dt.timedelta(days=60 * j)).isoformat() for j in range(3)]
    rows = []
    for sim in plan:
        for j, date in enumerate(dates):
            for level in LEVELS:
                truth: TwoInertiaDrive = _equivalent(sim, j / 2, level)
                values = {p: getattr(truth, p) * (1 + SCATTER[p] * rng.standard_normal()) for p in PARAMS}
                stds = {p: SCATTER[p] * abs(getattr(truth, p)) for p in PARAMS}
                rows.append(_row(sim.robot, sim.axis.name, date, f"{level:g}", values, stds))
    causes = fleet_drift(rows, margin=DEFAULT_MARGIN).causes()
    degraded = {(s.robot, s.axis.name): s.degradation for s in plan if s.degradation != "none"}
    healthy = [(s.robot, s.axis.name) for s in plan if s.degradation == "none"]
    right = sum(causes.get(k) == d for k, d in degraded.items())
    false = sum(k in causes for k in healthy)
    assert len(plan) == 240 and len(degraded) == 24
    assert right >= 0.9 * len(degraded), {k: (d, causes.get(k)) for k, d in degraded.items()}
    assert false <= 0.02 * len(healthy), [(k, causes[k]) for k in healthy if k in causes]
