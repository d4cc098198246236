"""Nonlinear elements: closed-form describing functions against numerical ones, invariants, validation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import iv, modstruve

from drivefreq import ParameterError
from drivefreq.nonlinear import (
    Backlash,
    CubicSpring,
    Friction,
    PiecewiseLinearSpring,
    Saturation,
    first_harmonic_gain,
    gaussian_gain,
)
from drivefreq.nonlinear.elements import _stribeck_j

SAT = Saturation(limit=1.5, slope=2.0)
COULOMB = Friction(viscous_damping=0.02, coulomb_torque=0.3)
TUSTIN = Friction(viscous_damping=0.02, coulomb_torque=0.3, breakaway_torque=0.45, stribeck_velocity=0.8)
CUBIC = CubicSpring(linear_stiffness=2.0, cubic_stiffness=0.4)
PIECEWISE = PiecewiseLinearSpring(inner_stiffness=1.0, outer_stiffness=3.0, breakpoint_twist=0.2)
DEADZONE = PiecewiseLinearSpring(inner_stiffness=0.0, outer_stiffness=2.0, breakpoint_twist=0.1)
BACKLASH = Backlash(half_width=0.3)

MEMORYLESS = {
    "saturation": (SAT, (1.5, -1.5)),
    "coulomb": (COULOMB, ()),
    "tustin": (TUSTIN, ()),
    "cubic": (CUBIC, ()),
    "piecewise": (PIECEWISE, (0.2, -0.2)),
    "deadzone": (DEADZONE, (0.1, -0.1)),
}

# amplitudes/RMS spanning "inside the linear range" to "far beyond the breakpoints"
LEVELS = [0.05, 0.13, 0.4, 1.0, 1.7, 4.0, 25.0]


# The midpoint-rule first harmonic with 2^16 samples is accurate to ~1e-9 for these
# characteristics (O(1/n²) at kinks and jumps); 1e-6 relative is the requirement.
@pytest.mark.parametrize("name", list(MEMORYLESS))
@pytest.mark.parametrize("amplitude", LEVELS)
def test_sidf_formula_matches_numerical_first_harmonic(name, amplitude):
    element, _ = MEMORYLESS[name]
    expected = first_harmonic_gain(element.evaluate, amplitude)
    got = complex(element.sidf(amplitude))
    assert abs(got - expected) <= 1e-6 * abs(expected) + 1e-12


@pytest.mark.parametrize("amplitude", [0.31, 0.35, 0.6, 1.0, 3.0, 40.0])
def test_backlash_sidf_with_phase_matches_simulated_play_operator(amplitude):
    # two periods of the play operator; the second is periodic steady state
    expected = first_harmonic_gain(BACKLASH.evaluate, amplitude, settle_periods=1)
    got = complex(BACKLASH.sidf(amplitude))
    assert abs(got - expected) <= 1e-6 * abs(expected)
    assert got.imag < 0  # backlash lags


def test_backlash_sidf_is_zero_inside_the_clearance():
    np.testing.assert_array_equal(BACKLASH.sidf([0.0, 0.1, 0.3]), 0.0)


# adaptive quadrature split at the kinks: ~1e-12
@pytest.mark.parametrize("name", list(MEMORYLESS))
@pytest.mark.parametrize("rms", LEVELS)
def test_ridf_formula_matches_gaussian_expectation(name, rms):
    element, kinks = MEMORYLESS[name]
    expected = gaussian_gain(element.evaluate, rms, breakpoints=kinks)
    np.testing.assert_allclose(element.ridf(rms), expected, rtol=1e-6)


def _rayleigh_average(element, sigma):
    """∫ N_sidf(A) · A³/(2σ⁴) e^{-A²/2σ²} dA: the narrow-band Gaussian describing function."""

    def w(a, part):
        n = complex(element.sidf(a))
        return (n.real if part == 0 else n.imag) * a**3 / (2 * sigma**4) * math.exp(-a * a / (2 * sigma**2))

    re = quad(w, 0, 40 * sigma, args=(0,), limit=400, epsabs=0, epsrel=1e-11)[0]
    im = quad(w, 0, 40 * sigma, args=(1,), limit=400, epsabs=0, epsrel=1e-11)[0]
    return complex(re, im)


@pytest.mark.parametrize("name", ["saturation", "cubic", "piecewise"])
@pytest.mark.parametrize("rms", [0.1, 0.7, 3.0])
def test_rayleigh_averaged_sidf_equals_gaussian_ridf_for_memoryless_elements(name, rms):
    # the identity behind the backlash's narrow-band RIDF (quadrature, 1e-9)
    element, _ = MEMORYLESS[name]
    np.testing.assert_allclose(_rayleigh_average(element, rms).real, element.ridf(rms), rtol=1e-8)


@pytest.mark.parametrize("rms", [0.2, 0.5, 2.0])
def test_backlash_ridf_is_the_rayleigh_average_of_its_sidf(rms):
    expected = _rayleigh_average(BACKLASH, rms)
    got = complex(BACKLASH.ridf(rms))
    assert abs(got - expected) <= 1e-8 * abs(expected)


def test_backlash_ridf_agrees_with_a_narrow_band_gaussian_monte_carlo():
    # narrow-band Gaussian process (2 % bandwidth) through the play operator; the
    # in-phase and quadrature correlations estimate Re and Im of the equivalent gain.
    rng = np.random.default_rng(7)
    n, f0 = 1 << 17, 1 / 64
    spec = np.zeros(n // 2 + 1, complex)
    k = np.arange(spec.size) / n
    band = np.abs(k - f0) < 0.01 * f0
    spec[band] = rng.standard_normal(band.sum()) + 1j * rng.standard_normal(band.sum())
    x = np.fft.irfft(spec, n)
    quadrature = np.fft.irfft(1j * spec, n)  # leads x by 90°: A cos θ for x = A sin θ
    sigma = 0.45
    x, quadrature = x * sigma / x.std(), quadrature * sigma / x.std()
    y = BACKLASH.evaluate(x)[4096:]
    x, quadrature = x[4096:], quadrature[4096:]
    est = complex(np.mean(x * y), np.mean(quadrature * y)) / np.mean(x * x)
    # a few percent: finite record (about 100 independent envelope samples) and bandwidth
    assert abs(est - complex(BACKLASH.ridf(sigma))) < 0.05 * abs(est)


def test_coulomb_sidf_is_the_reference_sheet_formula():
    v = np.array([0.5, 2.0, 8.0])
    np.testing.assert_allclose(COULOMB.sidf(v).real, 0.02 + 4 * 0.3 / (np.pi * v), rtol=1e-14)
    np.testing.assert_allclose(COULOMB.ridf(v), 0.02 + math.sqrt(2 / math.pi) * 0.3 / v, rtol=1e-14)


def test_friction_describing_functions_are_infinite_at_zero_level():
    assert np.isinf(COULOMB.sidf(0.0).real) and np.isinf(COULOMB.ridf(0.0))
    assert Friction(viscous_damping=0.3).sidf(0.0).real == 0.3
    # next to zero the value overflows to inf quietly (filterwarnings = error would raise a warning)
    big = Friction(coulomb_torque=1e6, breakaway_torque=2e6, stribeck_velocity=1.0)
    assert np.isinf(big.ridf(1e-305)) and np.isinf(big.sidf(1e-305).real)
    assert TUSTIN.ridf(0.0) == np.inf and np.isinf(TUSTIN.sidf(0.0).real)


def test_elements_know_whether_their_describing_functions_depend_on_the_level():
    linear = (
        Friction(viscous_damping=0.3),
        CubicSpring(linear_stiffness=2.0),
        PiecewiseLinearSpring(inner_stiffness=2.0, outer_stiffness=2.0, breakpoint_twist=0.1),
    )
    for el in linear:
        assert el.is_linear
        np.testing.assert_allclose(el.ridf([1e-3, 1.0, 1e3]), el.ridf(1.0), rtol=1e-14)
    for el in (COULOMB, TUSTIN, Friction(breakaway_torque=0.1, stribeck_velocity=1.0), CUBIC, PIECEWISE, DEADZONE):
        assert not el.is_linear
        assert el.ridf(0.01) != el.ridf(1.0)


def test_stribeck_integral_closed_form_and_quadrature_agree_at_the_switch():
    z = np.array([0.01, 1.999, 2.0, 2.001, 8.0, 30.0, 400.0])
    quadrature = [
        quad(
            lambda t, zz=zz: math.sin(t) * math.exp(-zz * math.sin(t)),
            0,
            math.pi / 2,
            epsabs=0,
            epsrel=1e-13,
            limit=200,
        )[0]
        for zz in z
    ]
    np.testing.assert_allclose(_stribeck_j(z), quadrature, rtol=1e-11)
    closed = 1 - math.pi / 2 * (iv(1, 2.0) - modstruve(1, 2.0))
    np.testing.assert_allclose(_stribeck_j(np.array([2.0 + 1e-12])), closed, rtol=1e-12)


def test_evaluate_characteristics():
    np.testing.assert_allclose(SAT.evaluate([-3.0, 0.5, 3.0]), [-3.0, 1.0, 3.0])
    np.testing.assert_allclose(TUSTIN.evaluate([-1e-9, 0.0, 1e-9]), [-0.45, 0.0, 0.45], atol=1e-9)
    np.testing.assert_allclose(TUSTIN.kinetic_torque([0.0, 1e6]), [0.45, 0.3])
    np.testing.assert_allclose(CUBIC.evaluate(2.0), 2.0 * 2 + 0.4 * 8)
    np.testing.assert_allclose(PIECEWISE.evaluate([0.1, 0.5, -0.5]), [0.1, 0.2 + 0.9, -1.1])
    np.testing.assert_allclose(DEADZONE.evaluate([0.05, 0.3]), [0.0, 0.4])


def test_spring_potentials_integrate_the_torque():
    for spring in (CUBIC, PIECEWISE, DEADZONE):
        for x in (-0.7, 0.15, 1.3):
            energy = quad(
                lambda s: float(spring.evaluate(s)),  # noqa: B023
                0,
                x,
                epsabs=0,
                epsrel=1e-12,
                points=[0.1, 0.2],
            )[0]
            np.testing.assert_allclose(spring.potential(x), energy, rtol=1e-10)


def test_backlash_play_operator_follows_only_when_pushed():
    x = np.array([0.0, 0.2, 0.5, 0.4, 0.0, -0.2, 0.1])
    np.testing.assert_allclose(BACKLASH.evaluate(x), [0.0, 0.0, 0.2, 0.2, 0.2, 0.1, 0.1], atol=1e-15)
    np.testing.assert_allclose(BACKLASH.evaluate(x[None, :], initial_output=0.25)[0, :2], [0.25, 0.25])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(limit=st.floats(1e-3, 1e3), amplitude=st.floats(0.0, 1e6))
def test_saturation_sidf_lies_in_zero_one(limit, amplitude):
    n = complex(Saturation(limit=limit).sidf(amplitude))
    assert n.imag == 0 and 0.0 < n.real <= 1.0
    assert 0.0 < float(Saturation(limit=limit).ridf(amplitude)) <= 1.0


@settings(max_examples=40, deadline=None, derandomize=True)
@given(fc=st.floats(1e-3, 10.0), v1=st.floats(1e-3, 1e3), v2=st.floats(1e-3, 1e3))
def test_coulomb_sidf_is_inversely_proportional_to_amplitude(fc, v1, v2):
    f = Friction(coulomb_torque=fc)
    n1, n2 = f.sidf(v1).real, f.sidf(v2).real
    np.testing.assert_allclose(n1 * v1, n2 * v2, rtol=1e-12)
    np.testing.assert_allclose(f.ridf(v1) * v1, f.ridf(v2) * v2, rtol=1e-12)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    k1=st.floats(1e-3, 1e3),
    k3=st.floats(0.0, 1e3),
    ratio=st.floats(1.0, 10.0),
    xb=st.floats(1e-3, 1.0),
    amplitude=st.floats(0.0, 100.0),
)
def test_hardening_spring_sidf_is_at_least_k1(k1, k3, ratio, xb, amplitude):
    cubic = CubicSpring(linear_stiffness=k1, cubic_stiffness=k3)
    pw = PiecewiseLinearSpring(inner_stiffness=k1, outer_stiffness=k1 * ratio, breakpoint_twist=xb)
    for spring in (cubic, pw):
        assert spring.sidf(amplitude).real >= k1 * (1 - 1e-12)
        assert spring.ridf(amplitude) >= k1 * (1 - 1e-12)


def test_saturation_sidf_falls_with_amplitude():
    n = SAT.sidf(np.linspace(1.5, 50, 200)).real
    assert np.all(np.diff(n) < 0) and n[0] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: Saturation(limit=0.0), r"limit=0.0 must be finite and > 0"),
        (lambda: Saturation(limit=1.0, slope=-1.0), r"slope=-1.0 must be finite and > 0"),
        (lambda: Friction(coulomb_torque=-0.1), r"coulomb_torque=-0.1 must be finite and >= 0"),
        (lambda: Friction(viscous_damping=float("nan")), r"viscous_damping=nan must be finite"),
        (lambda: Friction(coulomb_torque=0.3, breakaway_torque=0.2), r"breakaway_torque=0.2 must be >= coulomb_torque"),
        (lambda: Friction(coulomb_torque=0.3, breakaway_torque=0.4), r"stribeck_velocity is required"),
        (
            lambda: Friction(coulomb_torque=0.3, breakaway_torque=0.4, stribeck_velocity=0.0),
            r"stribeck_velocity=0.0 must be finite and > 0",
        ),
        (
            lambda: Friction(coulomb_torque=0.3, stribeck_velocity=-1.0),
            r"stribeck_velocity=-1.0 must be finite and > 0",
        ),
        (lambda: CubicSpring(linear_stiffness=0.0), r"linear_stiffness=0.0 must be finite and > 0"),
        (
            lambda: CubicSpring(linear_stiffness=1.0, cubic_stiffness=-1.0),
            r"cubic_stiffness=-1.0 must be finite and >= 0",
        ),
        (
            lambda: PiecewiseLinearSpring(inner_stiffness=-1.0, outer_stiffness=1.0, breakpoint_twist=0.1),
            r"inner_stiffness=-1.0 must be finite and >= 0",
        ),
        (
            lambda: PiecewiseLinearSpring(inner_stiffness=1.0, outer_stiffness=0.0, breakpoint_twist=0.1),
            r"outer_stiffness=0.0 must be finite and > 0",
        ),
        (
            lambda: PiecewiseLinearSpring(inner_stiffness=1.0, outer_stiffness=1.0, breakpoint_twist=0.0),
            r"breakpoint_twist=0.0 must be finite and > 0",
        ),
        (lambda: Backlash(half_width=-0.1), r"half_width=-0.1 must be finite and > 0"),
        (lambda: SAT.sidf(-1.0), r"amplitude=-1.0 must be >= 0"),
        (lambda: COULOMB.ridf([1.0, np.inf]), r"rms=.* must be finite"),
        (lambda: CUBIC.sidf("big"), r"amplitude must be a real number"),
        (lambda: first_harmonic_gain(SAT.evaluate, 0.0), r"amplitude=0.0 must be finite and > 0"),
        (lambda: first_harmonic_gain(lambda x: x[:-1], 1.0), r"func returned shape"),
        (lambda: first_harmonic_gain(SAT.evaluate, 1.0, n_samples=4), r"n_samples=4 must be an integer >= 16"),
        (lambda: gaussian_gain(SAT.evaluate, -1.0), r"rms=-1.0 must be finite and > 0"),
    ],
)
def test_invalid_element_input_is_rejected(make, match):
    with pytest.raises(ParameterError, match=match):
        make()
