"""Spike and dropout reports, and the real KU Leuven two-mass recording (shipped in examples/data)."""

from pathlib import Path

import numpy as np
import pytest

from drivefreq import ParameterError
from drivefreq.measure import (
    Rig,
    Tachometer,
    check_quality,
    find_held_runs,
    find_spikes,
    frf_from_recording,
    random_noise,
    read_recording,
)
from tests.helpers import KULEUVEN_MAT

ROOT = Path(__file__).resolve().parents[2]
KULEUVEN = KULEUVEN_MAT
BASE = __import__("drivefreq").get_axis("base").model


def _tach(n=1 << 14, seed=0):
    exc = random_noise(fs_hz=2000.0, n_samples=n, f_hi_hz=200.0, amplitude_a=2.0, rng=seed)
    return Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=seed).channel("tach").copy()


def test_clean_tachometer_signal_has_no_spikes():
    hits, sigma, method = find_spikes(_tach())
    assert hits.size == 0 and method == "cubic"
    # for white noise the cubic residual is 1.39 σ (module docstring): here noise dominates it
    assert sigma == pytest.approx(1.39 * 0.05, rel=0.15)


def test_injected_spikes_are_found_exactly():
    x = _tach(seed=1)
    where = np.array([100, 5000, 9001])
    x[where] += np.array([2.0, -3.0, 1.5])  # 20-40 noise standard deviations
    hits, _, _ = find_spikes(x)
    np.testing.assert_array_equal(hits, where)


def test_an_abrupt_onset_is_reported_at_its_first_sample():
    """The documented limitation: a delayed command starting from rest looks like a wrong sample."""
    from drivefreq.jobs import simulate_test
    from drivefreq.models import parse_effect

    axis = __import__("drivefreq").get_axis("base")
    for seed in (1, 3, 6):
        rec = simulate_test(
            axis, hidden=(parse_effect("time-delay:delay_s=0.0015"),), duration_s=4.0, nperseg=2048, seed=seed
        ).recording
        i_meas = rec.channel("i_meas")
        onset = int(np.argmax(np.abs(np.diff(i_meas[:8])) > 0.2)) + 1  # the first sample off rest
        q = rec.quality()["i_meas"]
        assert onset >= 3  # inside the checked samples (not the first two)
        assert q.spikes.tolist() in ([onset], [onset - 1])
        assert f"first at sample {q.spikes[0]} (t = {q.spikes[0] / 2000.0:.6g} s)" in q.describe(2000.0)
        assert rec.quality()["i_cmd"].clean  # the command's own onset is at sample 0: not checked


def test_periodic_detection_compares_periods():
    period = np.sin(2 * np.pi * np.arange(200) / 200 * 7)
    x = np.tile(period, 6) + 1e-3 * np.random.default_rng(0).standard_normal(1200)
    x += np.repeat(np.arange(6) * 0.5, 200)  # drift between periods does not count
    x[650] += 0.05
    hits, _, method = find_spikes(x, period_samples=200, skip_periods=1)
    assert method == "periodic" and hits.tolist() == [650]


def test_held_values_and_missing_samples_are_dropouts():
    x = np.arange(100.0)
    x[20:35] = x[20]
    x[60] = np.nan
    q = check_quality({"a": x}, fs_hz=10.0)["a"]
    assert q.held == ((20, 15),) and q.missing.tolist() == [60]
    assert q.n_dropout_samples == 16 and not q.clean
    assert "1 run of held values (15 samples)" in q.describe(10.0) and "1 missing sample (NaN)" in q.describe(10.0)
    assert q.spikes.size == 2 and q.brief() == "a 2 spikes, 1 missing, 15 held"  # the held corners are spikes too
    y = np.sin(np.arange(400) * 0.3)
    y[[100, 250]] += 5.0
    assert check_quality({"b": y}, fs_hz=10.0)["b"].brief() == "b 2 spikes"
    assert check_quality({"c": np.sin(np.arange(400) * 0.3)}, fs_hz=10.0)["c"].brief() == "c"
    assert find_held_runs(np.ones(50)) == ()  # a constant channel (a setting) is not a dropout


def test_quality_parameters_are_checked():
    with pytest.raises(ParameterError, match="skip_periods=-1"):
        check_quality({"a": np.ones(10)}, fs_hz=1.0, skip_periods=-1)
    with pytest.raises(ParameterError, match="threshold"):
        find_spikes(np.ones(10), threshold=0.0)


# ------------------------------------------------------------ real recording


@pytest.fixture(scope="module")
def kuleuven():
    return read_recording(KULEUVEN)


def test_kuleuven_file_reads_with_its_sample_rate(kuleuven):
    assert kuleuven.fs_hz == 2500.0 and len(kuleuven) == 50000
    assert {"iq_refx", "iq_adx", "theta_mx", "theta_my"} <= set(kuleuven.names)


def test_kuleuven_motor_side_shows_antiresonance_and_resonance(kuleuven):
    res = frf_from_recording(
        kuleuven, input="iq_refx", output="theta_mx", output_quantity="angle", period_samples=2500, drop_periods=1
    )
    frf = res.frf
    assert (frf.input, frf.output, frf.n_averages, len(frf)) == ("current", "motor-angle", 19, 240)
    acc = frf.to_output("motor-acceleration")  # flat in the rigid-body region: extrema stand out
    lo = acc.between(40.0, 65.0)
    hi = acc.between(60.0, 90.0)
    f_anti = lo.f_hz[np.argmin(np.abs(lo.h))]
    f_res = hi.f_hz[np.argmax(np.abs(hi.h))]
    assert 50.0 <= f_anti <= 57.0  # issue 3
    assert 73.0 <= f_res <= 80.0


def test_kuleuven_load_side_uses_the_flipped_angle(kuleuven):
    load = frf_from_recording(
        kuleuven, input="iq_refx", output="-theta_my", output_quantity="load-angle", period_samples=2500, drop_periods=1
    ).frf
    motor = frf_from_recording(
        kuleuven, input="iq_refx", output="theta_mx", output_quantity="motor-angle", period_samples=2500, drop_periods=1
    ).frf
    low = (load.f_hz >= 11) & (load.f_hz <= 20)  # rigid-body region: load follows the motor in phase
    ratio = load.h[low] / motor.h[low]
    assert np.all(np.abs(np.angle(ratio)) < np.pi / 4)
    flipped = frf_from_recording(
        kuleuven, input="iq_refx", output="theta_my", output_quantity="load-angle", period_samples=2500, drop_periods=1
    ).frf
    np.testing.assert_allclose(flipped.h, -load.h)


def test_kuleuven_measured_current_spikes_are_reported(kuleuven):
    report = kuleuven.quality(period_samples=2500, skip_periods=1)
    adx = report["iq_adx"]
    assert 200 <= adx.spikes.size <= 2000  # "a few hundred spike samples"
    assert adx.min_value < -20.0  # down to about -23 A
    assert report["theta_mx"].clean and report["theta_my"].clean
    assert report["iq_refx"].spikes.tolist() == [49999]  # the reference's last sample is reset to 0
    assert kuleuven.channel("iq_adx").min() < -20.0  # reported, not removed
