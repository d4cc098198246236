"""Linear effects and models with effects (structural mode, delay, current-loop lag)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import AXES, ParameterError
from drivefreq.models.effects import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects, format_effect, parse_effect

DRIVE = AXES["base"].model


def test_structural_mode_is_antiresonance_then_resonance_with_unit_dc_gain():
    e = StructuralMode(f_hz=14.0, zeta=0.003, strength=0.2)
    f = np.linspace(5, 30, 25001)
    mag = np.abs(e.factor(f))
    assert abs(e.factor([0.0])[0] - 1) < 1e-15
    # lightly damped: the extremes sit at the natural frequencies (within 0.1 %)
    assert f[np.argmin(mag)] == pytest.approx(14.0 / np.sqrt(1.2), rel=1e-3)
    assert f[np.argmax(mag)] == pytest.approx(14.0, rel=1e-3)
    assert e.f_anti_hz == pytest.approx(14.0 / np.sqrt(1.2))
    # at high frequency the pair tends to (w_r/w_a)^2 = 1 + strength
    assert abs(e.factor([1e5])[0]) == pytest.approx(1.2, rel=1e-4)


def test_time_delay_is_unit_magnitude_linear_phase():
    e = TimeDelay(delay_s=2.5e-3)
    f = np.array([1.0, 10.0, 100.0])
    np.testing.assert_allclose(np.abs(e.factor(f)), 1.0, rtol=1e-15)
    np.testing.assert_allclose(np.angle(e.factor(f)), -2 * np.pi * f * 2.5e-3, rtol=1e-12)
    assert e.rational() is None


def test_current_loop_lag_is_minus_3_db_at_its_bandwidth():
    e = CurrentLoopLag(fc_hz=150.0)
    assert abs(e.factor([150.0])[0]) == pytest.approx(1 / np.sqrt(2), rel=1e-12)
    assert np.angle(e.factor([150.0])[0]) == pytest.approx(-np.pi / 4, rel=1e-12)


def test_with_effects_multiplies_current_responses_only():
    effects = (StructuralMode(f_hz=14, zeta=0.04), CurrentLoopLag(fc_hz=100), TimeDelay(delay_s=1e-3))
    m = WithEffects(model=DRIVE, effects=effects)
    f = np.logspace(0, 2, 40)
    expect = DRIVE.frequency_response(f, output="motor-velocity").h
    for e in effects:
        expect = expect * e.factor(f)
    np.testing.assert_allclose(m.frequency_response(f, output="motor-velocity").h, expect, rtol=1e-13)
    np.testing.assert_allclose(
        m.frequency_response(f, output="load-velocity", input="load-torque").h,
        DRIVE.frequency_response(f, output="load-velocity", input="load-torque").h,
    )
    assert m.structure == "two-inertia+structural-mode+current-loop-lag+time-delay"


def test_rational_of_rational_effects_matches_the_response():
    m = WithEffects(model=DRIVE, effects=(StructuralMode(f_hz=14, zeta=0.04), CurrentLoopLag(fc_hz=100)))
    f = np.logspace(0, 2, 40)
    np.testing.assert_allclose(
        m.rational("motor-velocity").response(f), m.frequency_response(f, output="motor-velocity").h, rtol=1e-9
    )
    with pytest.raises(ParameterError, match=r"effect 'time-delay' is not rational"):
        WithEffects(model=DRIVE, effects=(TimeDelay(delay_s=1e-3),)).rational("motor-velocity")
    with pytest.raises(ParameterError, match=r"effects must be Effect objects"):
        WithEffects(model=DRIVE, effects=("time-delay",))


@settings(max_examples=100, deadline=None)
@given(
    st.sampled_from(["structural-mode", "time-delay", "current-loop-lag"]),
    st.floats(0.01, 0.9),
    st.floats(0.1, 1000.0),
    st.floats(0.001, 5.0),
)
def test_effect_specs_round_trip(name, a, b, c):
    e = {
        "structural-mode": lambda: StructuralMode(f_hz=b, zeta=a, strength=c),
        "time-delay": lambda: TimeDelay(delay_s=a * 1e-2),
        "current-loop-lag": lambda: CurrentLoopLag(fc_hz=b),
    }[name]()
    back = parse_effect(format_effect(e))
    assert type(back) is type(e) and back.parameters() == e.parameters()


@pytest.mark.parametrize(
    "text,match",
    [
        ("", r"effect specification is empty"),
        ("backlash:gap=1", r"effect 'backlash' is not a linear effect"),
        ("time-delay:delay=1", r"effect 'time-delay' has no parameter 'delay'; use delay_s"),
        ("time-delay:delay_s", r"'delay_s' must be key=value"),
        ("time-delay:delay_s=fast", r"delay_s='fast' is not a number"),
        ("time-delay:delay_s=1,delay_s=2", r"parameter 'delay_s' given twice"),
        ("time-delay", r"effect 'time-delay' needs delay_s"),
        ("structural-mode:zeta=0.1", r"needs f_hz"),
        ("structural-mode:f_hz=14,zeta=1.5", r"zeta=1.5 must lie in \(0, 1\)"),
        ("current-loop-lag:fc_hz=-5", r"fc_hz=-5.0 must be finite and > 0 Hz"),
        ("time-delay:delay_s=-1", r"delay_s=-1.0 must be finite and >= 0 s"),
    ],
)
def test_bad_effect_specs_are_rejected(text, match):
    with pytest.raises(ParameterError, match=match):
        parse_effect(text)
