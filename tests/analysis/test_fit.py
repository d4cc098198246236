"""The fit: honest χ², calibrated standard errors, the scale, identifiability, quantities, weights, errors.

Data are synthetic: the true model's response plus circular complex Gaussian
noise of a known standard uncertainty (``E|e|² = std²``), so every
statistical claim has an exact oracle.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import AXES, DataError, FitError, ParameterError
from drivefreq.analysis import fit
from drivefreq.analysis.fitting import optimize, prepare
from tests.helpers import noisy_frf

UPPER = AXES["upper-arm"].model  # two-inertia with Bl > 0
BASE = AXES["base"].model
TWIST = AXES["wrist-twist"].model  # first-order


def synth(model, f, *, output="motor-velocity", rel=0.03, seed=0, effects=(), metadata=None):
    return noisy_frf(model, f, output=output, rel=rel, seed=seed, effects=effects, metadata=metadata)


F = np.linspace(0.5, 40.0, 200)


@pytest.mark.parametrize("model,seed", [(UPPER, 1), (UPPER, 2), (BASE, 3), (TWIST, 4), (TWIST, 5)])
def test_chi2_per_line_is_about_one_for_the_right_model_on_honest_data(model, seed):
    r = fit(synth(model, F, seed=seed), model.structure)
    # 200 lines: chi2 per line ~ 1 ± 0.07 (sd sqrt(2/dof)); the brief's band 0.8–1.25 is > 3 sd
    assert 0.8 < r.statistics.chi2_per_line < 1.25
    assert r.statistics.within_noise


def test_mean_chi2_equals_the_degrees_of_freedom_and_errors_are_calibrated():
    # 30 fits of 12 lines, 6 identifiable parameters: E[chi2] = 2n - p = 18, not 2n = 24.
    # The mean of 30 chi2(18) values has sd sqrt(2*18/30) = 1.1, so 18 and 24 are 5.5 sd apart.
    f = np.linspace(2.0, 30.0, 12)
    chi2, pulls, dof = [], [], []
    for seed in range(30):
        r = fit(
            synth(UPPER, f, rel=0.05, seed=100 + seed), "two-inertia", fixed={"torque_constant": UPPER.torque_constant}
        )
        chi2.append(r.statistics.chi2)
        dof.append(r.statistics.dof)
        assert r.statistics.dof == 2 * 12 - r.n_params
        for name in ("stiffness", "inertia_load", "inertia_motor"):
            p = r.parameters[name]
            pulls.append((p.value - getattr(UPPER, name)) / p.std)
    assert abs(np.mean(chi2) - np.mean(dof)) < 3 * 1.1
    assert np.mean(chi2) < 24 - 3 * 1.1
    # standard errors: the spread of (estimate - truth)/std is ~1 (90 pulls; sd of the RMS ~ 0.08)
    assert 0.75 < np.sqrt(np.mean(np.square(pulls))) < 1.3


def test_parameters_are_recovered_when_kt_is_known():
    r = fit(synth(BASE, F, seed=7), "two-inertia", fixed={"torque_constant": BASE.torque_constant})
    for name in ("inertia_motor", "inertia_load", "damping_motor", "stiffness", "shaft_damping"):
        p = r.parameters[name]
        truth = getattr(BASE, name)
        assert abs(p.value - truth) < 4 * p.std, name
        assert p.value == pytest.approx(truth, rel=0.03), name
    assert r.parameters["torque_constant"].fixed and r.parameters["torque_constant"].std is None
    assert "fixed by the caller" in r.scale_note


def test_the_scale_is_normalized_and_said_so_when_nothing_fixes_it():
    r = fit(synth(BASE, F, seed=8), "two-inertia")
    kt = r.parameters["torque_constant"]
    assert kt.value == 1.0 and kt.fixed and kt.std is None
    assert "a normalization" in r.scale_note and "not identifiable" in r.scale_note
    # only ratios are identifiable: Jm/Kt and k/Kt come out right
    for name in ("inertia_motor", "stiffness"):
        assert r.parameters[name].value == pytest.approx(getattr(BASE, name) / BASE.torque_constant, rel=0.03)


def test_a_known_inertia_fixes_the_scale_and_kt_is_fitted():
    r = fit(synth(UPPER, F, seed=9), "two-inertia", fixed={"inertia_motor": UPPER.inertia_motor})
    kt = r.parameters["torque_constant"]
    assert not kt.fixed and kt.std is not None
    assert kt.value == pytest.approx(UPPER.torque_constant, rel=0.03)
    assert "inertia_motor" in r.scale_note


def test_a_load_side_frf_alone_leaves_a_direction_unidentifiable_and_no_std_is_reported_for_it():
    # Wl/Ic = Kt (c s + k)/D has 5 identifiable coefficients for 6 parameters (Kt held)
    load = synth(UPPER, F, output="load-velocity", seed=10)
    r = fit(load, "two-inertia", fixed={"torque_constant": UPPER.torque_constant})
    unident = [n for n, p in r.parameters.items() if p.note == "not identifiable from these data"]
    assert unident and all(r.parameters[n].std is None for n in unident)
    assert not set(unident) & set(r.correlation_names)
    assert r.n_params <= 5
    # the motor side joins: everything identifiable again
    motor = synth(UPPER, F, seed=11)
    joint = fit([motor, load], "two-inertia", fixed={"torque_constant": UPPER.torque_constant})
    assert not [n for n, p in joint.parameters.items() if p.note == "not identifiable from these data"]
    assert joint.statistics.n_lines == 400 and 0.8 < joint.statistics.chi2_per_line < 1.25


def test_correlations_are_a_valid_correlation_matrix():
    r = fit(synth(UPPER, F, seed=12), "two-inertia")
    c = r.correlations
    np.testing.assert_allclose(np.diag(c), 1.0, rtol=1e-12)
    np.testing.assert_allclose(c, c.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(c) > -1e-9)


def test_an_angle_frf_is_compared_as_angle():
    angle = synth(BASE, F, output="motor-angle", seed=13)
    r = fit(angle, "two-inertia", fixed={"torque_constant": BASE.torque_constant})
    pred = r.predict(angle)
    assert pred.output == "motor-angle"
    np.testing.assert_allclose(pred.h, r.model.frequency_response(F, output="motor-angle").h, rtol=1e-9)
    assert 0.8 < r.statistics.chi2_per_line < 1.25
    assert r.parameters["stiffness"].value == pytest.approx(BASE.stiffness, rel=0.03)


def test_coherence_and_averages_weight_like_the_equivalent_std():
    frf = synth(UPPER, F, seed=14)
    coh = np.full(F.size, 0.98)
    n = 40
    with_coh = frf.replace(std=None, coherence=coh, n_averages=n)
    with_std = frf.replace(std=with_coh.uncertainty())
    a, b = fit(with_coh, "two-inertia"), fit(with_std, "two-inertia")
    assert a.statistics.chi2 == pytest.approx(b.statistics.chi2, rel=1e-8)
    assert a.parameters["stiffness"].value == pytest.approx(b.parameters["stiffness"].value, rel=1e-8)


def test_a_model_object_gives_the_start_and_the_scale():
    r = fit(synth(BASE, F, seed=15), BASE)
    assert r.parameters["torque_constant"].value == BASE.torque_constant
    assert r.parameters["stiffness"].value == pytest.approx(BASE.stiffness, rel=0.03)


def test_bad_requests_are_rejected_with_the_rule():
    frf = synth(BASE, F, seed=16)
    with pytest.raises(ParameterError, match=r"model='three-inertia' is not a fittable structure"):
        fit(frf, "three-inertia")
    with pytest.raises(ParameterError, match=r"effect 'gremlin' is not known; use one of structural-mode"):
        fit(frf, "two-inertia", effects=["gremlin"])
    with pytest.raises(ParameterError, match=r"effect 'time-delay' has no parameter 'tau'; use delay_s"):
        fit(frf, "two-inertia", effects=["time-delay:tau=1"])
    with pytest.raises(
        ParameterError,
        match=r"effect 'structural-mode': start value f_hz=-3.0 must be finite and "
        r"within the range the fit searches, \[0.001, 1e\+06\] Hz",
    ):
        fit(frf, "two-inertia", effects=["structural-mode:f_hz=-3"])
    with pytest.raises(ParameterError, match=r"start value strength=nan must be finite"):
        fit(frf, "two-inertia", effects=["structural-mode:f_hz=14,strength=nan"])
    with pytest.raises(ParameterError, match=r"fixed parameter 'stifness' is not a parameter of two-inertia"):
        fit(frf, "two-inertia", fixed={"stifness": 1.0})
    with pytest.raises(ParameterError, match=r"FRF 0 \(current → wrist-acceleration\): output='wrist-acceleration'"):
        fit(frf.replace(output="wrist-acceleration"), "two-inertia")
    with pytest.raises(ParameterError, match=r"frfs must contain at least one FRF"):
        fit([], "two-inertia")
    with pytest.raises(ParameterError, match=r"frfs\[1\] must be an FRF, got str"):
        fit([frf, "frf.csv"], "two-inertia")
    # without std or coherence the noise is estimated from the FRF itself, which needs a few lines
    with pytest.raises(
        DataError,
        match=r"FRF 0: no uncertainty \(neither std nor coherence with n_averages\), "
        r"and the FRF has 5 lines; estimating its noise",
    ):
        fit(frf.replace(std=None).between(float(F[0]), float(F[4])), "two-inertia")


def test_fitting_without_start_values_is_a_fit_error():
    from drivefreq.analysis._params import make_layout

    data = prepare([synth(BASE, F, seed=17)])
    layout = make_layout("two-inertia", BASE.parameters(), [], {"torque_constant": 1.0})
    with pytest.raises(FitError, match=r"no start values to fit from"):
        optimize(layout, data, [])


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-6, 1e3), st.floats(1e-6, 1e3), st.floats(0.0, 1e2), st.floats(1e-3, 1e4))
def test_internal_coordinates_round_trip(jm, jl, bm, k):
    from drivefreq.analysis._params import make_layout

    start = {**BASE.parameters(), "inertia_motor": jm, "inertia_load": jl, "damping_motor": bm, "stiffness": k}
    layout = make_layout("two-inertia", start, [], {"torque_constant": 1.0})
    back = layout.from_internal(layout.to_internal(layout.values))
    for name in layout.free:
        assert back[name] == pytest.approx(layout.values[name], rel=1e-12, abs=1e-300)


def _load_acceleration_coefficients(jm, jl, bm, bl, k, c, kt):
    """Current → load acceleration of eq. 2 (motor side), numerator and denominator in s, written out here."""
    num = [kt * c, kt * k, 0.0]
    den = [jm * jl, jm * bl + jl * bm + c * (jm + jl), bm * bl + k * (jm + jl) + c * (bm + bl), k * (bm + bl)]
    return np.array(num), np.array(den)


def test_a_load_side_output_with_kt_held_leaves_every_base_parameter_undetermined():
    # The FRF current → load acceleration is N/D with N = Kt s(cs + k) and D of degree 3: six coefficients up
    # to a common scale, five numbers, for six parameters (Jm, Jl, Bm, Bl, k, c). Along the family, c and k
    # scale together: shown here by solving for another member and comparing the two responses. Before the
    # covariance compared the null direction's loadings in relative units, the dampings (raw units, ~1e-3)
    # loaded it by ~1e-3 and were reported with a standard error.
    from scipy.optimize import fsolve

    from tests.analysis.outside_sim import BASE, Drive, frf_of, simulate_linear

    p = dict(jm=BASE["Jm"], jl=BASE["Jl"], bm=BASE["Bm"], bl=0.004, k=BASE["k"], c=BASE["c"], kt=BASE["Kt"])
    num, den = _load_acceleration_coefficients(**p)
    mu = 1.1

    def other(x):
        jm, jl, bm = x
        n2, d2 = _load_acceleration_coefficients(jm, jl, bm, p["bm"] + p["bl"] - bm, mu * p["k"], mu * p["c"], p["kt"])
        return (d2[:3] / (mu * den[:3])) - 1.0

    jm2, jl2, bm2 = fsolve(other, [p["jm"], p["jl"], p["bm"]], xtol=1e-14)
    n2, d2 = _load_acceleration_coefficients(jm2, jl2, bm2, p["bm"] + p["bl"] - bm2, mu * p["k"], mu * p["c"], p["kt"])
    s = 2j * np.pi * np.linspace(0.5, 100.0, 50)
    h1 = np.polyval(num, s) / np.polyval(den, s)
    h2 = np.polyval(n2, s) / np.polyval(d2, s)
    assert np.max(np.abs(h2 / h1 - 1)) < 1e-9 and not np.isclose(jl2, p["jl"], rtol=1e-3)  # another drive, same FRF

    d = Drive(**{**BASE, "Bl": p["bl"]})
    u, y = simulate_linear(
        d, output="load-acceleration", fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.02, seed=8
    )
    frf = frf_of(u, y, fs_hz=1000.0, nperseg=2048, f_lo_hz=1.0, f_hi_hz=100.0, output="load-acceleration")
    r = fit([frf], "two-inertia", fixed={"torque_constant": BASE["Kt"]})
    for name in ("inertia_motor", "inertia_load", "damping_motor", "stiffness", "shaft_damping"):
        assert r.parameters[name].std is None, name


# Drives with the load damping 0 (on its search bound) whose load-side fits, with Kt held, end at a member of
# the family of equal FRFs where the linearized covariance alone gave some base parameters a standard error
# the family does not respect (the truth, another member, 5–10 σ away): the motor inertia a quarter of the
# load's, and a heavily damped motor at four times the load's inertia, alone and with a structural mode.
_FAMILY_DRIVES = {
    "light motor": (dict(Jm=9.945e-05, Jl=2.4513e-04, Bm=2.6439e-03, k=0.5832, c=4.5909e-04, Kt=0.09499), (7.0, 45.0)),
    "damped motor": (dict(Jm=4.428e-3, Jl=1.9723e-2, Bm=0.4098, k=120.46, c=0.02550, Kt=0.37705), (9.7, 177.0)),
    "damped motor, a mode": (
        dict(Jm=4.428e-3, Jl=1.9723e-2, Bm=0.4098, k=120.46, c=0.02550, Kt=0.37705, modes=[(45.7, 0.055, 0.11)]),
        (9.7, 177.0),
    ),
}


@pytest.mark.parametrize("drive", list(_FAMILY_DRIVES))
@pytest.mark.parametrize("seed", [1, 2])
def test_a_base_parameter_is_given_a_standard_error_only_if_the_family_of_equal_frfs_keeps_it(drive, seed):
    # The FRF current → load acceleration leaves a one-parameter family of drives (test above). The truth
    # is a member; the fit ends at another. A standard error that the family's other members exceed is no
    # measurement: every base parameter reported with one must hold the truth within 4 σ (a 1-in-15 000
    # event for a Gaussian estimate). Before the fit followed the null directions, the shaft damping came
    # out 4.6 and 5.6 σ from the truth ("light motor") and the load inertia 10 σ ("damped motor", seed 2).
    # The structural mode's frequency does not move along the family: it keeps its standard error.
    from tests.analysis.outside_sim import Drive, frf_of, simulate_linear

    p, (f_lo, f_hi) = _FAMILY_DRIVES[drive]
    d = Drive(**p, Bl=0.0)
    u, y = simulate_linear(
        d, output="load-acceleration", fs_hz=1000.0, duration_s=60.0, f_max_hz=1.2 * f_hi, noise_rel=0.02, seed=seed
    )
    frf = frf_of(u, y, fs_hz=1000.0, nperseg=2048, f_lo_hz=f_lo, f_hi_hz=f_hi, output="load-acceleration")
    effects = [f"structural-mode:f_hz={m[0]}" for m in p.get("modes", [])]
    r = fit([frf], "two-inertia", effects=effects, fixed={"torque_constant": p["Kt"]})
    truth = {
        "inertia_motor": p["Jm"],
        "inertia_load": p["Jl"],
        "damping_motor": p["Bm"],
        "stiffness": p["k"],
        "shaft_damping": p["c"],
    }
    for name, want in truth.items():
        q = r.parameters[name]
        assert q.std is None or abs(q.value - want) <= 4 * q.std, (name, q.value, want, q.std)
    if effects:
        q = r.parameters["structural-mode.f_hz"]
        assert q.std is not None and abs(q.value - p["modes"][0][0]) <= 4 * q.std


def test_a_fit_result_pickles_to_an_equal_read_only_copy():
    # the main job's second process draws sections from the comparison's fits: they cross a process boundary
    import pickle

    r = fit(synth(BASE, F, seed=7), "two-inertia")
    c = pickle.loads(pickle.dumps(r))
    assert c.values() == r.values() and c.structure == r.structure and c.effects == r.effects
    assert [(p.std, p.unit, p.note) for p in c.parameters.values()] == [
        (p.std, p.unit, p.note) for p in r.parameters.values()
    ]
    np.testing.assert_array_equal(c.correlations, r.correlations)
    assert c.statistics.chi2_per_line == r.statistics.chi2_per_line
    for k in range(len(r.frfs)):  # the copy predicts what the original does
        np.testing.assert_array_equal(c.predict(c.frfs[k]).h, r.predict(r.frfs[k]).h)
    with pytest.raises(TypeError, match="does not support item assignment"):
        c.parameters["stiffness"] = c.parameters["inertia_motor"]  # type: ignore[index]
    with pytest.raises(ValueError, match="read-only"):
        c.correlations[0, 0] = 2.0
