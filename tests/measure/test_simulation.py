"""Exact sampled simulation (drivefreq.measure._lti) and the rig's truth plant.

Oracles: python-control's forced_response (also a first-order hold, Python
loop), the same system on a finer grid for the fractional delay, the models'
closed-form frequency responses, and the other route of our own code (modal
vs Schur form) where the first has no independent twin.
"""

import numpy as np
import pytest

import drivefreq as df
from drivefreq import ParameterError
from drivefreq.measure import _lti
from drivefreq.measure import (Excitation, Rig, hold_factor, multisine, periodic_frf,
                               random_noise)
from drivefreq.models import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects

control = pytest.importorskip("control")

FS = 2000.0
BASE = df.get_axis("base").model


def _channel(model, i_out=0, i_in=0):
    a, b, c, d = model.matrices
    return _lti.SS(a, b[:, i_in], c[i_out:i_out + 1], d[i_out:i_out + 1, i_in])


def _command(n, seed=0):
    u = random_noise(fs_hz=FS, n_samples=n, f_hi_hz=300.0, amplitude_a=2.0, rng=seed).values.copy()
    u[:2] = 0.0   # forced_response starts at rest with u(0)=u[0]; ours ramps from 0 at t=-1/fs
    return u


def _forced(sys_ss, u, fs):
    t = np.arange(u.size) / fs
    return control.forced_response(control.ss(sys_ss.a, sys_ss.b[:, None], sys_ss.c, sys_ss.d[:, None]), t,
                                   u).outputs.reshape(sys_ss.n_outputs, -1)


def test_simulation_matches_forced_response_first_order_hold():
    u = _command(3000)
    sys_ss = _channel(BASE)
    y = _lti.simulate(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    # both integrate the same piecewise-linear command exactly; only rounding differs, accumulated over
    # 3000 steps of recurrences with poles at |z| ≈ 0.99 (about 1e-11 of the peak is observed)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_simulation_of_four_dof_model_matches_forced_response_on_all_outputs():
    model = df.models.four_dof_for_axis("base")
    a, b, c, d = model.matrices
    sys_ss = _lti.SS(a, b[:, 0], c, d[:, 0])
    u = _command(2000, seed=3)
    y = np.array(_lti.simulate(sys_ss, u, fs_hz=FS))
    ref = _forced(sys_ss, u, FS)
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    np.testing.assert_allclose(y / scale, ref / scale, rtol=0, atol=1e-10)  # rounding of an 8-state model


@pytest.mark.parametrize("delay_samples", [0.5, 2.5, 3.0])
def test_fractional_delay_is_exact_against_a_twice_finer_grid(delay_samples):
    # the delayed command's corners fall on the half-sample grid, where forced_response is exact too
    u = _command(1500, seed=1)
    fine = np.zeros(2 * u.size)
    fine[0::2] = u
    fine[1:-1:2] = 0.5 * (u[:-1] + u[1:])
    shift = int(round(2 * delay_samples))
    fine_delayed = np.r_[np.zeros(shift), fine[:fine.size - shift]]
    sys_ss = _channel(BASE)
    ref = _forced(sys_ss, fine_delayed, 2 * FS)[0][0::2]
    y = _lti.simulate(sys_ss, u, fs_hz=FS, delay_s=delay_samples / FS)[0]
    # exact up to rounding accumulated over 3000 fine steps (about 2e-11 of the peak observed)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_feedthrough_is_delayed_with_the_state_path():
    # a pure gain with a 0.25-sample delay: the output is the linear interpolation of the command
    sys_ss = _lti.SS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.array([2.0]))
    u = np.array([0.0, 1.0, 3.0, 2.0])
    y = _lti.simulate(sys_ss, u, fs_hz=1.0, delay_s=0.25)[0]
    np.testing.assert_allclose(y, 2 * np.array([0.0, 0.75, 2.5, 2.25]), rtol=1e-15)


