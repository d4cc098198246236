"""The simulated rig: sensors, anti-alias filter, time-domain plants, recordings, and rejected setups."""

import numpy as np
import pytest

import drivefreq as df
from drivefreq import ParameterError
from drivefreq.lti import SingleInputSS, simulate_foh
from drivefreq.measure import (
    Accelerometer,
    CurrentSensor,
    Excitation,
    Rig,
    Tachometer,
    TimeDomainPlant,
    butterworth,
    impact,
    multisine,
    periodic_frf,
    random_noise,
    welch_frf,
)
from drivefreq.models import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects

FS = 2000.0
BASE = df.get_axis("base").model
FOUR = df.models.four_dof_for_axis("base")


def _multisine(n_periods=3, f_hi=200.0, seed=1):
    return multisine(
        fs_hz=FS, period_samples=2000, n_periods=n_periods, f_lo_hz=1.0, f_hi_hz=f_hi, amplitude_a=2.0, rng=seed
    )


def _periodic(rec, out, exc, drop=1):
    return periodic_frf(
        rec.channel("i_cmd"),
        rec.channel(out),
        fs_hz=FS,
        period_samples=exc.period_samples,
        drop_periods=drop,
        excited_lines=exc.excited_lines,
    ).frf


def test_sensor_noise_has_its_standard_deviation_and_is_seeded():
    exc = random_noise(fs_hz=FS, n_samples=1 << 15, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    sensors = (CurrentSensor(noise_a=0.03), Tachometer(noise_rad_s=0.2))
    noisy = Rig(plant=BASE, sensors=sensors).run(exc, rng=5)
    clean = Rig(plant=BASE, sensors=(CurrentSensor(), Tachometer())).run(exc, rng=5)
    for name, sd in (("i_meas", 0.03), ("tach", 0.2)):
        resid = noisy.channel(name) - clean.channel(name)
        assert np.std(resid) == pytest.approx(sd, rel=0.02)  # 32768 samples: sd of the sd ≈ 0.4 %
    again = Rig(plant=BASE, sensors=sensors).run(exc, rng=5)
    np.testing.assert_array_equal(again.channel("tach"), noisy.channel("tach"))
    np.testing.assert_array_equal(clean.channel("i_meas"), exc.values)  # ideal current loop


def test_sensor_noise_is_white_and_differs_between_seeds():
    n = 1 << 19
    exc = random_noise(fs_hz=FS, n_samples=n, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    clean = Rig(plant=BASE, sensors=(Tachometer(),)).run(exc, rng=1).channel("tach")
    noisy = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=1).channel("tach")
    e = noisy - clean
    assert e.std() == pytest.approx(0.05, rel=5 * np.sqrt(0.5 / n))  # 5 sd of the sample sd
    psd = np.abs(np.fft.rfft(e.reshape(-1, 1024), axis=1)) ** 2
    low, high = psd[:, 1:256].mean(), psd[:, 256:512].mean()
    assert low / high == pytest.approx(1.0, abs=0.05)  # flat (each mean: 130 000 values, sd 0.3 %)
    other = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=2).channel("tach")
    assert abs(np.corrcoef(e, other - clean)[0, 1]) < 5 / np.sqrt(n)  # another seed: independent noise


def test_recording_carries_quantities_and_provenance():
    exc = random_noise(fs_hz=FS, n_samples=1024, f_hi_hz=200.0, amplitude_pct=10.0, current_limit_a=10.0, rng=0)
    rec = Rig(plant=BASE, hidden=(TimeDelay(delay_s=0.001),), sensors=(Tachometer(), Accelerometer())).run(exc, rng=3)
    assert dict(rec.quantities) == {"i_cmd": "current", "tach": "motor-velocity", "accel": "load-angle"}
    assert rec.metadata["seed"] == "3" and rec.metadata["excitation"] == "random"
    assert rec.metadata["hidden"] == "time-delay:delay_s=0.001"
    assert rec.metadata["excitation.amplitude_pct"] == "10.0"


def test_quantization_rounds_to_the_step():
    exc = random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    rec = Rig(plant=BASE, sensors=(Tachometer(quantization_rad_s=0.5),)).run(exc, rng=0)
    x = rec.channel("tach")
    np.testing.assert_allclose(x / 0.5, np.round(x / 0.5), atol=1e-12)
    assert len(np.unique(x)) > 10


