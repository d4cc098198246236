"""FRF estimation: Welch H1/H2/Hv, uncertainty and its honesty, periodic and stepped-sine estimators."""

import numpy as np
import pytest

import drivefreq as df
from drivefreq import DataError, ParameterError
from drivefreq.measure import (
    Rig,
    Tachometer,
    equivalent_averages,
    make_window,
    multisine,
    periodic_frf,
    random_noise,
    stepped_sine,
    stepped_sine_frf,
    welch_frf,
)
from drivefreq.measure.estimate import _leakage_kernel

signal = pytest.importorskip("scipy.signal")

FS = 2000.0
BASE = df.get_axis("base").model


def _filtered(n=1 << 15, seed=0, noise=0.1):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    y = signal.lfilter([0.2, 0.1], [1.0, -0.7], u) + noise * rng.standard_normal(n)
    return u, y


@pytest.mark.parametrize("detrend,sp", [("mean", "constant"), ("linear", "linear"), ("none", False)])
@pytest.mark.parametrize("window", ["hann", "hamming", "blackman", "boxcar"])
def test_welch_h1_and_coherence_equal_scipy(detrend, sp, window):
    u, y = _filtered()
    y = y + 1e-4 * np.arange(y.size)  # a drift, for the detrend modes
    frf = welch_frf(u, y, fs_hz=FS, nperseg=1024, noverlap=300, window=window, detrend=detrend)
    kw = dict(fs=FS, nperseg=1024, noverlap=300, window=window, detrend=sp)
    f, pxy = signal.csd(u, y, **kw)
    _, pxx = signal.welch(u, **kw)
    _, pyy = signal.welch(y, **kw)
    k = np.searchsorted(f, frf.f_hz)
    np.testing.assert_allclose(frf.h, (pxy / pxx)[k], rtol=1e-10)  # same arithmetic up to rounding
    np.testing.assert_allclose(frf.coherence, (np.abs(pxy) ** 2 / (pxx * pyy))[k], atol=1e-10)


def test_welch_of_a_pure_gain_is_exact():
    u = np.random.default_rng(1).standard_normal(4096)
    frf = welch_frf(u, -3.0 * u, fs_hz=FS, nperseg=256)
    np.testing.assert_allclose(frf.h, -3.0, rtol=1e-12)
    np.testing.assert_allclose(frf.coherence, 1.0, rtol=1e-12)
    assert frf.f_hz[0] == pytest.approx(FS / 256)  # DC dropped with a detrend


def test_h1_h2_hv_agree_without_noise_and_bracket_it_with_input_noise():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(1 << 15)
    y = 2.0 * u
    est = {e: welch_frf(u, y, fs_hz=FS, nperseg=512, estimator=e) for e in ("H1", "H2", "Hv")}
    for e in ("H2", "Hv"):
        np.testing.assert_allclose(est[e].h, est["H1"].h, rtol=1e-9)
    # noise on the measured input, equal to the output noise in relative terms
    un = u + 0.5 * rng.standard_normal(u.size)
    yn = y + 1.0 * rng.standard_normal(u.size)
    h = {e: np.median(welch_frf(un, yn, fs_hz=FS, nperseg=512, estimator=e).h.real) for e in ("H1", "H2", "Hv")}
    # Suu = 1 + 0.25, Syy = 4 + 1, Suy = 2 (closed forms; 64 averages: about 2 % scatter)
    assert h["H1"] == pytest.approx(2.0 / 1.25, rel=0.03)  # biased low by input noise
    assert h["H2"] == pytest.approx(5.0 / 2.0, rel=0.03)  # biased high by output noise
    assert h["Hv"] == pytest.approx((3.75 + np.sqrt(3.75**2 + 16.0)) / 4.0, rel=0.03)
    assert h["H1"] < 2.0 < h["H2"]