def test_double_integrator_takes_the_schur_route_and_is_exact():
    # 1/s²: a defective A (Jordan block); the eigenvector route is ill-conditioned
    sys_ss = _lti.rational_ss([1.0], [1.0, 0.0, 0.0])
    u = _command(800, seed=2)
    y = _lti.simulate(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def test_schur_route_equals_modal_route(monkeypatch):
    sys_ss = _channel(BASE)
    u = _command(1000, seed=4)
    modal = _lti.simulate(sys_ss, u, fs_hz=FS, delay_s=0.3 / FS)[0]
    monkeypatch.setattr(_lti, "_MAX_COND", 0.0)
    schur = _lti.simulate(sys_ss, u, fs_hz=FS, delay_s=0.3 / FS)[0]
    np.testing.assert_allclose(schur, modal, rtol=0, atol=1e-11 * np.max(np.abs(modal)))


def test_combined_filter_equals_parallel_sections(monkeypatch):
    sys_ss = _channel(BASE)
    u = _command(4000, seed=5)
    combined = _lti.simulate(sys_ss, u, fs_hz=FS)[0]
    monkeypatch.setattr(_lti, "_MAX_COMBINED_ORDER", 0)
    parallel = _lti.simulate(sys_ss, u, fs_hz=FS)[0]
    np.testing.assert_allclose(combined, parallel, rtol=0, atol=1e-10 * np.max(np.abs(parallel)))


def test_rational_state_space_has_the_rational_response():
    effect = StructuralMode(f_hz=14.0, zeta=0.04)
    r = effect.rational()
    f = np.array([1.0, 13.0, 14.0, 40.0])
    np.testing.assert_allclose(_lti.rational_ss(r.num, r.den).response(f)[0], r.response(f), rtol=1e-12)


def test_improper_rational_is_rejected():
    with pytest.raises(ParameterError, match="improper"):
        _lti.rational_ss([1.0, 0.0], [1.0])


def test_derivative_of_an_output_with_feedthrough_is_rejected():
    with pytest.raises(ParameterError, match="time derivative of the command"):
        _lti.with_derivative(_lti.SS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.ones(1)), 1, what="x")


def test_series_needs_a_single_output_first_system():
    two = _lti.SS(np.zeros((1, 1)), np.ones(1), np.ones((2, 1)), np.zeros(2))
    with pytest.raises(ParameterError, match="one output"):
        _lti.series(two, two)


def test_nonsquare_state_matrix_is_rejected():
    with pytest.raises(ParameterError, match="square"):
        _lti.SS(np.zeros((2, 3)), np.zeros(2), np.zeros((1, 2)), np.zeros(1))


def test_nonfinite_state_matrix_is_rejected():
    with pytest.raises(ParameterError, match="non-finite"):
        _lti.SS(np.array([[np.nan]]), np.ones(1), np.ones((1, 1)), np.zeros(1))


def test_zero_denominator_is_rejected():
    with pytest.raises(ParameterError, match="zero polynomial"):
        _lti.rational_ss([1.0], [0.0])


# --------------------------------------------------------------- ZOH check
def test_noise_free_base_axis_frf_has_no_zoh_delay():
    """Issue 3: within 0.1 dB and 0.5° of the model over 1–50 Hz (a ZOH would add 4.5° at 50 Hz)."""
    exc = multisine(fs_hz=FS, period_samples=4000, n_periods=3, f_lo_hz=0.5, f_hi_hz=200.0, amplitude_pct=20,
                    current_limit_a=10.0, rng=11)
    rec = Rig(plant=BASE).run(exc, rng=0)
    frf = periodic_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, period_samples=4000, drop_periods=1,
                       excited_lines=exc.excited_lines).frf.between(1.0, 50.0)
    model = BASE.frequency_response(frf.f_hz, output="motor-velocity")
    ratio = frf.h / model.h
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.1
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.5
    # and the residual is the first-order hold's sinc² (closed form), nothing else
    np.testing.assert_allclose(ratio / hold_factor(frf.f_hz, FS), 1.0, atol=1e-5)


def test_rig_response_equals_the_models_response_with_effects():
    effects = (StructuralMode(f_hz=14.0, zeta=0.04), CurrentLoopLag(fc_hz=80.0), TimeDelay(delay_s=0.0013))
    rig = Rig(plant=WithEffects(model=BASE, effects=effects[:2]), hidden=effects[2:])
    f = np.linspace(0.5, 100.0, 37)
    expected = WithEffects(model=BASE, effects=effects).frequency_response(f, output="motor-velocity")
    np.testing.assert_allclose(rig.response(f, sensor="tach").h, expected.h, rtol=1e-10)


