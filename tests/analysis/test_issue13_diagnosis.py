"""Issue 13's symptoms of the diagnosis, on FRFs from a simulator that shares no code with drivefreq.

The data come from ``outside_sim.py`` (the continuous drive equations written
out there, ``scipy.signal`` discretization, RK4 for the nonlinear ones, Welch
H1 or per-period estimates written there too). Each test is one symptom of
the issue: it fails on the main branch the issue was filed against.
"""

from __future__ import annotations

import pytest

from drivefreq import AXES, ParameterError
from drivefreq.analysis import diagnose, ladder
from drivefreq.jobs import compare
from tests.analysis.outside_sim import (
    BASE,
    Drive,
    FourDof,
    frf_of,
    periodic_frf_of,
    simulate_four_dof,
    simulate_linear,
    simulate_nonlinear,
)

KT = BASE["Kt"]
#: The current limit the levels refer to (not written into the files unless a test says so).
I_LIM = 2.0
THETA_LIM = KT * I_LIM / BASE["k"]  # the twist of the limit's torque on the linear spring


def linear_frf(seed=1, nperseg=2048, **drive):
    d = Drive(**{**BASE, **drive})
    u, y = simulate_linear(d, fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.05, seed=seed)
    return frf_of(u, y, fs_hz=1000.0, nperseg=nperseg, f_lo_hz=0.5, f_hi_hz=100.0, metadata={"fs_hz": "1000"})


def level_frfs(pcts, seed=10, **drive):
    d = Drive(**{**BASE, **drive})
    out = []
    for i, p in enumerate(pcts):
        u, y = simulate_nonlinear(
            d, fs_hz=500.0, duration_s=30.0, f_max_hz=50.0, rms_a=p / 100 * I_LIM, noise_rel=0.02, seed=seed + i
        )
        out.append(
            frf_of(
                u,
                y,
                fs_hz=500.0,
                nperseg=1024,
                f_lo_hz=0.5,
                f_hi_hz=45.0,
                metadata={"amplitude_pct": repr(p), "excitation.f_lo_hz": "0", "excitation.f_hi_hz": "50"},
            )
        )
    return out


def added(comparison):
    return [s.added for s in comparison.ladder.steps[1:] if s.how != "removed"]


# ---------------------------------------------------------------- symptom 1
@pytest.mark.parametrize("mode", [(14.6, 0.05, 0.05), (16.0, 0.03, 0.3)], ids=["14.6 Hz weak", "16 Hz strong"])
def test_a_structural_mode_near_the_drives_resonance_is_found(mode):
    # the base axis (torsional 10.1 Hz) plus a mode 45–60 % above it: the bare fit settles between the two
    c = compare([linear_frf(modes=[mode])], "two-inertia", fixed={"torque_constant": KT})
    assert c.fit.structure == "two-inertia+structural-mode" and c.fit.statistics.within_noise
    f = c.fit.parameters["structural-mode.f_hz"]
    # 5 % noise on 200 lines: the frequency within 3 standard errors (and 1 %) of the truth
    assert abs(f.value - mode[0]) < max(3 * f.std, 0.01 * mode[0])
    assert c.fit.parameters["stiffness"].value == pytest.approx(BASE["k"], rel=0.05)


# ---------------------------------------------------------------- symptom 2
@pytest.fixture(scope="module")
def friction_frfs():
    # Coulomb friction of 5 % of the torque at the limit, three levels given as amplitude_pct only
    return level_frfs((10.0, 25.0, 60.0), Tc=0.05 * KT * I_LIM)


@pytest.fixture(scope="module")
def spring_frfs():
    # a hardening spring: 30 % stiffer at the middle level's twist
    return level_frfs((10.0, 25.0, 60.0), seed=20, k3=27.0)


def test_friction_is_fitted_relative_to_the_unknown_limit(friction_frfs):
    c = compare(friction_frfs, "two-inertia", fixed={"torque_constant": KT})
    assert added(c) == ["coulomb-friction"]
    p = c.fit.parameters["coulomb-friction.torque_pct"]
    # the RIDF equivalent is Booton's linearization, exact for a Gaussian velocity only: 10 %
    assert p.value == pytest.approx(5.0, rel=0.1) and p.unit == "%"
    assert any("relative to it" in n for n in c.as_dict()["notes"])


def test_a_stiffening_spring_is_fitted_relative_to_the_unknown_limit(spring_frfs):
    c = compare(spring_frfs, "two-inertia", fixed={"torque_constant": KT})
    assert added(c) == ["stiffening-spring"]
    truth = 100 * 27.0 * THETA_LIM**2 / BASE["k"]
    # Booton's linearization of the cubic assumes a Gaussian twist; at the top level the spring is 2.7× as
    # stiff and the twist far from Gaussian: 20 %
    assert c.fit.parameters["stiffening-spring.stiffening_pct"].value == pytest.approx(truth, rel=0.2)


def test_with_the_limit_known_the_sizes_are_absolute(friction_frfs):
    c = compare(friction_frfs, "two-inertia", fixed={"torque_constant": KT}, current_limit_a=I_LIM)
    assert added(c) == ["coulomb-friction"]
    assert c.fit.parameters["coulomb-friction.torque_nm"].value == pytest.approx(0.05 * KT * I_LIM, rel=0.1)
    with pytest.raises(ParameterError, match=r"states a current limit of 2 A in its metadata, not the 3 A given"):
        compare(c.fit.frfs, "two-inertia", current_limit_a=3.0)