def test_equivalent_averages_closed_forms():
    # boxcar without overlap: independent segments; Hann at 50 %: ρ = 1/6 (periodic window)
    assert equivalent_averages(make_window("boxcar", 64), 10, 64) == pytest.approx(10.0)
    k = 20
    assert equivalent_averages(make_window("hann", 64), k, 32) == pytest.approx(k / (1 + 2 * (1 - 1 / k) / 36))


def test_hann_leakage_kernel_is_one_sixth_two_thirds_one_sixth():
    kernel, c = _leakage_kernel("hann")
    np.testing.assert_allclose(kernel, [1 / 6, 2 / 3, 1 / 6], rtol=1e-12)
    assert c == pytest.approx(35 / 108, rel=1e-12)  # derived by hand in the docstring's terms


def test_windows_match_scipy():
    for name in ("hann", "hamming", "blackman", "boxcar"):
        np.testing.assert_allclose(make_window(name, 100), signal.get_window(name, 100), atol=1e-15)


def _smoothed(frf, truth_of):
    """The truth as the estimate's expectation: smoothed by the chain's stencil (weights renormalized at 0 Hz)."""
    st = frf.chain.stencil()
    pts = frf.f_hz[:, None] + np.asarray(st.offsets_hz)
    w = np.where(pts > 0, np.asarray(st.weights), 0.0)
    pts = np.where(pts > 0, pts, frf.f_hz[:, None] / 2)  # (weight 0 there)
    h = np.column_stack([truth_of(col) for col in pts.T])
    return np.sum(w * h, axis=1) / np.sum(w, axis=1)


def _coverage(plant, seeds, *, level=0.95, nperseg=4096, smoothed=True):
    covered, lines = 0, 0
    for seed in seeds:
        exc = random_noise(
            fs_hz=FS, n_samples=1 << 17, f_hi_hz=200.0, amplitude_pct=20.0, current_limit_a=10.0, rng=seed
        )
        rec = Rig(plant=plant, sensors=(Tachometer(noise_rad_s=1.0),)).run(exc, rng=1000 + seed)
        frf = welch_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, nperseg=nperseg, f_lo_hz=1.0, f_hi_hz=50.0)

        def truth_of(f):
            return plant.frequency_response(f, output="motor-velocity").h

        truth = _smoothed(frf, truth_of) if smoothed else truth_of(frf.f_hz)
        sel = frf.coherence > 0.9
        covered += int(frf.covers(truth, level=level)[sel].sum())
        lines += int(sel.sum())
    return covered / lines, lines


@pytest.mark.parametrize("plant", [BASE, df.models.four_dof_for_axis("base")], ids=["base", "four-dof"])
@pytest.mark.parametrize("nperseg", [2048, 4096])
def test_estimate_lies_in_its_own_95_percent_band_around_the_smoothed_truth(plant, nperseg):
    """Issue 3: at >= 90 % of the lines with coherence > 0.9 (four records pooled); issue 13: std is the random
    error, and the estimate's expectation is the truth smoothed as the chain's stencil says."""
    cov, lines = _coverage(plant, range(4), nperseg=nperseg)
    assert lines > 150
    assert cov >= 0.90
    # and the band is not inflated: the 50 % region covers about half (binomial sd ≈ 3 %)
    half, _ = _coverage(plant, range(4), level=0.5, nperseg=nperseg)
    assert 0.35 < half < 0.7


def test_short_segments_are_not_honest_against_the_unsmoothed_truth():
    # the window's smoothing bias near the anti-resonance dominates at 2048-sample segments: it is the chain's
    # (FRF.chain.stencil), not noise, and std does not contain it
    cov, _ = _coverage(BASE, range(4), nperseg=2048, smoothed=False)
    assert cov < 0.88


