"""The forearm sway/yaw sub-system (Good, Sweet & Strobel 1985, eq. 6–7).

Oracles: an independent derivation (mass, damping and stiffness matrices
extracted in this file from the Lagrangian of the reference sheet, solved at
many frequencies), the paper's numbers, the sheet's mode shapes, round trips
between the dimensional and nondimensional forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import FOREARM_SWAY_YAW, ParameterError, SwayYaw, SwayYawNondimensional
from drivefreq.errors import DrivefreqError
from drivefreq.models._mechanical import classify_modes

F_HZ = np.geomspace(0.05, 500.0, 301)  # 0.05–500 Hz spans all modes of the test models


# ------------------------------------------------------------- the oracle
def lagrangian_matrices(m, r, c, a, kx, cx, kz, cz):
    """M, C, K and the input vectors from T, V, R of the reference sheet.

    Each matrix entry is extracted from the scalar energy functions by
    polarization (exact for quadratic forms), so nothing here repeats the
    model's algebra:  T = ½M(ẋ + cθ̇)² + ½Mr²θ̇²,  V = ½k_x x² + ½k_z(θ − θ_b)²,
    R = ½c_x ẋ² + ½c_z(θ̇ − θ̇_b)².
    """

    def kinetic(xd, thd):
        return 0.5 * m * (xd + c * thd) ** 2 + 0.5 * m * r * r * thd**2

    def potential(x, th, thb):
        return 0.5 * kx * x**2 + 0.5 * kz * (th - thb) ** 2

    def dissipation(xd, thd, thbd):
        return 0.5 * cx * xd**2 + 0.5 * cz * (thd - thbd) ** 2

    def hessian(fun, n):
        e = np.eye(n)
        h = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                h[i, j] = fun(*(e[i] + e[j])) - fun(*e[i]) - fun(*e[j])
        return h

    hm, hv, hr = hessian(kinetic, 2), hessian(potential, 3), hessian(dissipation, 3)
    # V = ½ [q θ_b] H [q θ_b]ᵀ: the generalized force of θ_b on q is -H[q, θ_b]
    return hm, hr[:2, :2], hv[:2, :2], -hv[:2, 2], -hr[:2, 2]


def solve_lagrangian(params, f_hz):
    """q(jω)/θ_b(jω) for q = (x, θ) by solving (−ω²M + jωC + K) q = (f_k + jω f_c)."""
    mass, damp, stiff, fk, fc = lagrangian_matrices(*params)
    out = []
    for w in 2 * np.pi * np.asarray(f_hz):
        out.append(np.linalg.solve(-w * w * mass + 1j * w * damp + stiff, fk + 1j * w * fc))
    return np.array(out).T  # (2, n_f)


def physical(model: SwayYaw):
    return (
        model.mass,
        model.radius_of_gyration,
        model.offset_cm,
        model.length_wrist,
        model.stiffness_lateral,
        model.damping_lateral,
        model.stiffness_torsional,
        model.damping_torsional,
    )


positive = st.floats(0.2, 5.0)
dimensional_models = st.builds(
    lambda m, r, c, a, kx, cx, kz, cz: SwayYaw(
        mass=10 * m,
        radius_of_gyration=0.3 * r,
        offset_cm=0.4 * (c - 2.0),
        length_wrist=a,
        stiffness_lateral=3e4 * kx,
        damping_lateral=40 * cx,
        stiffness_torsional=3e4 * kz,
        damping_torsional=30 * cz,
    ),
    positive,
    positive,
    positive,
    positive,
    positive,
    positive,
    positive,
    positive,
)


def agrees(a, b, scale, rtol):
    """|a − b| ≤ rtol·|b| + 1e-13·scale at every frequency.

    The oracle (a 2×2 solve) is exact to roundoff *relative to the solution
    vector*, ~1e-16·‖(x, aθ)‖; a component far smaller than that vector (sway
    with c ≈ 0, or x ∝ ω² at low frequency) cannot be checked elementwise below
    that level, hence the absolute floor of 1e-13 (≈ 500 ulp) of ``scale``.
    """
    return bool(np.all(np.abs(a - b) <= rtol * np.abs(b) + 1e-13 * scale))


# --------------------------------------------- (a) independent derivation
def check_against_lagrangian(model: SwayYaw) -> None:
    q = solve_lagrangian(physical(model), F_HZ)
    a = model.length_wrist
    wrist = q[0] + a * q[1]
    scale = np.hypot(np.abs(q[0]), a * np.abs(q[1]))
    # 1e-9: the closed forms (eq. 6–7) and the direct 2×2 solve agree to
    # roundoff (~1e-13); 1e-9 leaves room for the p→s conversion at 500 Hz.
    # The state-space realization gets 1e-7: at low frequency the sway output
    # (∝ ω²) is 1e-6 of the yaw state, and solving (jωI − A) x = B loses the
    # digits that the cancellation needs (observed up to 3e-9).
    for out, ref in (("sway-displacement", q[0]), ("yaw-angle", q[1]), ("wrist-displacement", wrist)):
        closed = model.rational(out, "base-angle").response(F_HZ)
        state_space = model.frequency_response(F_HZ, output=out, input="base-angle").h
        assert agrees(closed, ref, scale, 1e-9), out
        assert agrees(state_space, ref, scale, 1e-7), out
    for y in (-0.7 * a, 0.0, 0.4 * a, model.offset_cm, 1.3):
        ref = q[0] + y * q[1]
        big = scale * max(1.0, abs(y) / a)
        assert agrees(model.station_rational(y).response(F_HZ), ref, big, 1e-9), y
        assert agrees(model.station_response(F_HZ, y).h, ref, big, 1e-9), y


def test_preset_transfer_functions_match_lagrangian_solution():
    check_against_lagrangian(FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0))


@pytest.mark.parametrize("offset", [0.0, 4e-6, -0.3])
def test_centre_of_mass_at_or_behind_o_matches_lagrangian_solution(offset):
    # c = 0 decouples sway (x ≡ 0); tiny c makes x tiny against θ; c < 0 puts G behind O
    check_against_lagrangian(
        SwayYaw(
            mass=10.0,
            radius_of_gyration=0.3,
            offset_cm=offset,
            length_wrist=1.0,
            stiffness_lateral=3e4,
            damping_lateral=40.0,
            stiffness_torsional=3e4,
            damping_torsional=30.0,
        )
    )


@settings(max_examples=25, deadline=None, derandomize=True)
@given(dimensional_models)
def test_eq6_eq7_match_lagrangian_solution_for_random_parameters(model):
    check_against_lagrangian(model)


def test_nondimensional_model_is_eq6_with_displacements_over_a():
    nd = FOREARM_SWAY_YAW
    dim = nd.dimensional(mass=3.0, length_wrist=0.8)
    q = solve_lagrangian(physical(dim), F_HZ)
    a = dim.length_wrist
    refs = {"sway-displacement": q[0] / a, "yaw-angle": q[1], "wrist-displacement": q[0] / a + q[1]}
    p = 2j * np.pi * F_HZ / nd.omega0
    for out, ref in refs.items():
        # same 1e-9 as above: both sides are exact up to roundoff
        np.testing.assert_allclose(nd.rational(out, "base-angle").response(F_HZ), ref, rtol=1e-9)
        np.testing.assert_allclose(nd.frequency_response(F_HZ, output=out, input="base-angle").h, ref, rtol=1e-9)
        np.testing.assert_allclose(nd.rational_p(out)(p), ref, rtol=1e-9)
    np.testing.assert_allclose(nd.station_rational(-0.5).response(F_HZ), q[0] / a - 0.5 * q[1], rtol=1e-9)


def test_mechanical_matrices_equal_the_lagrangian_ones():
    model = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    mm = model.mechanical_matrices()
    ref = lagrangian_matrices(*physical(model))
    names = ("mass", "damping", "stiffness", "input_stiffness", "input_damping")
    for name, r in zip(names, ref):
        np.testing.assert_allclose(mm[name], r, rtol=1e-12, atol=1e-12 * np.max(np.abs(r)))  # roundoff only
        assert not mm[name].flags.writeable


def test_derived_outputs_are_powers_of_s():
    model = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    s = 2j * np.pi * F_HZ
    disp = model.frequency_response(F_HZ, output="wrist-displacement", input="base-angle").h
    acc = model.frequency_response(F_HZ, output="wrist-acceleration", input="base-angle").h
    np.testing.assert_allclose(acc, s**2 * disp, rtol=1e-12)  # exact multiplication
    assert model.dc_gain("yaw-angle", "base-angle") == pytest.approx(1.0, rel=1e-12)  # K/K
    assert model.dc_gain("sway-displacement", "base-angle") == 0.0


# ------------------------------------------------- (b) the paper's numbers
def test_preset_gives_paper_natural_frequencies_and_damping():
    f = FOREARM_SWAY_YAW.natural_frequencies()
    z = FOREARM_SWAY_YAW.damping_ratios()
    # The sheet's set (c̄=0.5, r̄=0.424, B=0.106, K=1.062, A=0.982) is given to
    # 3–4 significant digits; it reproduces 0.9 and 2.7 to 4 significant
    # digits (0.9001, 2.7002: rel. error < 2e-4) and ζ to the two digits the
    # paper prints (0.04507 → 0.045, 0.1402 → 0.14: rel. error < 2e-3).
    np.testing.assert_allclose([f["sway"], f["yaw"]], [0.9, 2.7], rtol=2e-4)
    np.testing.assert_allclose([z["sway"], z["yaw"]], [0.045, 0.14], rtol=2e-3)
    assert round(z["sway"], 3) == 0.045 and round(z["yaw"], 2) == 0.14
    assert round(f["sway"], 3) == 0.9 and round(f["yaw"], 3) == 2.7


def test_preset_in_hz_is_the_measured_13_and_37_hz():
    f = {m.name: m.f_hz for m in FOREARM_SWAY_YAW.modes()}
    assert FOREARM_SWAY_YAW.omega0 == pytest.approx(88.0, rel=1e-15)
    # 0.9·88/2π = 12.6 Hz and 2.7·88/2π = 37.8 Hz; the paper calls the measured
    # values "approximately 13 Hz and 37 Hz": within 5 %.
    assert f["sway"] == pytest.approx(0.9 * 88 / (2 * np.pi), rel=2e-4)
    assert f["yaw"] == pytest.approx(2.7 * 88 / (2 * np.pi), rel=2e-4)
    assert abs(f["sway"] / 13 - 1) < 0.05 and abs(f["yaw"] / 37 - 1) < 0.05


def test_modes_agree_with_poles_of_eq6_denominator():
    poles = np.roots(FOREARM_SWAY_YAW.characteristic_polynomial_p())
    upper = sorted((p for p in poles if p.imag > 0), key=abs)
    nf = FOREARM_SWAY_YAW.natural_frequencies()
    z = FOREARM_SWAY_YAW.damping_ratios()
    # roots of a quartic vs eigenvalues of the state matrix: roundoff only
    np.testing.assert_allclose([abs(p) for p in upper], [nf["sway"], nf["yaw"]], rtol=1e-10)
    np.testing.assert_allclose([-p.real / abs(p) for p in upper], [z["sway"], z["yaw"]], rtol=1e-9)


# --------------------------------------------------------- (c) mode shapes
def test_mode_shapes_are_the_sheets_plus_1_61_and_minus_0_585():
    shapes = FOREARM_SWAY_YAW.mode_shapes()
    # the sheet prints three significant digits
    assert shapes["sway"] == pytest.approx(1.61, abs=0.005)
    assert shapes["yaw"] == pytest.approx(-0.585, abs=0.0005)
    # and they are the undamped eigenvectors of M⁻¹K from the Lagrangian
    dim = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    mass, _, stiff, _, _ = lagrangian_matrices(*physical(dim))
    w2, vec = np.linalg.eig(np.linalg.solve(mass, stiff))
    ratios = [vec[0, i] / vec[1, i] for i in np.argsort(w2)]
    np.testing.assert_allclose([shapes["sway"], shapes["yaw"]], ratios, rtol=1e-9)  # roundoff
    for mode in dim.modes():
        assert mode.shape == (pytest.approx(shapes[mode.name], rel=1e-12), 1.0)


def test_sway_is_the_mode_with_more_lateral_strain_energy():
    for model in (
        FOREARM_SWAY_YAW,
        # stiff lateral support: the sway mode is now the upper one
        SwayYawNondimensional.from_paper(cbar=0.5, rbar=0.424, B=0.106, K=20.0, A=0.982, omega0=88.0),
    ):
        k = model.lateral_stiffness_ratio
        for mode in model.modes():
            ratio = mode.shape[0]
            lateral = k * ratio**2 / (k * ratio**2 + 1.0)
            assert (lateral > 0.5) == (mode.name == "sway"), (model, mode)
    stiff = SwayYawNondimensional.from_paper(cbar=0.5, rbar=0.424, B=0.106, K=20.0, A=0.982, omega0=88.0)
    assert [m.name for m in stiff.modes()] == ["yaw", "sway"]


def test_centre_of_mass_at_o_decouples_sway_and_yaw():
    model = SwayYawNondimensional.from_paper(cbar=0.0, rbar=0.4, B=0.1, K=1.0, A=1.0, omega0=88.0)
    shapes = model.mode_shapes()
    assert shapes["sway"] == math.inf and shapes["yaw"] == 0.0
    nf = model.natural_frequencies()
    # uncoupled: sway sqrt(K)=1, yaw 1/r̄ (undamped; damped |p| equals ω_n for a single DOF)
    np.testing.assert_allclose([nf["sway"], nf["yaw"]], [1.0, 1 / 0.4], rtol=1e-12)


def test_overdamped_modes_are_reported_with_zeta_above_one():
    model = SwayYawNondimensional.from_paper(cbar=0.5, rbar=0.424, B=6.0, K=1.062, A=2.0, omega0=88.0)
    modes = {m.name: m for m in model.modes()}
    assert set(modes) == {"sway", "yaw"}
    assert max(m.zeta for m in modes.values()) > 1.0
    # the product of all pole magnitudes is K/r̄² (constant term of D(p) over its lead)
    prod = 1.0
    for m in modes.values():
        prod *= (2 * np.pi * m.f_hz / model.omega0) ** 2
    assert prod == pytest.approx(1.062 / 0.424**2, rel=1e-9)


# ------------------------------------------------------- (d) round trips
@settings(max_examples=40, deadline=None, derandomize=True)
@given(dimensional_models)
def test_dimensional_to_nondimensional_and_back(model):
    nd = model.nondimensional()
    assert nd.omega0 == pytest.approx(
        math.sqrt(model.stiffness_torsional / (model.mass * model.length_wrist**2)), rel=1e-12
    )
    back = nd.dimensional(mass=model.mass, length_wrist=model.length_wrist)
    for name, value in model.parameters().items():
        assert getattr(back, name) == pytest.approx(value, rel=1e-12), name  # roundoff


@settings(max_examples=40, deadline=None, derandomize=True)
# B is 0 or >= 1e-6: a subnormal B underflows A·B to 0, and A is then lost (float range, not physics)
@given(
    st.floats(-1.0, 1.0),
    st.floats(0.1, 1.0),
    st.one_of(st.just(0.0), st.floats(1e-6, 1.0)),
    st.floats(0.1, 10.0),
    st.floats(0.0, 5.0),
    st.floats(1.0, 100.0),
    st.floats(0.1, 100.0),
    st.floats(0.1, 3.0),
)
def test_nondimensional_to_dimensional_and_back(cbar, rbar, b, k, a_ratio, f0, mass, length):
    nd = SwayYawNondimensional(
        offset_cm_ratio=cbar,
        radius_of_gyration_ratio=rbar,
        torsional_damping_number=b,
        lateral_stiffness_ratio=k,
        lateral_damping_ratio=a_ratio,
        reference_frequency_hz=f0,
    )
    back = nd.dimensional(mass=mass, length_wrist=length).nondimensional()
    for name, value in nd.parameters().items():
        expected = 0.0 if (name == "lateral_damping_ratio" and b == 0.0) else value
        assert getattr(back, name) == pytest.approx(expected, rel=1e-12, abs=1e-14), name


def test_dimensional_and_nondimensional_responses_agree():
    nd = FOREARM_SWAY_YAW
    dim = nd.dimensional(mass=6.0, length_wrist=1.7)
    for out, scale in (("yaw-angle", 1.0), ("sway-displacement", 1.7), ("wrist-displacement", 1.7)):
        np.testing.assert_allclose(
            dim.rational(out, "base-angle").response(F_HZ),
            scale * nd.rational(out, "base-angle").response(F_HZ),
            rtol=1e-10,
        )  # the same closed form: roundoff
        np.testing.assert_allclose(
            dim.frequency_response(F_HZ, output=out, input="base-angle").h,
            scale * nd.frequency_response(F_HZ, output=out, input="base-angle").h,
            rtol=1e-7,
        )  # two state-space realizations: see check_against_lagrangian
    np.testing.assert_allclose(
        dim.station_rational(-0.85).response(F_HZ), 1.7 * nd.station_rational(-0.5).response(F_HZ), rtol=1e-10
    )
    assert dim.natural_frequencies() == pytest.approx({m.name: m.f_hz for m in nd.modes()}, rel=1e-12)


def test_from_paper_and_symbols_round_trip():
    sym = FOREARM_SWAY_YAW.symbols()
    assert sym == pytest.approx(
        {"cbar": 0.5, "rbar": 0.424, "B": 0.106, "K": 1.062, "A": 0.982, "omega0": 88.0}, rel=1e-15
    )
    again = SwayYawNondimensional.from_paper(**sym)
    assert again.parameters() == FOREARM_SWAY_YAW.parameters()


def test_zero_damping_on_both_supports_has_a_equal_zero():
    model = SwayYaw(
        mass=5.0,
        radius_of_gyration=0.4,
        offset_cm=0.5,
        length_wrist=1.0,
        stiffness_lateral=4e4,
        damping_lateral=0.0,
        stiffness_torsional=4e4,
        damping_torsional=0.0,
    )
    nd = model.nondimensional()
    assert nd.lateral_damping_ratio == 0.0 and nd.torsional_damping_number == 0.0
    assert all(m.zeta == pytest.approx(0.0, abs=1e-9) for m in model.modes())  # undamped: Re p = 0 up to roundoff


def test_station_response_metadata_and_unit():
    model = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    frf = model.station_response([1.0, 2.0], -0.3)
    assert frf.output == "station-displacement" and frf.unit == "m/rad"
    assert frf.metadata["station_m"] == "-0.3"
    np.testing.assert_allclose(
        model.station_response(F_HZ, 1.0).h,
        model.frequency_response(F_HZ, output="wrist-displacement", input="base-angle").h,
        rtol=1e-12,
    )


# ------------------------------------------------------------ (e) errors
GOOD = dict(
    mass=6.0,
    radius_of_gyration=0.4,
    offset_cm=0.5,
    length_wrist=1.0,
    stiffness_lateral=5e4,
    damping_lateral=50.0,
    stiffness_torsional=4e4,
    damping_torsional=50.0,
)


@pytest.mark.parametrize(
    "name", ["mass", "radius_of_gyration", "length_wrist", "stiffness_lateral", "stiffness_torsional"]
)
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_dimensional_rejects_nonpositive(name, bad):
    with pytest.raises(ParameterError, match=f"{name}=.* must be finite"):
        SwayYaw(**{**GOOD, name: bad})


@pytest.mark.parametrize("name", ["damping_lateral", "damping_torsional"])
def test_dimensional_rejects_negative_damping(name):
    with pytest.raises(ParameterError, match=f"{name}=-1.0 must be finite and >= 0"):
        SwayYaw(**{**GOOD, name: -1.0})


@pytest.mark.parametrize("bad", [float("inf"), "half", True])
def test_dimensional_rejects_bad_offset(bad):
    with pytest.raises(ParameterError, match="offset_cm="):
        SwayYaw(**{**GOOD, "offset_cm": bad})


def test_lateral_damping_without_torsional_damping_has_no_nondimensional_form():
    model = SwayYaw(**{**GOOD, "damping_torsional": 0.0})
    with pytest.raises(ParameterError, match="damping_torsional=0 with damping_lateral=50.0 > 0.*A = a² c_x/c_z"):
        model.nondimensional()
    # the physical model itself is fine: eq. 6–7 only need A·B
    check_against_lagrangian(model)


ND_GOOD = dict(
    offset_cm_ratio=0.5,
    radius_of_gyration_ratio=0.424,
    torsional_damping_number=0.106,
    lateral_stiffness_ratio=1.062,
    lateral_damping_ratio=0.982,
    reference_frequency_hz=14.0,
)


@pytest.mark.parametrize("name", ["radius_of_gyration_ratio", "lateral_stiffness_ratio", "reference_frequency_hz"])
def test_nondimensional_rejects_nonpositive(name):
    with pytest.raises(ParameterError, match=f"{name}=0.0 must be finite and > 0"):
        SwayYawNondimensional(**{**ND_GOOD, name: 0.0})


@pytest.mark.parametrize("name", ["torsional_damping_number", "lateral_damping_ratio"])
def test_nondimensional_rejects_negative(name):
    with pytest.raises(ParameterError, match=f"{name}=-0.1 must be finite and >= 0"):
        SwayYawNondimensional(**{**ND_GOOD, name: -0.1})


def test_nondimensional_rejects_bad_offset():
    with pytest.raises(ParameterError, match="offset_cm_ratio=nan must be finite"):
        SwayYawNondimensional(**{**ND_GOOD, "offset_cm_ratio": float("nan")})


def test_from_paper_rejects_bad_omega0():
    with pytest.raises(ParameterError, match="omega0=-88.0 must be finite and > 0 rad/s"):
        SwayYawNondimensional.from_paper(cbar=0.5, rbar=0.4, B=0.1, K=1.0, A=1.0, omega0=-88.0)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"mass": 0.0, "length_wrist": 1.0}, "mass=0.0 must be finite and > 0 kg"),
        ({"mass": 1.0, "length_wrist": -1.0}, "length_wrist=-1.0 must be .* m"),
    ],
)
def test_dimensional_scale_must_be_positive(kw, match):
    with pytest.raises(ParameterError, match=match):
        FOREARM_SWAY_YAW.dimensional(**kw)


def test_rational_p_rejects_other_outputs():
    with pytest.raises(ParameterError, match="output='yaw-velocity' has no eq. 6–7 form"):
        FOREARM_SWAY_YAW.rational_p("yaw-velocity")


@pytest.mark.parametrize("bad", [float("nan"), "wrist"])
def test_station_must_be_a_finite_number(bad):
    model = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    with pytest.raises(ParameterError, match="station="):
        model.station_rational(bad)
    with pytest.raises(ParameterError, match="station="):
        model.station_response([1.0], bad)


def test_station_response_rejects_negative_frequency():
    with pytest.raises(ParameterError, match=r"f_hz\[0\]=-1.0 must be >= 0 Hz"):
        FOREARM_SWAY_YAW.station_response([-1.0], 0.5)


def test_channels_outside_the_model_are_rejected():
    with pytest.raises(ParameterError, match="input='current' is not an input of the sway-yaw .nondimensional. model"):
        FOREARM_SWAY_YAW.rational("yaw-angle", "current")
    with pytest.raises(ParameterError, match="output='motor-velocity' is not an output of the sway-yaw model"):
        FOREARM_SWAY_YAW.dimensional(mass=1.0, length_wrist=1.0).frequency_response(
            [1.0], output="motor-velocity", input="base-angle"
        )


def test_modal_helper_rejects_inconsistent_springs():
    # a free body with one spring cannot have two named elastic modes
    with pytest.raises(DrivefreqError, match="internal: 1 elastic modes for 2 springs"):
        classify_modes(
            np.eye(2), np.zeros((2, 2)), {"a": (1.0, np.array([1.0, -1.0])), "b": (2.0, np.array([1.0, -1.0]))}
        )