def test_the_axis_gives_the_limit_the_torque_constant_and_the_gear_ratio(friction_frfs):
    axis = AXES["base"]
    c = compare(friction_frfs, axis=axis, refine=False)
    for name in ("torque_constant", "gear_ratio"):
        p = c.fit.parameters[name]
        assert p.fixed and p.value == getattr(axis.model, name) and p.note == "from axis base"
    assert "reporting only" not in "\n".join(c.lines())
    assert all(f.chain.current_limit_a == axis.current_limit_a for f in c.fit.frfs)


# ---------------------------------------------------------------- symptom 5
def test_candidates_that_mean_nothing_are_listed_with_the_reason_not_ranked():
    frf = linear_frf(delay_s=1e-3)
    d = diagnose(frf, "two-inertia", fixed={"torque_constant": KT})
    assert d.suggestions[0].effect == "time-delay"
    lo, hi = float(frf.f_hz[0]), float(frf.f_hz[-1])
    for c in d.candidates:
        for name, value in c.parameters.items():
            std = c.stds[name]
            assert std is not None and std < abs(value), (c.effect, name)
            if name in ("f_hz", "fc_hz"):
                assert value <= 500.0  # below Nyquist of the 1 kHz test
            if name == "f_hz":
                assert lo <= value <= hi
    reasons = {n.effect: n.reason for n in d.not_identifiable}
    assert set(reasons) | {c.effect for c in d.candidates} == {"structural-mode", "time-delay", "current-loop-lag"}
    assert all(r for r in reasons.values())


def test_an_added_mode_outside_the_band_is_an_error_naming_the_band():
    frf = linear_frf()
    with pytest.raises(ParameterError, match=r"start value f_hz=300 is outside the data's band 0.9766–99.61 Hz"):
        ladder([frf], "two-inertia", add=["structural-mode:f_hz=300"])


# ---------------------------------------------------------------- symptom 8
def test_the_ladder_finishes_the_job_by_default():
    frf = linear_frf(modes=[(30.0, 0.03, 0.2)], delay_s=1.5e-3)
    c = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    assert sorted(added(c)) == ["structural-mode", "time-delay"] and c.ladder.stopped == "within noise"
    doc = c.as_dict()
    for name, truth in (("time-delay.delay_s", 1.5e-3), ("structural-mode.f_hz", 30.0)):
        p = doc["parameters"][name]
        assert abs(p["value"] - truth) < 4 * p["std"]  # the final model's parameters, with their std
    one = compare([frf], "two-inertia", fixed={"torque_constant": KT}, refine=False)
    assert len(one.ladder.steps) == 1 and one.diagnosis.suggestions


# ---------------------------------------------------------------- symptom 9
def test_the_four_dof_structure_is_proposed_where_the_axis_has_one():
    truth = FourDof()
    u, y = simulate_four_dof(truth, fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.01, seed=5)
    frf = frf_of(u, y, fs_hz=1000.0, nperseg=4096, f_lo_hz=0.5, f_hi_hz=100.0)
    c = compare([frf], axis=AXES["base"])
    assert c.fit.structure == "four-dof" and c.ladder.steps[1].added == "four-dof"
    modes = {m.name: m.f_hz for m in c.fit.base.modes() if m.f_hz}
    for name, f in truth.modes_hz().items():
        assert modes[name] == pytest.approx(f, rel=0.03), name  # sway and yaw are seen weakly: 3 %
    plain = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    assert not plain.fit.structure.startswith("four-dof")  # no axis: the structure is not tried


# ---------------------------------------------------------------- ambiguities
def test_backlash_at_two_levels_is_called_ambiguous_with_the_test_that_tells():
    c = compare(level_frfs((10.0, 60.0), seed=30, gap=0.02), "two-inertia", fixed={"torque_constant": KT})
    amb = c.as_dict()["ambiguities"]
    assert any({"backlash", "stiffening-spring"} <= set(a["effects"]) and "preload" in a["next_test"] for a in amb)
    assert set(added(c)) <= {"backlash", "stiffening-spring"}


def test_one_level_with_a_misfit_says_another_level_is_needed():
    # a periodic test at one level: the friction's distortion is the same every period, a misfit of the BLA
    d = Drive(**BASE, Tc=0.05 * KT * I_LIM)
    u, y = simulate_nonlinear(
        d, fs_hz=500.0, duration_s=40.0, f_max_hz=50.0, rms_a=0.2 * I_LIM, noise_rel=0.02, seed=3, period_samples=1000
    )
    frf = periodic_frf_of(
        u, y, fs_hz=500.0, period_samples=1000, f_lo_hz=0.5, f_hi_hz=45.0, metadata={"amplitude_pct": "20"}
    )
    c = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    amb = c.as_dict()["ambiguities"]
    assert amb and "coulomb-friction" in amb[0]["effects"] and "another excitation level" in amb[0]["next_test"]
    assert added(c) == []


def test_one_level_within_noise_says_a_nonlinearity_is_neither_shown_nor_excluded():
    # Coulomb friction at 5 % of the limit, one random test at 20 %: the best linear approximation is a linear
    # drive with more damping, so the linear model is within noise and the friction cannot be seen at one level
    c = compare(level_frfs((20.0,), seed=21, Tc=0.05 * KT * I_LIM), "two-inertia", fixed={"torque_constant": KT})
    assert c.fit.statistics.within_noise and added(c) == []
    amb = c.as_dict()["ambiguities"]
    assert (
        len(amb) == 1 and "coulomb-friction" in amb[0]["effects"] and "another excitation level" in amb[0]["next_test"]
    )
    assert "neither show nor exclude" in amb[0]["reason"]


def test_no_ambiguity_without_a_reason():
    # a linear drive at two levels within noise: the levels agree, nothing is left open
    c = compare(level_frfs((10.0, 60.0), seed=41), "two-inertia", fixed={"torque_constant": KT})
    assert c.fit.statistics.within_noise and c.as_dict()["ambiguities"] == [] and added(c) == []
