"""jobs.measure and measure.run_test: a simulated test of an axis, each rule of its options once."""

from __future__ import annotations

import numpy as np
import pytest

import drivefreq as df
from drivefreq.errors import ParameterError
from drivefreq.jobs import measure_to_file, simulate_test
from drivefreq.measure import Rig, Tachometer, read_frf, read_recording, run_test

BASE = df.get_axis("base")
SHORT = {"duration_s": 4.0, "fs_hz": 1000.0, "nperseg": 1024, "period_samples": 1000, "f_max_hz": 100.0}


def test_simulate_test_rejects_unknown_models_and_short_impact_records():
    with pytest.raises(ParameterError, match="model='sway-yaw' must be one of 'two-inertia', 'four-dof'"):
        simulate_test(BASE, model="sway-yaw")
    with pytest.raises(
        ParameterError,
        match=r"duration_s=3 at fs_hz=2000 is 6000 samples: 1 impact interval\(s\) "
        r"of nperseg=4096; at least 2 are needed",
    ):
        simulate_test(BASE, excitation="impact", duration_s=3.0, nperseg=4096)


def test_a_segment_longer_than_the_record_is_the_estimators_rule_told_in_the_tests_terms():
    with pytest.raises(
        ParameterError,
        match=r"^duration_s=1 at fs_hz=2000 is 2000 samples: nperseg=4096 is longer "
        r"than the record \(2000 samples\); give at most nperseg=2000",
    ) as info:
        simulate_test(BASE, duration_s=1.0, nperseg=4096)
    assert info.value.parameter == "nperseg"


@pytest.mark.parametrize(
    "options,message,parameter",
    [
        ({"f_max_hz": 600.0}, r"f_max_hz=600.0 must be a finite frequency between 0 and fs_hz/2 = 500 Hz", "f_max_hz"),
        ({"f_max_hz": float("nan")}, r"f_max_hz=nan must be a finite frequency", "f_max_hz"),
        ({"period_samples": 7}, r"period_samples=7 must be an integer >= 8", "period_samples"),
        ({"seed": -1}, r"seed=-1 must be an integer >= 0", "seed"),
        ({"excitation": "chirp", "duration_s": 2.5}, r"2 period\(s\) of period_samples=1000; at least 3", "duration_s"),
        ({"output": "yaw-angle"}, r"output='yaw-angle' is not measured; the rig records current", "output"),
    ],
)
def test_bad_options_are_refused_naming_their_parameter(options, message, parameter):
    with pytest.raises(ParameterError, match=message) as info:
        simulate_test(BASE, **{**SHORT, **options})
    assert info.value.parameter == parameter


def test_run_test_measures_any_rig_and_records_the_provenance_given():
    # a rig with one sensor: its FRF is the model's (times the first-order hold) where the coherence is high
    rig = Rig(plant=BASE.model, sensors=(Tachometer(noise_rad_s=0.01),))
    test = run_test(rig, current_limit_a=10.0, metadata={"axis": "mine"}, **SHORT)
    keys = list(test.frf.metadata)
    assert keys[keys.index("source") :][:3] == ["source", "axis", "excitation"]  # the provenance given, in place
    assert test.frf.metadata["axis"] == "mine" and test.frf.chain.current_limit_a == 10.0
    truth = BASE.model.frequency_response(test.frf.f_hz, output="motor-velocity").h
    truth = truth * df.measure.hold_factor(test.frf.f_hz, 1000.0)
    band = (test.frf.f_hz > 2) & (test.frf.f_hz < 50) & (test.frf.coherence > 0.99)
    # 99 % confidence regions: a right estimator covers the truth at ~99 % of the lines (90 % leaves room)
    assert band.sum() > 20 and np.mean(test.frf.covers(truth, level=0.99)[band]) >= 0.9


def test_measure_to_file_writes_what_it_simulated_and_checks_its_outputs_first(tmp_path):
    job = measure_to_file(BASE, out=tmp_path / "f.csv", time_series=tmp_path / "r.npz", seed=4, **SHORT)
    frf = read_frf(job.out)
    np.testing.assert_array_equal(frf.f_hz, job.test.frf.f_hz)
    np.testing.assert_allclose(frf.h, job.test.frf.h, rtol=1e-15)  # the CSV keeps 17 significant digits
    rec = read_recording(job.time_series)
    np.testing.assert_array_equal(rec.channel("tach"), job.test.recording.channel("tach"))
    assert job.lines()[0].startswith(f"wrote {job.out}: current → motor-velocity")
    assert job.lines()[-1] == f"wrote {job.time_series}: 4 channels × 4000 samples at 1000 Hz"
    with pytest.raises(ParameterError, match="is the same file as out=") as info:
        measure_to_file(BASE, out=tmp_path / "g.csv", time_series=tmp_path / "g.csv", **SHORT)
    assert info.value.parameter == "time_series" and not (tmp_path / "g.csv").exists()


def test_a_closed_loop_test_of_the_axis_and_its_rules(tmp_path):
    job = measure_to_file(
        BASE,
        out=tmp_path / "cl.csv",
        time_series=tmp_path / "cl.npz",
        seed=2,
        closed_loop="kp=0.25,ti_s=0.05,current_loop_hz=500,delay_s=0.0005",
        **SHORT,
    )
    frf = read_frf(job.out)
    assert frf.chain.estimator == "three-channel" and frf.metadata["reference_channel"] == "r"
    assert frf.metadata["controller"] == job.test.recording.metadata["controller"]
    rec = read_recording(job.time_series)
    assert rec.names == ("r", "i_cmd", "i_meas", "tach", "accel") and rec.quantity("r") == "current"
    assert job.lines()[1].startswith("  closed loop: PI, kp 0.25 A·s/rad, ti 0.05 s") and job.lines()[1].endswith(
        "excitation at the current command, recorded as 'r'"
    )
    ref = simulate_test(BASE, closed_loop="kp=0.25,ti_s=0.05", excite="reference", amplitude_rad_s=1.0, **SHORT)
    assert ref.recording.quantity("r") == "velocity-command" and ref.loop.excite == "reference"
    with pytest.raises(ParameterError, match=r"closed_loop='kp=x': kp='x' is not a number") as info:
        simulate_test(BASE, closed_loop="kp=x", **SHORT)
    assert info.value.parameter == "closed_loop"
    with pytest.raises(
        ParameterError,
        match=r"excite='reference' places the excitation in a closed velocity loop; "
        r"give the controller",
    ) as info:
        simulate_test(BASE, excite="reference", **SHORT)
    assert info.value.parameter == "excite"