def test_the_stencil_of_a_welch_estimate_and_the_leakage_of_h2_come_from_the_window():
    u, y = _filtered()
    h1 = welch_frf(u, y, fs_hz=FS, nperseg=1024)
    assert h1.chain.stencil() == df.EstimatorStencil.hann_h1(FS / 1024)
    assert (h1.chain.fs_hz, h1.chain.estimator, h1.chain.window, h1.chain.nperseg) == (FS, "H1", "hann", 1024)
    # H2 cannot be described by a stencil: its std carries the estimated bias instead (>= the random error)
    h2 = welch_frf(u, y, fs_hz=FS, nperseg=1024, estimator="H2")
    n_d = float(h2.metadata["n_equivalent"])  # (6 digits)
    random = np.abs(h2.h) * np.sqrt((1 - h2.coherence) / (h2.coherence * n_d))
    assert h2.chain.stencil() is None and np.all(h2.std >= random * (1 - 1e-5)) and np.any(h2.std > random * 1.01)
    # the boxcar has no smoothing
    assert welch_frf(u, y, fs_hz=FS, nperseg=1024, window="boxcar").chain.stencil() is None


def test_hamming_and_blackman_kernels_are_their_taps_squared():
    for name, taps in (("hamming", [-0.23, 0.54, -0.23]), ("blackman", [0.04, -0.25, 0.42, -0.25, 0.04])):
        kernel, _ = _leakage_kernel(name)
        np.testing.assert_allclose(kernel, np.square(taps) / np.sum(np.square(taps)), rtol=1e-12)
        # the same kernel from the window's DFT (the derivation in _leakage_kernel's docstring)
        a = np.fft.fft(make_window(name, 64)) / 64
        idx = np.arange(-(len(taps) // 2), len(taps) // 2 + 1)
        np.testing.assert_allclose(a[idx % 64].real, taps, atol=1e-12)


def test_periodic_estimate_is_exact_without_noise_and_measures_the_noise():
    exc = multisine(fs_hz=FS, period_samples=1000, n_periods=8, f_lo_hz=2.0, f_hi_hz=300.0, amplitude_a=1.0, rng=4)
    u = exc.values
    h_true = signal.freqz([0.2, 0.1], [1.0, -0.7], worN=exc.excited_f_hz, fs=FS)[1]
    y = signal.lfilter([0.2, 0.1], [1.0, -0.7], np.tile(u[:1000], 9))[1000:]  # steady state
    res = periodic_frf(u, y, fs_hz=FS, period_samples=1000, excited_lines=exc.excited_lines)
    np.testing.assert_allclose(res.frf.h, h_true, rtol=1e-10)
    sigma = 0.05
    yn = y + sigma * np.random.default_rng(0).standard_normal(y.size)
    res = periodic_frf(u, yn, fs_hz=FS, period_samples=1000, excited_lines=exc.excited_lines)
    # amplitude spectra 2|DFT|/P of white noise: σ_Y = 2σ/√P per period; the mean of R periods: /√R
    np.testing.assert_allclose(np.sqrt(np.mean(res.output_noise**2)), 2 * sigma / np.sqrt(1000 * 8), rtol=0.05)
    assert res.frf.n_averages == 8
    assert np.mean(res.frf.covers(h_true)) > 0.9


def test_periodic_estimator_detects_lines_itself():
    exc = multisine(
        fs_hz=FS, period_samples=500, n_periods=4, f_lo_hz=10.0, f_hi_hz=200.0, grid="odd", amplitude_a=1.0, rng=1
    )
    res = periodic_frf(exc.values, 2 * exc.values, fs_hz=FS, period_samples=500)
    np.testing.assert_array_equal(res.frf.f_hz, exc.excited_f_hz)
    np.testing.assert_allclose(res.frf.h, 2.0, rtol=1e-12)


class _CubicPlant:
    """A static odd nonlinearity y = x + 0.3 x³ (a TimeDomainPlant), for distortion detection."""

    outputs = ("motor-velocity",)

    def simulate(self, current_a, *, fs_hz):
        x = np.asarray(current_a)
        return {"motor-velocity": x + 0.3 * x**3}


def test_odd_odd_multisine_reveals_odd_distortion_and_not_even():
    exc = multisine(
        fs_hz=FS, period_samples=2000, n_periods=4, f_lo_hz=1.0, f_hi_hz=100.0, grid="odd-odd", amplitude_a=1.0, rng=2
    )
    rig = Rig(plant=_CubicPlant(), sensors=(Tachometer(noise_rad_s=1e-3),))
    rec = rig.run(exc, rng=0)
    res = periodic_frf(
        rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, period_samples=2000, excited_lines=exc.excited_lines
    )
    lv = res.levels_db()
    assert lv["odd"] > lv["noise"] + 30  # cubic distortion lands on odd lines (3, 7, ...)
    assert lv["even"] < lv["noise"] + 6  # even lines: noise only
    linear = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=1e-3),)).run(exc, rng=0)
    lin = periodic_frf(
        linear.channel("i_cmd"),
        linear.channel("tach"),
        fs_hz=FS,
        period_samples=2000,
        drop_periods=1,
        excited_lines=exc.excited_lines,
    ).levels_db()
    assert lin["odd"] < lin["noise"] + 6


