"""The nonlinear drive in the time domain: linear limit, friction physics at zero velocity, batching."""

import numpy as np
import pytest
from scipy.optimize import brentq

from drivefreq import AXES, ParameterError
from drivefreq.nonlinear import (
    PLANT_OUTPUTS,
    CubicSpring,
    Friction,
    NonlinearDrive,
    PiecewiseLinearSpring,
    Saturation,
    VelocityServo,
    get_nonlinear_axis,
)
from drivefreq.nonlinear.simulate import _MIN_BATCH, simulate_records

LIN = AXES["base"].model


def linear_drive(**over):
    kw = dict(
        inertia_motor=LIN.inertia_motor,
        inertia_load=LIN.inertia_load,
        torque_constant=LIN.torque_constant,
        spring=CubicSpring(linear_stiffness=LIN.stiffness),
        shaft_damping=LIN.shaft_damping,
        friction_motor=Friction(viscous_damping=LIN.damping_motor),
    )
    kw.update(over)
    return NonlinearDrive(**kw)


def frictional_drive(**over):
    """Coulomb (and optionally Stribeck) friction on both inertias, hardening spring."""
    kw = dict(
        inertia_motor=1e-3,
        inertia_load=1.2e-3,
        torque_constant=1.0,
        spring=CubicSpring(linear_stiffness=2.0, cubic_stiffness=0.4),
        shaft_damping=2e-3,
        friction_motor=Friction(viscous_damping=5e-3, coulomb_torque=0.05),
        friction_load=Friction(viscous_damping=1e-3, coulomb_torque=0.03),
        limiter=Saturation(limit=5.0),
    )
    kw.update(over)
    return NonlinearDrive(**kw)


def first_harmonic(y, t, f, start):
    sel = t >= start
    ph = 2 * np.pi * f * t[sel]
    n = sel.sum()
    return 2 / n * (np.sum(y[sel] * np.sin(ph)) + 1j * np.sum(y[sel] * np.cos(ph)))


def _linear_error(model, h, step, velocity=False):
    fs, f0 = 2000.0, 8.0  # 250 samples per period
    t = np.arange(int(3 * fs)) / fs
    cmd = np.sin(2 * np.pi * f0 * t)
    out = (
        model.simulate(np.zeros_like(t), fs_hz=fs, velocity_command=cmd, max_step_s=step)
        if velocity
        else model.simulate(cmd, fs_hz=fs, max_step_s=step)
    )
    g = first_harmonic(out["motor-velocity"], t, f0, 2.0)
    # the first-order hold of a sampled sine has fundamental sinc²(f/fs), zero phase
    return abs(g / (h * np.sinc(f0 / fs) ** 2) - 1)


def test_linear_drive_simulation_converges_to_the_two_inertia_response_at_second_order():
    h = LIN.frequency_response([8.0], output="motor-velocity").h[0]
    # 2, 4, 8 internal steps per 0.5 ms sample
    errors = [_linear_error(linear_drive(), h, step) for step in (2.5e-4, 1.25e-4, 6.25e-5)]
    assert errors[0] < 1e-4  # around the default step: 1e-4 relative (0.001 dB)
    assert 3.0 < errors[0] / errors[1] < 5.0 and 3.0 < errors[1] / errors[2] < 5.0  # second order


def test_linear_servo_simulation_matches_the_closed_loop_formula():
    servo = VelocityServo(drive=linear_drive(), proportional_gain=0.03, integral_gain=0.3)
    s = 2j * np.pi * 8.0
    p = LIN.rational("motor-velocity", "current")(s)
    c = 0.03 + 0.3 / s
    h = p * c / (1 + p * c)
    assert _linear_error(servo, h, 2e-4, velocity=True) < 2e-4


def test_free_decay_comes_to_rest_and_stays_there():
    d = frictional_drive()
    out = d.simulate(
        np.zeros(3000), fs_hz=1000.0, initial={"motor-velocity": 50.0, "load-velocity": -20.0, "shaft-twist": 0.3}
    )
    moving = (out["motor-velocity"] != 0) | (out["load-velocity"] != 0)
    last = np.flatnonzero(moving)[-1]
    assert last < 1500  # at rest well within the record ...
    assert not moving[last + 1 :].any()  # ... exactly, for good
    assert np.ptp(out["shaft-twist"][last + 1 :]) == 0.0
    # static equilibrium: the residual spring torque is within both stiction limits
    assert abs(d.spring.evaluate(out["shaft-twist"][-1])) <= 0.03


