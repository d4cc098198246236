"""The noise of an FRF estimated from the FRF itself (issue 13, symptom 6): against known noise."""

import math

import numpy as np
import pytest

import drivefreq as df
from drivefreq import FRF, DataError, ParameterError
from drivefreq.measure import Rig, Tachometer, estimate_noise, run_test

F = np.arange(1, 401) * 0.5


def _noise(rng, n):
    """Circular complex Gaussian noise with E|e|² = 1."""
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2)


def _inverse_ratio(h, sigma, *, records=40, seed=0, **options):
    """E[σ²/σ̂²] per line over *records* records of ``h`` plus noise of std *sigma* (what χ² rests on)."""
    rng = np.random.default_rng(seed)
    out = [
        sigma**2 / estimate_noise(FRF(f_hz=F, h=h + sigma * _noise(rng, F.size)), **options) ** 2
        for _ in range(records)
    ]
    return np.array(out)


def _resonance(zeta, f_n=50.1):
    return 1.0 / (1.0 - (F / f_n) ** 2 + 2j * zeta * F / f_n)


SMOOTH = {
    "first-order lag": 1.0 / (1.0 + 1j * F / 40.0),
    "base axis": df.get_axis("base").model.frequency_response(F, output="motor-velocity").h,
}


@pytest.mark.parametrize("name", list(SMOOTH))
def test_known_noise_on_a_smooth_frf_is_recovered(name):
    h = SMOOTH[name]
    sigma = 0.01 * np.median(np.abs(h))
    inv = _inverse_ratio(h, sigma)
    # 40 records × 400 lines: the pooled mean has a spread of ~1 %; 0.97–1.08 allows the estimate's own
    # residual bias (neighbouring lines share data, so the pool's ratios are correlated; measured 1.02–1.06)
    assert 0.97 < inv.mean() < 1.08
    # per line (40 records): the spread of one record's estimate is ~25 %, of the mean over 40 ~4 %
    per_line = inv.mean(axis=0)
    assert np.all((per_line > 0.8) & (per_line < 1.5))
    # the estimate itself, one record: its median within 12 % of σ
    rng = np.random.default_rng(7)
    est = estimate_noise(FRF(f_hz=F, h=h + sigma * _noise(rng, F.size)))
    assert abs(np.median(est) / sigma - 1) < 0.12


@pytest.mark.parametrize("zeta", [0.05, 0.01, 0.001])
def test_known_noise_on_a_lightly_damped_resonance_is_recovered(zeta):
    h = _resonance(zeta)  # peak |h| = 1/(2ζ): 10 … 500 times the noise at 1 %
    inv = _inverse_ratio(h, 0.01)
    assert 0.97 < inv.mean() < 1.08
    per_line = inv.mean(axis=0)
    near = np.abs(F - 50.1) < 10  # the resonance and the lines around it
    assert np.all(per_line[near] > 0.6) and np.all(per_line[near] < 1.6)
    assert np.all(per_line[5:] > 0.6) and np.all(per_line[5:] < 1.6)


def test_a_local_polynomial_alone_could_not_follow_a_sharp_resonance():
    # why the local model has a denominator: the quadratic's residuals near the peak are tens of σ
    rng = np.random.default_rng(3)
    data = FRF(f_hz=F, h=_resonance(0.005) + 0.01 * _noise(rng, F.size))
    poly = estimate_noise(data, degrees=(2, 0))
    rational = estimate_noise(data)
    near = np.abs(F - 50.1) < 3
    assert np.max(poly[near]) > 5 * 0.01
    assert np.max(rational[near]) < 2 * 0.01


def test_on_welch_estimates_of_the_rig_the_estimate_follows_the_actual_error():
    # the actual error against the truth smoothed as the chain says (the expectation of a Hann H1), pooled over
    # 6 records; the chain's window gives the correlation of neighbouring lines
    axis = df.get_axis("base")
    rig = Rig(plant=axis.model, sensors=(Tachometer(noise_rad_s=0.5),))
    err, est, est_plain = [], [], []
    for seed in range(6):
        frf = run_test(
            rig, current_limit_a=10.0, seed=seed, nperseg=2048, fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0
        ).frf.between(3.0, 100.0)
        st = frf.chain.stencil()
        pts = frf.f_hz[:, None] + np.asarray(st.offsets_hz)
        truth = np.column_stack([rig.response(col, sensor="tach").h * frf.chain.hold_factor(col) for col in pts.T])
        err.append(np.abs(frf.h - truth @ np.asarray(st.weights)) ** 2)
        est.append(estimate_noise(frf) ** 2)
        est_plain.append(estimate_noise(frf.replace(chain=None)) ** 2)
    err, est, est_plain = map(np.array, (err, est, est_plain))
    # above the first 10 lines: 6 records × ~185 lines, a spread of the pooled ratio of ~3 %; 10 % allows the
    # estimator's bias; and by band of 20 Hz (~40 lines × 6: spread ~7 %) within 30 %
    far = slice(10, None)
    for e in (est, est_plain):
        assert abs(math.sqrt(err[:, far].mean() / e[:, far].mean()) - 1) < 0.1
    f = frf.f_hz
    for lo in range(20, 100, 20):
        sel = (f >= lo) & (f < lo + 20)
        assert abs(math.sqrt(err[:, sel].mean() / est[:, sel].mean()) - 1) < 0.3
    # at the cut end, where the noise falls tenfold over 15 lines, the estimate errs on the safe side
    near = slice(0, 10)
    assert 0.4 < math.sqrt(err[:, near].mean() / est[:, near].mean()) < 1.0


