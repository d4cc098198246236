"""The paper's factored notation K(a)[z,w]: parsing, formatting, round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import FactoredTF, ParameterError, Rational, factor, format_factored, parse


def test_paper_eq3_parses_to_the_polynomials_of_the_shorthand():
    f = parse("26.7[0.10,44.7]/((20.7)[0.29,60.1])")
    g = f.rational()
    # independent expansion of K (s^2/w^2 + 2 z s/w + 1) / ((s/a + 1)(s^2/W^2 + 2 Z s/W + 1))
    num = 26.7 * np.array([1 / 44.7**2, 2 * 0.10 / 44.7, 1.0])
    den = np.polymul([1 / 20.7, 1.0], [1 / 60.1**2, 2 * 0.29 / 60.1, 1.0])
    s = 1j * np.logspace(-1, 3, 50)
    np.testing.assert_allclose(g(s), np.polyval(num, s) / np.polyval(den, s), rtol=1e-12)
    assert g.dc_gain == pytest.approx(26.7, rel=1e-12)


def test_integrators_gains_and_groups():
    f = parse("10/(s(5))")
    assert f.s_power == -1 and f.den_real == (5.0,) and f.gain == 10.0
    s = 2j
    assert f(s) == pytest.approx(10 / (s * (s / 5 + 1)))
    g = parse("2 s^2 (3) / (4 (7))")  # spaces, a group with its own gain
    assert g.gain == pytest.approx(0.5) and g.s_power == 2
    assert g(s) == pytest.approx(2 * s**2 * (s / 3 + 1) / (4 * (s / 7 + 1)))
    assert parse("5").rational().dc_gain == 5.0
    assert parse("(-3)").num_real == (-3.0,)  # right-half-plane zero
    assert parse("1*[0.5,2]*(1)").num_quad == ((0.5, 2.0),)


def test_format_matches_the_papers_layout():
    f = parse("26.7[0.10,44.7]/((20.7)[0.29,60.1])")
    assert f.format() == "26.7[0.1,44.7]/((20.7)[0.29,60.1])"
    assert parse("236(222)/((20.7)[0.29,60.1])").format() == "236(222)/((20.7)[0.29,60.1])"
    assert parse("10/(s(5))").format() == "10/(s(5))"
    assert parse("3/s^2").format() == "3/s^2"
    assert parse("4/(2)").format() == "4/(2)"
    assert parse("7s").format() == "7s"
    assert parse("2/s").format() == "2/s"


def test_factor_of_polynomials_recovers_factors():
    # (s+2)(s^2+2*0.3*10 s+100) / (s (s+50)): build polynomials independently
    num = np.polymul([1, 2], [1, 6, 100])
    den = np.polymul([1, 0], [1, 50])
    f = factor((num, den))
    assert f.s_power == -1
    np.testing.assert_allclose(f.num_real, [2.0], rtol=1e-12)
    np.testing.assert_allclose(np.array(f.num_quad), [[0.3, 10.0]], rtol=1e-12)
    np.testing.assert_allclose(f.den_real, [50.0], rtol=1e-12)
    # gain = lim s->0 of s * H(s) normalized: 2*100/50
    assert f.gain == pytest.approx(4.0, rel=1e-12)
    assert format_factored((num, den)) == "4(2)[0.3,10]/(s(50))"


def test_factor_accepts_python_control_systems():
    import control

    g = control.tf([26.7], [1 / 20.7, 1])
    assert format_factored(g) == "26.7/(20.7)"
    with pytest.raises(ParameterError, match="expected a SISO system"):
        factor(control.tf([[[1], [1]]], [[[1, 1], [1, 2]]]))
    with pytest.raises(ParameterError, match="continuous-time"):
        factor(control.tf([1], [1, 0.5], 0.1))


# --- hypothesis round trips -------------------------------------------------
freq = st.floats(0.05, 5000.0, allow_nan=False)
damp = st.floats(0.001, 0.99)


def _separated(values, rel=0.02):
    vals = sorted(values)
    return all(b > a * (1 + rel) for a, b in zip(vals, vals[1:]))


factored_tfs = st.builds(
    lambda g, p, nr, nq, dr, dq: FactoredTF(
        gain=g, s_power=p, num_real=tuple(nr), num_quad=tuple(nq), den_real=tuple(dr), den_quad=tuple(dq)
    ),
    st.floats(1e-3, 1e4) | st.floats(-1e4, -1e-3),
    st.integers(-2, 2),
    st.lists(freq, max_size=2),
    st.lists(st.tuples(damp, freq), max_size=2),
    st.lists(freq, max_size=2),
    st.lists(st.tuples(damp, freq), max_size=2),
)


@settings(max_examples=200, deadline=None)
@given(factored_tfs)
def test_format_then_parse_is_exact_at_full_precision(f):
    g = parse(f.format(digits=None))
    assert g.gain == f.gain and g.s_power == f.s_power
    assert g.num_real == f.num_real and g.den_real == f.den_real
    assert g.num_quad == f.num_quad and g.den_quad == f.den_quad


@settings(max_examples=200, deadline=None)
@given(factored_tfs)
def test_parse_then_format_is_a_fixed_point(f):
    text = f.format(digits=4)
    assert parse(text).format(digits=4) == text


@settings(max_examples=150, deadline=None)
@given(factored_tfs)
def test_factor_of_expanded_polynomials_returns_the_factors(f):
    roots_w = [abs(a) for a in f.num_real + f.den_real] + [w for _, w in f.num_quad + f.den_quad]
    if not _separated(roots_w) or len(roots_w) > 4:
        return  # nearly repeated roots are ill-conditioned for np.roots
    back = factor(f.rational())
    assert back.s_power == f.s_power
    # root finding of polynomials with coefficients spanning many decades: 1e-6 relative
    np.testing.assert_allclose(back.gain, f.gain, rtol=1e-6)
    np.testing.assert_allclose(back.num_real, f.num_real, rtol=1e-6)
    np.testing.assert_allclose(back.den_real, f.den_real, rtol=1e-6)
    np.testing.assert_allclose(
        np.array(back.num_quad).reshape(-1, 2), np.array(f.num_quad).reshape(-1, 2), rtol=1e-6, atol=1e-9
    )
    np.testing.assert_allclose(
        np.array(back.den_quad).reshape(-1, 2), np.array(f.den_quad).reshape(-1, 2), rtol=1e-6, atol=1e-9
    )


@pytest.mark.parametrize(
    "text,match",
    [
        ("", r"is empty"),
        ("26.7[0.10 44.7]", r"expected ',', found '4' at position 10"),
        ("26.7[0.10,44.7", r"expected '\]', found end of text at position 14"),
        ("26.7/", r"expected a denominator after '/'"),
        ("26.7/(20.7", r"expected '\)', found end of text"),
        ("26.7 x", r"unexpected 'x' at position 5"),
        ("(0)", r"a real factor \(0\) is not allowed"),
        ("[0.1,0]", r"natural frequency w=0.0 must be > 0 rad/s"),
        ("[0.1,]", r"expected a number, found '\]'"),
        ("s^", r"expected an integer power after '\^'"),
        ("1/(0(5))", r"the denominator gain must not be zero"),
    ],
)
def test_bad_text_names_the_position_and_rule(text, match):
    with pytest.raises(ParameterError, match=match):
        parse(text)


def test_bad_arguments_are_rejected():
    with pytest.raises(ParameterError, match="must be a string"):
        parse(3.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="num_real contains a=0"):
        FactoredTF(gain=1.0, num_real=(0.0,))
    with pytest.raises(ParameterError, match=r"den_quad w=-1.0 must be finite and > 0 rad/s"):
        FactoredTF(gain=1.0, den_quad=((0.1, -1.0),))
    with pytest.raises(ParameterError, match="must be \\(z, w\\) pairs"):
        FactoredTF(gain=1.0, den_quad=((0.1,),))
    with pytest.raises(ParameterError, match="s_power=0.5 must be an integer"):
        FactoredTF(gain=1.0, s_power=0.5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="numerator is zero"):
        factor(Rational([0.0], [1.0, 1.0]))
    with pytest.raises(ParameterError, match="cannot read a transfer function from str"):
        factor("26.7/(20.7)")
    with pytest.raises(ParameterError, match="digits=0 must be an integer >= 1"):
        parse("1/(2)").format(digits=0)


def test_format_orders_ties_by_the_written_value():
    # a real factor at 0.0500001 and a quadratic at 0.05 both print as 0.05 at 4 digits;
    # the order must follow the printed value so that formatting is idempotent
    f = FactoredTF(gain=1.0, num_real=(0.0500001,), num_quad=((0.5, 0.05),))
    text = f.format(digits=4)
    assert text == "1(0.05)[0.5,0.05]"
    assert parse(text).format(digits=4) == text
