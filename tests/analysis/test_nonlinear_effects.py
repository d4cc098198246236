"""Nonlinear effects through random-input describing functions: the equivalent drive, levels, diagnosis.

Oracles: the fixed point of the statistical linearization solved here with
``scipy.optimize.root`` (eq. 2 as a state space written in the test), the nonlinear package's ``equivalent_linear`` on a
drive built by hand (the mapping of effects to elements), closed forms of the
RIDFs, and synthetic FRFs at several levels made from the exact RIDF
equivalent of a known truth plus circular Gaussian noise of known std.
"""

import dataclasses

import numpy as np
import pytest

from drivefreq import AXES, FRF, DataError, FitError, MeasurementChain, ParameterError
from drivefreq.analysis import diagnose, fit
from drivefreq.analysis.nonlinear import (
    Backlash,
    CoulombFriction,
    CurrentLimit,
    ExcitationLevel,
    StiffeningSpring,
    equivalent_model,
    equivalent_models,
    excitation_level,
    level_excitation,
)
from drivefreq.nonlinear import CubicSpring, Friction, NonlinearDrive, Saturation, equivalent_linear

BASE = AXES["base"].model
LIMIT = AXES["base"].current_limit_a
F = np.linspace(0.5, 50.0, 100)
BAND = (0.0, 50.0)


def level(pct):
    return ExcitationLevel(rms_a=pct / 100 * LIMIT, band_hz=BAND)


def meta(pct):
    return {
        "amplitude_pct": repr(pct),
        "current_limit_a": repr(LIMIT),
        "excitation_f_lo_hz": "0",
        "excitation_f_hi_hz": "50",
    }


def synth_levels(base, effects, pcts=(5.0, 10.0, 20.0), rel=0.02, seed=0):
    rng = np.random.default_rng(seed)
    models = equivalent_models(base, effects, [level(p) for p in pcts])
    out = []
    for p, m in zip(pcts, models):
        h = m.frequency_response(F, output="motor-velocity").h
        std = rel * np.abs(h)
        e = (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)) / np.sqrt(2)
        out.append(FRF(f_hz=F, h=h + std * e, std=std, metadata=meta(p)))
    return out


def test_the_equivalent_drive_matches_the_nonlinear_packages_statistical_linearization():
    base = dataclasses.replace(BASE, damping_motor=0.5 * BASE.damping_motor)
    effects = (CoulombFriction(torque_nm=0.12), StiffeningSpring(cubic_stiffness=0.8), CurrentLimit(limit_a=6.0))
    drive = NonlinearDrive(
        inertia_motor=base.inertia_motor,
        inertia_load=base.inertia_load,
        torque_constant=base.torque_constant,
        spring=CubicSpring(linear_stiffness=base.stiffness, cubic_stiffness=0.8),
        shaft_damping=base.shaft_damping,
        friction_motor=Friction(viscous_damping=base.damping_motor, coulomb_torque=0.12),
        limiter=Saturation(limit=6.0),
    )
    for pct in (2.0, 10.0, 40.0):
        ours = equivalent_model(base, effects, level(pct), n_points=400)
        theirs = equivalent_linear(drive, pct / 100 * LIMIT, band_hz=BAND, n_points=400, tol=1e-12).model
        # same midpoint rule on the same lines: agreement to the solvers' tolerance
        for name in ("damping_motor", "stiffness", "torque_constant"):
            assert getattr(ours, name) == pytest.approx(getattr(theirs, name), rel=1e-7), (pct, name)


def _oracle_equivalent(base, fc, k3, limit, rms, band, n_points):
    """The RIDF fixed point by scipy.optimize.root, on eq. 2 as a state space written here (resolvent by numpy).

    Unknowns log σ_v (motor velocity) and log σ_x (twist); the RIDFs in closed form (Gelb & Vander Velde
    ch. 3): Bm + sqrt(2/π) Fc/σ_v, k + 3 k3 σ_x², Kt·erf(limit/(σ_i √2)) with σ_i the command's RMS.
    """
    from scipy import optimize, special

    jm, jl, bl, c = base.inertia_motor, base.inertia_load, base.damping_load, base.shaft_damping
    kt = base.torque_constant * special.erf(limit / (rms * np.sqrt(2)))
    lo, hi = band
    w = 2 * np.pi * (lo + (np.arange(n_points) + 0.5) * (hi - lo) / n_points)

    def rms_of(bm, k):
        # states (twist, ωm, ωl): Jm ω̇m = Kt i - bm ωm - k Δθ - c(ωm - ωl), Jl ω̇l = k Δθ + c(ωm - ωl) - bl ωl
        a = np.array([[0, 1, -1], [-k / jm, -(bm + c) / jm, c / jm], [k / jl, c / jl, -(bl + c) / jl]])
        x = np.linalg.solve(1j * w[:, None, None] * np.eye(3) - a, np.array([0, kt / jm, 0]) + 0j)
        h = x[:, [1, 0]].T  # (ωm, Δθ) per A
        return np.sqrt(np.sum(np.abs(h) ** 2, axis=-1) * rms**2 / n_points)  # ∫|H|² S df, S = rms²/(hi-lo)

    def residual(y):
        sv, sx = np.exp(y)
        return np.log(rms_of(base.damping_motor + np.sqrt(2 / np.pi) * fc / sv, base.stiffness + 3 * k3 * sx**2)) - y

    sol = optimize.root(residual, np.log(rms_of(base.damping_motor, base.stiffness)), tol=1e-14)
    assert sol.success
    sv, sx = np.exp(sol.x)
    return base.damping_motor + np.sqrt(2 / np.pi) * fc / sv, base.stiffness + 3 * k3 * sx**2, kt