def test_tachometer_ripple_is_a_position_dependent_modulation():
    exc = Excitation(kind="random", values=np.full(20000, 0.5), fs_hz=FS)  # spins up to a steady speed
    plain = Rig(plant=BASE).run(exc, rng=0).channel("tach")
    rip = Rig(plant=BASE, sensors=(Tachometer(ripple_fraction=0.02, ripple_per_rev=8),)).run(exc, rng=0)
    rel = rip.channel("tach")[-5000:] / plain[-5000:] - 1.0
    assert np.max(rel) == pytest.approx(0.02, rel=0.01) and np.min(rel) == pytest.approx(-0.02, rel=0.01)


def test_integrated_accelerometer_has_the_leaky_integrators_response():
    acc = Accelerometer(location="load", record="angle", highpass_hz=0.2)
    rig = Rig(plant=BASE, sensors=(acc,))
    f = np.array([0.5, 2.0, 10.0, 40.0])
    wh = 2 * np.pi * 0.2
    s = 2j * np.pi * f
    expected = BASE.frequency_response(f, output="load-angle").h * (s / (s + wh)) ** 2
    np.testing.assert_allclose(rig.response(f, sensor="accel").h, expected, rtol=1e-10)
    # a simulated estimate agrees; a 2 Hz corner lets the integrators' transient (time constant
    # 0.08 s) die out in the dropped first 2 s
    fast = Rig(plant=BASE, sensors=(Accelerometer(highpass_hz=2.0),))
    exc = _multisine(n_periods=4, f_hi=100.0)
    frf = _periodic(fast.run(exc, rng=0), "accel", exc, drop=2)
    want = fast.response(frf.f_hz, sensor="accel").h * _hold(frf.f_hz)
    np.testing.assert_allclose(frf.h, want, rtol=1e-4)  # aliases of the held command: ~3e-6 up to 100 Hz


def _hold(f):
    from drivefreq.measure import hold_factor

    return hold_factor(f, FS)


def test_accelerometer_bias_gives_an_offset_not_a_drift():
    exc = Excitation(kind="random", values=np.zeros(40000), fs_hz=FS)
    x = Rig(plant=BASE, sensors=(Accelerometer(bias=0.1, highpass_hz=0.5),)).run(exc, rng=0).channel("accel")
    wh = 2 * np.pi * 0.5
    assert x[-1] == pytest.approx(0.1 / wh**2, rel=1e-3)  # DC gain of 1/(s+ωh)², settled after 20 s
    assert abs(x[-1] - x[-2000]) < 1e-4 * abs(x[-1])


def test_wrist_accelerometer_on_the_four_dof_model():
    rig = Rig(plant=FOUR, sensors=(Accelerometer(location="wrist", record="acceleration"),))
    f = np.array([5.0, 14.6, 39.4])
    np.testing.assert_allclose(
        rig.response(f, sensor="accel").h, FOUR.frequency_response(f, output="wrist-acceleration").h, rtol=1e-9
    )


def test_four_dof_impact_at_the_wrist():
    exc = impact(
        fs_hz=FS, n_impacts=12, interval_samples=8192, width_s=0.002, amplitude_a=100.0, quantity="wrist-force"
    )
    rig = Rig(plant=FOUR, input="wrist-force", sensors=(Accelerometer(location="wrist", record="acceleration"),))
    rec = rig.run(exc, rng=0)
    frf = welch_frf(
        rec.channel("i_cmd"),
        rec.channel("accel"),
        fs_hz=FS,
        nperseg=8192,
        noverlap=0,
        window="boxcar",
        detrend="none",
        f_lo_hz=2.0,
        f_hi_hz=50.0,
        input="wrist-force",
        output="wrist-acceleration",
    )
    model = FOUR.frequency_response(frf.f_hz, output="wrist-acceleration", input="wrist-force").h
    # noise-free impacts: exact except the ring-down left at the end of each 4 s interval (< 1e-3)
    np.testing.assert_allclose(frf.h, model * _hold(frf.f_hz), rtol=2e-3)


