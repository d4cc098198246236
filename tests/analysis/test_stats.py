"""Error statistics and the failing-band test: definitions, calibration on honest noise, detection."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import FRF, DataError
from drivefreq.analysis.bands import failing_bands, signature
from drivefreq.analysis.stats import chi2_isf, error_statistics, flagged_ranges, line_errors, usable_lines
from drivefreq.measure.noise import NOISE_DOF
from drivefreq.models.effects import CurrentLoopLag, StructuralMode, TimeDelay


def cnoise(rng, n):
    """Circular complex Gaussian with E|e|² = 1."""
    return (rng.normal(size=n) + 1j * rng.normal(size=n)) / np.sqrt(2)


def test_line_errors_follow_their_definitions():
    f = np.array([1.0, 2.0, 3.0])
    h = np.array([1.0 + 0j, 2j, -1.0])
    std = np.array([0.1, 0.2, 0.25])  # relative 0.1, 0.1, 0.25: all used (limit 0.25)
    hm = np.array([1.1 + 0j, 2j * np.exp(-1j * np.radians(10)), -1.0])
    ln = line_errors(FRF(f_hz=f, h=h, std=std), hm)
    np.testing.assert_allclose(ln.err_db, [20 * np.log10(1.1), 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ln.err_deg, [0.0, -10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ln.z, (hm - h) / std, rtol=1e-14)


def test_lines_at_the_noise_floor_and_at_0_hz_are_left_out_and_counted():
    f = np.array([0.0, 1.0, 2.0, 3.0])
    frf = FRF(f_hz=f, h=[1.0, 1.0, 0.1, 1.0], std=[0.1, 0.1, 0.2, 0.1])
    mask, _ = usable_lines(frf)
    assert mask.tolist() == [False, True, False, True]
    assert line_errors(frf, np.ones(4)).n_excluded == 2
    # the limit of the log-linearization: σ/|ĥ| = 0.25 is used, just above it is not
    frf = FRF(f_hz=f[1:], h=[1.0, 1.0, 1.0], std=[0.25, 0.2501, 0.01])
    assert usable_lines(frf)[0].tolist() == [True, False, True]
    # zero coherence gives an infinite uncertainty: left out as well
    frf = FRF(f_hz=f[1:], h=[1.0, 1.0, 1.0], coherence=[0.9, 0.0, 0.9], n_averages=10)
    assert usable_lines(frf)[0].tolist() == [True, False, True]


def test_fit_pct_is_one_minus_relative_rms_error():
    f = np.arange(1.0, 5.0)
    h = np.array([1, 2, 3, 4], complex)
    frf = FRF(f_hz=f, h=h, std=0.01 * np.ones(4))
    hm = h * 1.1
    st_ = error_statistics([line_errors(frf, hm)], [hm], [frf], n_params=0)
    assert st_.fit_pct == pytest.approx(90.0, rel=1e-12)
    assert st_.rms_db == pytest.approx(20 * np.log10(1.1), rel=1e-12)


def test_chi2_per_line_divides_by_lines_minus_half_the_parameters():
    f = np.arange(1.0, 11.0)
    frf = FRF(f_hz=f, h=np.ones(10), std=np.full(10, 0.2))
    hm = np.ones(10) + 0.2  # |z| = 1 at every line: Σ|z|² = 10
    st_ = error_statistics([line_errors(frf, hm)], [hm], [frf], n_params=4)
    assert st_.chi2 == pytest.approx(20.0) and st_.dof == 16
    assert st_.chi2_per_line == pytest.approx(10 / (10 - 4 / 2))


def test_frf_without_any_uncertainty_or_with_a_zero_std_is_rejected():
    f = np.arange(1.0, 4.0)
    with pytest.raises(
        DataError,
        match=r"no uncertainty \(neither std nor coherence with n_averages\), and the FRF "
        r"has 3 lines; estimating its noise from the FRF itself needs at least 11",
    ):
        usable_lines(FRF(f_hz=f, h=np.ones(3)))
    with pytest.raises(DataError, match=r"line 1 \(f_hz=2\): std=0"):
        usable_lines(FRF(f_hz=f, h=np.ones(3), std=[0.1, 0.0, 0.1]))
    with pytest.raises(DataError, match=r"no line has its signal clearly above the noise \(std <= 0.25·\|h\|\)"):
        usable_lines(FRF(f_hz=f, h=np.ones(3), std=[2.0, 2.0, 2.0]))


def test_too_few_lines_for_the_parameters_is_rejected():
    frf = FRF(f_hz=[1.0, 2.0], h=[1.0, 1.0], std=[0.1, 0.1])
    ln = line_errors(frf, np.ones(2))
    with pytest.raises(DataError, match=r"2 usable lines cannot constrain 4 parameters"):
        error_statistics([ln], [np.ones(2)], [frf], n_params=4)


def test_chi2_quantile_matches_the_exponential_closed_form_for_two_dof():
    # χ² with 2 dof is exponential with mean 2: P(X > x) = exp(-x/2)
    for q in (0.1, 1e-3, 1e-7):
        assert chi2_isf(q, 2) == pytest.approx(-2 * np.log(q), rel=1e-10)


def test_honest_noise_rarely_makes_a_failing_band():
    # family-wise alpha = 1 % per FRF: among 300 noise-only FRFs expect about 3 or fewer
    rng = np.random.default_rng(11)
    false = sum(bool(flagged_ranges(cnoise(rng, 400))) for _ in range(300))
    assert false <= 8


def test_a_local_miss_makes_one_band_around_it():
    rng = np.random.default_rng(3)
    z = cnoise(rng, 400)
    z[200:212] += 3.0  # 3 sigma over 12 lines
    ranges = flagged_ranges(z)
    assert len(ranges) == 1
    lo, hi = ranges[0]
    assert 195 <= lo <= 201 and 210 <= hi <= 216


def test_one_bad_line_does_not_make_a_wide_band():
    rng = np.random.default_rng(4)
    z = cnoise(rng, 400)
    z[100] = 12.0
    assert flagged_ranges(z) == [(100, 100)]


@settings(max_examples=50, deadline=None)
@given(st.floats(0.1, 10.0), st.floats(-np.pi, np.pi))
def test_errors_do_not_depend_on_the_unit_of_the_response(scale, angle):
    # multiplying data, model and std by one complex number changes no normalized error
    rng = np.random.default_rng(0)
    f = np.arange(1.0, 21.0)
    h = 1 + 0.3 * cnoise(rng, 20)
    hm = h + 0.05 * cnoise(rng, 20)
    std = np.full(20, 0.05)
    c = scale * np.exp(1j * angle)
    a = line_errors(FRF(f_hz=f, h=h, std=std), hm)
    b = line_errors(FRF(f_hz=f, h=c * h, std=scale * std), c * hm)
    np.testing.assert_allclose(np.abs(b.z), np.abs(a.z), rtol=1e-9)
    np.testing.assert_allclose(b.err_db, a.err_db, atol=1e-9)


def _extra(effect, f):
    g = effect.factor(f)
    return 20 * np.log10(np.abs(g)), np.degrees(np.unwrap(np.angle(g)))


def test_signatures_name_the_shape_of_each_effect():
    f = np.linspace(1, 50, 200)
    db, deg = _extra(StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1), f)
    sig = signature(f, db, deg, f_top_hz=50)
    assert sig.startswith("extra anti-resonance/resonance pair near")
    # the quoted frequency is the residual's peak: within 5 % of the mode (the pair's zero pulls it up)
    assert float(sig.split("near ")[1].split()[0]) == pytest.approx(14.0, rel=0.05)
    db, deg = _extra(TimeDelay(delay_s=2e-3), f)
    sig = signature(f, db, deg, f_top_hz=50)
    assert sig.startswith("phase lag growing linearly with frequency (about 2 ms")
    db, deg = _extra(CurrentLoopLag(fc_hz=40.0), f)
    assert signature(f, db, deg, f_top_hz=50).startswith("extra roll-off above")
    assert signature(f, np.full(200, 3.0), np.zeros(200), f_top_hz=50).startswith("gain 3 dB higher")
    assert signature(f, np.zeros(200), np.full(200, -8.0), f_top_hz=80).startswith("phase 8° behind")


def test_failing_bands_of_frfs_at_several_levels_say_the_gain_changes_with_level():
    rng = np.random.default_rng(5)
    f = np.linspace(1, 20, 100)
    lines = []
    for amp, gain_db in ((5.0, 3.0), (20.0, 0.0), (60.0, -3.0)):
        h = np.ones(100) * 10 ** (gain_db / 20)
        std = np.full(100, 0.02)
        frf = FRF(f_hz=f, h=h + 0.02 * cnoise(rng, 100), std=std, metadata={"amplitude_pct": amp})
        lines.append(line_errors(frf, np.ones(100), index=len(lines)))
    bands = failing_bands(lines)
    assert len(bands) == 1
    assert bands[0].signature.startswith("gain changes with excitation level")
    assert bands[0].amplitudes_pct == (5.0, 60.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 300), st.integers(0, 2**31 - 1), st.floats(0.0, 6.0))
def test_flagged_ranges_are_sorted_disjoint_and_end_on_real_misses(n, seed, bump):
    rng = np.random.default_rng(seed)
    z = cnoise(rng, n)
    z[n // 3 : n // 3 + max(1, n // 10)] += bump
    ranges = flagged_ranges(z)
    for (_a0, a1), (b0, _b1) in zip(ranges, ranges[1:]):
        assert a1 < b0 - 1
    for lo, hi in ranges:
        assert 0 <= lo <= hi < n
        assert abs(z[lo]) >= 1 and abs(z[hi]) >= 1


def test_level_signature_locates_a_moving_resonance_beside_a_low_frequency_gain_change():
    # data over model at 20 % against 5 %: +7 dB at low frequency (friction's equivalent damping falls)
    # and a torsional peak moving from 9.6 to 10.5 Hz; the band spans both
    from drivefreq.analysis.bands import _level_signature
    from drivefreq.analysis.stats import LineErrors

    f = np.logspace(np.log10(0.5), np.log10(50.0), 300)

    def peak_db(fn, zeta=0.1):
        r = f / fn
        return -20 * np.log10(np.abs(1 - r**2 + 2j * zeta * r))

    extra_20 = 7.0 / (1 + (f / 2.0) ** 2) + peak_db(10.5) - peak_db(9.6)
    lines = [
        LineErrors(
            index=k,
            output="motor-velocity",
            input="current",
            amplitude_pct=a,
            f_hz=f,
            err_db=-extra,
            err_deg=np.zeros_like(f),
            z=np.zeros(f.size, complex),
            n_excluded=0,
        )
        for k, (a, extra) in enumerate(((5.0, np.zeros_like(f)), (20.0, extra_20)))
    ]
    sig = _level_signature(lines, 0.5, 50.0)
    assert sig.startswith("resonance moves with excitation level near ")
    f_named = float(sig.split("near ", 1)[1].split(" Hz", 1)[0])
    assert 9.0 <= f_named <= 11.0, sig
    # 7/(1 + (0.5/2)²) = 6.6 dB at the lowest line
    assert "gain changes with excitation level (+6.6 dB at 20 % against 5 % near 0.5 Hz)" in sig


def test_bands_on_an_estimated_noise_keep_their_false_alarm_rate_with_the_f_thresholds():
    # σ̂² the mean of 21 other lines' exponential residuals (the estimator's pool): |z|² is then F-distributed,
    # and χ² thresholds (no tolerance) flag honest data in ~11 % of FRFs against α = 1 %; the F thresholds of
    # noise_dof hold it (measured 0.2 %). 1000 FRFs: the rates are known to ±0.3 % and ±1 %.
    rng = np.random.default_rng(0)
    n, trials = 200, 1000
    with_f = with_chi2 = 0
    for _ in range(trials):
        e = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)
        s2 = np.convolve(rng.exponential(1.0, n + 20), np.ones(21) / 21, mode="valid")
        z = e / np.sqrt(s2)
        with_f += bool(flagged_ranges(z, noise_dof=NOISE_DOF, noise_tolerance=0.0))
        with_chi2 += bool(flagged_ranges(z, noise_tolerance=0.0))
    assert with_f / trials <= 0.01
    assert with_chi2 / trials >= 0.05


def test_line_errors_of_an_estimated_noise_carry_its_degrees_of_freedom():
    rng = np.random.default_rng(3)
    f = np.arange(1, 201) * 0.5
    h = 1 / (1 + 1j * f / 30) + 0.01 * (rng.standard_normal(200) + 1j * rng.standard_normal(200))
    le = line_errors(FRF(f_hz=f, h=h), h)
    assert le.noise_source == "estimated" and le.noise_dof == NOISE_DOF
    known = line_errors(FRF(f_hz=f, h=h, std=np.full(200, 0.01)), h)
    assert known.noise_dof == np.inf


def test_a_std_from_eight_periods_counts_with_its_fourteen_degrees_of_freedom():
    # σ̂² at each line from 8 complex periods (2·7 dof), independent across lines: with χ² thresholds (no
    # tolerance) honest data make a band in 30 % of FRFs (measured); the F thresholds hold α (0.2 %; conservative for w > 1)
    rng = np.random.default_rng(1)
    n, trials, periods = 200, 500, 8
    with_f = with_chi2 = 0
    for _ in range(trials):
        x = (rng.standard_normal((periods, n)) + 1j * rng.standard_normal((periods, n))) / np.sqrt(2)
        mean = x.mean(0)  # σ² of the mean = 1/periods
        s2 = np.sum(np.abs(x - mean) ** 2, axis=0) / (periods * (periods - 1))
        z = mean / np.sqrt(s2)
        with_f += bool(flagged_ranges(z, noise_dof=2 * (periods - 1), noise_tolerance=0.0))
        with_chi2 += bool(flagged_ranges(z, noise_tolerance=0.0))
    assert with_f / trials <= 0.02
    assert with_chi2 / trials >= 0.1
    f = np.arange(1, 41) * 1.0
    frf = FRF(f_hz=f, h=np.ones(40) + 0j, std=np.full(40, 0.01), n_averages=periods)
    assert line_errors(frf, frf.h).noise_dof == 14


def test_the_campaigns_eight_period_files_of_a_linear_drive_are_within_noise():
    # tests/data/none-eight-periods: campaign case c0198 (its own simulator and writer; see tests/data/README.md)
    from pathlib import Path

    from drivefreq import read_frf
    from drivefreq.jobs import compare

    folder = Path(__file__).parents[1] / "data" / "none-eight-periods"
    c = compare([read_frf(p) for p in sorted(folder.glob("*.csv"))], "two-inertia", fixed={"torque_constant": 0.10113})
    assert c.fit.statistics.noise_source == "std"
    assert c.fit.statistics.within_noise and c.fit.effects == () and c.ladder.ambiguities == ()