def test_stepped_sine_estimate_matches_the_model():
    exc = stepped_sine([2.0, 9.6, 30.0], fs_hz=FS, settle_s=0.5, measure_cycles=5, amplitude_a=1.0)
    rec = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.01),)).run(exc, rng=1)
    frf = stepped_sine_frf(rec.channel("i_cmd"), rec.channel("tach"), exc, fs_hz=FS)
    model = BASE.frequency_response(frf.f_hz, output="motor-velocity").h
    np.testing.assert_allclose(frf.h, model, rtol=2e-3)  # settled to e^-10; hold factor < 1e-4
    assert np.all(frf.std < 0.01 * np.abs(model))


# ------------------------------------------------------------------- errors
def test_nperseg_larger_than_the_record_is_rejected():
    with pytest.raises(ParameterError, match="does not pad"):
        welch_frf(np.ones(100), np.ones(100), fs_hz=FS, nperseg=128)


def test_noverlap_out_of_range_is_rejected():
    with pytest.raises(ParameterError, match="noverlap=64 must be an integer"):
        welch_frf(np.ones(100), np.ones(100), fs_hz=FS, nperseg=64, noverlap=64)


def test_missing_samples_are_rejected_not_filled():
    u = np.ones(100)
    u[7] = np.nan
    with pytest.raises(DataError, match="does not fill gaps"):
        welch_frf(u, np.ones(100), fs_hz=FS, nperseg=32)


@pytest.mark.parametrize("detrend", ["none", "mean", "linear"])
@pytest.mark.parametrize("where", [0, 37, 74])  # in the first segment, in the middle, in the unused tail
def test_welch_finds_a_bad_sample_wherever_it_is(detrend, where):
    rng = np.random.default_rng(0)
    u, y = rng.standard_normal(76), rng.standard_normal(76)  # nperseg 16, step 8: samples 72..75 unused
    y[where] = np.inf
    with pytest.raises(DataError, match=f"y has 1 missing or non-finite samples \\(first at sample {where}\\)"):
        welch_frf(u, y, fs_hz=FS, nperseg=16, detrend=detrend)


def test_unequal_records_are_rejected():
    with pytest.raises(ParameterError, match="equally long"):
        welch_frf(np.ones(100), np.ones(99), fs_hz=FS, nperseg=32)
    with pytest.raises(ParameterError, match="must be 1-D"):
        welch_frf(np.ones((2, 50)), np.ones((2, 50)), fs_hz=FS, nperseg=32)


def test_input_without_power_is_rejected():
    u = np.zeros(256)
    with pytest.raises(DataError, match="no power"):
        welch_frf(u, u, fs_hz=FS, nperseg=64)


def test_zero_cross_spectrum_is_rejected_for_h2():
    u = np.random.default_rng(0).standard_normal(256)
    with pytest.raises(DataError, match="H2 is undefined"):
        welch_frf(u, np.zeros(256), fs_hz=FS, nperseg=64, estimator="H2")


def test_empty_band_is_rejected():
    with pytest.raises(ParameterError, match="no line of the"):
        welch_frf(np.ones(256), np.ones(256), fs_hz=FS, nperseg=64, f_lo_hz=10.0, f_hi_hz=20.0)