def test_anti_alias_filter_appears_in_the_command_to_sensor_frf():
    rig = Rig(plant=BASE, anti_alias_hz=400.0)
    f = np.array([10.0, 100.0, 400.0])
    num, den = butterworth(4, 400.0)
    aa = np.polyval(num, 2j * np.pi * f) / np.polyval(den, 2j * np.pi * f)
    np.testing.assert_allclose(
        rig.response(f, sensor="tach").h, BASE.frequency_response(f, output="motor-velocity").h * aa, rtol=1e-10
    )
    assert abs(aa[2]) == pytest.approx(2**-0.5, rel=1e-12)  # −3 dB at the corner


def test_measured_current_sees_delay_and_loop_lag_but_not_a_structural_mode():
    effects = (CurrentLoopLag(fc_hz=100.0), StructuralMode(f_hz=14.0), TimeDelay(delay_s=0.0015))
    rig = Rig(plant=WithEffects(model=BASE, effects=effects), sensors=(CurrentSensor(),))
    f = np.array([5.0, 14.0, 100.0])
    lag = CurrentLoopLag(fc_hz=100.0).factor(f) * np.exp(-2j * np.pi * f * 0.0015)
    np.testing.assert_allclose(rig.response(f, sensor="i_meas").h, lag, rtol=1e-12)
    # so H from measured current to speed removes delay and lag
    exc = _multisine(n_periods=3, f_hi=100.0)
    rec = Rig(plant=WithEffects(model=BASE, effects=effects), sensors=(CurrentSensor(), Tachometer())).run(exc, rng=0)
    a = periodic_frf(
        rec.channel("i_meas"),
        rec.channel("tach"),
        fs_hz=FS,
        period_samples=2000,
        drop_periods=1,
        excited_lines=exc.excited_lines,
    ).frf
    expected = BASE.frequency_response(a.f_hz, output="motor-velocity").h * StructuralMode(f_hz=14.0).factor(a.f_hz)
    np.testing.assert_allclose(a.h, expected, rtol=2e-3)  # the hold factors of both channels largely cancel


class _LinearInDisguise:
    """A TimeDomainPlant that runs the exact linear simulation itself: the protocol's plumbing test."""

    outputs = ("motor-velocity", "load-velocity")

    def simulate(self, current_a, *, fs_hz):
        a, b, c, d = BASE.matrices
        y = simulate_foh(SingleInputSS(a, b[:, 0], c[:2], d[:2, 0]), current_a, fs_hz=fs_hz)
        return {"motor-velocity": y[0], "load-velocity": y[1]}


def test_time_domain_plant_plugs_in_like_a_linear_model():
    plant = _LinearInDisguise()
    assert isinstance(plant, TimeDomainPlant)
    exc = random_noise(fs_hz=FS, n_samples=8192, f_hi_hz=200.0, amplitude_a=1.0, rng=2)
    lin = Rig(
        plant=BASE,
        sensors=(Tachometer(noise_rad_s=0.1), CurrentSensor(noise_a=0.01)),
        hidden=(TimeDelay(delay_s=0.002),),
    ).run(exc, rng=4)
    td = Rig(
        plant=plant,
        sensors=(Tachometer(noise_rad_s=0.1), CurrentSensor(noise_a=0.01)),
        hidden=(TimeDelay(delay_s=0.002),),
    ).run(exc, rng=4)
    for name in ("tach", "i_meas"):
        np.testing.assert_allclose(
            td.channel(name), lin.channel(name), rtol=0, atol=1e-9 * np.max(np.abs(lin.channel(name)))
        )
    assert not Rig(plant=plant).is_linear


def test_time_domain_plant_accelerometer_from_velocity():
    rig_td = Rig(plant=_LinearInDisguise(), sensors=(Accelerometer(record="velocity"),))
    rig_lin = Rig(plant=BASE, sensors=(Accelerometer(record="velocity"),))
    exc = random_noise(fs_hz=FS, n_samples=8192, f_hi_hz=100.0, amplitude_a=1.0, rng=3)
    a = rig_td.run(exc, rng=0).channel("accel")
    b = rig_lin.run(exc, rng=0).channel("accel")
    # the time-domain route filters the sampled load velocity through the hold: close, not exact
    assert np.max(np.abs(a - b)) < 1e-2 * np.max(np.abs(b))


# ------------------------------------------------------------------- errors
class _Broken:
    outputs = ("motor-velocity",)

    def simulate(self, current_a, *, fs_hz):
        return {"motor-velocity": np.zeros(3)}


