"""Controllers: closed forms of the PI and the notch, their python-control conversion, and every error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivefreq.design import Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI
from drivefreq.errors import ParameterError

F = np.logspace(-1, 3, 97)


def test_pi_is_kp_plus_ki_over_jw_with_ki_from_ti():
    pi = VelocityPI(kp=0.2, ti_s=0.05)
    w = 2 * np.pi * F
    np.testing.assert_allclose(pi.response(F), 0.2 + (0.2 / 0.05) / (1j * w), rtol=1e-14)
    assert pi.integral_gain == pytest.approx(4.0) and pi.integral_time_s == pytest.approx(0.05)
    # the corner 1/(2π ti) is where the PI's phase is -45°
    assert np.degrees(np.angle(pi.response([pi.corner_hz])[0])) == pytest.approx(-45.0, abs=1e-9)


def test_pi_given_by_ki_equals_the_same_pi_given_by_ti():
    a, b = VelocityPI(kp=0.2, ki=4.0), VelocityPI(kp=0.2, ti_s=0.05)
    np.testing.assert_allclose(a.response(F), b.response(F), rtol=1e-14)
    assert a.as_dict() == pytest.approx(b.as_dict())


def test_p_controller_is_flat_and_allows_0_hz():
    p = VelocityPI(kp=0.3)
    assert p.integral_time_s == math.inf and p.corner_hz == 0.0
    np.testing.assert_array_equal(p.response([0.0, 1.0]), [0.3, 0.3])
    assert p.as_dict()["ti_s"] is None and VelocityPI(kp=0.3, ki=0.0).integral_gain == 0.0


def test_notch_depth_width_and_unit_gain_far_away():
    n = Notch(f_hz=10.0, width_hz=8.0, depth_db=-20.0)
    assert n.zeta_pole == pytest.approx(0.4) and n.zeta_zero == pytest.approx(0.04)
    assert 20 * np.log10(abs(n.response([10.0])[0])) == pytest.approx(-20.0, abs=1e-12)
    np.testing.assert_allclose(np.abs(n.response([1e-3, 1e6])), [1.0, 1.0], atol=1e-6)


def test_notch_width_is_the_distance_of_the_half_power_points_of_a_deep_notch():
    # with ζz → 0 the notch |1-r²|/|1-r²+2jζp r| is 1/√2 where |1-r²| = 2ζp r: r₂ - r₁ = 2ζp exactly
    n = Notch.from_damping(50.0, zeta_zero=1e-9, zeta_pole=0.3)
    f = np.linspace(20.0, 100.0, 400001)
    half = f[np.abs(n.response(f)) <= 1 / np.sqrt(2)]
    assert half[-1] - half[0] == pytest.approx(n.width_hz, rel=1e-4)  # grid step 2e-4 Hz


def test_notch_from_damping_round_trips():
    n = Notch.from_damping(9.61, zeta_zero=0.29, zeta_pole=1.0)
    assert (n.zeta_zero, n.zeta_pole) == pytest.approx((0.29, 1.0))
    assert n.as_dict()["width_hz"] == pytest.approx(19.22)


def test_controller_is_the_product_of_its_elements_with_the_exact_delay():
    pi, n = VelocityPI(kp=0.1, ti_s=0.1), Notch(f_hz=20.0, width_hz=10.0, depth_db=-12.0)
    lag, delay = CurrentLoopLag(fc_hz=300.0), TimeDelay(delay_s=1e-3)
    c = Controller(pi=pi, notches=(n,), current_loop=lag, delay=delay)
    w = 2 * np.pi * F
    expected = pi.response(F) * n.response(F) / (1j * w / (2 * np.pi * 300.0) + 1) * np.exp(-1j * w * 1e-3)
    np.testing.assert_allclose(c.response(F), expected, rtol=1e-12)
    assert c.with_pi(VelocityPI(kp=1.0)).notches == (n,)
    assert c.with_notch(n).notches == (n, n)
    assert Controller(pi=pi, notches=n).notches == (n,)  # a single notch is accepted as it is
    text = c.describe()
    assert "notch 20 Hz" in text and "current loop 300 Hz" in text and "delay 1 ms" in text


def test_to_control_matches_the_response_and_only_approximates_the_delay():
    control = pytest.importorskip("control")
    c = Controller(
        pi=VelocityPI(kp=0.1, ti_s=0.1),
        notches=(Notch(f_hz=20.0, width_hz=10.0, depth_db=-12.0),),
        current_loop=CurrentLoopLag(fc_hz=300.0),
    )
    tf = c.to_control()
    np.testing.assert_allclose(tf(2j * np.pi * F), c.response(F), rtol=1e-10)
    d = Controller(pi=c.pi, delay=TimeDelay(delay_s=1e-3))
    f = F[1 / (np.pi * 1e-3) >= F]  # ωτ <= 2, where the order-3 Padé is within 0.1°
    ratio = d.to_control()(2j * np.pi * f) / d.response(f)
    np.testing.assert_allclose(np.abs(ratio), 1.0, rtol=1e-12)  # Padé is all-pass
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.1
    assert isinstance(tf, control.TransferFunction)
    assert len(d.to_control(pade_order=6).den[0][0]) == 1 + 1 + 6  # PI pole and 6 Padé poles


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": 0.0}, r"kp=0.0 must be finite and > 0 A·s/rad"),
        ({"kp": 1.0, "ti_s": 0.1, "ki": 2.0}, r"give ti_s or ki, not both"),
        ({"kp": 1.0, "ti_s": -1.0}, r"ti_s=-1.0 must be finite and > 0 s"),
        ({"kp": 1.0, "ki": -1.0}, r"ki=-1.0 must be finite and >= 0 A/rad"),
    ],
)
def test_bad_pi_is_rejected(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        VelocityPI(**kwargs)


def test_pi_with_integral_action_has_no_response_at_0_hz():
    with pytest.raises(ParameterError, match=r"f_hz must not contain 0 Hz: a PI with integral action"):
        VelocityPI(kp=1.0, ti_s=1.0).response([0.0, 1.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"f_hz": 0.0, "width_hz": 1.0, "depth_db": -3.0}, r"f_hz=0.0 must be finite and > 0 Hz"),
        ({"f_hz": 10.0, "width_hz": -1.0, "depth_db": -3.0}, r"width_hz=-1.0 must be finite and > 0 Hz"),
        ({"f_hz": 10.0, "width_hz": 1.0, "depth_db": 3.0}, r"depth_db=3.0 must be <= 0 dB"),
        ({"f_hz": 10.0, "width_hz": 1.0, "depth_db": float("-inf")}, r"depth_db=-inf must be finite dB"),
    ],
)
def test_bad_notch_is_rejected(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Notch(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"zeta_zero": 0.1, "zeta_pole": 0.0}, r"zeta_pole=0.0 must be finite and > 0"),
        ({"zeta_zero": 0.5, "zeta_pole": 0.2}, r"zeta_zero=0.5 must lie in \(0, 0.2\]"),
        ({"zeta_zero": 0.0, "zeta_pole": 0.2}, r"zeta_zero=0.0 must lie in \(0, 0.2\]"),
    ],
)
def test_bad_notch_damping_is_rejected(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Notch.from_damping(10.0, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pi": 0.1}, r"pi must be a VelocityPI, got float"),
        ({"notches": ("notch",)}, r"notches must be Notch objects, got str"),
        ({"current_loop": 300.0}, r"current_loop must be a CurrentLoopLag \(fc_hz=...\) or None, got float"),
        ({"delay": 1e-3}, r"delay must be a TimeDelay \(delay_s=...\) or None, got float"),
    ],
)
def test_bad_controller_is_rejected(kwargs, match):
    args = {"pi": VelocityPI(kp=1.0), **kwargs}
    with pytest.raises(ParameterError, match=match):
        Controller(**args)


def test_bad_pade_order_is_rejected():
    pytest.importorskip("control")
    with pytest.raises(ParameterError, match=r"pade_order=0 must be an integer >= 1"):
        Controller(pi=VelocityPI(kp=1.0), delay=TimeDelay(delay_s=1e-3)).to_control(pade_order=0)
