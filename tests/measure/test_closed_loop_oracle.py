"""Closed-loop estimates against an independent simulator of a digital velocity loop.

The oracle shares no code with drivefreq: the two-inertia drive's continuous
equations (Good, Sweet & Strobel 1985, eq. 2) written here, sampled with
scipy's first-order (triangle) hold (``scipy.signal.cont2discrete``,
``method="foh"``, the command samples joined by straight lines), a PI
discretized by Tustin's rule and run sample by sample as a drive's firmware
runs it, one sample of computation delay between reading the velocity and
applying the command, and the tachometer's noise fed back. The recorded
velocity is ``scipy.signal.lsim`` of the continuous plant driven by the
delayed command (``lsim`` interpolates linearly: the same hold). The truth is
the oracle's own sampled plant ``G_d(z) = z⁻¹ P_foh(z)`` and its loop
functions ``S = 1/(1 + K_d G_d)``, ``T = 1 - S``.

The numbers (noise, excitation level, record length) are chosen so that the
fed-back noise matters: 0.5 rad/s RMS of tachometer noise against a 0.1 A RMS
excitation at the current command of the base-like axis with a stiff PI
(kp 0.25 A·s/rad, crossover ≈ 13 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from drivefreq import FRF, DataError, ParameterError
from drivefreq.measure import loop_frfs, three_channel_frf, three_channel_periodic_frf, welch_frf

FS = 2000.0
H = 1.0 / FS
#: The base axis of the paper with a load damping > 0 (so that no fitted parameter sits on its bound of 0).
PLANT = {
    "inertia_motor": 0.000985,
    "inertia_load": 0.001,
    "damping_motor": 0.0369,
    "damping_load": 0.004,
    "stiffness": 1.998,
    "shaft_damping": 0.009,
    "torque_constant": 0.985,
}
KP, TI = 0.25, 0.05
NOISE = 0.5  # rad/s RMS, tachometer
AMPLITUDE = 0.1  # A RMS, excitation at the current command
N = 60_000  # 30 s
NPERSEG = 4096
F_MAX = 100.0  # Hz, the band analysed (the excitation reaches 200 Hz)


def plant_matrices(
    p: dict[str, float] = PLANT, lag_hz: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 2 in states (shaft twist θm-θl, ωm, ωl[, motor current]); input the current command.

    Outputs ωm and the motor current: with a current-loop lag ``1/(1 + s/(2π lag_hz))`` its state, else
    the command itself.
    """
    jm, jl, bm, bl = p["inertia_motor"], p["inertia_load"], p["damping_motor"], p["damping_load"]
    k, c, kt = p["stiffness"], p["shaft_damping"], p["torque_constant"]
    a = np.array([[0.0, 1.0, -1.0], [-k / jm, -(bm + c) / jm, c / jm], [k / jl, c / jl, -(bl + c) / jl]])
    if lag_hz is None:
        return a, np.array([[0.0], [kt / jm], [0.0]]), np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    wc = 2 * np.pi * lag_hz
    a = np.block([[a, np.array([[0.0], [kt / jm], [0.0]])], [np.zeros((1, 3)), -wc * np.ones((1, 1))]])
    return a, np.array([[0.0], [0.0], [0.0], [wc]]), np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def oracle(
    r: np.ndarray,
    n: np.ndarray,
    *,
    excite: str = "current",
    kp: float = KP,
    ti: float = TI,
    delay_samples: int = 1,
    lag_hz: float | None = None,
    plant: dict[str, float] = PLANT,
) -> tuple[np.ndarray, np.ndarray]:
    """(current command, measured velocity) of the digital loop, computed sample by sample."""
    return oracle_channels(r, n, excite=excite, kp=kp, ti=ti, delay_samples=delay_samples, lag_hz=lag_hz, plant=plant)[
        :2
    ]