def test_rejected_rig_setups():
    with pytest.raises(ParameterError, match="channel names must be unique"):
        Rig(plant=BASE, sensors=(Tachometer(), Tachometer()))
    with pytest.raises(ParameterError, match="sensors must be"):
        Rig(plant=BASE, sensors=("tach",))
    with pytest.raises(ParameterError, match="hidden must hold Effect"):
        Rig(plant=BASE, hidden=("time-delay",))
    with pytest.raises(ParameterError, match="cannot take them"):
        Rig(plant=FOUR, input="wrist-force", hidden=(TimeDelay(delay_s=0.001),))
    with pytest.raises(ParameterError, match="not an input of the four-dof model"):
        Rig(plant=FOUR, input="base-angle")
    with pytest.raises(ParameterError, match="neither a drivefreq linear model"):
        Rig(plant=object())
    with pytest.raises(ParameterError, match="not WithEffects"):
        Rig(plant=WithEffects(model=_LinearInDisguise(), effects=(TimeDelay(delay_s=0.001),)))
    with pytest.raises(ParameterError, match="anti_alias_hz"):
        Rig(plant=BASE, anti_alias_hz=-1.0)
    with pytest.raises(ParameterError, match="sensor name='-cmd'"):
        Rig(plant=BASE, command_name="-cmd")


def test_rejected_runs():
    exc = random_noise(fs_hz=FS, n_samples=256, f_hi_hz=100.0, amplitude_a=1.0, rng=0)
    with pytest.raises(ParameterError, match="must be below fs/2"):
        Rig(plant=BASE, anti_alias_hz=1500.0).run(exc, rng=0)
    with pytest.raises(ParameterError, match="must be an Excitation"):
        Rig(plant=BASE).run(np.ones(10), rng=0)
    with pytest.raises(ParameterError, match="must return a finite array of 256 samples"):
        Rig(plant=_Broken()).run(exc, rng=0)
    with pytest.raises(ParameterError, match="tachometer needs 'motor-velocity'"):
        Rig(plant=_NoSpeed()).run(exc, rng=0)
    with pytest.raises(ParameterError, match="needs load-acceleration"):
        Rig(plant=_NoSpeed(), sensors=(Accelerometer(record="acceleration"),)).run(exc, rng=0)
    with pytest.raises(ParameterError, match="output='wrist-acceleration' is not an output of the two-inertia plant"):
        Rig(plant=BASE, sensors=(Accelerometer(location="wrist"),)).run(exc, rng=0)
    with pytest.raises(ParameterError, match="needs a linear plant"):
        Rig(plant=_LinearInDisguise()).response([1.0], sensor="tach")
    with pytest.raises(ParameterError, match="no sensor 'accel'"):
        Rig(plant=BASE).response([1.0], sensor="accel")


class _NoSpeed:
    outputs = ("load-angle",)

    def simulate(self, current_a, *, fs_hz):
        return {"load-angle": np.zeros(np.size(current_a))}


def test_rejected_sensor_settings():
    with pytest.raises(ParameterError, match="leading '-'"):
        Tachometer(name="-tach")
    with pytest.raises(ParameterError, match="ripple_per_rev"):
        Tachometer(ripple_fraction=0.1)
    with pytest.raises(ParameterError, match="noise_a=-1.0"):
        CurrentSensor(noise_a=-1.0)
    with pytest.raises(ParameterError, match="location='elbow'"):
        Accelerometer(location="elbow")
    with pytest.raises(ParameterError, match="record='jerk'"):
        Accelerometer(record="jerk")
    with pytest.raises(ParameterError, match="quantization=0.0"):
        Accelerometer(quantization=0.0)


def test_the_nonlinear_drive_plugs_into_the_rig():
    """The nonlinear drive (issue 4) follows the TimeDomainPlant protocol of this rig."""
    nl = df.get_nonlinear_axis("base")
    assert isinstance(nl.drive, TimeDomainPlant)
    limit = nl.axis.current_limit_a
    exc = random_noise(fs_hz=FS, n_samples=8192, f_hi_hz=100.0, amplitude_pct=60.0, current_limit_a=limit, rng=1)
    rec = Rig(plant=nl.drive, sensors=(CurrentSensor(), Tachometer(noise_rad_s=0.05))).run(exc, rng=2)
    assert not Rig(plant=nl.drive).is_linear
    i_meas = rec.channel("i_meas")
    assert np.max(np.abs(i_meas)) <= limit * (1 + 1e-12)  # the limiter's current is the measured one
    assert np.max(np.abs(exc.values)) > limit  # ... and the command exceeded it
    assert np.all(np.isfinite(rec.channel("tach")))