@pytest.mark.parametrize(
    "make",
    [
        frictional_drive,
        lambda: get_nonlinear_axis("base").drive,
        lambda: frictional_drive(
            friction_motor=Friction(
                viscous_damping=5e-3, coulomb_torque=0.05, breakaway_torque=0.08, stribeck_velocity=0.5
            )
        ),
    ],
)
def test_energy_never_increases_without_input(make):
    d = make()
    out = d.simulate(
        np.zeros(4000), fs_hz=2000.0, initial={"motor-velocity": 50.0, "load-velocity": -20.0, "shaft-twist": 0.3}
    )
    e = d.energy(out["motor-velocity"], out["load-velocity"], out["shaft-twist"])
    # exact friction impulses dissipate; the rest is a second-order scheme whose energy
    # error is bounded by ~(ω dt)² ≈ 1e-4 of the energy, far below the dissipation per sample
    assert np.max(np.diff(e)) <= 1e-12 * e[0]
    assert e[-1] < 0.01 * e[0]


def test_drive_at_rest_stays_exactly_at_rest_below_breakaway():
    d = frictional_drive(
        friction_motor=Friction(viscous_damping=5e-3, coulomb_torque=0.05, breakaway_torque=0.08, stribeck_velocity=0.5)
    )
    cmd = np.full(2000, 0.079)  # Kt·i = 0.079 N·m: above Fc, below Fs
    out = d.simulate(cmd, fs_hz=1000.0)
    for key in ("motor-velocity", "load-velocity", "shaft-twist"):
        assert not np.any(out[key])  # no creep, no chattering: exactly zero


def test_stiction_keeps_a_sliding_drive_sliding_below_breakaway():
    d = frictional_drive(
        friction_motor=Friction(
            viscous_damping=5e-3, coulomb_torque=0.05, breakaway_torque=0.08, stribeck_velocity=0.5
        ),
        friction_load=Friction(viscous_damping=1e-3),
    )
    cmd = np.full(8000, 0.07)  # between Fc and Fs (8 s: 20 time constants)
    cmd[:100] = 0.2  # a kick above breakaway first
    out = d.simulate(cmd, fs_hz=1000.0)
    assert np.all(out["motor-velocity"][100:] > 0)
    # steady sliding: Kt i = (Bm + Bl) v + Fc + (Fs - Fc) exp(-v/vs)
    v = brentq(lambda v: 6e-3 * v + 0.05 + 0.03 * np.exp(-v / 0.5) - 0.07, 1.0, 10.0, xtol=1e-14)
    np.testing.assert_allclose(out["motor-velocity"][-1], v, rtol=1e-6)


def test_breakaway_happens_when_the_torque_reaches_static_friction():
    fs = 1000.0
    d = frictional_drive(
        friction_motor=Friction(viscous_damping=5e-3, coulomb_torque=0.05, breakaway_torque=0.08, stribeck_velocity=0.5)
    )
    t = np.arange(2000) / fs
    cmd = 0.1 * t  # current ramp 0.1 A/s, Kt = 1
    first = np.flatnonzero(d.simulate(cmd, fs_hz=fs)["motor-velocity"])[0]
    # Kt·i reaches Fs = 0.08 N·m at t = 0.8 s; motion starts within that sample interval
    assert t[first - 1] <= 0.8 + 1e-12 and t[first] >= 0.8


def test_no_chattering_in_stick_slip():
    fs, f0 = 1000.0, 1.0
    d = frictional_drive()
    t = np.arange(int(4 * fs)) / fs
    out = d.simulate(0.08 * np.sin(2 * np.pi * f0 * t), fs_hz=fs)
    w = out["motor-velocity"][int(fs) :]
    assert np.mean(w == 0) > 0.1  # it sticks for part of every period
    # runs of rest and of motion are all long (no step-to-step flipping), and the
    # direction reverses twice per period
    s = np.sign(w)
    starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])
    lengths = np.diff(np.r_[starts, s.size])
    assert lengths[1:-1].min() >= 10
    moving = s[starts][s[starts] != 0]
    assert np.count_nonzero(moving[1:] != moving[:-1]) in (5, 6)  # 3 periods


