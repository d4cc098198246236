"""The linear core: Rational, state-space responses, channels, modes and the exact sampled-data simulation.

Oracles for the simulation: python-control's forced_response (also a
first-order hold, a Python loop), the same system on a finer grid for the
fractional delay, closed-form step responses, and the other route of our own
code (modal vs Schur form) where the first has no independent twin.
"""

import math

import numpy as np
import pytest

import drivefreq as df
from drivefreq import ParameterError, Rational, lti
from drivefreq.lti import (
    SingleInputSS,
    modes_from_poles,
    output_row,
    pole_of,
    poly_from_roots,
    rational_ss,
    series,
    simulate_foh,
    ss_response,
    ss_to_rational,
    with_derivative,
)

FS = 2000.0
BASE = df.get_axis("base").model


def test_rational_normalizes_and_evaluates():
    g = Rational([2.0, 4.0], [2.0, 6.0, 8.0])  # (2s+4)/(2s^2+6s+8)
    np.testing.assert_allclose(g.den, [1.0, 3.0, 4.0])
    s = np.array([0.5j, 3j])
    np.testing.assert_allclose(g(s), (2 * s + 4) / (2 * s**2 + 6 * s + 8), rtol=1e-15)
    assert g.dc_gain == pytest.approx(0.5)
    np.testing.assert_allclose(np.sort_complex(g.zeros), [-2.0])
    assert (g * Rational([1.0], [1.0, 1.0])).den.size == 4


def test_dc_gain_of_integrators_and_cancelled_origin_roots():
    assert Rational([1.0], [1.0, 0.0]).dc_gain == np.inf
    assert Rational([-1.0], [1.0, 0.0]).dc_gain == -np.inf
    assert Rational([3.0, 0.0], [1.0, 2.0, 0.0]).dc_gain == pytest.approx(1.5)  # 3s/(s(s+2))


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


def test_unchecked_constructor_gives_the_same_object_as_the_checked_one():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    coef = st.floats(-1e3, 1e3, allow_nan=False).filter(lambda x: abs(x) > 1e-6)

    @settings(max_examples=100, deadline=None)
    @given(st.lists(coef, min_size=1, max_size=5), st.lists(coef, min_size=1, max_size=5))
    def check(num, den):
        a, b = Rational(num, den), Rational.unchecked(np.array(num), np.array(den))
        np.testing.assert_array_equal(a.num, b.num)
        np.testing.assert_array_equal(a.den, b.den)
        assert not b.num.flags.writeable and not b.den.flags.writeable

    check()


# ------------------------------------------------------------------ responses and channels
def test_ss_response_of_a_static_system_is_its_feedthrough():
    d = np.array([[2.0, -1.0]])
    h = ss_response(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), d, 1j * np.array([1.0, 5.0]))
    assert h.shape == (1, 2, 2)
    np.testing.assert_array_equal(h[0, :, 0], [2.0, -1.0])
    np.testing.assert_array_equal(h[0, :, 1], [2.0, -1.0])


def test_single_input_response_is_the_rational_it_was_built_from():
    r = df.models.StructuralMode(f_hz=14.0, zeta=0.04).rational()
    f = np.array([1.0, 13.0, 14.0, 40.0])
    np.testing.assert_allclose(rational_ss(r.num, r.den).response(f)[0], r.response(f), rtol=1e-12)


def test_output_row_serves_native_outputs_and_their_derivatives():
    outputs = ("motor-velocity", "load-velocity", "current")
    assert output_row(outputs, "load-velocity", owner="x") == (1, 0)
    assert output_row(outputs, "current", owner="x") == (2, 0)
    assert output_row(outputs, "motor-angle", owner="x") == (0, -1)
    assert output_row(outputs, "load-acceleration", owner="x") == (1, 1)
    with pytest.raises(
        ParameterError,
        match=r"output='yaw-angle' is not an output of the demo plant; use one "
        r"of motor-angle, motor-velocity, motor-acceleration, load-angle",
    ):
        output_row(outputs, "yaw-angle", owner="demo plant")
    with pytest.raises(ParameterError, match="'not-a-quantity' is not a known output quantity"):
        output_row(outputs, "not-a-quantity", owner="demo plant")


def test_hold_factor_is_sinc_squared():
    f = np.array([0.0, 50.0, 1000.0])
    np.testing.assert_allclose(
        lti.hold_factor(f, 2000.0),
        [1.0, (math.sin(math.pi / 40) / (math.pi / 40)) ** 2, (2 / math.pi) ** 2],
        rtol=1e-14,
    )
    assert 20 * math.log10(lti.hold_factor([50.0], 2000.0)[0]) == pytest.approx(-0.0179, abs=1e-4)
    with pytest.raises(ParameterError, match="fs_hz=0.0 must be finite and > 0 Hz"):
        lti.hold_factor(f, 0.0)


