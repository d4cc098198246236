"""Two-inertia drive (paper eq. 2-3): closed forms, the paper's factors, passivity."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import AXES, ParameterError, TwoInertiaDrive, parse

BASE = AXES["base"].model


def make(**over):
    kw = dict(
        inertia_motor=2e-3,
        inertia_load=3e-3,
        damping_motor=0.02,
        damping_load=0.005,
        stiffness=4.0,
        shaft_damping=0.01,
        torque_constant=0.8,
    )
    kw.update(over)
    return TwoInertiaDrive(**kw)


def test_dc_gain_is_kt_over_total_damping():
    d = make()
    assert d.dc_gain("motor-velocity") == pytest.approx(0.8 / 0.025, rel=1e-12)
    assert d.dc_gain("load-velocity") == pytest.approx(0.8 / 0.025, rel=1e-12)
    # load torque: 1/(Bm+Bl) on both velocities
    assert d.dc_gain("motor-velocity", "load-torque") == pytest.approx(1 / 0.025, rel=1e-12)


def test_antiresonance_is_sqrt_k_over_jl_and_zero_of_wm_ic():
    d = make()
    ar = d.antiresonance()
    assert ar.f_hz == pytest.approx(np.sqrt(4.0 / 3e-3) / (2 * np.pi), rel=1e-12)
    assert ar.zeta == pytest.approx((0.005 + 0.01) / (2 * np.sqrt(4.0 * 3e-3)), rel=1e-12)
    zeros = d.rational("motor-velocity", "current").zeros
    np.testing.assert_allclose(np.sort(np.abs(zeros)), [2 * np.pi * ar.f_hz] * 2, rtol=1e-10)


def test_load_velocity_zero_is_k_over_c():
    d = make()
    zeros = d.rational("load-velocity", "current").zeros
    np.testing.assert_allclose(zeros, [-4.0 / 0.01], rtol=1e-12)


def test_closed_form_transfer_functions_match_state_space_response():
    # The polynomials of eq. 2 (closed form) against the state-space matrices
    # (independent assembly of the equations of motion): agree to roundoff.
    d = make()
    f = np.logspace(-1, 2.5, 200)
    resp = d.response(f)
    for i_out, out in enumerate(d.outputs):
        for i_in, inp in enumerate(d.inputs):
            np.testing.assert_allclose(d.rational(out, inp).response(f), resp[i_out, i_in], rtol=1e-9)


def test_base_axis_reproduces_paper_eq3_factors():
    # Paper eq. 3: Wm/Ic = 26.7[0.10,44.7]/((20.7)[0.29,60.1]), Wl/Ic = 26.7(222)/(same).
    paper_m = parse("26.7[0.10,44.7]/((20.7)[0.29,60.1])")
    paper_l = parse("26.7(222)/((20.7)[0.29,60.1])")
    fm = BASE.factored("motor-velocity", "current")
    fl = BASE.factored("load-velocity", "current")
    rel = 0.015  # the tolerance: every factor within 1.5 %
    assert fm.gain == pytest.approx(26.7, rel=0.01)  # DC gain within 1 %
    assert fl.gain == pytest.approx(26.7, rel=0.01)
    for got, want in ((fm, paper_m), (fl, paper_l)):
        np.testing.assert_allclose(got.den_real, want.den_real, rtol=rel)
        np.testing.assert_allclose(np.array(got.den_quad), np.array(want.den_quad), rtol=rel)
        np.testing.assert_allclose(got.num_real, want.num_real, rtol=rel)
        # the zero damping 0.10 is given with two digits: 0.1007 is within 1.5 %
        np.testing.assert_allclose(np.array(got.num_quad), np.array(want.num_quad), rtol=rel)


def test_base_axis_modes_match_paper_text():
    rigid, tors = BASE.modes()
    assert rigid.name == "rigid-body" and tors.name == "torsional"
    assert rigid.tau_s == pytest.approx(0.048, rel=0.03)  # "approximately 1/20.7 = 48 ms"
    assert tors.f_hz == pytest.approx(9.6, rel=0.01)  # "60 rad/s = 9.6 Hz"
    assert tors.zeta == pytest.approx(0.29, rel=0.015)


def test_shaft_twist_is_velocity_difference_integrated():
    d = make()
    f = np.linspace(0.5, 80, 50)
    s = 2j * np.pi * f
    for inp in d.inputs:
        twist = d.frequency_response(f, output="shaft-twist", input=inp).h
        wm = d.frequency_response(f, output="motor-velocity", input=inp).h
        wl = d.frequency_response(f, output="load-velocity", input=inp).h
        np.testing.assert_allclose(twist, (wm - wl) / s, rtol=1e-10)


def test_angle_and_acceleration_outputs_are_derivative_relatives():
    d = make()
    f = np.array([0.3, 3.0, 30.0])
    s = 2j * np.pi * f
    v = d.frequency_response(f, output="motor-velocity").h
    np.testing.assert_allclose(d.frequency_response(f, output="motor-angle").h, v / s, rtol=1e-12)
    np.testing.assert_allclose(d.frequency_response(f, output="motor-acceleration").h, v * s, rtol=1e-12)
    np.testing.assert_allclose(d.rational("motor-angle", "current").response(f), v / s, rtol=1e-9)


def test_python_control_objects_agree_with_numpy_response():
    d = make()
    f = np.logspace(0, 2, 20)
    sys = d.state_space()
    assert list(sys.input_labels) == ["current", "load-torque"]
    assert list(sys.output_labels) == ["motor-velocity", "load-velocity", "shaft-twist"]
    resp = sys(2j * np.pi * f)
    np.testing.assert_allclose(resp, d.response(f), rtol=1e-10)
    g = d.transfer_function("load-velocity", "current")
    np.testing.assert_allclose(g(2j * np.pi * f), d.frequency_response(f, output="load-velocity").h, rtol=1e-10)


def test_torsional_frequency_uses_effective_inertia_for_undamped_drive():
    # Undamped drive with dampings -> 0: torsional w^2 = k (Jm+Jl)/(Jm Jl).
    d = make(damping_motor=0.0, damping_load=0.0, shaft_damping=0.0)
    w = np.sqrt(4.0 * (2e-3 + 3e-3) / (2e-3 * 3e-3))
    assert d.mode("torsional").f_hz == pytest.approx(w / (2 * np.pi), rel=1e-12)
    assert d.mode("torsional").zeta == pytest.approx(0.0, abs=1e-12)
    assert d.modes()[0].tau_s == float("inf")
    assert d.dc_gain("motor-velocity") == float("inf")


def test_overdamped_drive_reports_torsional_pair_with_zeta_above_one():
    d = make(shaft_damping=5.0)
    tors = d.mode("torsional")
    assert tors.zeta > 1
    rigid = d.mode("rigid-body")
    poles = np.sort(np.abs(d.poles().real))
    assert -1 / rigid.tau_s == pytest.approx(-poles[0], rel=1e-9)
    assert (2 * np.pi * tors.f_hz) ** 2 == pytest.approx(poles[1] * poles[2], rel=1e-9)


def test_load_side_values_scale_with_gear_ratio_squared():
    d = make(gear_ratio=50.0)
    ls = d.load_side()
    assert ls["inertia_load"] == pytest.approx(3e-3 * 2500)
    assert ls["stiffness"] == pytest.approx(4.0 * 2500)
    assert ls["torque_constant"] == pytest.approx(0.8 * 50)


def test_rigid_approximation_matches_at_low_frequency():
    d = make()
    r = d.rigid()
    f = np.array([0.01, 0.05])
    np.testing.assert_allclose(
        r.frequency_response(f, output="motor-velocity").h,
        d.frequency_response(f, output="motor-velocity").h,
        rtol=2e-3,
    )


positive = st.floats(1e-4, 1e2, allow_nan=False, allow_infinity=False)
nonneg = st.one_of(st.just(0.0), st.floats(1e-5, 1e1))


@settings(max_examples=150, deadline=None)
@given(
    jm=positive,
    jl=positive,
    bm=nonneg,
    bl=nonneg,
    k=positive,
    c=nonneg,
    kt=positive,
    f=st.lists(st.floats(1e-3, 1e4), min_size=1, max_size=20),
)
def test_collocated_mobility_is_passive(jm, jl, bm, bl, k, c, kt, f):
    d = TwoInertiaDrive(
        inertia_motor=jm,
        inertia_load=jl,
        damping_motor=bm,
        damping_load=bl,
        stiffness=k,
        shaft_damping=c,
        torque_constant=kt,
    )
    h = d.rational("motor-velocity", "current").response(np.sort(f))
    # Re Wm/Ic >= 0 up to roundoff relative to |h|
    assert np.all(h.real >= -1e-9 * np.abs(h))


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("inertia_motor", 0.0, r"inertia_motor=0.0 must be finite and > 0 kg·m²"),
        ("inertia_load", -1.0, r"inertia_load=-1.0 must be finite and > 0"),
        ("stiffness", float("nan"), r"stiffness=nan must be finite"),
        ("damping_motor", -0.1, r"damping_motor=-0.1 must be finite and >= 0 N·m·s/rad"),
        ("shaft_damping", "a lot", r"shaft_damping='a lot' must be a real number"),
        ("torque_constant", True, r"torque_constant=True must be a real number"),
        ("gear_ratio", 0, r"gear_ratio=0.0 must be finite and > 0"),
    ],
)
def test_invalid_parameters_are_rejected_with_the_rule(field, value, match):
    with pytest.raises(ParameterError, match=match):
        make(**{field: value})


def test_unknown_channel_names_are_rejected():
    d = make()
    with pytest.raises(ParameterError, match=r"input='wrist-force' is not an input of the two-inertia model"):
        d.frequency_response([1.0], output="motor-velocity", input="wrist-force")
    with pytest.raises(ParameterError, match=r"output='yaw-angle' is not an output of the two-inertia model"):
        d.frequency_response([1.0], output="yaw-angle")
    with pytest.raises(ParameterError, match=r"not a known output quantity"):
        d.frequency_response([1.0], output="motor-speed")
    with pytest.raises(ParameterError, match=r"integrates 'motor-velocity': f_hz must not contain 0"):
        d.frequency_response([0.0, 1.0], output="motor-angle")
    with pytest.raises(ParameterError, match=r"has no mode 'sway'"):
        d.mode("sway")


def test_models_are_frozen():
    d = make()
    with pytest.raises(AttributeError):
        d.stiffness = 3.0  # type: ignore[misc]
    a = d.matrices[0]
    with pytest.raises(ValueError):
        a[0, 0] = 1.0
