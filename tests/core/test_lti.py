"""The small numerical core: Rational, state space to transfer function, modes."""

import numpy as np
import pytest

from drivefreq import ParameterError, Rational
from drivefreq.lti import modes_from_poles, pole_of, poly_from_roots, ss_response, ss_to_rational


def test_rational_normalizes_and_evaluates():
    g = Rational([2.0, 4.0], [2.0, 6.0, 8.0])       # (2s+4)/(2s^2+6s+8)
    np.testing.assert_allclose(g.den, [1.0, 3.0, 4.0])
    s = np.array([0.5j, 3j])
    np.testing.assert_allclose(g(s), (2 * s + 4) / (2 * s**2 + 6 * s + 8), rtol=1e-15)
    assert g.dc_gain == pytest.approx(0.5)
    np.testing.assert_allclose(np.sort_complex(g.zeros), [-2.0])
    assert (g * Rational([1.0], [1.0, 1.0])).den.size == 4


def test_dc_gain_of_integrators_and_cancelled_origin_roots():
    assert Rational([1.0], [1.0, 0.0]).dc_gain == np.inf
    assert Rational([-1.0], [1.0, 0.0]).dc_gain == -np.inf
    assert Rational([3.0, 0.0], [1.0, 2.0, 0.0]).dc_gain == pytest.approx(1.5)   # 3s/(s(s+2))


def test_minreal_cancels_only_coincident_roots():
    num = poly_from_roots([-1.0, -5.0], 2.0)
    den = poly_from_roots([-1.0, -3.0, -7.0])
    g = Rational(num, den).minreal()
    np.testing.assert_allclose(np.sort(g.poles.real), [-7.0, -3.0])
    np.testing.assert_allclose(g.zeros.real, [-5.0])
    s = 1j * np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(g(s), 2 * (s + 5) / ((s + 3) * (s + 7)), rtol=1e-12)
    h = Rational([1.0, 2.0], [1.0, 3.0])
    assert h.minreal() is h


def test_ss_to_rational_matches_the_state_space_response():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = int(rng.integers(1, 6))
        a = rng.normal(size=(n, n)) - 3 * np.eye(n)
        b, c, d = rng.normal(size=(n, 1)), rng.normal(size=(1, n)), rng.normal(size=(1, 1))
        s = 1j * np.logspace(-1, 2, 30)
        g = ss_to_rational(a, b, c, d)
        np.testing.assert_allclose(g(s), ss_response(a, b, c, d, s)[0, 0], rtol=1e-8, atol=1e-12)


def test_ss_to_rational_finds_the_relative_degree():
    # double integrator chain x1' = x2, x2' = u, y = x1: 1/s^2, no spurious zeros
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    g = ss_to_rational(a, np.array([0.0, 1.0]), np.array([1.0, 0.0]), 0.0)
    np.testing.assert_array_equal(g.num, [1.0])
    np.testing.assert_allclose(g.den, [1.0, 0.0, 0.0])
    assert ss_to_rational(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), 2.5).dc_gain == 2.5


def test_rational_to_and_from_python_control():
    import control

    g = Rational([1.0, 2.0], [1.0, 3.0, 5.0])
    sys = g.to_control(input="current", output="motor-velocity")
    assert list(sys.input_labels) == ["current"]
    back = Rational.from_control(control.ss(sys))
    np.testing.assert_allclose(back(2j), g(2j), rtol=1e-12)


def test_modes_from_poles_splits_real_and_pairs():
    p1 = pole_of(10.0, 0.05)
    modes = modes_from_poles([p1, p1.conjugate(), -3.0])
    assert [m.name for m in modes] == ["real", "oscillatory"]
    assert modes[0].tau_s == pytest.approx(1 / 3)
    assert modes[1].f_hz == pytest.approx(10.0) and modes[1].zeta == pytest.approx(0.05)
    assert modes_from_poles([0.0])[0].tau_s == np.inf


def test_rational_errors():
    with pytest.raises(ParameterError, match="den must not be the zero polynomial"):
        Rational([1.0], [0.0])
    with pytest.raises(ParameterError, match=r"num\[0\]=nan must be finite"):
        Rational([np.nan], [1.0])


def test_trusted_constructor_gives_the_same_object_as_the_checked_one():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    coef = st.floats(-1e3, 1e3, allow_nan=False).filter(lambda x: abs(x) > 1e-6)

    @settings(max_examples=100, deadline=None)
    @given(st.lists(coef, min_size=1, max_size=5), st.lists(coef, min_size=1, max_size=5))
    def check(num, den):
        a, b = Rational(num, den), Rational._trusted(np.array(num), np.array(den))
        np.testing.assert_array_equal(a.num, b.num)
        np.testing.assert_array_equal(a.den, b.den)
        assert not b.num.flags.writeable and not b.den.flags.writeable

    check()
