"""Excitation signals: levels, spectra, periodicity, seeding, and every rejected option."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import ParameterError
from drivefreq.measure import Excitation, impact, multisine, periodic_chirp, random_noise, stepped_sine
from drivefreq.measure.excitation import as_generator

FS = 1000.0


def test_random_noise_has_the_requested_rms_and_no_power_outside_the_band():
    exc = random_noise(
        fs_hz=FS, n_samples=8192, f_lo_hz=20.0, f_hi_hz=100.0, amplitude_pct=20.0, current_limit_a=5.0, rng=1
    )
    assert exc.rms == pytest.approx(1.0, rel=1e-12)  # 20 % of 5 A
    spec = np.abs(np.fft.rfft(exc.values)) ** 2
    f = np.fft.rfftfreq(exc.values.size, 1 / FS)
    out = spec[(f < 20.0) | (f > 100.0)].sum() / spec.sum()
    assert out < 1e-12  # float32 spectrum: rounding only
    assert exc.metadata["amplitude_pct"] == "20.0"


def test_random_noise_is_gaussian():
    x = random_noise(fs_hz=FS, n_samples=1 << 16, f_hi_hz=400.0, amplitude_a=1.0, rng=2).values
    kurtosis = np.mean(x**4) / np.mean(x**2) ** 2
    assert kurtosis == pytest.approx(3.0, abs=0.1)  # sampling sd of kurtosis ≈ sqrt(24/n) = 0.02


def test_equal_seeds_give_equal_signals_and_different_seeds_differ():
    a = random_noise(fs_hz=FS, n_samples=512, f_hi_hz=100.0, amplitude_a=1.0, rng=5).values
    b = random_noise(fs_hz=FS, n_samples=512, f_hi_hz=100.0, amplitude_a=1.0, rng=np.random.default_rng(5)).values
    c = random_noise(fs_hz=FS, n_samples=512, f_hi_hz=100.0, amplitude_a=1.0, rng=6).values
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize(
    "grid,rule", [("full", lambda k: k >= 0), ("odd", lambda k: k % 2 == 1), ("odd-odd", lambda k: k % 4 == 1)]
)
def test_multisine_excites_exactly_its_grid(grid, rule):
    exc = multisine(
        fs_hz=FS, period_samples=1000, n_periods=3, f_lo_hz=5.0, f_hi_hz=80.0, grid=grid, amplitude_a=2.0, rng=3
    )
    assert exc.peak == pytest.approx(2.0, rel=1e-12)
    assert exc.n_periods == 3 and len(exc) == 3000
    np.testing.assert_array_equal(exc.values[:1000], exc.values[2000:])
    mag = np.abs(np.fft.rfft(exc.values[:1000]))
    lines = np.flatnonzero(mag > 1e-9 * mag.max())
    np.testing.assert_array_equal(lines, exc.excited_lines)
    assert np.all(rule(lines)) and lines[0] >= 5 and lines[-1] <= 80
    np.testing.assert_allclose(mag[lines], mag[lines][0], rtol=1e-9)  # flat amplitude spectrum
    np.testing.assert_allclose(exc.excited_f_hz, lines * 1.0)


def test_schroeder_multisine_is_deterministic_and_has_lower_crest_factor_than_random_phases():
    kw = dict(fs_hz=FS, period_samples=2000, n_periods=1, f_lo_hz=1.0, f_hi_hz=200.0, amplitude_a=1.0)
    s1 = multisine(phases="schroeder", **kw)
    s2 = multisine(phases="schroeder", **kw)
    r = multisine(phases="random", rng=0, **kw)
    np.testing.assert_array_equal(s1.values, s2.values)
    assert s1.peak / s1.rms < r.peak / r.rms


def test_periodic_chirp_sweeps_its_band_and_repeats():
    exc = periodic_chirp(fs_hz=FS, period_samples=2000, n_periods=2, f_lo_hz=10.0, f_hi_hz=100.0, amplitude_a=3.0)
    assert exc.peak == pytest.approx(3.0, rel=1e-3)
    np.testing.assert_array_equal(exc.values[:2000], exc.values[2000:])
    mag = np.abs(np.fft.rfft(exc.values[:2000]))
    f = np.fft.rfftfreq(2000, 1 / FS)
    inband = mag[(f >= 15) & (f <= 95)]
    assert inband.min() > 0.3 * inband.max()  # a linear sweep: flat-ish in band
    assert mag[f > 150].max() < 0.05 * inband.max()


def test_stepped_sine_lays_out_its_steps():
    exc = stepped_sine([5.0, 20.0], fs_hz=FS, settle_s=0.5, measure_cycles=4, amplitude_a=1.5)
    s0, s1 = exc.steps
    assert (s0.start, s0.settle_samples, s0.measure_samples) == (0, 500, 800)  # 4 cycles of 5 Hz
    assert (s1.start, s1.settle_samples, s1.measure_samples) == (1300, 500, 200)
    assert len(exc) == 2000 and exc.peak == pytest.approx(1.5, rel=1e-3)
    t = np.arange(s1.settle_samples + s1.measure_samples) / FS
    np.testing.assert_allclose(exc.values[1300:], 1.5 * np.sin(2 * np.pi * 20.0 * t), atol=1e-12)


def test_impact_pulses_are_half_sines_one_per_interval():
    exc = impact(fs_hz=FS, n_impacts=3, interval_samples=500, width_s=0.01, amplitude_a=4.0)
    assert exc.segment_samples == 500 and len(exc) == 1500
    x = exc.values.reshape(3, 500)
    np.testing.assert_array_equal(x[0], x[2])
    assert np.flatnonzero(x[0])[0] == 3 and np.flatnonzero(x[0])[-1] == 11  # starts 2 samples in
    assert x[0].max() == pytest.approx(4.0, rel=1e-12)


def test_impact_amplitude_spread_varies_the_hits():
    exc = impact(
        fs_hz=FS, n_impacts=50, interval_samples=100, width_s=0.004, amplitude_a=1.0, amplitude_spread=0.1, rng=0
    )
    peaks = exc.values.reshape(50, 100).max(axis=1)
    assert 0.05 < np.std(peaks) < 0.15


@settings(max_examples=30, deadline=None)
@given(n=st.integers(64, 2048), seed=st.integers(0, 2**31), lo=st.floats(0, 100), width=st.floats(10, 300))
def test_random_noise_rms_and_band_hold_for_any_design(n, seed, lo, width):
    hi = min(lo + width, 0.49 * FS)
    df_ = FS / n
    if not any(lo <= k * df_ <= hi for k in range(1, n // 2 + 1)):
        with pytest.raises(ParameterError, match="no line"):
            random_noise(fs_hz=FS, n_samples=n, f_lo_hz=lo, f_hi_hz=hi, amplitude_a=1.0, rng=seed)
        return
    exc = random_noise(fs_hz=FS, n_samples=n, f_lo_hz=lo, f_hi_hz=hi, amplitude_a=0.7, rng=seed)
    assert exc.rms == pytest.approx(0.7, rel=1e-9)
    f = np.fft.rfftfreq(n, 1 / FS)
    spec = np.abs(np.fft.rfft(exc.values)) ** 2
    tol = 1e-9 * FS / n  # band edges are inclusive up to rounding of k·fs/n
    assert spec[(f < lo - tol) | (f > hi + tol)].sum() <= 1e-10 * spec.sum()


# ------------------------------------------------------------------- errors
def test_amplitude_needs_exactly_one_of_the_two_forms():
    with pytest.raises(ParameterError, match="exactly one of amplitude_a and amplitude_pct"):
        random_noise(fs_hz=FS, n_samples=64, f_hi_hz=100.0, rng=0)
    with pytest.raises(ParameterError, match="exactly one of amplitude_a and amplitude_pct"):
        random_noise(fs_hz=FS, n_samples=64, f_hi_hz=100.0, amplitude_a=1.0, amplitude_pct=5.0, rng=0)


def test_amplitude_pct_needs_the_current_limit():
    with pytest.raises(ParameterError, match="needs current_limit_a"):
        random_noise(fs_hz=FS, n_samples=64, f_hi_hz=100.0, amplitude_pct=5.0, rng=0)


def test_amplitude_pct_is_only_for_current():
    with pytest.raises(ParameterError, match="needs amplitude_a"):
        impact(
            fs_hz=FS,
            n_impacts=2,
            interval_samples=100,
            width_s=0.005,
            amplitude_pct=5.0,
            current_limit_a=3.0,
            quantity="wrist-force",
        )


def test_amplitude_a_with_a_limit_records_the_percentage():
    exc = impact(fs_hz=FS, n_impacts=2, interval_samples=100, width_s=0.005, amplitude_a=1.5, current_limit_a=3.0)
    assert float(exc.metadata["amplitude_pct"]) == pytest.approx(50.0)


def test_band_must_lie_below_nyquist_and_be_ordered():
    with pytest.raises(ParameterError, match="below the Nyquist"):
        random_noise(fs_hz=FS, n_samples=64, f_hi_hz=500.0, amplitude_a=1.0, rng=0)
    with pytest.raises(ParameterError, match="must be > f_lo_hz"):
        random_noise(fs_hz=FS, n_samples=64, f_lo_hz=100.0, f_hi_hz=50.0, amplitude_a=1.0, rng=0)


def test_random_phases_need_rng():
    with pytest.raises(ParameterError, match="needs rng"):
        multisine(fs_hz=FS, period_samples=100, n_periods=1, f_lo_hz=10, f_hi_hz=100, amplitude_a=1.0)


def test_empty_multisine_grid_is_rejected():
    with pytest.raises(ParameterError, match="no DFT line of the odd-odd grid"):
        multisine(
            fs_hz=FS,
            period_samples=100,
            n_periods=1,
            f_lo_hz=20.0,
            f_hi_hz=25.0,
            grid="odd-odd",
            amplitude_a=1.0,
            rng=0,
        )


def test_rng_must_be_a_generator_or_seed():
    with pytest.raises(ParameterError, match="numpy.random.Generator or an int seed"):
        as_generator("seven")
    with pytest.raises(ParameterError, match="numpy.random.Generator or an int seed"):
        as_generator(-1)


def test_stepped_sine_frequencies_must_be_below_nyquist():
    with pytest.raises(ParameterError, match=r"must lie in \(0, fs_hz/2"):
        stepped_sine([10.0, 600.0], fs_hz=FS, settle_s=0.1, amplitude_a=1.0)


def test_impact_width_must_fit_the_interval():
    with pytest.raises(ParameterError, match="at least 2 samples"):
        impact(fs_hz=FS, n_impacts=2, interval_samples=100, width_s=0.001, amplitude_a=1.0)


def test_impact_spread_needs_rng():
    with pytest.raises(ParameterError, match="amplitude_spread > 0 needs rng"):
        impact(fs_hz=FS, n_impacts=2, interval_samples=100, width_s=0.005, amplitude_a=1.0, amplitude_spread=0.1)


def test_excitation_checks_its_fields():
    with pytest.raises(ParameterError, match="kind='noise'"):
        Excitation(kind="noise", values=[0.0, 1.0], fs_hz=FS)
    with pytest.raises(ParameterError, match="not a whole number of periods"):
        Excitation(kind="multisine", values=np.zeros(10), fs_hz=FS, period_samples=4)
    with pytest.raises(ParameterError, match="must be finite"):
        Excitation(kind="random", values=[0.0, np.nan], fs_hz=FS)
    with pytest.raises(ParameterError, match="not a known input quantity"):
        Excitation(kind="random", values=[0.0, 1.0], fs_hz=FS, quantity="voltage")


def test_excitation_values_are_read_only():
    exc = random_noise(fs_hz=FS, n_samples=64, f_hi_hz=100.0, amplitude_a=1.0, rng=0)
    with pytest.raises(ValueError):
        exc.values[0] = 1.0
