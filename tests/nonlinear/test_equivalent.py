"""Random excitation: amplitude-dependent FRFs of the nonlinear drive and its RIDF equivalent linear models."""

import math

import numpy as np
import pytest
from scipy import signal

from drivefreq import AXES, FitError, ParameterError, TwoInertiaDrive
from drivefreq.nonlinear import (
    NOMINAL_BAND_HZ,
    NOMINAL_RMS_PCT,
    RandomExcitation,
    equivalent_gains,
    equivalent_linear,
    get_nonlinear_axis,
)

AXIS = get_nonlinear_axis("base")
DRIVE, SERVO = AXIS.drive, AXIS.servo
LIMIT = DRIVE.current_limit_a
FS = 1000.0


def band_noise(rms, n, seed, band=(0.0, 50.0)):
    """Band-limited white Gaussian noise (random phases, flat amplitude spectrum over the band)."""
    rng = np.random.default_rng(seed)
    spec = rng.standard_normal(n // 2 + 1) + 1j * rng.standard_normal(n // 2 + 1)
    f = np.fft.rfftfreq(n, 1 / FS)
    spec[(f <= band[0]) | (f > band[1])] = 0
    x = np.fft.irfft(spec, n)
    return x * rms / x.std()


def h1(u, y):
    """H1 = S_uy/S_uu and coherence (Welch, Hann, 4096 points)."""
    f, puu = signal.welch(u, FS, nperseg=4096)
    _, pyy = signal.welch(y, FS, nperseg=4096)
    _, puy = signal.csd(u, y, FS, nperseg=4096)
    return f, puy / puu, np.abs(puy) ** 2 / (puu * pyy)


@pytest.fixture(scope="module")
def random_tests():
    """Simulated random-excitation tests at 5 % and 20 % RMS of the current limit (32 s each)."""
    out = {}
    for pct, seed in ((5.0, 11), (20.0, 12)):
        u = band_noise(pct / 100 * LIMIT, 1 << 15, seed)
        y = DRIVE.simulate(u, fs_hz=FS)["motor-velocity"]
        out[pct] = h1(u, y)
    return out


def test_nominal_level_equivalent_linear_drive_is_the_linear_preset():
    eq = equivalent_linear(DRIVE, NOMINAL_RMS_PCT / 100 * LIMIT, band_hz=NOMINAL_BAND_HZ)
    lin = AXIS.linear
    assert lin is AXES["base"].model
    for name in ("damping_motor", "damping_load", "stiffness", "torque_constant", "inertia_motor", "shaft_damping"):
        np.testing.assert_allclose(getattr(eq.model, name), getattr(lin, name), rtol=1e-9, atol=1e-15)
    assert eq.limiter_gain == pytest.approx(1.0, abs=1e-12)


def test_equivalent_gains_are_the_ridfs_at_rms_values_of_the_linear_response():
    eq = equivalent_linear(DRIVE, 0.15 * LIMIT)
    # the RMS values recomputed from the equivalent model's own FRF (another code path)
    f = (np.arange(20000) + 0.5) * (50.0 / 20000)
    psd = (0.15 * LIMIT) ** 2 / 50.0
    for out in ("motor-velocity", "load-velocity", "shaft-twist"):
        h = eq.model.frequency_response(f, output=out).h
        np.testing.assert_allclose(eq.rms[out], math.sqrt(np.sum(np.abs(h) ** 2) * psd * 50.0 / 20000), rtol=1e-4)
    np.testing.assert_allclose(eq.model.damping_motor, DRIVE.friction_motor.ridf(eq.rms["motor-velocity"]), rtol=1e-8)
    np.testing.assert_allclose(eq.model.stiffness, DRIVE.spring.ridf(eq.rms["shaft-twist"]), rtol=1e-8)
    np.testing.assert_allclose(eq.limiter_gain, DRIVE.limiter.ridf(eq.rms["limiter-input"]), rtol=1e-8)
    assert eq.rms["limiter-input"] == pytest.approx(0.15 * LIMIT)
    assert eq.mechanics.torque_constant == DRIVE.torque_constant
    assert isinstance(eq.model, TwoInertiaDrive)


def test_random_test_frf_rises_with_level_like_the_equivalent_linear_models(random_tests):
    f5, h5, _ = random_tests[5.0]
    f20, h20, _ = random_tests[20.0]
    j = np.argmin(np.abs(f5 - 2.0))
    # Coulomb friction fades with level: the low-frequency gain rises (the paper's gain variation)
    assert 20 * np.log10(abs(h20[j]) / abs(h5[j])) > 3.0
    eq5, eq20 = equivalent_linear(DRIVE, 0.05 * LIMIT), equivalent_linear(DRIVE, 0.2 * LIMIT)
    assert eq20.model.dc_gain("motor-velocity") > 1.5 * eq5.model.dc_gain("motor-velocity")
    # the hardening spring: the torsional mode moves up
    assert eq20.model.mode("torsional").f_hz > 1.05 * eq5.model.mode("torsional").f_hz


@pytest.mark.parametrize("pct", [5.0, 20.0])
def test_random_test_frf_matches_the_ridf_equivalent_linear_drive(random_tests, pct):
    f, h, coh = random_tests[pct]
    eq = equivalent_linear(DRIVE, pct / 100 * LIMIT)
    sel = (f > 1.0) & (f < 40.0) & (coh > 0.9)
    assert sel.sum() > 100
    model = eq.frequency_response(f[sel]).h
    ddb = 20 * np.log10(np.abs(h[sel]) / np.abs(model))
    ddeg = np.degrees(np.angle(h[sel] / model))
    # statistical linearization is approximate (it ignores the sticking at 5 %, worst near the
    # anti-resonance) and H1 has random error: measured at 5 % 0.47 dB RMS, 1.5 dB and 9 deg
    # worst, at 20 % 0.14 dB RMS, 0.7 dB and 8 deg
    assert np.sqrt(np.mean(ddb**2)) < 0.7 and np.abs(ddb).max() < 2.0
    assert np.abs(ddeg).max() < 12.0


def test_servo_random_test_matches_the_closed_loop_equivalent_linear_model():
    rms = 0.2 * LIMIT / SERVO.proportional_gain  # velocity command whose P demand is 20 % RMS
    r = band_noise(rms, 1 << 15, 21)
    y = SERVO.simulate(np.zeros_like(r), fs_hz=FS, velocity_command=r)["motor-velocity"]
    f, h, coh = h1(r, y)
    eq = equivalent_linear(SERVO, rms, input="velocity-command")
    sel = (f > 1.0) & (f < 40.0) & (coh > 0.9)
    assert sel.sum() > 100
    model = eq.frequency_response(f[sel]).h
    ddb = 20 * np.log10(np.abs(h[sel]) / np.abs(model))
    # measured 0.13 dB RMS, 0.6 dB and 4.5 deg worst
    assert np.sqrt(np.mean(ddb**2)) < 0.5 and np.abs(ddb).max() < 1.5
    assert np.abs(np.degrees(np.angle(h[sel] / model))).max() < 8.0
    frf = eq.frequency_response([1.0, 10.0], output="load-velocity")
    assert frf.input == "velocity-command" and frf.output == "load-velocity"


@pytest.mark.parametrize("model,input", [(DRIVE, "current"), (SERVO, "current"), (SERVO, "velocity-command")])
def test_all_levels_solved_at_once_equal_each_level_alone(model, input):
    scale = 1.0 if input == "current" else 1.0 / SERVO.proportional_gain
    rms = np.array([0.03, 0.1, 0.3]) * LIMIT * scale
    bands = [(0.0, 50.0), (0.0, 50.0), (2.0, 80.0)]
    batch = equivalent_gains(model, RandomExcitation(excitation_rms=rms, band_hz=bands, input=input, n_points=500))
    assert batch.converged.all() and not batch.stuck.any()
    for i, (level, band) in enumerate(zip(rms, bands)):
        one = equivalent_linear(model, level, input=input, band_hz=band, n_points=500)
        # the same Newton iteration per level (the levels only share the numpy calls): equal to rounding
        np.testing.assert_allclose(
            [batch.gains[k][i] for k in ("limiter", "friction-motor", "spring")],
            [one.limiter_gain, one.model.damping_motor, one.model.stiffness],
            rtol=1e-12,
        )
        np.testing.assert_allclose([batch.rms[k][i] for k in one.rms], list(one.rms.values()), rtol=1e-12)


def test_a_start_from_a_nearby_drive_gives_the_same_solution_in_fewer_iterations():
    import dataclasses

    exc = RandomExcitation(excitation_rms=[0.01 * LIMIT, 0.05 * LIMIT, 0.2 * LIMIT], n_points=500)
    near = dataclasses.replace(DRIVE, inertia_load=1.001 * DRIVE.inertia_load)
    cold = equivalent_gains(near, exc)
    warm = equivalent_gains(near, exc, start=equivalent_gains(DRIVE, exc))  # level 0 stuck in the start too
    assert warm.iterations < cold.iterations and warm.stuck.tolist() == cold.stuck.tolist() == [True, False, False]
    for table in ("gains", "rms"):
        for key, val in getattr(cold, table).items():
            # both stop below tol = 1e-10 in log RMS; Newton's quadratic last step leaves far less
            np.testing.assert_allclose(getattr(warm, table)[key], val, rtol=1e-10, err_msg=key)
    with pytest.raises(ParameterError, match=r"start has 3 levels; the excitation has 1"):
        equivalent_gains(near, RandomExcitation(excitation_rms=1.0), start=warm)


def test_a_stuck_level_is_flagged_without_spoiling_the_others():
    sol = equivalent_gains(DRIVE, RandomExcitation(excitation_rms=[0.01 * LIMIT, 0.2 * LIMIT]))
    assert sol.stuck.tolist() == [True, False] and sol.converged.all()
    assert sol.rms["motor-velocity"][0] == 0 and sol.rms["load-velocity"][0] == 0
    assert sol.gains["friction-motor"][0] == 1e300  # the RIDF damping at σ = 0, capped
    np.testing.assert_allclose(
        sol.gains["friction-motor"][1], equivalent_linear(DRIVE, 0.2 * LIMIT).model.damping_motor, rtol=1e-12
    )
    assert not sol.rms["shaft-twist"].flags.writeable


def test_random_excitation_lines_are_the_midpoints_of_each_band():
    exc = RandomExcitation(excitation_rms=[1.0, 2.0], band_hz=[(0.0, 50.0), (10.0, 20.0)], n_points=20)
    np.testing.assert_allclose(exc.f_hz[0], (np.arange(20) + 0.5) * 2.5, rtol=1e-15)
    np.testing.assert_allclose(exc.f_hz[1], 10.0 + (np.arange(20) + 0.5) * 0.5, rtol=1e-15)
    # a flat spectrum: the lines' squared amplitudes add up to the variance
    np.testing.assert_allclose(exc.line_amplitude**2 * 20, [1.0, 4.0], rtol=1e-14)
    assert RandomExcitation(excitation_rms=3.0).band_hz.tolist() == [[0.0, 50.0]]


@pytest.mark.parametrize(
    "kw,match",
    [
        (
            dict(excitation_rms=[0.5, -1.0]),
            r"excitation_rms=\[0.5, -1.0\] must be finite and > 0 \(one value per level\)",
        ),
        (dict(excitation_rms=[]), r"excitation_rms=\[\] must be finite and > 0"),
        (dict(excitation_rms="a"), r"excitation_rms='a' must be finite and > 0"),
        (
            dict(excitation_rms=[1.0, 2.0], band_hz=[(0, 50)] * 3),
            r"must be a pair \(f_lo, f_hi\) in Hz, or one pair per level",
        ),
        (dict(excitation_rms=1.0, band_hz=(0.0, np.inf)), r"must satisfy 0 <= f_lo < f_hi < inf"),
        (dict(excitation_rms=1.0, band_hz=(-1.0, 5.0)), r"must satisfy 0 <= f_lo < f_hi < inf"),
        (dict(excitation_rms=1.0, input="torque"), r"input='torque' must be one of"),
        (dict(excitation_rms=1.0, n_points=8), r"n_points=8 must be an integer >= 16"),
    ],
)
def test_invalid_random_excitations_are_rejected(kw, match):
    with pytest.raises(ParameterError, match=match):
        RandomExcitation(**kw)


def test_level_where_friction_holds_the_drive_raises_fit_error():
    # sqrt(2/π)·Fc exceeds what 1 % RMS can push against: no moving equivalent solution
    with pytest.raises(FitError, match=r"friction holds the drive at rest"):
        equivalent_linear(DRIVE, 0.01 * LIMIT)


def test_equivalent_linear_does_not_converge_in_too_few_iterations():
    with pytest.raises(FitError, match=r"did not converge in 1 iterations"):
        equivalent_linear(DRIVE, 0.3 * LIMIT, max_iter=1)


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: equivalent_linear(DRIVE, 0.0), r"excitation_rms=0.0 must be finite and > 0"),
        (lambda: equivalent_linear(DRIVE, 1.0, input="torque"), r"input='torque' must be one of"),
        (lambda: equivalent_linear(DRIVE, 1.0, band_hz=(10.0, 5.0)), r"band_hz=\(10.0, 5.0\) must satisfy"),
        (lambda: equivalent_linear(DRIVE, 1.0, band_hz=3.0), r"band_hz=3.0 must be a pair"),
        (lambda: equivalent_linear(DRIVE, 1.0, n_points=3), r"n_points=3 must be an integer >= 16"),
        (lambda: equivalent_linear(DRIVE, 1.0, input="velocity-command"), r"needs a VelocityServo"),
        (lambda: equivalent_linear(SERVO, 1.0).frequency_response([0.0, 1.0]), r"f_hz must be > 0"),
        (lambda: equivalent_linear(SERVO, 1.0).frequency_response([1.0], output="current"), r"output='current' must"),
        (lambda: get_nonlinear_axis("wrist-twist"), r"axis='wrist-twist' \(an axis preset\) has no nonlinear preset"),
        (lambda: get_nonlinear_axis("elbow"), r"axis='elbow' \(not a known axis\) has no nonlinear preset"),
    ],
)
def test_invalid_equivalent_requests_are_rejected(call, match):
    with pytest.raises((ParameterError, FitError), match=match):
        call()


def test_preset_numbers_follow_the_documented_choices():
    lin = AXIS.linear
    fm, spring = DRIVE.friction_motor, DRIVE.spring
    np.testing.assert_allclose(fm.viscous_damping, 0.25 * lin.damping_motor, rtol=1e-14)
    assert 0.01 < fm.coulomb_torque / (LIMIT * lin.torque_constant) < 0.03  # 1-3 % of the torque limit
    x_ref = lin.inertia_load / (lin.inertia_motor + lin.inertia_load) * LIMIT * lin.torque_constant / lin.stiffness
    np.testing.assert_allclose(np.sqrt(spring.sidf(x_ref).real / spring.linear_stiffness), 1.4, rtol=1e-12)
    assert spring.linear_stiffness < lin.stiffness < 1.01 * spring.linear_stiffness
    assert DRIVE.limiter.limit == LIMIT == 10.0
    # the servo's rigid-body velocity bandwidth is a quarter of the torsional mode
    bw = SERVO.proportional_gain * lin.torque_constant / (lin.inertia_motor + lin.inertia_load)
    assert 0.2 < bw / (2 * np.pi * lin.mode("torsional").f_hz) < 0.3
