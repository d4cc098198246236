"""python-control FrequencyResponseData in and out: FRF.from_control against to_control, from_lti and python-control."""

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import FRF, DrivefreqError, ParameterError, get_axis


def test_to_control_then_from_control_round_trips():
    rng = np.random.default_rng(0)
    f = np.sort(rng.uniform(0, 1e3, 50))
    frf = FRF(f_hz=f, h=rng.normal(size=50) + 1j * rng.normal(size=50), input="torque", output="load-angle")
    back = FRF.from_control(frf.to_control())  # the quantities travel as the signal names
    assert (back.input, back.output) == ("torque", "load-angle")
    np.testing.assert_array_equal(back.h, frf.h)
    # Hz → rad/s → Hz: (2π f)/(2π) is f to within one rounding of each of the two operations
    np.testing.assert_allclose(back.f_hz, f, rtol=4 * np.finfo(float).eps, atol=0)
    assert back.metadata["source"] == "python-control"


def test_from_control_matches_from_lti_on_a_drive_model():
    # the same transfer function through python-control's FRD and through drivefreq's evaluation
    sys = get_axis("base").model.transfer_function("motor-velocity", "current")
    f = np.geomspace(0.5, 200, 60)
    frd = control.frd(sys, 2 * np.pi * f)
    a = FRF.from_control(frd, input="current", output="motor-velocity")
    b = FRF.from_lti(sys, f, input="current", output="motor-velocity")
    np.testing.assert_allclose(a.f_hz, f, rtol=4 * np.finfo(float).eps)
    # both evaluate the same rational function at s = jω, ω rounded once differently: ~1e-15 relative
    np.testing.assert_allclose(a.h, b.h, rtol=1e-12)


def test_mimo_channels_are_selected_by_index():
    w = np.array([1.0, 2.0, 4.0])
    data = np.arange(2 * 3 * 3).reshape(2, 3, 3) * (1 + 1j)
    frd = control.frd(data, w)
    frf = FRF.from_control(frd, input="current", output="load-velocity", input_index=2, output_index=1)
    np.testing.assert_array_equal(frf.h, data[1, 2, :])
    with pytest.raises(
        ParameterError,
        match=r"input_index=3 must be an integer in \[0, 2\] \(the system has 3 "
        r"inputs\)",
    ):
        FRF.from_control(frd, input="current", output="load-velocity", input_index=3)
    with pytest.raises(ParameterError, match=r"output_index=True must be an integer in \[0, 1\]"):
        FRF.from_control(frd, input="current", output="load-velocity", output_index=True)


def test_quantities_must_be_given_or_be_the_signal_names():
    frd = control.frd([1, 2j], [1.0, 2.0])
    with pytest.raises(ParameterError, match=r"the system's input 'u\[0\]' is no quantity name; give input="):
        FRF.from_control(frd)
    with pytest.raises(ParameterError, match=r"the system's output 'y\[0\]' is no quantity name; give output="):
        FRF.from_control(frd, input="current")
    with pytest.raises(ParameterError, match=r"input='volts' is not a known input quantity"):
        FRF.from_control(frd, input="volts", output="motor-velocity")


def test_rules_of_the_frf_apply():
    with pytest.raises(
        ParameterError,
        match=r"from_control needs a control\.FrequencyResponseData, got "
        r"TransferFunction \(evaluate other LTI systems with FRF\.from_lti\)",
    ):
        FRF.from_control(control.tf([1], [1, 1]), input="current", output="motor-velocity")
    # python-control keeps frequencies in the order given; drivefreq needs them increasing
    with pytest.raises(ParameterError, match=r"f_hz\[1\]=0\.159.* is not greater than the previous 0\.477"):
        FRF.from_control(control.frd([1, 2, 3], [3.0, 1.0, 2.0]), input="current", output="motor-velocity")
    with pytest.raises(ParameterError, match=r"h\[1\]=.*nan.* must be finite"):
        FRF.from_control(control.frd([1, np.nan], [1.0, 2.0]), input="current", output="motor-velocity")


def test_discrete_time_systems_keep_their_sample_time_and_metadata_is_added():
    frd = control.frd([1, 2j], [1.0, 2.0], dt=0.01)
    frf = FRF.from_control(frd, input="current", output="motor-velocity", metadata={"source": "bench 3", "x": "1"})
    assert dict(frf.metadata) == {"source": "bench 3", "control_dt_s": "0.01", "x": "1"}
    np.testing.assert_allclose(frf.omega, [1.0, 2.0], rtol=4 * np.finfo(float).eps)


names = st.sampled_from(["current", "torque", "motor-velocity", "load-angle", "u[0]", "", "x"])


@settings(max_examples=200, deadline=None)
@given(
    w=st.lists(st.floats(-10, 1e6) | st.sampled_from([np.nan, np.inf]), min_size=1, max_size=8),
    re_=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=8, max_size=8),
    inp=names | st.none(),
    out=names | st.none(),
    index=st.integers(-2, 2),
    dt=st.sampled_from([0, 0.01, True]),
)
def test_only_drivefreq_errors_escape_from_control(w, re_, inp, out, index, dt):
    try:
        frd = control.frd(np.array(re_[: len(w)], dtype=complex), np.array(w), dt=dt)
    except Exception:  # noqa: BLE001 - python-control refuses the system itself: nothing of ours to test
        return
    try:
        FRF.from_control(frd, input=inp, output=out, input_index=index)
    except DrivefreqError as exc:
        assert "\n" not in str(exc)
