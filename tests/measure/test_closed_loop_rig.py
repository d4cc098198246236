"""The rig's closed-loop mode: against the independent simulator, the loop's own equations, and its rules.

The oracle (:mod:`tests.measure.test_closed_loop_oracle`) runs the digital
loop sample by sample with scipy; here the rig's records must equal it to the
precision of ``scipy.signal.lsim``. For what the oracle cannot do (a
fractional delay, a notch) the records are checked against the two equations
that define the loop: the recorded command is the Tustin controller applied
to the recorded velocity error (``scipy.signal.lfilter``), and the recorded
velocity is the plant driven by the delayed first-order hold of the command
(``scipy.signal.lsim`` on a grid that holds the hold's corners).
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest
import scipy.signal as sig

import drivefreq.models.controllers
from drivefreq import DataError, ParameterError, TwoInertiaDrive
from drivefreq.measure import (
    Accelerometer,
    ClosedLoop,
    CurrentSensor,
    Recording,
    Rig,
    Tachometer,
    frf_from_recording,
    hold_factor,
    multisine,
    random_noise,
    run_test,
)
from drivefreq.models import Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI, parse_controller
from tests.measure.test_closed_loop_oracle import FS, KP, PLANT, TI, H, oracle_channels, plant_matrices

MODEL = TwoInertiaDrive(**PLANT, gear_ratio=1.0)
NOISE = 0.3


def _noise(seed: int, n: int, sd: float) -> np.ndarray:
    """The first sensor noise the rig draws from ``rng=seed`` (Rig.run: float32, sensor by sensor)."""
    return (np.random.default_rng(seed).standard_normal(n, dtype=np.float32) * np.float32(sd)).astype(float)


def _rig(controller: Controller, excite: str = "current", **kw) -> Rig:
    return Rig(
        plant=MODEL,
        sensors=(Tachometer(noise_rad_s=NOISE), CurrentSensor()),
        loop=ClosedLoop(controller=controller, excite=excite),
        **kw,
    )


@pytest.mark.parametrize("excite", ["current", "reference"])
@pytest.mark.parametrize("delay_samples", [0, 1, 2])
def test_records_equal_the_independent_simulator(excite, delay_samples):
    lag_hz = 300.0
    controller = Controller(
        pi=VelocityPI(kp=KP, ti_s=TI),
        current_loop=CurrentLoopLag(fc_hz=lag_hz),
        delay=TimeDelay(delay_s=delay_samples * H) if delay_samples else None,
    )
    quantity = "current" if excite == "current" else "velocity-command"
    exc = random_noise(fs_hz=FS, n_samples=8000, f_hi_hz=200.0, amplitude_a=1.0, rng=0, quantity=quantity)
    rec = _rig(controller, excite).run(exc, rng=7)
    u, y, current = oracle_channels(
        exc.values, _noise(7, 8000, NOISE), excite=excite, delay_samples=delay_samples, lag_hz=lag_hz
    )
    # lsim's own rounding (it integrates the same hold with scipy's expm) is ~1e-11 of the peak
    for name, expected in (("i_cmd", u), ("tach", y), ("i_meas", current)):
        np.testing.assert_allclose(rec.channel(name), expected, rtol=0, atol=1e-9 * np.max(np.abs(expected)))
    np.testing.assert_array_equal(rec.channel("r"), exc.values)


def test_a_fractional_delay_and_a_notch_obey_the_loop_equations():
    tau = 0.6 * H  # no whole sample: the hold's look-ahead is solved for
    notch = Notch(f_hz=9.6, width_hz=6.0, depth_db=-12.0)
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI), notches=(notch,), delay=TimeDelay(delay_s=tau))
    exc = random_noise(fs_hz=FS, n_samples=4000, f_hi_hz=200.0, amplitude_a=1.0, rng=1)
    rec = _rig(controller).run(exc, rng=3)
    # 1. the command is the Tustin controller on the recorded velocity error (the noise included)
    num, den = np.polymul([KP * TI, KP], notch.rational().num), np.polymul([TI, 0.0], notch.rational().den)
    bz, az = sig.bilinear(num, den, fs=FS)
    np.testing.assert_allclose(
        rec.channel("i_cmd") - exc.values,
        sig.lfilter(bz, az, -rec.channel("tach")),
        rtol=0,
        atol=1e-9 * np.max(np.abs(rec.channel("i_cmd"))),
    )
    # 2. the velocity is the plant driven by the command's hold, delayed: on a grid of h/5 the delayed hold's
    # corners (k + 0.6) h are grid points, so lsim's linear interpolation is exact
    a, b, c = plant_matrices()
    t_fine = np.arange(-5, 5 * exc.values.size) * (H / 5)
    corners = np.r_[-H, np.arange(exc.values.size) * H] + tau
    w = np.interp(t_fine, corners, np.r_[0.0, rec.channel("i_cmd")], left=0.0)
    _, y, _ = sig.lsim(sig.StateSpace(a, b, c[:1], np.zeros((1, 1))), w, t_fine - t_fine[0])
    expected = y[5::5] + _noise(3, exc.values.size, NOISE)
    np.testing.assert_allclose(rec.channel("tach"), expected, rtol=0, atol=1e-8 * np.max(np.abs(expected)))


def test_a_hidden_delay_and_the_controllers_add_up_in_the_loop():
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI), delay=TimeDelay(delay_s=H))
    exc = random_noise(fs_hz=FS, n_samples=3000, f_hi_hz=200.0, amplitude_a=1.0, rng=2)
    both = _rig(controller, hidden=(TimeDelay(delay_s=H),)).run(exc, rng=4)
    u, y, _ = oracle_channels(exc.values, _noise(4, 3000, NOISE), delay_samples=2)
    np.testing.assert_allclose(both.channel("i_cmd"), u, rtol=0, atol=1e-9 * np.max(np.abs(u)))
    assert both.metadata["hidden"] == f"time-delay:delay_s={H!r}"


def test_the_recording_says_what_the_loop_was():
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI))
    exc = random_noise(fs_hz=FS, n_samples=2048, f_hi_hz=200.0, amplitude_a=2.0, rng=0, quantity="velocity-command")
    rig = Rig(
        plant=MODEL,
        sensors=(Tachometer(name="fb"), Tachometer(name="tach2", quantization_rad_s=0.01), Accelerometer()),
        loop=ClosedLoop(controller=controller, excite="reference", feedback="fb", reference_name="w_ref"),
    )
    rec = rig.run(exc, rng=1)
    assert dict(rec.quantities) == {
        "w_ref": "velocity-command",
        "i_cmd": "current",
        "fb": "motor-velocity",
        "tach2": "motor-velocity",
        "accel": "load-angle",
    }
    meta = rec.metadata
    assert (meta["controller"], meta["loop.excite"], meta["reference_channel"], meta["feedback_channel"]) == (
        controller.describe(),
        "reference",
        "w_ref",
        "fb",
    )
    assert meta["command_channel"] == "i_cmd" and meta["command_hold"] == "first-order"
    # a second tachometer with quantization records the same velocity, rounded
    np.testing.assert_allclose(rec.channel("tach2"), rec.channel("fb"), atol=0.005 + 1e-12)


def test_run_test_in_closed_loop_gives_the_three_channel_frf_and_the_loop_functions():
    controller = Controller(
        pi=VelocityPI(kp=KP, ti_s=TI),
        notches=(Notch(f_hz=30.0, width_hz=10.0, depth_db=-6.0),),
        current_loop=CurrentLoopLag(fc_hz=300.0),
        delay=TimeDelay(delay_s=0.7 * H),
    )
    rig = _rig(controller)
    test = run_test(rig, current_limit_a=10.0, amplitude_pct=2.0, duration_s=30.0, nperseg=4096, f_max_hz=100.0)
    # the estimate from the command is the plant with the current loop and the delay, and the hold: its 95 %
    # regions hold the rig's response at ~95 % of the 204 lines (≥ 90 %: a right region fails with p < 0.3 %)
    truth = rig.response(test.frf.f_hz, sensor="tach").h * hold_factor(test.frf.f_hz, FS)
    assert np.mean(test.frf.covers(truth)) >= 0.9
    assert test.frf.chain.estimator == "three-channel" and test.frf.metadata["loop.excite"] == "current"
    assert test.frf.chain.command_hold == "first-order" and test.frf.metadata["reference_channel"] == "r"
    assert test.loop is not None and test.loop.excite == "current"
    np.testing.assert_allclose(test.loop.sensitivity.h + test.loop.complementary.h, 1.0, atol=1e-12)
    assert test.loop.sensitivity.chain.command_hold is None  # S and T are no plant FRFs
    ref = run_test(
        _rig(controller, "reference"),
        current_limit_a=10.0,
        excitation="multisine",
        amplitude_rad_s=2.0,
        duration_s=6.0,
        period_samples=2048,
        f_max_hz=100.0,
    )
    assert ref.periodic is not None and ref.frf.metadata["amplitude_rad_s"] == "2.0"
    assert "amplitude_pct" not in ref.frf.metadata and ref.loop.complementary.input == "velocity-command"
    with pytest.raises(ParameterError, match=r"an excitation at the velocity reference needs amplitude_rad_s"):
        run_test(_rig(controller, "reference"), current_limit_a=10.0, duration_s=1.0)
    with pytest.raises(
        ParameterError,
        match=r"amplitude_rad_s=2.0 is the level of an excitation at the velocity "
        r"reference of a closed loop; this test excites the current",
    ):
        run_test(rig, current_limit_a=10.0, duration_s=1.0, amplitude_rad_s=2.0)


def test_frf_from_a_closed_loop_recording_with_its_reference():
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI))
    exc = random_noise(fs_hz=FS, n_samples=16384, f_hi_hz=200.0, amplitude_a=0.5, rng=0)
    rec = _rig(controller).run(exc, rng=1)
    res = frf_from_recording(rec, input="i_cmd", output="tach", reference="r", loop_functions=True, nperseg=2048)
    assert res.frf.chain.estimator == "three-channel" and res.frf.metadata["loop"] == "closed"
    assert res.frf.metadata["reference_channel"] == "r" and res.frf.metadata["loop.excite"] == "current"
    assert res.frf.metadata["controller"] == controller.describe()
    assert res.frf.metadata["quality.reference"] == "0 spikes, 0 missing, 0 held"
    assert res.loop.sensitivity.input == "current" and res.loop.sensitivity.output == "current"
    ms = multisine(fs_hz=FS, period_samples=2048, n_periods=4, f_lo_hz=1.0, f_hi_hz=150.0, amplitude_a=0.5, rng=0)
    periodic = frf_from_recording(
        _rig(controller).run(ms, rng=1),
        input="i_cmd",
        output="tach",
        reference="r",
        period_samples=2048,
        drop_periods=1,
        f_hi_hz=100.0,
        loop_functions=True,
    )
    assert periodic.frf.metadata["method"] == "periodic" and periodic.frf.f_hz[-1] <= 100.0
    assert periodic.loop.sensitivity.f_hz[-1] <= 100.0 and periodic.periodic.n_periods == 3


def test_frf_from_recording_rejects_what_does_not_go_with_a_reference():
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI))
    exc = random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=200.0, amplitude_a=0.5, rng=0)
    rec = _rig(controller).run(exc, rng=1)
    with pytest.raises(ParameterError, match=r"loop_functions=True needs a reference channel"):
        frf_from_recording(rec, input="i_cmd", output="tach", loop_functions=True)
    with pytest.raises(ParameterError, match=r"reference_quantity='current' needs a reference channel"):
        frf_from_recording(rec, input="i_cmd", output="tach", reference_quantity="current")
    with pytest.raises(ParameterError, match=r"estimator='H2': with a reference channel the FRF is the three-channel"):
        frf_from_recording(rec, input="i_cmd", output="tach", reference="r", estimator="H2")
    with pytest.raises(
        ParameterError,
        match=r"the reference 'tach' records 'motor-velocity'; an excitation of a "
        r"velocity loop is added to the current command",
    ):
        frf_from_recording(rec, input="i_cmd", output="i_meas", reference="tach", nperseg=1024)
    with pytest.raises(
        ParameterError,
        match=r"S and T need the current command the excitation was added to as the "
        r"input: channel 'i_cmd' of the recording, not 'i_meas'",
    ):
        frf_from_recording(rec, input="i_meas", output="tach", reference="r", loop_functions=True, nperseg=1024)
    ref = _rig(controller, "reference").run(
        random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=200.0, amplitude_a=0.5, rng=0, quantity="velocity-command"),
        rng=1,
    )
    with pytest.raises(
        ParameterError,
        match=r"S and T need the fed-back velocity as the output: channel 'tach' of "
        r"the recording, not 'i_meas'",
    ):
        frf_from_recording(
            ref,
            input="i_cmd",
            output="i_meas",
            output_quantity="current",
            reference="r",
            loop_functions=True,
            nperseg=1024,
        )
    bare = Recording(
        channels={k: ref.channel(k) for k in ("r", "i_cmd", "tach")},
        fs_hz=FS,
        quantities={"tach": "motor-velocity"},
        source="drive.csv",
    )
    with pytest.raises(
        DataError,
        match=r"drive.csv: the reference channel 'r' has no stated quantity; say where the "
        r"excitation entered",
    ):
        frf_from_recording(bare, input="i_cmd", output="tach", reference="r", loop_functions=True, nperseg=1024)
    said = frf_from_recording(
        bare,
        input="i_cmd",
        output="tach",
        reference="r",
        loop_functions=True,
        nperseg=1024,
        reference_quantity="velocity-command",
    )
    assert said.loop.excite == "reference"


def test_rejected_closed_loops():
    controller = Controller(pi=VelocityPI(kp=KP, ti_s=TI))
    with pytest.raises(ParameterError, match=r"controller must be a drivefreq.models.Controller, got VelocityPI"):
        ClosedLoop(controller=controller.pi)
    with pytest.raises(ParameterError, match=r"excite='torque' must be one of"):
        ClosedLoop(controller=controller, excite="torque")
    with pytest.raises(ParameterError, match=r"sensor name='r,1' must be non-empty, without commas"):
        ClosedLoop(controller=controller, reference_name="r,1")
    loop = ClosedLoop(controller=controller)
    with pytest.raises(ParameterError, match=r"loop must be a ClosedLoop or None, got Controller"):
        Rig(plant=MODEL, loop=controller)
    with pytest.raises(
        ParameterError,
        match=r"the loop feeds back the tachometer 'tach', which the rig does not "
        r"have \(its tachometers: none\)",
    ):
        Rig(plant=MODEL, sensors=(CurrentSensor(),), loop=loop)
    with pytest.raises(ParameterError, match=r"the fed-back tachometer 'tach' has ripple or quantization"):
        Rig(plant=MODEL, sensors=(Tachometer(quantization_rad_s=0.1),), loop=loop)
    with pytest.raises(ParameterError, match=r"reference_name='i_meas' is already a channel of the rig"):
        Rig(
            plant=MODEL,
            sensors=(Tachometer(), CurrentSensor()),
            loop=ClosedLoop(controller=controller, reference_name="i_meas"),
        )
    with pytest.raises(
        ParameterError,
        match=r"the velocity loop drives the current; input='load-torque' cannot "
        r"close it",
    ):
        Rig(plant=MODEL, input="load-torque", loop=loop)

    class Spinning:
        outputs = ("motor-velocity",)

        def simulate(self, current_a, *, fs_hz):
            return {"motor-velocity": np.cumsum(current_a) / fs_hz}

    with pytest.raises(
        ParameterError,
        match=r"the closed loop is simulated as one linear system; a time-domain "
        r"plant cannot run in it",
    ):
        Rig(plant=Spinning(), loop=loop)
    exc = random_noise(fs_hz=FS, n_samples=256, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    with pytest.raises(
        ParameterError,
        match=r"the excitation drives 'current' but the loop excites 'reference': "
        r"'velocity-command'",
    ):
        Rig(plant=MODEL, loop=ClosedLoop(controller=controller, excite="reference")).run(exc, rng=0)


def test_an_ill_posed_loop_is_refused():
    control = pytest.importorskip("control")
    # a static plant, velocity = d · current, and a Tustin PI with feedthrough d_K = kp + ki h/2: 1 + d_K d = 0
    d_k = KP + KP / TI * H / 2
    plant = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 1)),
        np.zeros((1, 0)),
        [[-1.0 / d_k]],
        inputs=["current"],
        outputs=["motor-velocity"],
    )
    rig = Rig(plant=plant, loop=ClosedLoop(controller=Controller(pi=VelocityPI(kp=KP, ti_s=TI))))
    exc = random_noise(fs_hz=FS, n_samples=256, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    with pytest.raises(ParameterError, match=r"the loop is not well posed"):
        rig.run(exc, rng=0)


def test_parse_controller_reads_the_cli_syntax():
    c = parse_controller(
        "kp=0.25,ti_s=0.05,notch_hz=9.6,notch_width_hz=5,notch_depth_db=-10,current_loop_hz=500,delay_s=0.00025"
    )
    assert (c.pi.kp, c.pi.ti_s, c.notches[0].f_hz, c.notches[0].width_hz, c.notches[0].depth_db) == (
        0.25,
        0.05,
        9.6,
        5.0,
        -10.0,
    )
    assert c.current_loop.fc_hz == 500.0 and c.delay.delay_s == 0.00025
    assert parse_controller("kp=0.1,ki=2").pi.integral_gain == 2.0
    assert parse_controller("kp=0.1").pi.integral_gain == 0.0  # a P controller
    for text, match in (
        ("kp=a", r"kp='a' is not a number"),
        ("kp=1,foo=2", r"unknown controller key 'foo'"),
        ("ti_s=1", r"the controller needs kp"),
        (
            "kp=1,notch_hz=3",
            r"a notch needs notch_hz, "
            r"notch_width_hz, notch_depth_db together",
        ),
        ("kp=1,kp=2", r"parameter 'kp' given twice"),
        ("kp", r"'kp' must be key=value"),
        ("kp=-1", r"kp=-1.0 must be finite and > 0"),
        (None, r"the controller is empty"),
    ):
        with pytest.raises(ParameterError, match=match):
            parse_controller(text)


def test_the_controller_module_examples_run():
    result = doctest.testmod(drivefreq.models.controllers, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