# ------------------------------------------------------------------ exact sampled-data simulation
def _channel(model, i_out=0, i_in=0):
    a, b, c, d = model.matrices
    return SingleInputSS(a, b[:, i_in], c[i_out : i_out + 1], d[i_out : i_out + 1, i_in])


def _command(n, seed=0):
    from drivefreq.measure import random_noise

    u = random_noise(fs_hz=FS, n_samples=n, f_hi_hz=300.0, amplitude_a=2.0, rng=seed).values.copy()
    u[:2] = 0.0  # forced_response starts at rest with u(0)=u[0]; ours ramps from 0 at t=-1/fs
    return u


def _forced(sys_ss, u, fs):
    control = pytest.importorskip("control")
    t = np.arange(u.size) / fs
    return control.forced_response(
        control.ss(sys_ss.a, sys_ss.b[:, None], sys_ss.c, sys_ss.d[:, None]), t, u
    ).outputs.reshape(sys_ss.n_outputs, -1)


def test_simulation_matches_forced_response_first_order_hold():
    u = _command(3000)
    sys_ss = _channel(BASE)
    y = simulate_foh(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    # both integrate the same piecewise-linear command exactly; only rounding differs, accumulated over
    # 3000 steps of recurrences with poles at |z| ≈ 0.99 (about 1e-11 of the peak is observed)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_simulation_of_four_dof_model_matches_forced_response_on_all_outputs():
    model = df.models.four_dof_for_axis("base")
    a, b, c, d = model.matrices
    sys_ss = SingleInputSS(a, b[:, 0], c, d[:, 0])
    u = _command(2000, seed=3)
    y = np.array(simulate_foh(sys_ss, u, fs_hz=FS))
    ref = _forced(sys_ss, u, FS)
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    np.testing.assert_allclose(y / scale, ref / scale, rtol=0, atol=1e-10)  # rounding of an 8-state model


@pytest.mark.parametrize("delay_samples", [0.5, 2.5, 3.0])
def test_fractional_delay_is_exact_against_a_twice_finer_grid(delay_samples):
    # the delayed command's corners fall on the half-sample grid, where forced_response is exact too
    u = _command(1500, seed=1)
    fine = np.zeros(2 * u.size)
    fine[0::2] = u
    fine[1:-1:2] = 0.5 * (u[:-1] + u[1:])
    shift = int(round(2 * delay_samples))
    fine_delayed = np.r_[np.zeros(shift), fine[: fine.size - shift]]
    sys_ss = _channel(BASE)
    ref = _forced(sys_ss, fine_delayed, 2 * FS)[0][0::2]
    y = simulate_foh(sys_ss, u, fs_hz=FS, delay_s=delay_samples / FS)[0]
    # exact up to rounding accumulated over 3000 fine steps (about 2e-11 of the peak observed)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_feedthrough_is_delayed_with_the_state_path():
    # a pure gain with a 0.25-sample delay: the output is the linear interpolation of the command
    sys_ss = SingleInputSS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.array([2.0]))
    u = np.array([0.0, 1.0, 3.0, 2.0])
    y = simulate_foh(sys_ss, u, fs_hz=1.0, delay_s=0.25)[0]
    np.testing.assert_allclose(y, 2 * np.array([0.0, 0.75, 2.5, 2.25]), rtol=1e-15)


def test_a_delay_longer_than_the_record_gives_silence():
    (y,) = simulate_foh(_channel(BASE), np.ones(10), fs_hz=FS, delay_s=20 / FS)
    np.testing.assert_array_equal(y, np.zeros(10))


def test_double_integrator_takes_the_schur_route_and_is_exact():
    # 1/s²: a defective A (Jordan block); the eigenvector route is ill-conditioned
    sys_ss = rational_ss([1.0], [1.0, 0.0, 0.0])
    u = _command(800, seed=2)
    y = simulate_foh(sys_ss, u, fs_hz=FS)[0]
    ref = _forced(sys_ss, u, FS)[0]
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