def test_the_equivalent_drives_are_the_fixed_point_of_an_independent_statistical_linearization():
    base = dataclasses.replace(BASE, damping_motor=0.5 * BASE.damping_motor)
    effects = (CoulombFriction(torque_nm=0.12), StiffeningSpring(cubic_stiffness=0.8), CurrentLimit(limit_a=6.0))
    pcts = (2.0, 10.0, 40.0)
    models = equivalent_models(base, effects, [level(p) for p in pcts])  # all levels in one solve
    for pct, ours in zip(pcts, models):
        bm, k, kt = _oracle_equivalent(base, 0.12, 0.8, 6.0, pct / 100 * LIMIT, BAND, 64)
        # same midpoint rule on the same 64 lines; both iterations stop below 1e-9 in log σ, and Newton's
        # last step leaves far less (measured 3e-12 at most); 63 lines instead of 64 would differ by 1e-8–1e-7
        np.testing.assert_allclose(
            [ours.damping_motor, ours.stiffness, ours.torque_constant], [bm, k, kt], rtol=1e-10, err_msg=f"{pct} %"
        )


def test_prepared_levels_give_the_same_drives_as_levels_given_each_call():
    levels = [level(p) for p in (5.0, 10.0, 20.0)]
    effects = (CoulombFriction(torque_nm=0.1), Backlash(half_width_rad=0.01))
    once = equivalent_models(BASE, effects, level_excitation(levels))
    each = equivalent_models(BASE, effects, levels)
    alone = [equivalent_model(BASE, effects, lv) for lv in levels]
    for a, b, c in zip(once, each, alone):
        assert a.parameters() == b.parameters()
        # one level alone runs the same Newton iteration as inside the batch
        np.testing.assert_allclose(list(c.parameters().values()), list(a.parameters().values()), rtol=1e-12)


def test_a_level_where_the_coulomb_friction_holds_the_drive_is_a_fit_error():
    # sqrt(2/π)·Fc far above what 1 % RMS of the limit can push against
    with pytest.raises(FitError, match=r"the Coulomb friction holds the drive at rest"):
        equivalent_models(BASE, (CoulombFriction(torque_nm=5.0),), [level(1.0), level(20.0)])


def test_each_effect_moves_its_equivalent_parameter_the_way_its_ridf_says():
    lo, hi = level(5.0), level(40.0)
    eq = [equivalent_model(BASE, (CoulombFriction(torque_nm=0.1),), lv) for lv in (lo, hi)]
    assert eq[0].damping_motor > eq[1].damping_motor > BASE.damping_motor  # Fc·sqrt(2/π)/σ falls with level
    eq = [equivalent_model(BASE, (StiffeningSpring(cubic_stiffness=2.0),), lv) for lv in (lo, hi)]
    assert BASE.stiffness < eq[0].stiffness < eq[1].stiffness  # k + 3 k3 σ² rises
    eq = [equivalent_model(BASE, (Backlash(half_width_rad=0.02),), lv) for lv in (lo, hi)]
    assert eq[0].stiffness < eq[1].stiffness < BASE.stiffness  # the gap softens small motion
    # the limiter's RIDF has a closed form at the command's (known) RMS: erf(limit/(σ√2))
    from scipy.special import erf

    eq = equivalent_model(BASE, (CurrentLimit(limit_a=3.0),), hi)
    assert eq.torque_constant == pytest.approx(BASE.torque_constant * erf(3.0 / (4.0 * np.sqrt(2))), rel=1e-12)


def test_the_level_comes_from_the_chain():
    frf = FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.1), metadata=meta(20.0))
    lv = excitation_level(frf)
    assert lv.rms_a == pytest.approx(2.0) and lv.band_hz == (0.0, 50.0)

    def bare(m):
        return FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.1), metadata=m)

    lv = excitation_level(bare({"excitation_rms_a": "0.7"}))
    assert lv.rms_a == 0.7 and lv.band_hz == (0.0, 50.0)  # band defaults to 0 … the top line (50 Hz)
    with pytest.raises(DataError, match=r"nonlinear effects need the excitation level"):
        excitation_level(bare({"amplitude_pct": "20"}))
    with pytest.raises(ParameterError, match=r"current_limit_a='ten' is not a number"):
        bare({"amplitude_pct": "20", "current_limit_a": "ten"})
    with pytest.raises(ParameterError, match=r"current_limit_a='-1' must be a finite number > 0"):
        bare({"amplitude_pct": "20", "current_limit_a": "-1"})
    with pytest.raises(DataError, match=r"the excitation RMS must be > 0 A"):
        excitation_level(bare({"amplitude_pct": "0", "current_limit_a": "10"}))
    with pytest.raises(
        ParameterError,
        match=r"the excitation band excitation.f_lo_hz=60.0 … excitation.f_hi_hz=50.0 "
        r"Hz is empty",
    ):
        bare({**meta(20.0), "excitation_f_lo_hz": "60"})