def _records(n=3):
    rng = np.random.default_rng(3)
    return np.cumsum(rng.standard_normal((n, 1500)), axis=1) * 0.05


@pytest.mark.parametrize(
    "model",
    [
        frictional_drive(
            friction_motor=Friction(
                viscous_damping=5e-3, coulomb_torque=0.05, breakaway_torque=0.08, stribeck_velocity=0.5
            )
        ),
        frictional_drive(spring=PiecewiseLinearSpring(inner_stiffness=0.0, outer_stiffness=2.0, breakpoint_twist=0.01)),
        VelocityServo(drive=frictional_drive(), proportional_gain=0.03, integral_gain=0.3),
    ],
)
def test_a_record_alone_gives_exactly_what_it_gives_inside_a_batch(model):
    # a record alone and a few together run on Python floats, _MIN_BATCH or more as one numpy batch:
    # the same arithmetic (np.exp and math.exp of the Stribeck term may differ in the last bit)
    rec = _records(_MIN_BATCH)
    batch = model.simulate(rec, fs_hz=1000.0)
    alone = model.simulate(rec[1], fs_hz=1000.0)
    pair = model.simulate(rec[1:3], fs_hz=1000.0)
    for key in model.outputs:
        scale = np.max(np.abs(batch[key][1])) + 1e-300
        np.testing.assert_allclose(alone[key], batch[key][1], rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(pair[key][0], alone[key])


def test_servo_velocity_command_is_batched_like_the_current():
    servo = VelocityServo(drive=frictional_drive(), proportional_gain=0.03, integral_gain=0.3)
    rec = _records()
    batch = servo.simulate(np.zeros_like(rec), fs_hz=1000.0, velocity_command=20 * rec)
    alone = servo.simulate(np.zeros(rec.shape[1]), fs_hz=1000.0, velocity_command=20 * rec[2])
    np.testing.assert_allclose(
        alone["motor-velocity"], batch["motor-velocity"][2], rtol=0, atol=1e-12 * np.abs(alone["motor-velocity"]).max()
    )


def test_command_is_a_first_order_hold():
    d = frictional_drive()
    rng = np.random.default_rng(5)
    cmd = rng.standard_normal(400) * 0.3
    cmd[0] = 0.0  # the same (flat) ramp from t = -1/fs at both rates
    coarse = d.simulate(cmd, fs_hz=1000.0, max_step_s=2.5e-4)  # 4 internal steps per sample
    fine_cmd = np.interp(np.arange(1597) / 4.0, np.arange(400), cmd)  # the same ramps, sampled 4x
    fine = d.simulate(fine_cmd, fs_hz=4000.0, max_step_s=2.5e-4)  # 1 internal step per sample
    assert np.any(coarse["motor-velocity"])
    for key in ("motor-velocity", "load-velocity", "shaft-twist"):
        np.testing.assert_allclose(coarse[key], fine[key][::4], rtol=0, atol=1e-12 * np.abs(coarse[key]).max())


def test_outputs_follow_the_plant_protocol():
    d = frictional_drive()
    cmd = np.linspace(-12.0, 12.0, 50)
    out = d.simulate(cmd, fs_hz=500.0)
    assert tuple(out) == d.outputs == PLANT_OUTPUTS == ("motor-velocity", "load-velocity", "shaft-twist", "current")
    assert all(v.shape == cmd.shape for v in out.values())
    np.testing.assert_array_equal(out["current"], np.clip(cmd, -5.0, 5.0))  # after the limiter


def test_linear_drive_follows_the_rig_hold_convention_like_lsim():
    # the command ramps from 0 at t = -1/fs to its first sample (rig convention); scipy's lsim
    # with linear interpolation on the extended record is the exact answer for a linear drive
    from scipy.signal import lsim

    fs = 1000.0
    rng = np.random.default_rng(9)
    cmd = rng.standard_normal(300)
    out = linear_drive().simulate(cmd, fs_hz=fs, max_step_s=5e-5)
    a, b, c, _ = LIN.matrices
    t = np.arange(-1, cmd.size) / fs
    _, y, _ = lsim((a, b[:, :1], c, np.zeros((3, 1))), np.r_[0.0, cmd], t - t[0], interp=True)
    for i, key in enumerate(("motor-velocity", "load-velocity", "shaft-twist")):
        # second-order scheme at 20 steps per sample: 1e-5 of the signal scale
        np.testing.assert_allclose(out[key], y[1:, i], rtol=0, atol=1e-5 * np.abs(y[:, i]).max())


def test_servo_integral_action_removes_the_friction_error():
    servo = VelocityServo(drive=frictional_drive(), proportional_gain=0.03, integral_gain=0.3)
    out = servo.simulate(np.zeros(8000), fs_hz=1000.0, velocity_command=np.full(8000, 5.0))
    np.testing.assert_allclose(out["motor-velocity"][-1], 5.0, rtol=1e-3)
    # the steady current balances viscous + Coulomb friction of both inertias
    np.testing.assert_allclose(out["current"][-1], 5.0 * 6e-3 + 0.08, rtol=1e-3)


def test_controller_response_is_pi():
    servo = get_nonlinear_axis("base").servo
    np.testing.assert_allclose(servo.controller_response([1.0]), 0.03 + 0.3 / (2j * np.pi), rtol=1e-14)


@pytest.mark.parametrize(
    "call,match",
    [
        (
            lambda d: d.simulate(np.zeros(1), fs_hz=1e3),
            r"current_a must have shape \(n,\) or \(n_records, n\) with n >= 2",
        ),
        (lambda d: d.simulate(np.zeros((2, 2, 2)), fs_hz=1e3), r"current_a must have shape"),
        (lambda d: d.simulate([0.0, np.nan], fs_hz=1e3), r"current_a must be finite"),
        (lambda d: d.simulate(["a", "b"], fs_hz=1e3), r"current_a must be an array of numbers"),
        (lambda d: d.simulate(np.zeros(4), fs_hz=0.0), r"fs_hz=0.0 must be finite and > 0 Hz"),
        (lambda d: d.simulate(np.zeros(4), fs_hz=1e3, max_step_s=-1.0), r"max_step_s=-1.0 must be finite and > 0 s"),
        (
            lambda d: d.simulate(np.zeros(4), fs_hz=1e3, initial={"motor-angle": 1.0}),
            r"initial\['motor-angle'\] is not a state",
        ),
        (lambda d: d.simulate(np.zeros(4), fs_hz=1e3, initial={"integrator": 1.0}), r"initial\['integrator'\] is not"),
        (
            lambda d: simulate_records(d, np.zeros(4), fs_hz=1e3, velocity_command=np.zeros(4)),
            r"velocity_command needs a VelocityServo",
        ),
        (
            lambda d: VelocityServo(drive=d, proportional_gain=0.1).simulate(
                np.zeros(4), fs_hz=1e3, velocity_command=np.zeros(5)
            ),
            r"velocity_command has shape \(5,\) but current_a has \(4,\)",
        ),
        (lambda d: VelocityServo(drive=d, proportional_gain=0.0), r"proportional_gain=0.0 must be finite and > 0"),
        (lambda d: VelocityServo(drive=d, proportional_gain=0.1, integral_gain=-1.0), r"integral_gain=-1.0 must be"),
        (lambda d: VelocityServo(drive="drive", proportional_gain=0.1), r"drive must be a NonlinearDrive, got str"),
        (
            lambda d: VelocityServo(drive=d, proportional_gain=0.1, integral_gain=1.0).controller_response([0.0, 1.0]),
            r"f_hz must not contain 0",
        ),
        (lambda d: linear_drive(spring=2.0), r"spring must be a CubicSpring or PiecewiseLinearSpring, got float"),
        (lambda d: linear_drive(friction_load=0.1), r"friction_load must be a Friction, got float"),
        (lambda d: linear_drive(limiter=10.0), r"limiter must be a Saturation or None, got float"),
        (lambda d: linear_drive(inertia_motor=0.0), r"inertia_motor=0.0 must be finite and > 0 kg·m²"),
        (lambda d: linear_drive(shaft_damping=-1.0), r"shaft_damping=-1.0 must be finite and >= 0"),
    ],
)
def test_invalid_simulation_input_is_rejected(call, match):
    with pytest.raises(ParameterError, match=match):
        call(frictional_drive())
