"""System describing functions G(jω; a): harmonic balance vs sine dwell, the paper's trends (Fig. 9)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drivefreq import AXES, ParameterError
from drivefreq.nonlinear import (
    CubicSpring,
    DescribingFunctionMap,
    DwellSettings,
    Friction,
    NonlinearDrive,
    PiecewiseLinearSpring,
    Saturation,
    VelocityServo,
    describing_function_map,
    get_nonlinear_axis,
    input_amplitudes,
    solve_balance,
)
from drivefreq.nonlinear.dwell import sine_dwell_batch

AXIS = get_nonlinear_axis("base")
DRIVE, SERVO = AXIS.drive, AXIS.servo
LIN = AXES["base"].model
F_GRID = np.logspace(0, 2, 14)


@pytest.fixture(scope="module")
def open_maps():
    amps = [3, 10, 30, 100]
    return (
        describing_function_map(DRIVE, F_GRID, amps),
        describing_function_map(DRIVE, F_GRID, amps, method="simulate"),
    )


@pytest.fixture(scope="module")
def closed_maps():
    amps = [10, 30, 100, 200]
    return (
        describing_function_map(SERVO, F_GRID, amps),
        describing_function_map(SERVO, F_GRID, amps, method="simulate"),
    )


def _differences(a, b):
    return (np.abs(20 * np.log10(np.abs(a.g) / np.abs(b.g))), np.abs(np.degrees(np.angle(a.g / b.g))))


@pytest.mark.parametrize("which", ["open_maps", "closed_maps"])
def test_balance_and_sine_dwell_agree_where_distortion_is_small(which, request):
    balance, dwell = request.getfixturevalue(which)
    assert balance.converged.all()
    ddb, ddeg = _differences(dwell, balance)
    low = dwell.thd < 0.05
    assert low.sum() >= 20  # the grid really has such cases
    assert ddb[low].max() < 1.0 and ddeg[low].max() < 5.0
    assert (~low).any()  # ... and cases where the hypothesis fails


def test_balance_of_a_linear_drive_is_its_frequency_response():
    d = NonlinearDrive(
        inertia_motor=LIN.inertia_motor,
        inertia_load=LIN.inertia_load,
        torque_constant=LIN.torque_constant,
        spring=CubicSpring(linear_stiffness=LIN.stiffness),
        shaft_damping=LIN.shaft_damping,
        friction_motor=Friction(viscous_damping=LIN.damping_motor),
        limiter=Saturation(limit=1e6),
    )
    m = describing_function_map(d, F_GRID, [1e-3, 10.0])
    h = LIN.frequency_response(F_GRID, output="motor-velocity").h
    np.testing.assert_allclose(m.g, np.vstack([h, h]), rtol=1e-12)
    s = VelocityServo(drive=d, proportional_gain=0.03, integral_gain=0.3)
    p, c = h, 0.03 + 0.3 / (2j * np.pi * F_GRID)
    np.testing.assert_allclose(describing_function_map(s, F_GRID, [1.0]).g[0], p * c / (1 + p * c), rtol=1e-12)


@pytest.mark.parametrize("f_hz", [0.5, 7.0, 40.0])
def test_balance_sticks_exactly_below_the_coulomb_threshold(f_hz):
    # |(α V + 4Fc/π)| = Kt·U with Re α >= 0 has a moving solution iff Kt·U > 4Fc/π, at any frequency
    d = NonlinearDrive(
        inertia_motor=1e-3,
        inertia_load=1e-3,
        torque_constant=1.0,
        spring=CubicSpring(linear_stiffness=2.0),
        shaft_damping=1e-3,
        friction_motor=Friction(viscous_damping=1e-2, coulomb_torque=0.1),
    )
    threshold = 4 * 0.1 / np.pi
    amp = threshold * np.array([0.98, 1.02])
    sol = solve_balance(d, np.full(2, f_hz), amp)
    assert sol.converged.all()
    assert sol.stuck_motor.tolist() == [True, False]
    assert sol.motor_velocity[0] == 0 and abs(sol.motor_velocity[1]) > 0
    assert not sol.motor_velocity.flags.writeable and not sol.gains["spring"].flags.writeable


def test_below_breakaway_both_methods_report_a_stuck_drive():
    # 0.5 % of 10 A: Kt·i = 0.049 N·m < Fc = 0.17 N·m, the motor never moves
    for method in ("balance", "simulate"):
        m = describing_function_map(DRIVE, [2.0, 20.0], [0.5], method=method)
        assert np.all(m.g == 0) and np.all(np.isneginf(m.mag_db)) and np.all(np.isnan(m.phase_deg))
        if m.thd is not None:
            assert np.all(np.isnan(m.thd))


def test_sine_dwell_agrees_with_an_independent_ode_solver():
    # RK45 (rtol 1e-9) with the friction smoothed as Fc·tanh(v/1e-4): the two disagree only
    # through the smoothing (the bench shows 0.01 dB with 1e-3 smoothing over the grid)
    f, a = 15.0, 30.0
    m = describing_function_map(DRIVE, [f], [a], method="simulate")
    amp = input_amplitudes(DRIVE, [a])[0]
    fm, sp = DRIVE.friction_motor, DRIVE.spring
    omega = 2 * np.pi * f

    def rhs(t, y):
        x, wm, wl = y
        tau = sp.linear_stiffness * x + sp.cubic_stiffness * x**3 + DRIVE.shaft_damping * (wm - wl)
        tm = fm.viscous_damping * wm + fm.coulomb_torque * np.tanh(wm / 1e-4)
        return [
            wm - wl,
            (DRIVE.torque_constant * min(max(amp * np.sin(omega * t), -10), 10) - tm - tau) / DRIVE.inertia_motor,
            tau / DRIVE.inertia_load,
        ]

    t = 0.6 + np.arange(600) / (40 * f)  # 15 periods after 0.6 s, 40 samples per period
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0, 0.0], rtol=1e-9, atol=1e-11, t_eval=t, method="RK45")
    wm = sol.y[1]
    g = 2 / t.size * (np.sum(wm * np.sin(omega * t)) + 1j * np.sum(wm * np.cos(omega * t))) / amp
    assert abs(g / m.g[0, 0] - 1) < 2e-3  # 0.02 dB, 0.1 deg


def test_a_sine_dwell_case_alone_equals_the_same_case_inside_a_batch():
    f = np.array([4.0, 9.0, 60.0, 9.0])
    amp = np.array([1.0, 3.0, 6.0, 0.5])
    sol = solve_balance(DRIVE, f, amp)
    init = {"motor-velocity": sol.motor_velocity, "load-velocity": sol.load_velocity, "shaft-twist": sol.shaft_twist}
    kw = dict(input="current", output="motor-velocity", settings=DwellSettings())
    batch = sine_dwell_batch(DRIVE, f, amp, initial=init, **kw)
    for i in (1, 3):
        one = sine_dwell_batch(
            DRIVE, f[i : i + 1], amp[i : i + 1], initial={k: v[i : i + 1] for k, v in init.items()}, **kw
        )
        np.testing.assert_allclose(one["h1"], batch["h1"][i : i + 1], rtol=1e-12)
        np.testing.assert_allclose(one["thd"], batch["thd"][i : i + 1], rtol=1e-9)


def test_sine_dwell_reports_its_progress_about_a_hundred_times():
    seen = []
    describing_function_map(SERVO, [10.0, 50.0], [30.0], method="simulate", progress=seen.append)
    assert 50 <= len(seen) <= 110 and seen[0] == 0.0 and seen[-1] == 1.0
    assert np.all(np.diff(seen) > 0)


def test_map_cases_do_not_depend_on_the_rest_of_the_grid(open_maps):
    _, dwell = open_maps
    alone = describing_function_map(DRIVE, F_GRID[5:6], [30.0], method="simulate")
    np.testing.assert_allclose(alone.g[0, 0], dwell.g[2, 5], rtol=1e-12)


def test_default_dwell_settings_grow_the_window_for_low_frequencies():
    assert DwellSettings.for_frequencies([1.0, 100.0]) == DwellSettings()
    low = DwellSettings.for_frequencies([0.2, 10.0])
    assert low.measure_steps == 3 * 3600
    n, dt, _ = low.plan(np.array([0.2]))
    assert dt[0] <= low.max_step_s


def test_dwell_settings_give_whole_periods_of_whole_steps():
    s = DwellSettings()
    f = np.logspace(0, 2, 40)
    n, dt, settle = s.plan(f)
    assert np.all(s.measure_steps % n == 0) and np.all(settle >= s.min_settle_periods * n)
    np.testing.assert_allclose(n * dt * f, 1.0, rtol=1e-12)
    assert np.all(dt <= s.max_step_s) and np.all(n >= s.min_steps_per_period)
    assert np.all(s.measure_steps // n >= s.min_measure_periods)
    assert np.all(settle * dt >= s.settle_s - 1e-12)


# ------------------------------------------------------------------ the paper's trends
def test_open_loop_dc_gain_rises_with_amplitude_as_coulomb_damping_fades(open_maps):
    for m in open_maps:
        low = np.abs(m.g[:, 0])  # 1 Hz, below the rigid-body corner
        assert np.all(np.diff(low) > 0)
        assert low[-1] / low[0] > 2.0  # the paper saw 300 % gain variations
    sol = solve_balance(DRIVE, np.full(4, 1.0), input_amplitudes(DRIVE, [3, 10, 30, 100]))
    assert np.all(np.diff(sol.gains["friction-motor"]) < 0)


def _resonance(m, i):
    """Frequency and sharpness (peak over the preceding anti-resonance dip) of the closed-loop resonance."""
    mag = np.abs(m.g[i])
    dip = np.argmin(mag)
    peak = dip + np.argmax(mag[dip:])
    return m.f_hz[peak], mag[peak] / mag[dip]


@pytest.fixture(scope="module")
def resonance_maps():
    f = np.logspace(np.log10(5), np.log10(30), 60)
    amps = [10, 30, 100]
    return (describing_function_map(SERVO, f, amps), describing_function_map(SERVO, f, amps, method="simulate"))


def test_closed_loop_resonance_rises_in_frequency_and_sharpens_with_amplitude(resonance_maps):
    for m in resonance_maps:
        f_res, sharp = zip(*(_resonance(m, i) for i in range(3)))
        assert f_res[0] < f_res[1] < f_res[2]
        assert sharp[0] < sharp[1] < sharp[2]


def test_closed_loop_poles_of_the_equivalent_linear_system_lose_damping(resonance_maps):
    balance, _ = resonance_maps
    zetas, freqs = [], []
    d = DRIVE
    for i, a in enumerate(balance.amplitudes_pct):
        f_res, _ = _resonance(balance, i)
        sol = solve_balance(SERVO, [f_res], input_amplitudes(SERVO, [a]), input="velocity-command")
        n, bm, bl, k = (float(sol.gains[key][0]) for key in ("limiter", "friction-motor", "friction-load", "spring"))
        eq = LIN.__class__(
            inertia_motor=d.inertia_motor,
            inertia_load=d.inertia_load,
            damping_motor=bm,
            damping_load=bl,
            stiffness=k,
            shaft_damping=d.shaft_damping,
            torque_constant=d.torque_constant * n,
        )
        num, den = eq.rational("motor-velocity", "current").num, eq.rational("motor-velocity", "current").den
        char = np.polyadd(np.polymul([1.0, 0.0], den), np.polymul([SERVO.proportional_gain, SERVO.integral_gain], num))
        poles = np.roots(char)
        pole = poles[np.argmin(np.abs(np.abs(poles) - 2 * np.pi * f_res) + 1e9 * (poles.imag <= 0))]
        zetas.append(-pole.real / abs(pole))
        freqs.append(abs(pole) / (2 * np.pi))
    assert zetas[0] > zetas[1] > zetas[2]  # "a decrease in damping of the closed-loop poles"
    assert freqs[0] < freqs[1] < freqs[2]  # "a slight increase in the frequency of these poles"


def test_limiter_lowers_the_closed_loop_gain_at_high_frequency():
    f = [50.0, 100.0]
    for method in ("balance", "simulate"):
        m = describing_function_map(SERVO, f, [30, 100, 200, 300], method=method)
        mag = np.abs(m.g)
        assert np.all(np.diff(mag[1:], axis=0) < 0)  # beyond the limit: falls with amplitude
        np.testing.assert_allclose(mag[1], mag[0], rtol=0.02)  # up to it: the loop is linear there
        assert np.all(mag[3] < 0.7 * mag[1])


def test_hardening_spring_raises_the_open_loop_antiresonance(open_maps):
    balance, _ = open_maps
    f = np.logspace(np.log10(4), np.log10(20), 80)
    m = describing_function_map(DRIVE, f, [10, 100])
    dips = f[np.argmin(np.abs(m.g), axis=1)]
    assert dips[1] > 1.2 * dips[0]
    np.testing.assert_allclose(dips[0], LIN.antiresonance().f_hz, rtol=0.05)


def test_clearance_spring_drive_balance_and_dwell_agree_where_distortion_is_small():
    d = NonlinearDrive(
        inertia_motor=1e-3,
        inertia_load=1e-3,
        torque_constant=1.0,
        shaft_damping=5e-3,
        spring=PiecewiseLinearSpring(inner_stiffness=0.0, outer_stiffness=2.0, breakpoint_twist=0.02),
        friction_motor=Friction(viscous_damping=0.03, coulomb_torque=0.05),
        limiter=Saturation(limit=5),
    )
    f = np.logspace(0, 1.7, 8)
    balance = describing_function_map(d, f, [20, 60])
    dwell = describing_function_map(d, f, [20, 60], method="simulate")
    ddb, ddeg = _differences(dwell, balance)
    low = dwell.thd < 0.05
    assert low.sum() >= 4 and ddb[low].max() < 1.0 and ddeg[low].max() < 5.0


# ------------------------------------------------------------------ the result object
def test_map_object_converts_to_frf_and_json(open_maps):
    balance, dwell = open_maps
    frf = dwell.to_frf(30)
    assert frf.input == "current" and frf.output == "motor-velocity" and frf.amplitude_pct == 30.0
    np.testing.assert_array_equal(frf.h, dwell.g[2])
    doc = balance.to_dict()
    assert set(doc) >= {"amplitudes_pct", "f_hz", "mag_db", "phase_deg", "thd"}
    assert doc["thd"] is None and len(doc["mag_db"]) == 4 and len(doc["mag_db"][0]) == F_GRID.size
    assert np.asarray(dwell.to_dict()["thd"]).shape == (4, F_GRID.size)
    assert balance.unit == "rad/s/A"
    servo_map = describing_function_map(SERVO, [1.0], [10])
    assert servo_map.input == "velocity-command" and servo_map.to_frf(10).input == "velocity-command"
    np.testing.assert_allclose(servo_map.input_amplitude, 0.1 * 10 / 0.03)


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: describing_function_map(DRIVE, [0.0, 1.0], [10]), r"f_hz=0.0 must be > 0 Hz"),
        (lambda: describing_function_map(DRIVE, [1.0], [-10]), r"amplitudes_pct=-10.0 must be > 0"),
        (lambda: describing_function_map(DRIVE, [1.0], [10], method="fast"), r"method='fast' must be one of"),
        (lambda: describing_function_map(DRIVE, [1.0], [10], output="current"), r"output='current' must be one of"),
        (
            lambda: describing_function_map(DRIVE, [1.0], [10], input="velocity-command"),
            r"input='velocity-command' needs a VelocityServo",
        ),
        (
            lambda: solve_balance(DRIVE, np.ones(1), np.ones(1), input="velocity-command"),
            r"input='velocity-command' needs a VelocityServo",
        ),
        (lambda: solve_balance(DRIVE, [1.0, 2.0], [1.0]), r"f_hz has shape \(2,\) but amplitude has \(1,\)"),
        (lambda: solve_balance(DRIVE, [0.0], [1.0]), r"f_hz must be > 0 Hz and amplitude >= 0"),
        (lambda: solve_balance(DRIVE, [1.0], [1.0], input="torque"), r"input='torque' must be one of"),
        (lambda: describing_function_map(DRIVE, [1.0], [10], input="torque"), r"input='torque' must be one of"),
        (
            lambda: input_amplitudes(
                NonlinearDrive(
                    inertia_motor=1, inertia_load=1, torque_constant=1, spring=CubicSpring(linear_stiffness=1)
                ),
                [10],
            ),
            r"no current limiter",
        ),
        (
            lambda: describing_function_map(DRIVE, [0.01], [10], method="simulate", settings=DwellSettings()),
            r"f_hz=0.01 is too low",
        ),
        (lambda: DwellSettings(step_s=1e-3, max_step_s=1e-4), r"max_step_s=0.0001 must be >= step_s=0.001"),
        (lambda: DwellSettings(measure_steps=7), r"measure_steps=7 must be an integer >= 16"),
        (
            lambda: DwellSettings(measure_steps=64, min_steps_per_period=64, min_measure_periods=2).plan(np.ones(1)),
            r"cannot hold min_measure_periods=2",
        ),
        (lambda: describing_function_map(DRIVE, [1.0], [10]).to_frf(20), r"amplitude_pct=20 is not in the map"),
        (
            lambda: DescribingFunctionMap(
                amplitudes_pct=[1.0],
                f_hz=[1.0, 2.0],
                g=np.ones((1, 3)),
                thd=None,
                method="balance",
                closed_loop=False,
                input="current",
                output="motor-velocity",
                input_amplitude=[1.0],
                current_limit_a=1.0,
                converged=np.ones((1, 2)),
            ),
            r"g has shape \(1, 3\); expected",
        ),
        (
            lambda: DescribingFunctionMap(
                amplitudes_pct=[1.0],
                f_hz=[1.0],
                g=np.ones((1, 1)),
                thd=np.ones((2, 1)),
                method="balance",
                closed_loop=False,
                input="current",
                output="motor-velocity",
                input_amplitude=[1.0],
                current_limit_a=1.0,
                converged=np.ones((1, 1)),
            ),
            r"thd has shape \(2, 1\)",
        ),
        (
            lambda: DescribingFunctionMap(
                amplitudes_pct=[1.0],
                f_hz=[1.0],
                g=np.ones((1, 1)),
                thd=None,
                method="balance",
                closed_loop=False,
                input="current",
                output="motor-velocity",
                input_amplitude=[1.0],
                current_limit_a=1.0,
                converged=np.ones((2, 1)),
            ),
            r"converged has shape \(2, 1\)",
        ),
    ],
)
def test_invalid_map_requests_are_rejected(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