def test_periodic_estimator_needs_whole_periods():
    with pytest.raises(DataError, match="needs whole periods"):
        periodic_frf(np.ones(1001), np.ones(1001), fs_hz=FS, period_samples=100)


def test_periodic_estimator_needs_two_periods_left():
    with pytest.raises(ParameterError, match="leaves 1"):
        periodic_frf(np.ones(300), np.ones(300), fs_hz=FS, period_samples=100, drop_periods=2)
    with pytest.raises(ParameterError, match="drop_periods=-1"):
        periodic_frf(np.ones(300), np.ones(300), fs_hz=FS, period_samples=100, drop_periods=-1)


def test_periodic_estimator_checks_lines_and_threshold():
    u = np.tile(np.sin(2 * np.pi * np.arange(100) / 100 * 3), 3)
    with pytest.raises(ParameterError, match="line numbers in"):
        periodic_frf(u, u, fs_hz=FS, period_samples=100, excited_lines=[0, 3])
    with pytest.raises(DataError, match="no power at line 4"):
        periodic_frf(u, u, fs_hz=FS, period_samples=100, excited_lines=[4])
    with pytest.raises(ParameterError, match="must be < 0 dB"):
        periodic_frf(u, u, fs_hz=FS, period_samples=100, min_input_db=3.0)
    with pytest.raises(DataError, match="no power at any line"):
        periodic_frf(np.zeros(300), u, fs_hz=FS, period_samples=100)


def test_stepped_sine_errors():
    exc = stepped_sine([5.0], fs_hz=FS, settle_s=0.1, amplitude_a=1.0)
    with pytest.raises(ParameterError, match="outside the record"):
        stepped_sine_frf(exc.values[:100], exc.values[:100], exc, fs_hz=FS)
    with pytest.raises(ParameterError, match="at least one SineStep"):
        stepped_sine_frf(exc.values, exc.values, (), fs_hz=FS)
    twice = exc.steps + exc.steps
    with pytest.raises(ParameterError, match="share the frequency"):
        stepped_sine_frf(exc.values, exc.values, twice, fs_hz=FS)
    with pytest.raises(DataError, match="no component"):
        stepped_sine_frf(np.zeros(len(exc)), exc.values, exc, fs_hz=FS)


def test_confidence_radius_uses_the_f_quantile():
    stats = pytest.importorskip("scipy.stats")
    base = dict(f_hz=[1.0, 2.0], h=[1.0 + 0j, 2.0j], std=[0.1, 0.2])
    frf = df.FRF(**base, n_averages=10)
    expected = np.array([0.1, 0.2]) * np.sqrt(stats.f.ppf(0.95, 2, 18) * 10 / 9)
    np.testing.assert_allclose(frf.confidence_radius(level=0.95), expected, rtol=1e-10)
    big = df.FRF(**base)  # no n_averages: the large-sample circular Gaussian region
    np.testing.assert_allclose(big.confidence_radius(level=0.9), np.array([0.1, 0.2]) * np.sqrt(-np.log(0.1)))
    assert np.all(np.isinf(df.FRF(**base, n_averages=1).confidence_radius()))
    assert df.FRF(f_hz=[1.0], h=[1.0]).confidence_radius() is None
    assert frf.covers(frf).all() and not frf.covers(frf.h + 1.0).any()


def test_covers_rejects_what_it_cannot_compare():
    frf = df.FRF(f_hz=[1.0, 2.0], h=[1.0, 2.0], std=[0.1, 0.1])
    with pytest.raises(ParameterError, match="has no uncertainty"):
        df.FRF(f_hz=[1.0], h=[1.0]).covers([1.0])
    with pytest.raises(ParameterError, match="exactly the same lines"):
        frf.covers(df.FRF(f_hz=[1.0, 3.0], h=[1.0, 2.0]))
    with pytest.raises(ParameterError, match=r"reference has shape \(3,\)"):
        frf.covers([1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="level=1.5"):
        frf.confidence_radius(level=1.5)