@pytest.mark.parametrize("route", ["modal", "schur", "static"])
def test_each_route_gives_the_closed_form_step_response(monkeypatch, route):
    monkeypatch.setattr(lti, "_CHUNK", 1000)  # the Schur route in 5 chunks: states carried across
    T = 1 / FS
    t = np.arange(5000) / FS
    u = np.ones(5000)
    if route == "schur":  # a double integrator (repeated poles): the triangular route
        sys_ss = SingleInputSS(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]), np.eye(2), np.zeros(2))
        pos, vel = simulate_foh(sys_ss, u, fs_hz=FS)
        # the command ramps from 0 at t = -1/fs to 1 at t = 0 (first-order hold), then stays at 1
        assert np.allclose(vel, t + T / 2, rtol=1e-10, atol=0)
        assert np.allclose(pos, t**2 / 2 + T * t / 2 + T**2 / 6, rtol=1e-10, atol=0)
    elif route == "modal":  # a leaky integrator 1/(s + 10): the parallel form
        sys_ss = SingleInputSS(np.array([[-10.0]]), np.array([1.0]), np.array([[1.0], [0.0]]), np.zeros(2))
        y, zero = simulate_foh(sys_ss, u, fs_hz=FS)
        # the ramp from t = -T to 0 is a unit step delayed by T/2 for t >= 0, to first order in T (0.5e-6 s)
        tail = y[int(FS) :]
        assert np.allclose(tail, (1 - np.exp(-10 * (t[int(FS) :] + T / 2))) / 10, rtol=1e-5, atol=0)
        assert np.array_equal(zero, np.zeros(5000))
    else:  # no states: only the direct term
        (y,) = simulate_foh(
            SingleInputSS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.array([2.0])), u, fs_hz=FS
        )
        assert np.array_equal(y, 2 * u)


def test_the_modal_route_is_one_lfilter_pass_of_the_merged_sections():
    from scipy.signal import lfilter

    u = _command(50000, seed=2)
    sys_ss = _channel(BASE)
    calls = []
    (y,) = simulate_foh(sys_ss, u, fs_hz=FS, progress=lambda i, n: calls.append((i, n)))
    assert calls == [(50000, 50000)]
    # the base axis's sections (a real pole and a complex pair) merge into one third-order filter
    phi, taps = lti.discretize_foh(sys_ss, fs_hz=FS)
    lam, vec = np.linalg.eig(phi)
    ((bb, aa),) = lti._combine(lti._sections(lam, vec, taps, sys_ss.c)[0])
    assert aa.size == 4
    np.testing.assert_array_equal(y, lfilter(bb, aa, u))


def test_the_schur_route_reports_progress_chunk_by_chunk(monkeypatch):
    monkeypatch.setattr(lti, "_CHUNK", 4096)
    calls = []
    simulate_foh(rational_ss([1.0], [1.0, 0.0, 0.0]), np.ones(10000), fs_hz=FS, progress=lambda i, n: calls.append(i))
    assert calls == [4096, 8192, 10000]


def test_schur_route_equals_modal_route(monkeypatch):
    sys_ss = _channel(BASE)
    u = _command(1000, seed=4)
    modal = simulate_foh(sys_ss, u, fs_hz=FS, delay_s=0.3 / FS)[0]
    monkeypatch.setattr(lti, "_MAX_COND", 0.0)
    schur = simulate_foh(sys_ss, u, fs_hz=FS, delay_s=0.3 / FS)[0]
    np.testing.assert_allclose(schur, modal, rtol=0, atol=1e-11 * np.max(np.abs(modal)))


def test_combined_filter_equals_parallel_sections(monkeypatch):
    sys_ss = _channel(BASE)
    u = _command(4000, seed=5)
    combined = simulate_foh(sys_ss, u, fs_hz=FS)[0]
    monkeypatch.setattr(lti, "_MAX_COMBINED_ORDER", 0)
    parallel = simulate_foh(sys_ss, u, fs_hz=FS)[0]
    np.testing.assert_allclose(combined, parallel, rtol=0, atol=1e-10 * np.max(np.abs(parallel)))


def test_state_space_building_errors():
    with pytest.raises(ParameterError, match="improper"):
        rational_ss([1.0, 0.0], [1.0])
    with pytest.raises(ParameterError, match="the denominator must not be the zero polynomial"):
        rational_ss([1.0], [0.0])
    with pytest.raises(ParameterError, match="time derivative of the command"):
        with_derivative(SingleInputSS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.ones(1)), 1, what="x")
    with pytest.raises(ParameterError, match="x would need the integral of a plant output"):
        with_derivative(SingleInputSS(np.zeros((1, 1)), np.ones(1), np.ones((1, 1)), np.zeros(1)), -1, what="x")
    two = SingleInputSS(np.zeros((1, 1)), np.ones(1), np.ones((2, 1)), np.zeros(2))
    with pytest.raises(ParameterError, match="first system must have one output"):
        series(two, two)
    with pytest.raises(ParameterError, match="must be square"):
        SingleInputSS(np.zeros((2, 3)), np.zeros(2), np.zeros((1, 2)), np.zeros(1))
    with pytest.raises(ParameterError, match="matrix A has non-finite entries"):
        SingleInputSS(np.array([[np.nan]]), np.ones(1), np.ones((1, 1)), np.zeros(1))