def oracle_channels(
    r: np.ndarray,
    n: np.ndarray,
    *,
    excite: str = "current",
    kp: float = KP,
    ti: float = TI,
    delay_samples: int = 1,
    lag_hz: float | None = None,
    plant: dict[str, float] = PLANT,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(current command, measured velocity, motor current) of the digital loop (module docstring).

    The command reaches the plant *delay_samples* later; with none, each step solves the loop's
    equation for the command, which the hold needs at once.
    """
    a, b, c = plant_matrices(plant, lag_hz)
    ad, bd, cd, dd, _ = sig.cont2discrete((a, b, c[:1], np.zeros((1, 1))), H, method="foh")
    bd, cd, dd = bd[:, 0], cd[0], float(dd[0, 0])
    ki = kp / ti
    gain = kp + ki * H / 2  # Tustin PI: c[k] = kp e[k] + ki h (Σ_{j<k} e[j] + e[k]/2)
    x, integral = np.zeros(a.shape[0]), 0.0
    queue = [0.0] * delay_samples  # commands on their way to the plant
    u = np.empty(r.size)
    for k in range(r.size):
        r_ref, r_cur = (r[k], 0.0) if excite == "reference" else (0.0, r[k])
        if delay_samples:
            applied = queue[0]
            error = r_ref - (cd @ x + dd * applied) - n[k]
            u[k] = gain * error + ki * H * integral + r_cur
            queue = queue[1:] + [u[k]]
        else:
            u[k] = (gain * (r_ref - cd @ x - n[k]) + ki * H * integral + r_cur) / (1.0 + gain * dd)
            applied = u[k]
            error = r_ref - (cd @ x + dd * applied) - n[k]
        integral += error
        x = ad @ x + bd * applied
    delayed = np.r_[np.zeros(delay_samples), u[: r.size - delay_samples]]
    t = np.arange(r.size + 1) * H  # the command ramps from 0 at t = -h
    _, out, _ = sig.lsim(sig.StateSpace(a, b, c, np.zeros((2, 1))), np.r_[0.0, delayed], t)
    current = out[1:, 1] if lag_hz is not None else delayed
    return u, out[1:, 0] + n, current


def sampled_plant(f_hz: np.ndarray) -> np.ndarray:
    """``G_d = z⁻¹ P_foh(z)`` on the unit circle: the oracle's command → velocity, exactly."""
    a, b, c = plant_matrices()
    ad, bd, cd, dd, _ = sig.cont2discrete((a, b, c[:1], np.zeros((1, 1))), H, method="foh")
    _, resp = sig.dfreqresp(sig.dlti(ad, bd, cd, dd, dt=H), w=2 * np.pi * f_hz * H)
    return resp * np.exp(-2j * np.pi * f_hz * H)


def tustin_pi(f_hz: np.ndarray, kp: float = KP, ti: float = TI) -> np.ndarray:
    z = np.exp(2j * np.pi * f_hz * H)
    return kp + kp / ti * H / 2 * (z + 1) / (z - 1)


def band_limited_noise(rng: np.random.Generator, n: int, rms: float, f_hi_hz: float = 200.0) -> np.ndarray:
    """A Gaussian signal with a flat spectrum on 0 < f <= f_hi_hz (its DFT lines drawn directly)."""
    spec = np.zeros(n // 2 + 1, complex)
    k = np.arange(1, int(f_hi_hz * n / FS) + 1)
    spec[k] = rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size)
    x = np.fft.irfft(spec, n)
    return x * (rms / np.sqrt(np.mean(x**2)))


@pytest.fixture(scope="module")
def welch_records() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(r, u, y) of four seeded closed-loop tests, excitation at the current command."""
    out = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        r = band_limited_noise(rng, N, AMPLITUDE)
        u, y = oracle(r, NOISE * rng.standard_normal(N))
        out.append((r, u, y))
    return out


def test_three_channel_is_within_its_95_percent_region_while_naive_h1_is_biased_at_the_resonance(welch_records):
    inside, err_3, err_1, std_3, std_1 = [], [], [], [], []
    for r, u, y in welch_records:
        g = three_channel_frf(r, u, y, fs_hz=FS, nperseg=NPERSEG, f_hi_hz=F_MAX)
        h1 = welch_frf(u, y, fs_hz=FS, nperseg=NPERSEG, f_hi_hz=F_MAX)
        truth = sampled_plant(g.f_hz)
        inside.append(g.covers(truth))
        err_3.append(g.h - truth)
        err_1.append(h1.h - truth)
        std_3.append(g.std)
        std_1.append(h1.std)
    # 4 × 204 lines: the pooled fraction of a right 95 % region has a standard deviation of 0.8 %
    # (binomial), so ≥ 93 % fails a right estimator with probability < 1 %
    assert np.mean(np.concatenate(inside)) >= 0.93
    f = g.f_hz
    near = (f >= 7.0) & (f <= 13.0)  # anti-resonance 7.1 Hz, resonance 9.6 Hz, crossover ≈ 13 Hz
    # the mean of 4 records has the noise σ/2: a bias of more than σ shows as |mean error| > σ, while an
    # unbiased estimate's |mean error| exceeds σ with probability exp(-4) = 1.8 % per line
    bias_1 = np.abs(np.mean(err_1, axis=0))[near] / np.median(std_1, axis=0)[near]
    bias_3 = np.abs(np.mean(err_3, axis=0))[near] / np.median(std_3, axis=0)[near]
    assert np.all(bias_1 > 1.0), bias_1
    assert np.mean(bias_3 > 1.0) <= 0.1, bias_3


def test_loop_functions_match_the_closed_forms_of_the_digital_loop(welch_records):
    r, u, y = welch_records[0]
    h_ru = welch_frf(r, u, fs_hz=FS, nperseg=NPERSEG, f_hi_hz=F_MAX, input="current", output="current")
    current = loop_frfs(h_ru, excite="current")
    rng = np.random.default_rng(10)
    r_ref = band_limited_noise(rng, N, 1.0)  # rad/s RMS at the velocity reference
    _, y_ref = oracle(r_ref, NOISE * rng.standard_normal(N), excite="reference")
    h_ry = welch_frf(
        r_ref, y_ref, fs_hz=FS, nperseg=NPERSEG, f_hi_hz=F_MAX, input="velocity-command", output="motor-velocity"
    )
    reference = loop_frfs(h_ry, excite="reference")
    f = h_ru.f_hz
    s = 1.0 / (1.0 + tustin_pi(f) * sampled_plant(f))
    for res in (current, reference):
        # one record of 204 lines: a right 95 % region holds ≥ 90 % of them but with probability < 0.3 %
        assert np.mean(res.sensitivity.covers(s)) >= 0.9
        assert np.mean(res.complementary.covers(1.0 - s)) >= 0.9
        np.testing.assert_allclose(res.sensitivity.h + res.complementary.h, 1.0, atol=1e-12)
    assert current.sensitivity.metadata["loop_function"] == "sensitivity"
    assert reference.complementary.metadata["loop_function"] == "complementary"
    assert (reference.sensitivity.input, reference.sensitivity.output) == ("velocity-command", "motor-velocity")


def test_compare_recovers_the_plant_parameters_within_3_sigma():
    from drivefreq.jobs import compare

    rng = np.random.default_rng(20)
    period, periods = 4096, 8
    k = np.arange(1, int(200.0 * period / FS) + 1)
    spec = np.zeros(period // 2 + 1, complex)
    spec[k] = np.exp(2j * np.pi * rng.random(k.size))  # a random-phase multisine, 0.49–200 Hz
    one = np.fft.irfft(spec, period)
    r = np.tile(one * (0.3 / np.sqrt(np.mean(one**2))), periods)
    u, y = oracle(r, NOISE * rng.standard_normal(r.size))
    # the oracle drives its plant with the command's first-order hold, as drivefreq's rig does: say so
    res = three_channel_periodic_frf(
        r,
        u,
        y,
        fs_hz=FS,
        period_samples=period,
        drop_periods=1,
        metadata={"command_hold": "first-order", "fs_hz": repr(FS)},
    )
    frf = res.frf.between(0.0, F_MAX)
    # 204 lines, 7 periods: the F-distribution region of a right estimate holds ≥ 90 % with probability > 99 %
    assert np.mean(frf.covers(sampled_plant(frf.f_hz))) >= 0.9
    fit = compare([frf], "two-inertia", add=["time-delay"], fixed={"torque_constant": PLANT["torque_constant"]}).fit
    truth = {
        **{name: value for name, value in PLANT.items() if name != "torque_constant"},
        "time-delay.delay_s": H,
    }  # one sample of computation delay
    for name, value in truth.items():
        p = fit.parameters[name]
        assert abs(p.value - value) <= 3 * p.std, (name, p.value, value, p.std)


def test_three_channel_with_the_input_as_reference_is_welch_h1():
    # open loop, r = u: S_ry/S_ru = S_uy/S_uu and S_rr S_vv/(n_d |S_ru|²) = S_yy (1-γ²)/(n_d S_uu) exactly
    rng = np.random.default_rng(3)
    u = rng.standard_normal(20_000)
    y = sig.lfilter([0.2, 0.1], [1.0, -0.9], u) + 0.3 * rng.standard_normal(u.size)
    g = three_channel_frf(u, u, y, fs_hz=FS, nperseg=1024)
    h1 = welch_frf(u, y, fs_hz=FS, nperseg=1024)
    np.testing.assert_array_equal(g.f_hz, h1.f_hz)
    np.testing.assert_allclose(g.h, h1.h, rtol=1e-12)
    # H1's std is its random error (its window's smoothing is the chain's stencil); the three-channel estimate
    # is a ratio of smoothed spectra, without a stencil, so its std carries the window's bias estimate too
    from drivefreq.measure.estimate import _with_leakage

    assert h1.chain.stencil() is not None and g.chain.stencil() is None
    np.testing.assert_allclose(g.std, _with_leakage(h1.h, h1.std, "hann"), rtol=1e-9)
    np.testing.assert_allclose(g.coherence, h1.coherence, rtol=1e-9)  # the equivalent coherence is γ² here
    assert g.n_averages == h1.n_averages and g.chain.estimator == "three-channel"


def test_the_per_period_estimate_is_the_ratio_of_the_reference_cross_spectra():
    rng = np.random.default_rng(4)
    period, periods = 256, 6
    one = rng.standard_normal(period)
    r = np.tile(one, periods)
    u = r + 0.2 * rng.standard_normal(r.size)
    y = sig.lfilter([0.5], [1.0, -0.5], u) + 0.1 * rng.standard_normal(r.size)
    res = three_channel_periodic_frf(r, u, y, fs_hz=FS, period_samples=period, drop_periods=1)
    spectra = [np.fft.rfft(x[period:].reshape(-1, period), axis=1) for x in (r, u, y)]
    sry = np.sum(spectra[0].conj() * spectra[2], axis=0)
    sru = np.sum(spectra[0].conj() * spectra[1], axis=0)
    lines = np.rint(res.frf.f_hz * period / FS).astype(int)
    assert lines.size == period // 2  # every line of a white periodic reference is excited
    np.testing.assert_allclose(res.frf.h, (sry / sru)[lines], rtol=1e-10)
    assert res.frf.chain.estimator == "three-channel" and res.n_periods == periods - 1


def test_lines_the_reference_does_not_excite_are_not_reported_they_give_the_inverse_controller(welch_records):
    r, u, y = welch_records[1]
    g = three_channel_frf(r, u, y, fs_hz=FS, nperseg=NPERSEG)
    assert 200.0 <= g.f_hz[-1] <= 200.0 + 4 * FS / NPERSEG  # the band, and the window's leakage
    assert int(g.metadata["unreported_lines"]) == NPERSEG // 2 - g.f_hz.size
    every = three_channel_frf(r, u, y, fs_hz=FS, nperseg=NPERSEG, f_lo_hz=400.0, min_reference_db=-300.0)
    # there the fed-back noise alone relates u and y: u = -K_d y, so the ratio is -1/K_d
    np.testing.assert_allclose(every.h, -1.0 / tustin_pi(every.f_hz), rtol=0.02)


def test_reference_must_be_periodic_for_the_per_period_estimate():
    r = np.tile(np.sin(np.arange(64) * 0.3), 4)
    r[200] += 1e-3
    with pytest.raises(DataError, match=r"the reference is not periodic with period_samples=64: period 3 differs"):
        three_channel_periodic_frf(r, r, r, fs_hz=FS, period_samples=64)


def test_bad_records_and_options_are_rejected():
    r = np.random.default_rng(5).standard_normal(4096)
    with pytest.raises(ParameterError, match=r"r has 4096 samples and u 4095"):
        three_channel_frf(r, r[:-1], r, fs_hz=FS, nperseg=512)
    with pytest.raises(ParameterError, match=r"r has 4096 samples and y 10"):
        three_channel_periodic_frf(r, r, r[:10], fs_hz=FS, period_samples=512)
    with pytest.raises(ParameterError, match=r"min_reference_db=0.0 must be < 0 dB"):
        three_channel_frf(r, r, r, fs_hz=FS, nperseg=512, min_reference_db=0.0)
    with pytest.raises(DataError, match=r"the reference has no power at f=3.90625 Hz"):
        three_channel_frf(np.zeros(4096), r, r, fs_hz=FS, nperseg=512)
    with pytest.raises(DataError, match=r"the reference and the input are uncorrelated at f=3.90625 Hz"):
        three_channel_frf(r, np.zeros(4096), r, fs_hz=FS, nperseg=512)
    with pytest.raises(ParameterError, match=r"nperseg=8192 is longer than the record"):
        three_channel_frf(r, r, r, fs_hz=FS, nperseg=8192)


def test_loop_functions_need_the_frf_of_their_excitation_point():
    frf = FRF(f_hz=[1.0, 2.0], h=[0.5, 0.6], input="current", output="motor-velocity")
    with pytest.raises(
        ParameterError,
        match=r"for excite='current' the loop functions need the FRF excitation at the "
        r"current command → current command \(current → current\), got "
        r"current → motor-velocity",
    ):
        loop_frfs(frf, excite="current")
    with pytest.raises(
        ParameterError,
        match=r"for excite='reference' the loop functions need the FRF velocity "
        r"reference → fed-back velocity",
    ):
        loop_frfs(frf, excite="reference")
    with pytest.raises(ParameterError, match=r"h_rx must be an FRF, got list"):
        loop_frfs([1.0], excite="current")
    with pytest.raises(ParameterError, match=r"excite='torque' must be one of"):
        loop_frfs(frf, excite="torque")
