"""The four-DOF drive + forearm model (Good, Sweet & Strobel 1985, Fig. 3–4).

Oracles: the paper's mode frequencies; the reduction to the two-inertia model
of eq. 2 as the forearm support stiffens; Fig. 3's three resonances; matrices
extracted in this file from the Lagrangian and solved directly; the exact
kinematic link to the sway/yaw sub-system; Maxwell–Betti reciprocity; the
interlacing of constrained and free natural frequencies.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivefreq import FOREARM_SWAY_YAW, FourDofDrive, ParameterError, base_four_dof
from drivefreq.models import AXES, four_dof_for_axis

MODEL = base_four_dof()
F_HZ = np.geomspace(0.1, 200.0, 301)


def stiffened(model: FourDofDrive, factor: float) -> FourDofDrive:
    fa = model.forearm
    return dataclasses.replace(
        model,
        forearm=dataclasses.replace(
            fa, stiffness_lateral=fa.stiffness_lateral * factor, stiffness_torsional=fa.stiffness_torsional * factor
        ),
    )


# ----------------------------------------------------------- the oracle
def lagrangian_matrices(model: FourDofDrive):
    """M, C, K, F of q = (θm, θ_b, x, θ) by polarization of T, V, R and δW.

    T = ½Jm θ̇m² + ½J_b θ̇_b² + ½M(ẋ + cθ̇)² + ½Mr²θ̇²
    V = ½k(θm − Nθ_b)² + ½k_x x² + ½k_z(θ − θ_b)²
    R = ½Bm θ̇m² + ½N²Bl θ̇_b² + ½c(θ̇m − Nθ̇_b)² + ½c_x ẋ² + ½c_z(θ̇ − θ̇_b)²
    δW = Kt Ic δθm + Tl δ(Nθ_b) + F δ(x + aθ)
    """
    d, fa = model.drive, model.forearm
    n = d.gear_ratio
    jb = d.inertia_load * n**2 - fa.mass * (fa.offset_cm**2 + fa.radius_of_gyration**2)

    def kinetic(tm, tb, x, th):
        return (
            0.5 * d.inertia_motor * tm**2
            + 0.5 * jb * tb**2
            + 0.5 * fa.mass * (x + fa.offset_cm * th) ** 2
            + 0.5 * fa.mass * fa.radius_of_gyration**2 * th**2
        )

    def potential(tm, tb, x, th):
        return (
            0.5 * d.stiffness * (tm - n * tb) ** 2
            + 0.5 * fa.stiffness_lateral * x**2
            + 0.5 * fa.stiffness_torsional * (th - tb) ** 2
        )

    def dissipation(tm, tb, x, th):
        return (
            0.5 * d.damping_motor * tm**2
            + 0.5 * n**2 * d.damping_load * tb**2
            + 0.5 * d.shaft_damping * (tm - n * tb) ** 2
            + 0.5 * fa.damping_lateral * x**2
            + 0.5 * fa.damping_torsional * (th - tb) ** 2
        )

    def hessian(fun):
        e = np.eye(4)
        return np.array([[fun(*(e[i] + e[j])) - fun(*e[i]) - fun(*e[j]) for j in range(4)] for i in range(4)])

    def work(tm, tb, x, th):  # δW per unit input, columns (Ic, Tl, F)
        return np.array([d.torque_constant * tm, n * tb, x + fa.length_wrist * th])

    forcing = np.array([work(*e) for e in np.eye(4)])
    return hessian(kinetic), hessian(dissipation), hessian(potential), forcing


def solve(model: FourDofDrive, f_hz):
    """Receptances q/u at f_hz: shape (4 coordinates, 3 inputs, n_f)."""
    mass, damp, stiff, forcing = lagrangian_matrices(model)
    out = [np.linalg.solve(-w * w * mass + 1j * w * damp + stiff, forcing) for w in 2 * np.pi * np.asarray(f_hz)]
    return np.moveaxis(np.array(out), 0, -1)


# -------------------------------------------------------- preset modes
def test_base_preset_modes_are_named_and_near_the_paper():
    modes = MODEL.modes()
    assert [m.name for m in modes] == ["rigid-body", "torsional", "sway", "yaw"]
    f = {m.name: m.f_hz for m in modes}
    # the rule: each within 10 % of the paper (torsional 9–9.6 Hz,
    # sway 14 Hz, yaw 40 Hz — paper Fig. 3 and eq. 3)
    assert abs(f["torsional"] / 9.6 - 1) < 0.10 and abs(f["torsional"] / 9.0 - 1) < 0.10
    assert abs(f["sway"] / 14.0 - 1) < 0.10
    assert abs(f["yaw"] / 40.0 - 1) < 0.10
    rigid = modes[0]
    assert rigid.f_hz is None and rigid.tau_s > 0
    # rigid body: the paper's aperiodic mode of eq. 3, 1/20.7 s = 48 ms (the
    # forearm does not change the total inertia, so within 2 %)
    assert rigid.tau_s == pytest.approx(1 / 20.7, rel=0.02)
    np.testing.assert_allclose(rigid.shape, [1.0, 1.0, 0.0, 1.0], atol=1e-9)  # everything turns together


def test_coupling_raises_sway_and_yaw_and_interlaces():
    # Holding θ_b adds one constraint; Rayleigh's theorem interlaces the free
    # and constrained undamped frequencies: 0 ≤ √(k/Jm) ≤ ω_t ≤ ω_sway,fixed ≤
    # ω_s ≤ ω_yaw,fixed ≤ ω_y. Checked on the Lagrangian matrices (no model code).
    mass, _, stiff, _ = lagrangian_matrices(MODEL)
    free = np.sqrt(np.clip(np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real), 0, None))
    keep = [0, 2, 3]
    fixed = np.sqrt(
        np.sort(np.linalg.eigvals(np.linalg.solve(mass[np.ix_(keep, keep)], stiff[np.ix_(keep, keep)])).real)
    )
    assert np.all(free[:-1] <= fixed + 1e-9) and np.all(fixed <= free[1:] + 1e-9)
    # the model's damped modes follow the same order and move the way the paper says (13→14, 37→40 Hz)
    f = {m.name: m.f_hz for m in MODEL.modes()}
    fixed_base = MODEL.forearm.natural_frequencies()
    assert fixed[0] / (2 * np.pi) < f["torsional"] < fixed_base["sway"] < f["sway"] < fixed_base["yaw"] < f["yaw"]


def test_modes_are_named_by_strain_energy():
    energy = MODEL.strain_energy_fractions()
    for name, fractions in energy.items():
        assert max(fractions, key=fractions.get) == name
        assert sum(fractions.values()) == pytest.approx(1.0, rel=1e-12)


def test_poles_of_modes_are_eigenvalues_of_the_state_matrix():
    poles = MODEL.poles()
    assert poles.size == 7
    for m in MODEL.modes():
        assert np.min(np.abs(poles - m.pole)) < 1e-9 * abs(m.pole)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.floats(0.05, 1.5), st.floats(0.3, 3.0), st.floats(0.3, 3.0), st.floats(0.0, 3.0))
def test_every_parameter_set_has_the_four_named_modes(mu, stiff_x, stiff_z, damp):
    fa = FOREARM_SWAY_YAW.dimensional(mass=10 * mu, length_wrist=1.0)
    fa = dataclasses.replace(
        fa,
        stiffness_lateral=fa.stiffness_lateral * stiff_x,
        stiffness_torsional=fa.stiffness_torsional * stiff_z,
        damping_lateral=fa.damping_lateral * damp,
        damping_torsional=fa.damping_torsional * damp,
    )
    model = FourDofDrive(drive=MODEL.drive, forearm=fa)
    modes = model.modes()
    assert sorted(m.name for m in modes) == ["rigid-body", "sway", "torsional", "yaw"]
    poles = model.poles()
    # each complex mode pole is an eigenvalue; the product of all |poles| is
    # det(A) up to sign — every pole is used exactly once
    prod = 1.0
    for m in modes:
        if m.name == "rigid-body":
            prod *= abs(m.pole)
        else:
            prod *= (2 * np.pi * m.f_hz) ** 2
            if m.zeta < 1:
                assert np.min(np.abs(poles - m.pole)) < 1e-8 * abs(m.pole)
    assert prod == pytest.approx(abs(np.prod(poles)), rel=1e-8)


# ------------------------------------------------- reduction to eq. 2
def test_stiff_forearm_reduces_to_two_inertia_poles_and_wm_ic():
    drive = MODEL.rigid_limit()
    assert drive is MODEL.drive
    target_poles = np.sort_complex(np.roots(drive.characteristic_polynomial()))
    f = np.linspace(0.1, 50.0, 500)
    wm2 = drive.frequency_response(f, output="motor-velocity").h
    wl2 = drive.frequency_response(f, output="load-velocity").h
    errors = []
    for factor in (1e2, 1e4, 1e6):
        model = stiffened(MODEL, factor)
        slow = np.sort_complex(model.poles()[:3])
        e_pole = np.max(np.abs(slow - target_poles) / np.abs(target_poles))
        e_wm = np.max(np.abs(model.frequency_response(f, output="motor-velocity").h - wm2) / np.abs(wm2))
        e_wl = np.max(np.abs(model.frequency_response(f, output="load-velocity").h - wl2) / np.abs(wl2))
        errors.append((e_pole, e_wm, e_wl))
    errors = np.array(errors)
    # the forearm modes move to √factor × (14, 40) Hz; their effect below
    # 50 Hz falls like 1/factor: each step of 100 must cut every error by > 30
    assert np.all(errors[1:] < errors[:-1] / 30)
    assert np.all(errors[-1] < 1e-5)
    # at the preset stiffness the coupling is visible: the torsional pole moved
    assert errors[0, 0] > 1e-5


def test_stiff_forearm_keeps_the_whole_load_inertia():
    # J_b + M(c² + r²) = N² Jl, whatever the stiffness
    model = stiffened(MODEL, 1e6)
    fa = model.forearm
    assert model.base_inertia + fa.mass * (fa.offset_cm**2 + fa.radius_of_gyration**2) == pytest.approx(
        model.drive.inertia_load * model.drive.gear_ratio**2, rel=1e-14
    )
    # DC gain of the collocated mobility is Kt/(Bm+Bl) for any forearm (closed form, eq. 2)
    d = model.drive
    assert MODEL.dc_gain("motor-velocity") == pytest.approx(
        d.torque_constant / (d.damping_motor + d.damping_load), rel=1e-9
    )


# ------------------------------------------------------- Fig. 3 peaks
def test_wrist_accelerance_shows_three_resonances_below_50_hz():
    f = np.linspace(0.5, 50.0, 9901)
    h = np.abs(MODEL.frequency_response(f, output="wrist-acceleration", input="wrist-force").h)
    peaks = f[1:-1][(h[1:-1] > h[:-2]) & (h[1:-1] > h[2:])]
    assert peaks.size == 3
    modes = {m.name: m.f_hz for m in MODEL.modes()}
    # each peak belongs to a mode (accelerance peaks sit a little above ω_n)
    for peak, name in zip(peaks, ("torsional", "sway", "yaw")):
        assert 0.0 < peak / modes[name] - 1 < 0.10, (peak, name)
    # and lies within 10 % of Fig. 3's 9, 14 and 40 Hz
    np.testing.assert_allclose(peaks, [9.0, 14.0, 40.0], rtol=0.10)


def test_wrist_acceleration_is_s_squared_times_wrist_displacement():
    s = 2j * np.pi * F_HZ
    disp = MODEL.frequency_response(F_HZ, output="wrist-displacement", input="wrist-force").h
    acc = MODEL.frequency_response(F_HZ, output="wrist-acceleration", input="wrist-force").h
    np.testing.assert_allclose(acc, s**2 * disp, rtol=1e-12)  # exact powers of jω
    assert MODEL.dc_gain("wrist-acceleration", "wrist-force") == 0.0
    assert MODEL.dc_gain("wrist-displacement", "wrist-force") == np.inf  # the arm turns freely
    with pytest.raises(ParameterError, match="integrates 'wrist-velocity': f_hz must not contain 0"):
        MODEL.frequency_response([0.0, 1.0], output="wrist-displacement", input="wrist-force")


# ---------------------------------------- independent check of the matrices
def test_mechanical_matrices_equal_the_lagrangian_ones():
    mm = MODEL.mechanical_matrices()
    for name, ref in zip(("mass", "damping", "stiffness", "input"), lagrangian_matrices(MODEL)):
        np.testing.assert_allclose(mm[name], ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))  # roundoff
        assert not mm[name].flags.writeable
    np.testing.assert_allclose(mm["stiffness"], mm["stiffness"].T, rtol=0, atol=0)


def test_every_channel_matches_the_direct_lagrangian_solution():
    q = solve(MODEL, F_HZ)  # (θm, θ_b, x, θ) per unit input
    n, a = MODEL.drive.gear_ratio, MODEL.forearm.length_wrist
    s = 2j * np.pi * F_HZ
    refs = {
        "motor-angle": q[0],
        "motor-velocity": s * q[0],
        "load-velocity": s * n * q[1],
        "base-angle": q[1],
        "base-velocity": s * q[1],
        "shaft-twist": q[0] - n * q[1],
        "sway-displacement": q[2],
        "yaw-angle": q[3],
        "yaw-velocity": s * q[3],
        "wrist-displacement": q[2] + a * q[3],
        "wrist-acceleration": s**2 * (q[2] + a * q[3]),
    }
    for j, inp in enumerate(MODEL.inputs):
        for out, ref in refs.items():
            h = MODEL.frequency_response(F_HZ, output=out, input=inp).h
            # two exact solutions of the same linear system: 1e-9 covers the
            # conditioning of the 7-state solve (observed < 1e-11)
            np.testing.assert_allclose(h, ref[j], rtol=1e-9, err_msg=f"{out}/{inp}")
            r = MODEL.rational(out, inp).response(F_HZ)
            # polynomial form of a 7th-order system (ss_to_rational): 1e-7
            np.testing.assert_allclose(r, ref[j], rtol=1e-7, err_msg=f"rational {out}/{inp}")


def test_forearm_rows_follow_the_sway_yaw_subsystem_exactly():
    # The forearm feels the drive only through θ_b, so for any input acting on
    # the motor or the base, yaw/θ_b and wrist/θ_b are eq. 6–7 of the sub-system.
    sub = MODEL.forearm
    for inp in ("current", "load-torque"):
        base = MODEL.frequency_response(F_HZ, output="base-angle", input=inp).h
        for out in ("yaw-angle", "sway-displacement", "wrist-displacement"):
            ratio = MODEL.frequency_response(F_HZ, output=out, input=inp).h / base
            np.testing.assert_allclose(
                ratio, sub.rational(out, "base-angle").response(F_HZ), rtol=1e-8, err_msg=f"{out}/{inp}"
            )  # quotient of 7-state solves: roundoff


def test_reciprocity_between_wrist_force_and_drive_inputs():
    # symmetric M, C, K: receptance(i←j) = receptance(j←i) for the collocated generalized forces
    n, kt = MODEL.drive.gear_ratio, MODEL.drive.torque_constant
    wrist_per_tl = MODEL.frequency_response(F_HZ, output="wrist-displacement", input="load-torque").h
    base_per_f = MODEL.frequency_response(F_HZ, output="base-angle", input="wrist-force").h
    np.testing.assert_allclose(wrist_per_tl, n * base_per_f, rtol=1e-9)
    wrist_per_ic = MODEL.frequency_response(F_HZ, output="wrist-displacement", input="current").h
    motor_per_f = MODEL.frequency_response(F_HZ, output="motor-angle", input="wrist-force").h
    np.testing.assert_allclose(wrist_per_ic, kt * motor_per_f, rtol=1e-9)


def test_energy_quadratic_forms_match_the_lagrangian_at_random_states():
    rng = np.random.default_rng(7)
    mm = MODEL.mechanical_matrices()
    d, fa = MODEL.drive, MODEL.forearm
    n = d.gear_ratio
    for _ in range(20):
        q, qd = rng.normal(size=4), rng.normal(size=4)
        tm, tb, x, th = qd
        t = (
            0.5 * d.inertia_motor * tm**2
            + 0.5 * MODEL.base_inertia * tb**2
            + 0.5 * fa.mass * (x + fa.offset_cm * th) ** 2
            + 0.5 * fa.mass * fa.radius_of_gyration**2 * th**2
        )
        tm, tb, x, th = q
        v = (
            0.5 * d.stiffness * (tm - n * tb) ** 2
            + 0.5 * fa.stiffness_lateral * x**2
            + 0.5 * fa.stiffness_torsional * (th - tb) ** 2
        )
        assert 0.5 * qd @ mm["mass"] @ qd == pytest.approx(t, rel=1e-12)
        assert 0.5 * q @ mm["stiffness"] @ q == pytest.approx(v, rel=1e-12)


# ---------------------------------------------------------- construction
def test_from_base_inertia_sets_the_drive_load_inertia():
    drive = AXES["base"].model
    forearm = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    model = FourDofDrive.from_base_inertia(drive=drive, forearm=forearm, base_inertia=5.0)
    assert model.base_inertia == pytest.approx(5.0, rel=1e-12)
    assert model.drive.inertia_load == pytest.approx((5.0 + 6.0 * (0.25 + 0.424**2)) / 100**2, rel=1e-12)
    assert model.drive.inertia_motor == drive.inertia_motor
    params = model.parameters()
    assert params["base_inertia"] == pytest.approx(5.0) and params["mass"] == 6.0
    assert set(params) == set(model.units)


def test_four_dof_for_axis_gives_the_base_preset():
    assert four_dof_for_axis("base").parameters() == MODEL.parameters()


# ----------------------------------------------------------------- errors
def test_rejects_a_forearm_heavier_than_the_load():
    forearm = FOREARM_SWAY_YAW.dimensional(mass=30.0, length_wrist=1.0)
    with pytest.raises(ParameterError, match=r"M\(c²\+r²\)=12.89.* must be smaller than .* N²·Jl=10 kg·m²"):
        FourDofDrive(drive=AXES["base"].model, forearm=forearm)


def test_rejects_wrong_part_types():
    forearm = MODEL.forearm
    with pytest.raises(ParameterError, match="drive must be a TwoInertiaDrive, got FirstOrderAxis"):
        FourDofDrive(drive=AXES["wrist-twist"].model, forearm=forearm)
    with pytest.raises(ParameterError, match="forearm is nondimensional; give it a scale first"):
        FourDofDrive(drive=MODEL.drive, forearm=FOREARM_SWAY_YAW)
    with pytest.raises(ParameterError, match="forearm must be a SwayYaw, got TwoInertiaDrive"):
        FourDofDrive(drive=MODEL.drive, forearm=MODEL.drive)


def test_from_base_inertia_errors():
    forearm = MODEL.forearm
    with pytest.raises(ParameterError, match="base_inertia=0.0 must be finite and > 0 kg·m²"):
        FourDofDrive.from_base_inertia(drive=MODEL.drive, forearm=forearm, base_inertia=0.0)
    with pytest.raises(ParameterError, match="drive must be a TwoInertiaDrive, got str"):
        FourDofDrive.from_base_inertia(drive="base", forearm=forearm, base_inertia=1.0)
    with pytest.raises(ParameterError, match="forearm must be a SwayYaw, got SwayYawNondimensional"):
        FourDofDrive.from_base_inertia(drive=MODEL.drive, forearm=FOREARM_SWAY_YAW, base_inertia=1.0)


@pytest.mark.parametrize("name", ["upper-arm", "forearm", "wrist-twist", "nope"])
def test_axes_without_a_four_dof_preset_are_rejected(name):
    with pytest.raises(ParameterError, match=f"axis '{name}' has no four-DOF/sway-yaw preset; only base"):
        four_dof_for_axis(name)


def test_unknown_channels_are_rejected():
    with pytest.raises(ParameterError, match="input='base-angle' is not an input of the four-dof model"):
        MODEL.rational("yaw-angle", "base-angle")
    with pytest.raises(ParameterError, match="output='station-displacement' is not an output of the four-dof"):
        MODEL.frequency_response([1.0], output="station-displacement", input="wrist-force")


def test_state_space_agrees_with_python_control():
    sys = MODEL.state_space()
    assert list(sys.input_labels) == list(MODEL.inputs) and list(sys.output_labels) == list(MODEL.outputs)
    f = np.array([1.0, 9.0, 14.0, 40.0])
    resp = sys(2j * np.pi * f)  # (outputs, inputs, f) from python-control
    np.testing.assert_allclose(resp, MODEL.response(f), rtol=1e-10)  # same matrices, two solvers
    g = MODEL.transfer_function("wrist-acceleration", "wrist-force")
    np.testing.assert_allclose(
        g(2j * np.pi * f), MODEL.frequency_response(f, output="wrist-acceleration", input="wrist-force").h, rtol=1e-7
    )  # polynomial form, as in the channel test above
