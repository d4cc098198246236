"""The rig's truth plant, simulated exactly (drivefreq.lti.simulate_foh; its own tests: tests/core/test_lti.py).

Oracles: python-control's forced_response (also a first-order hold, Python
loop) and the models' closed-form frequency responses.
"""

import numpy as np
import pytest

import drivefreq as df
from drivefreq import ParameterError
from drivefreq.lti import simulate_foh
from drivefreq.measure import Excitation, Rig, hold_factor, multisine, periodic_frf, random_noise
from drivefreq.models import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects

control = pytest.importorskip("control")

FS = 2000.0
BASE = df.get_axis("base").model


def _command(n, seed=0):
    u = random_noise(fs_hz=FS, n_samples=n, f_hi_hz=300.0, amplitude_a=2.0, rng=seed).values.copy()
    u[:2] = 0.0  # forced_response starts at rest with u(0)=u[0]; ours ramps from 0 at t=-1/fs
    return u


def _forced(sys_ss, u, fs):
    t = np.arange(u.size) / fs
    return control.forced_response(
        control.ss(sys_ss.a, sys_ss.b[:, None], sys_ss.c, sys_ss.d[:, None]), t, u
    ).outputs.reshape(sys_ss.n_outputs, -1)


# --------------------------------------------------------------- ZOH check
def test_noise_free_base_axis_frf_has_no_zoh_delay():
    """Issue 3: within 0.1 dB and 0.5° of the model over 1–50 Hz (a ZOH would add 4.5° at 50 Hz)."""
    exc = multisine(
        fs_hz=FS,
        period_samples=4000,
        n_periods=3,
        f_lo_hz=0.5,
        f_hi_hz=200.0,
        amplitude_pct=20,
        current_limit_a=10.0,
        rng=11,
    )
    rec = Rig(plant=BASE).run(exc, rng=0)
    frf = periodic_frf(
        rec.channel("i_cmd"),
        rec.channel("tach"),
        fs_hz=FS,
        period_samples=4000,
        drop_periods=1,
        excited_lines=exc.excited_lines,
    ).frf.between(1.0, 50.0)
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
    est = [
        periodic_frf(
            r.channel("i_cmd"),
            r.channel("tach"),
            fs_hz=FS,
            period_samples=2000,
            drop_periods=1,
            excited_lines=exc.excited_lines,
        ).frf
        for r in (plain, late)
    ]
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
    frf = periodic_frf(
        rec.channel("i_cmd"),
        rec.channel("tach"),
        fs_hz=FS,
        period_samples=4000,
        drop_periods=2,
        excited_lines=exc.excited_lines,
    ).frf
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
    y = simulate_foh(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