def test_time_delay_appears_as_linear_phase_in_the_estimate():
    delay = 0.0013
    exc = multisine(fs_hz=FS, period_samples=2000, n_periods=3, f_lo_hz=1.0, f_hi_hz=200.0, amplitude_a=2.0, rng=3)
    plain = Rig(plant=BASE).run(exc, rng=0)
    late = Rig(plant=BASE, hidden=(TimeDelay(delay_s=delay),)).run(exc, rng=0)
    est = [periodic_frf(r.channel("i_cmd"), r.channel("tach"), fs_hz=FS, period_samples=2000, drop_periods=1,
                        excited_lines=exc.excited_lines).frf for r in (plain, late)]
    band = est[0].f_hz <= 50.0
    phase = np.unwrap(np.angle(est[1].h / est[0].h))[band]
    slope = np.polyfit(2 * np.pi * est[0].f_hz[band], phase, 1)[0]
    # exact up to the aliases of the held command (below 2e-5 of the response up to 50 Hz at 2 kHz)
    np.testing.assert_allclose(-slope, delay, rtol=1e-4)


def test_hidden_structural_mode_is_visible_in_the_estimate():
    mode = StructuralMode(f_hz=14.0, zeta=0.03, strength=0.2)
    exc = multisine(fs_hz=FS, period_samples=4000, n_periods=4, f_lo_hz=1.0, f_hi_hz=100.0, amplitude_a=2.0, rng=5)
    rec = Rig(plant=BASE, hidden=(mode,)).run(exc, rng=0)
    # two periods (4 s) dropped: the mode's transient (time constant 0.38 s) has decayed to 3e-5
    frf = periodic_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, period_samples=4000, drop_periods=2,
                       excited_lines=exc.excited_lines).frf
    ratio = frf.h / BASE.frequency_response(frf.f_hz, output="motor-velocity").h
    # the ratio to the base model is the mode's factor (times the hold): a dip at 12.8 Hz, a peak at 14 Hz
    np.testing.assert_allclose(ratio, mode.factor(frf.f_hz) * hold_factor(frf.f_hz, FS), rtol=1e-4)
    assert abs(frf.f_hz[np.argmin(np.abs(ratio))] - mode.f_anti_hz) < 0.5
    assert abs(frf.f_hz[np.argmax(np.abs(ratio))] - mode.f_hz) < 0.5


def test_python_control_system_is_accepted_as_plant():
    tf = BASE.transfer_function("motor-velocity", "current")
    exc = random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=200.0, amplitude_a=1.0, rng=2)
    ours = Rig(plant=BASE).run(exc, rng=0).channel("tach")
    theirs = Rig(plant=tf).run(exc, rng=0).channel("tach")
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9 * np.max(np.abs(ours)))


def test_python_control_system_without_quantity_names_needs_plant_outputs():
    sys_ = control.tf([1.0], [1.0, 1.0])
    with pytest.raises(ParameterError, match="plant_outputs"):
        Rig(plant=sys_)
    rig = Rig(plant=sys_, plant_outputs=("motor-velocity",))
    assert rig.is_linear


def test_discrete_python_control_system_is_rejected():
    with pytest.raises(ParameterError, match="continuous-time"):
        Rig(plant=control.tf([1.0], [1.0, -0.5], 0.01))


def test_excitation_must_drive_the_rig_input():
    exc = Excitation(kind="impact", values=np.ones(8), fs_hz=FS, quantity="wrist-force")
    with pytest.raises(ParameterError, match="rig's input"):
        Rig(plant=BASE).run(exc, rng=0)


def test_near_repeated_poles_stay_exact():
    # the integrated accelerometer: two equal leaky integrators behind the plant (cond(V) ≈ 7e6)
    from drivefreq.measure import Accelerometer

    rig = Rig(plant=BASE, sensors=(Accelerometer(highpass_hz=2.0),))
    sys_ss = rig._signal_system(rig.sensors[0])
    u = _command(4000, seed=6)
    y = _lti.simulate(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_own_matrix_exponential_matches_scipy():
    from scipy.linalg import expm as scipy_expm

    rng = np.random.default_rng(0)
    for scale in (1e-4, 1e-2, 1.0, 30.0):
        a = scale * rng.standard_normal((6, 6))
        # scaling and squaring: relative error grows mildly with the norm (Higham 2005)
        np.testing.assert_allclose(_lti.expm(a), scipy_expm(a), rtol=1e-10, atol=1e-13 * np.abs(scipy_expm(a)).max())