def test_excitations_and_recordings_pickle_for_multiprocessing():
    import pickle

    import drivefreq as df
    from drivefreq import measure as m

    exc = m.random_noise(fs_hz=1000.0, n_samples=2048, f_hi_hz=100.0, amplitude_a=1.0, rng=1)
    rec = m.Rig(plant=df.get_axis("base").model).run(exc, rng=2)
    exc2, rec2 = pickle.loads(pickle.dumps((exc, rec)))
    np.testing.assert_array_equal(exc2.values, exc.values)
    assert dict(exc2.metadata) == dict(exc.metadata)
    assert list(rec2.channels) == list(rec.channels)
    for name in rec.channels:
        np.testing.assert_array_equal(rec2.channel(name), rec.channel(name))
    assert dict(rec2.metadata) == dict(rec.metadata) and rec2.fs_hz == rec.fs_hz


def test_the_rigs_sensor_chain_is_what_its_response_adds_to_the_plants():
    # the accelerometer's leaky integrations and the anti-alias filter: the chain's factor is exactly the
    # sensor's dynamics against the ideal quantity (what the comparison multiplies the model by)
    from drivefreq import LeakyIntegration, Lowpass
    from drivefreq.measure import Accelerometer, recording_chain

    plant = df.get_axis("base").model
    rig = Rig(
        plant=plant,
        sensors=(Accelerometer(location="load", record="angle", highpass_hz=0.3), CurrentSensor()),
        anti_alias_hz=300.0,
        anti_alias_order=3,
    )
    assert rig.sensor_chain("accel") == (LeakyIntegration(f_hz=0.3),) * 2 + (Lowpass(f_hz=300.0, order=3),)
    f = np.array([0.1, 1.0, 10.0, 100.0])
    chain = df.MeasurementChain(sensor_chain=rig.sensor_chain("accel"))
    want = plant.frequency_response(f, output="load-angle").h * chain.factor(f)
    np.testing.assert_allclose(rig.response(f, sensor="accel").h, want, rtol=1e-10)
    rec = rig.run(random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=100.0, amplitude_a=1.0, rng=1), rng=2)
    assert rec.metadata["sensor_chain.accel"] == (
        "leaky-integration:f_hz=0.3;leaky-integration:f_hz=0.3;lowpass:f_hz=300,order=3"
    )
    # from the command: the hold and the accelerometer's chain; from the measured current (which has the same
    # anti-alias filter): the filter cancels and the hold does not apply
    by_cmd = recording_chain(rec, "i_cmd", "accel")
    assert by_cmd.command_hold == "first-order" and by_cmd.sensor_chain == rig.sensor_chain("accel")
    by_meas = recording_chain(rec, "i_meas", "accel")
    assert by_meas.command_hold is None and by_meas.sensor_chain == (LeakyIntegration(f_hz=0.3),) * 2
    # an input with dynamics of its own that do not cancel: the sensor chain is left unknown
    assert recording_chain(rec, "accel", "i_meas").sensor_chain == ()


def test_a_recordings_chain_entries_are_read_by_their_rules():
    from drivefreq.measure import Recording, recording_chain

    rec = Recording(
        channels={"u": [0.0, 1.0], "y": [1.0, 0.0]}, fs_hz=1.0, source="r.csv", metadata={"excitation.rms_a": "lots"}
    )
    with pytest.raises(df.DataError, match=r"r.csv: metadata excitation_rms_a='lots' is not a number"):
        recording_chain(rec, "u", "y")
    rec = Recording(
        channels={"u": [0.0, 1.0], "y": [1.0, 0.0]}, fs_hz=1.0, source="r.csv", metadata={"sensor_chain.y": "lowpass"}
    )
    with pytest.raises(df.DataError, match=r"r.csv: metadata sensor_chain element 'lowpass' needs f_hz"):
        recording_chain(rec, "u", "y")
    # an 'excitation' entry that is no excitation kind is provenance, not the chain's
    rec = Recording(channels={"u": [0.0, 1.0], "y": [1.0, 0.0]}, fs_hz=1.0, metadata={"excitation": "shaker"})
    assert recording_chain(rec, "u", "y") is None