def test_the_correlation_of_neighbouring_welch_lines_is_the_windows_squared():
    # the module's derivation: the H1 errors of two lines m apart correlate as ρ_w(m)² (Hann: 4/9, 1/36)
    from drivefreq.measure.noise import _correlation

    frf = FRF(f_hz=[1.0, 2.0], h=[1, 1], metadata={"estimator": "H1", "window": "hann", "nperseg": "8", "fs_hz": "8"})
    np.testing.assert_allclose(_correlation(frf, np.array([0, 1, -1, 2, 3])), [1, 4 / 9, 4 / 9, 1 / 36, 0])
    assert np.array_equal(_correlation(frf.replace(chain=None), np.array([0, 1, 2])), [1, 0, 0])
    # measured: the errors of a Welch H1 (Hann, no overlap) of a filtered white noise
    signal = pytest.importorskip("scipy.signal")
    rng = np.random.default_rng(0)
    errs = []
    for _ in range(20):
        u = rng.standard_normal(64 * 256)
        y = signal.lfilter([0.2, 0.1], [1, -0.5], u) + 0.5 * rng.standard_normal(u.size)
        est = df.welch_frf(u, y, fs_hz=1.0, nperseg=256, noverlap=0)
        errs.append(est.h - signal.freqz([0.2, 0.1], [1, -0.5], worN=est.f_hz, fs=1.0)[1])
    e = np.array(errs)[:, 5:-5]
    rho1 = np.mean(e[:, 1:] * np.conj(e[:, :-1])).real / np.mean(np.abs(e) ** 2)
    assert rho1 == pytest.approx(4 / 9, abs=0.05)  # 20 × 118 pairs: spread ~0.02


def test_what_cannot_be_estimated_is_an_error():
    with pytest.raises(ParameterError, match=r"estimate_noise needs an FRF, got list"):
        estimate_noise([1, 2, 3])
    with pytest.raises(
        DataError,
        match=r"the FRF has 10 lines; estimating its noise from the FRF itself needs at "
        r"least 11 \(a local model over 8 of them at every line\)",
    ):
        estimate_noise(FRF(f_hz=F[:10], h=np.ones(10)))
    with pytest.raises(DataError, match=r"the FRF is exactly smooth \(its local model fits every window\)"):
        estimate_noise(FRF(f_hz=F, h=1.0 + 0.01 * F))
    with pytest.raises(ParameterError, match=r"degrees=\(2,\) must be a pair \(numerator, denominator\)"):
        estimate_noise(FRF(f_hz=F, h=np.ones(F.size)), degrees=(2,))
    with pytest.raises(ParameterError, match=r"half_width=2 must be an integer >= 3"):
        estimate_noise(FRF(f_hz=F, h=np.ones(F.size)), half_width=2)


def test_a_resonance_narrower_than_two_lines_adds_the_leakage_term():
    # an outside simulator's drive (lsim of the continuous equations, Welch H1 written there) with a torsional
    # resonance about 1.6 lines wide: the H1 error there is the segments' leakage, ~60 times the floor over five
    # lines, which a pool of 21 lines cannot follow (E[σ²/σ̂²] 7.2 at the peak without the leakage term)
    from drivefreq import MeasurementChain
    from tests.analysis.outside_sim import BASE, Drive, frf_of, simulate_linear

    d = Drive(**{**BASE, "c": 0.00126, "Bm": 0.004})
    chain = MeasurementChain(fs_hz=250.0, estimator="H1", window="hann", nperseg=2048)
    h, bare, stated = [], [], []
    for seed in range(12):
        u, y = simulate_linear(
            d, output="load-acceleration", fs_hz=250.0, duration_s=200.0, f_max_hz=30.0, noise_rel=0.02, seed=seed
        )
        frf = frf_of(u, y, fs_hz=250.0, nperseg=2048, f_lo_hz=2.0, f_hi_hz=25.0, output="load-acceleration")
        h.append(frf.h)
        plain = FRF(f_hz=frf.f_hz, h=frf.h, input="current", output="load-acceleration")
        bare.append(estimate_noise(plain))
        stated.append(estimate_noise(plain.replace(chain=chain, n_averages=frf.n_averages)))
    h = np.array(h)
    var = np.mean(np.abs(h - h.mean(0)) ** 2, axis=0) * 12 / 11  # the actual error's variance, line by line
    peak = int(np.argmax(np.abs(h.mean(0))))
    near = slice(peak - 6, peak + 7)
    # E[σ²/σ̂²] (what χ² per line rests on); 12 records give the variance to ±40 % a line, ±12 % over 13 lines.
    # Without the chain the law's coefficient is fitted: measured 2.5 at the peak's ±6 lines (the deleted
    # residual itself sees 0.6 of the error there) and 1.00 over the band; with the Hann H1 and n_averages
    # stated, the law's own coefficient: 1.3 and 1.05
    ratio = var * np.mean(1.0 / np.array(bare) ** 2, axis=0)
    assert np.mean(ratio[near]) < 3.5 and 0.8 < np.mean(ratio) < 1.2
    ratio = var * np.mean(1.0 / np.array(stated) ** 2, axis=0)
    assert np.mean(ratio[near]) < 1.8 and 0.85 < np.mean(ratio) < 1.25