def test_backlash_and_stiffening_spring_cannot_be_combined_and_need_two_inertia():
    with pytest.raises(ParameterError, match=r"backlash and stiffening-spring both replace"):
        equivalent_model(BASE, (Backlash(half_width_rad=0.01), StiffeningSpring(cubic_stiffness=1.0)), level(10))
    from drivefreq.models import base_four_dof

    with pytest.raises(ParameterError, match=r"nonlinear effects need the two-inertia model, not 'four-dof'"):
        equivalent_model(base_four_dof(), (CoulombFriction(torque_nm=0.1),), level(10))


# Coulomb friction and the stiffening spring are also tested on rig-made data (test_analysis_rig.py);
# the current limit and backlash here, on exact RIDF data.
CASES = [
    ("current-limit", BASE, CurrentLimit(limit_a=3.0), "limit_a"),
    (
        "backlash",
        dataclasses.replace(BASE, stiffness=1.5 * BASE.stiffness),
        Backlash(half_width_rad=0.03),
        "half_width_rad",
    ),
]


@pytest.mark.parametrize("name,truth,effect,param", CASES, ids=[c[0] for c in CASES])
def test_a_hidden_nonlinearity_is_found_from_three_levels(name, truth, effect, param):
    pcts = (5.0, 10.0, 20.0) if name != "current-limit" else (10.0, 20.0, 40.0)
    d = diagnose(
        synth_levels(truth, (effect,), pcts=pcts, seed=3),
        "two-inertia",
        fixed={"torque_constant": BASE.torque_constant},
    )
    assert any("excitation level" in b.signature for b in d.bands)
    top = d.suggestions[0]
    assert top.effect == name
    # exact RIDF data: the parameter comes back within a few percent (30 % is the bar for dampings)
    assert top.parameters[param] == pytest.approx(getattr(effect, param), rel=0.05)
    assert top.chi2_after < 1.5 and top.chi2_before >= 3 * top.chi2_after


def test_without_the_limit_nonlinear_effects_are_fitted_relative_to_it():
    # the same RIDF data with only amplitude_pct: torque_pct = 100 Tc/(Kt I_lim) comes back, the limit unknown
    tc = 0.1
    frfs = synth_levels(BASE, (CoulombFriction(torque_nm=tc),), seed=4)
    bare = [
        f.replace(chain=MeasurementChain(amplitude_pct=f.amplitude_pct, excitation_band_hz=f.chain.excitation_band_hz))
        for f in frfs
    ]
    d = diagnose(bare, "two-inertia", fixed={"torque_constant": BASE.torque_constant})
    top = d.suggestions[0]
    assert top.effect == "coulomb-friction" and "torque_pct" in top.parameters
    # exact RIDF data at 2 % noise: a few percent (as for the absolute sizes above)
    assert top.parameters["torque_pct"] == pytest.approx(100 * tc / (BASE.torque_constant * LIMIT), rel=0.05)
    assert any("relative to it" in n for n in d.notes)
    with pytest.raises(DataError, match=r"nonlinear effects need the excitation level: amplitude_pct"):
        fit([f.replace(chain=None) for f in frfs], "two-inertia", effects=["coulomb-friction"])
    with pytest.raises(
        ParameterError,
        match=r"start value torque_nm cannot be used: the FRFs give amplitude_pct "
        r"but not the current limit",
    ):
        fit(bare, "two-inertia", effects=["coulomb-friction:torque_nm=0.1"])


def test_a_current_limit_above_every_level_is_not_determined():
    # A linear drive measured at 5, 10 and 20 % of the limit, fitted with a current limit started at 20 times
    # the axis's: erf(limit/(σ_i √2)) is 1 to the last bit at every level, so the limit's column of the
    # Jacobian is null and the data say nothing of it. The fit's walk along its flat directions
    # (_engine._moves_along_family) leaves such a column out: the limit is undetermined, and the drive's
    # parameters, which do not move with it, keep their standard errors.
    frfs = synth_levels(BASE, ())
    r = fit(frfs, "two-inertia", effects=[f"current-limit:limit_a={20 * LIMIT}"])
    q = r.parameters["current-limit.limit_a"]
    assert q.std is None and q.note == "not identifiable from these data", (q.std, q.note)
    # the drive's own parameters keep theirs: nothing moves with a parameter that has no effect
    assert all(r.parameters[n].std is not None for n in ("inertia_motor", "stiffness", "damping_motor"))
