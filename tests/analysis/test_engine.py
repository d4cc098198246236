"""The fit engine (issue 14): the compiled residual's values and analytic Jacobian, the covariance, the
estimator stencil, BLAS on one thread, and the parallel diagnosis.

The Jacobian is held against central differences of the *same* residual (Richardson-extrapolated, so
the reference is accurate to ~1e-9), at seeded random parameter points of every structure and effect;
the data there are the model itself times 1 + 2 % noise, so no phase residual sits near ±π where
differences would jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from drivefreq import AXES, FRF, FitError, ParameterError
from drivefreq.analysis import fit, predict
from drivefreq.analysis._engine import (
    EstimatorStencil,
    one_blas_thread,
    prepare,
    reference_engine,
    uncertainties,
)
from drivefreq.analysis._params import (
    STRUCTURES,
    StructureInfo,
    make_layout,
    resolve_effect,
)
from drivefreq.analysis._problem import Problem
from drivefreq.analysis.diagnosis import _refit_each, candidate_effects
from drivefreq.analysis.nonlinear import (
    Backlash,
    CoulombFriction,
    CurrentLimit,
    StiffeningSpring,
)
from drivefreq.models import base_four_dof
from drivefreq.models.effects import (
    CurrentLoopLag,
    Effect,
    StructuralMode,
    TimeDelay,
    WithEffects,
)
from drivefreq.models.sway_yaw import FOREARM_SWAY_YAW
from drivefreq.models.two_inertia import TwoInertiaDrive

BASE = AXES["base"].model
UPPER = AXES["upper-arm"].model
TWIST = AXES["wrist-twist"].model
F = np.linspace(0.5, 60.0, 240)
HOLD = {"command_hold": "first-order", "fs_hz": "400"}


def _level(pct: float) -> dict[str, str]:
    return {"amplitude_pct": repr(pct), "current_limit_a": "10", "excitation_f_lo_hz": "0", "excitation_f_hi_hz": "60"}


@dataclass(frozen=True, kw_only=True, eq=False)
class Notch(Effect):
    """A user's own linear effect (no closed form in the engine): a real zero, ``1 + s/(2π f0)``."""

    f0_hz: float
    units: ClassVar[dict[str, str]] = {"f0_hz": "Hz"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"f0_hz": (1.0, 1e4)}
    log_parameters: ClassVar[tuple[str, ...]] = ("f0_hz",)
    name: ClassVar[str] = "notch"

    def factor(self, f_hz):
        return 1.0 + 1j * np.asarray(f_hz, float) / self.f0_hz


def _perturbed(values: dict[str, float], names, rng, *, lo=0.7, hi=1.4) -> dict[str, float]:
    out = dict(values)
    for n in names:
        if out[n] > 0:
            out[n] = out[n] * math.exp(rng.uniform(math.log(lo), math.log(hi)))
    return out


def _data(layout, specs, rng, *, stencil=None):
    """The FRFs (model at the layout's values times 1 + 2 % complex noise, σ = 3 %) and the prepared data."""
    base, linear, nonlinear = layout.build(layout.values)
    out = []
    for output, input, meta in specs:
        template = FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01), input=input, output=output, metadata=meta)
        model = WithEffects(model=base, effects=linear) if linear else base
        h = predict(model, template, nonlinear=nonlinear).h
        h = h * (1 + 0.02 * (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)))
        out.append(template.replace(h=h, std=0.03 * np.abs(h)))
    return prepare(out, stencil=stencil)


def _reference_jacobian(problem: Problem, u: np.ndarray) -> np.ndarray:
    """Richardson-extrapolated central differences (second-order one-sided at a bound) of the residual."""
    cols = []
    for i, name in enumerate(problem.layout.free):
        scale = 1.0 if problem.layout.log[name] else max(abs(u[i]), problem.layout.typ.get(name, 1.0))

        def r(x, i=i, scale=scale):
            v = u.copy()
            v[i] += x * scale
            return problem.residual(v)

        h = 1e-4
        if u[i] - 2 * h * scale < problem.lo[i]:  # at the lower bound (a damping at 0)
            d1 = (-3 * r(0) + 4 * r(h) - r(2 * h)) / (2 * h)
            d2 = (-3 * r(0) + 4 * r(h / 2) - r(h)) / h
            cols.append((8 * d2 - d1) / 7 / scale)  # O(h²) one-sided formula, Richardson to O(h³)
        else:
            d1 = (r(h) - r(-h)) / (2 * h)
            d2 = (r(h / 2) - r(-h / 2)) / h
            cols.append((4 * d2 - d1) / 3 / scale)
    return np.column_stack(cols)


def _check(layout, data):
    problem = Problem(layout, data)
    u = layout.to_internal(layout.values)
    r = problem.residual(u)
    assert np.all(np.abs(r) < 1e5), "the test point must be evaluable"
    ja, jf = problem.jacobian(u), _reference_jacobian(problem, u)
    # 1e-6: the brief's bound; the analytic columns are exact to rounding and the reference to ~1e-9.
    # A parameter the FRFs do not depend on (Kt from the load torque) has a zero column in both.
    size = np.linalg.norm(jf, axis=0)
    err = np.linalg.norm(ja - jf, axis=0) / np.maximum(size, 1e-9 * size.max())
    worst = int(np.argmax(err))
    assert err[worst] < 1e-6, (layout.free[worst], err[worst])


CURRENT = [
    ("motor-velocity", "current", HOLD),
    ("load-acceleration", "current", {}),
    ("shaft-twist", "current", {}),
    ("motor-angle", "current", {}),
]
TORQUE = [
    ("motor-velocity", "load-torque", {}),
    ("load-velocity", "load-torque", {}),
    ("shaft-twist", "load-torque", {}),
]
DRIVE = (
    "inertia_motor",
    "inertia_load",
    "damping_motor",
    "damping_load",
    "stiffness",
    "shaft_damping",
    "torque_constant",
)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("specs", [CURRENT, TORQUE], ids=["current", "load-torque"])
def test_two_inertia_jacobian_equals_central_differences(seed, specs):
    rng = np.random.default_rng(seed)
    vals = _perturbed(UPPER.parameters(), DRIVE, rng)
    layout = make_layout("two-inertia", vals, [], {})
    _check(layout, _data(layout, specs, rng))


def test_a_damping_at_its_bound_gets_its_one_sided_derivative():
    rng = np.random.default_rng(4)
    layout = make_layout("two-inertia", BASE.parameters(), [], {})  # Bl = 0: on the bound
    assert layout.values["damping_load"] == 0.0
    _check(layout, _data(layout, CURRENT[:2], rng))


@pytest.mark.parametrize("seed", [5, 6])
def test_first_order_jacobian_equals_central_differences(seed):
    rng = np.random.default_rng(seed)
    vals = _perturbed(TWIST.parameters(), ("inertia_motor", "damping_motor", "torque_constant"), rng)
    layout = make_layout("first-order", vals, [], {})
    _check(layout, _data(layout, [("motor-velocity", "current", HOLD), ("load-velocity", "load-torque", {})], rng))


def _effect_starts(rng):
    return {
        "structural-mode": (
            StructuralMode,
            {"f_hz": rng.uniform(12, 40), "zeta": rng.uniform(0.02, 0.2), "strength": rng.uniform(0.05, 0.5)},
            "linear",
        ),
        "time-delay": (TimeDelay, {"delay_s": rng.uniform(2e-4, 3e-3)}, "linear"),
        "current-loop-lag": (CurrentLoopLag, {"fc_hz": rng.uniform(30, 300)}, "linear"),
        "notch": (Notch, {"f0_hz": rng.uniform(20, 200)}, "linear"),
    }


@pytest.mark.parametrize(
    "effects",
    [
        ["structural-mode"],
        ["time-delay"],
        ["current-loop-lag"],
        ["notch"],
        ["structural-mode", "structural-mode", "time-delay", "current-loop-lag"],
    ],
    ids=lambda e: "+".join(e),
)
@pytest.mark.parametrize("seed", [7, 8])
def test_linear_effects_jacobian_equals_central_differences(effects, seed):
    rng = np.random.default_rng(seed)
    vals = _perturbed({**BASE.parameters(), "damping_load": 1e-3}, DRIVE, rng)
    layout = make_layout("two-inertia", vals, [_effect_starts(rng)[e] for e in effects], {})
    _check(layout, _data(layout, CURRENT[:2] + TORQUE[:1], rng))


def test_the_estimator_stencil_and_the_hold_follow_in_the_jacobian():
    rng = np.random.default_rng(9)
    layout = make_layout(
        "two-inertia", {**BASE.parameters(), "damping_load": 1e-3}, [_effect_starts(rng)["structural-mode"]], {}
    )
    stencil = EstimatorStencil.hann_h1(F[1] - F[0])
    _check(layout, _data(layout, CURRENT[:1] + TORQUE[:1], rng, stencil=stencil))


NONLINEAR = {
    "coulomb-friction": (CoulombFriction, {"torque_nm": 0.05}),
    "stiffening-spring": (StiffeningSpring, {"cubic_stiffness": 30.0}),
    "backlash": (Backlash, {"half_width_rad": 2e-3}),
    "current-limit": (CurrentLimit, {"limit_a": 3.0}),
}


@pytest.mark.parametrize(
    "effects",
    [
        ["coulomb-friction"],
        ["stiffening-spring"],
        ["backlash"],
        ["current-limit"],
        ["coulomb-friction", "current-limit", "structural-mode"],
    ],
    ids=lambda e: "+".join(e),
)
@pytest.mark.parametrize("seed", [10, 11])
def test_nonlinear_effects_jacobian_equals_central_differences(effects, seed):
    rng = np.random.default_rng(seed)
    vals = _perturbed({**BASE.parameters(), "damping_load": 1e-3}, DRIVE, rng)
    specs = []
    for e in effects:
        if e in NONLINEAR:
            cls, start = NONLINEAR[e]
            specs.append((cls, {k: v * math.exp(rng.uniform(-0.3, 0.3)) for k, v in start.items()}, "nonlinear"))
        else:
            specs.append(_effect_starts(rng)[e])
    layout = make_layout("two-inertia", vals, specs, {})
    frfs = [
        ("motor-velocity", "current", _level(5.0)),
        ("motor-velocity", "current", _level(30.0)),
        ("load-velocity", "load-torque", {}),
    ]
    _check(layout, _data(layout, frfs, rng))


@pytest.mark.parametrize("seed", [12, 13])
def test_four_dof_jacobian_equals_central_differences(seed):
    rng = np.random.default_rng(seed)
    model = base_four_dof()
    vals = {**model.drive.parameters(), **model.forearm.parameters()}
    info = STRUCTURES["four-dof"]
    vals = _perturbed(vals, [n for n in info.fitted if n != "inertia_load"], rng)
    vals["inertia_load"] *= math.exp(rng.uniform(0.0, 0.3))  # keeps room for the base inertia
    layout = make_layout("four-dof", vals, [], {})
    _check(
        layout,
        _data(
            layout,
            [
                ("motor-velocity", "current", {}),
                ("wrist-acceleration", "current", {}),
                ("base-velocity", "load-torque", {}),
            ],
            rng,
        ),
    )


@pytest.mark.parametrize("seed", [14, 15])
def test_sway_yaw_jacobian_equals_central_differences(seed):
    rng = np.random.default_rng(seed)
    vals = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0).parameters()
    vals = _perturbed(vals, STRUCTURES["sway-yaw"].fitted, rng)
    layout = make_layout("sway-yaw", vals, [], {})
    _check(
        layout,
        _data(
            layout,
            [
                ("wrist-acceleration", "base-angle", {}),
                ("yaw-angle", "base-angle", {}),
                ("sway-displacement", "base-angle", {}),
            ],
            rng,
        ),
    )


# ------------------------------------------------------------------ values
def test_the_compiled_responses_are_the_models_own():
    """The closed forms of the engine against the models' transfer functions (and the effects' factors)."""
    effects = [StructuralMode(f_hz=17.0, zeta=0.05, strength=0.3), TimeDelay(delay_s=1e-3), CurrentLoopLag(fc_hz=90.0)]
    specs = [resolve_effect(e) for e in effects]
    for model, structure, chans in [
        (UPPER, "two-inertia", CURRENT + TORQUE),
        (TWIST, "first-order", [("motor-velocity", "current", HOLD), ("load-velocity", "load-torque", {})]),
    ]:
        layout = make_layout(structure, model.parameters(), specs, {})
        frfs = [
            FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01), input=i, output=o, metadata=m)
            for o, i, m in chans
        ]
        got = Problem(layout, prepare(frfs)).responses(layout.to_internal(layout.values))
        for frf, h in zip(frfs, got):
            want = model.frequency_response(F, output=frf.output, input=frf.input).h
            if frf.input == "current":
                want = want * np.prod([e.factor(F) for e in effects], axis=0)
            if frf.chain is not None and frf.chain.command_hold == "first-order":
                want = want * np.sinc(F / 400.0) ** 2
            # two evaluations of the same polynomials in a different order: rounding only
            np.testing.assert_allclose(h, want, rtol=1e-11)


def test_a_structure_that_cannot_be_built_has_no_responses(monkeypatch):
    def broken(values):
        raise ParameterError("this model cannot be built")

    monkeypatch.setitem(
        STRUCTURES, "broken", StructureInfo(name="broken", cls=TwoInertiaDrive, fitted=("stiffness",), build=broken)
    )
    layout = make_layout("broken", BASE.parameters(), [], {})
    frf = FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01))
    problem = Problem(layout, prepare([frf]))
    assert np.all(problem.residual(layout.to_internal(layout.values)) == 1e6)
    with pytest.raises(FitError, match=r"the broken model cannot be built at its start values"):
        problem.responses(layout.to_internal(layout.values))


# -------------------------------------------------------------- covariance
def test_the_covariance_equals_the_finite_difference_one():
    rng = np.random.default_rng(16)
    truth = [StructuralMode(f_hz=23.0, zeta=0.04, strength=0.2)]
    frfs = []
    for pct in (10.0, 40.0):
        h = BASE.frequency_response(F, output="motor-velocity").h * truth[0].factor(F)
        e = (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)) / math.sqrt(2)
        frfs.append(FRF(f_hz=F, h=h + 0.02 * np.abs(h) * e, std=0.02 * np.abs(h), metadata=_level(pct)))
    for effects in (["structural-mode:f_hz=23"], ["structural-mode:f_hz=23", "coulomb-friction"]):
        r = fit(frfs, "two-inertia", effects=effects)
        data = prepare(frfs)
        ours = uncertainties(r.layout, data, r.values())
        with reference_engine():
            theirs = uncertainties(r.layout, data, r.values())
        for a, b in zip(ours[1:], theirs[1:]):
            assert np.array_equal(a, b)  # identifiable, at-bound masks and rank
        ok = ~np.isnan(theirs[0])
        # the finite-difference Jacobian (steps 1e-5) is accurate to ~1e-8; the covariance follows
        np.testing.assert_allclose(ours[0][ok], theirs[0][ok], rtol=1e-5, atol=1e-5 * np.max(np.abs(theirs[0][ok])))


# ------------------------------------------------------------------ stencil
def _two_inertia_response(f_hz, jm, jl, bm, bl, k, c, kt):
    """Eq. 2 as state space (ωm, ωl, Δθ), solved at each frequency here (no drivefreq model code)."""
    a = np.array([[-(bm + c) / jm, c / jm, -k / jm], [c / jl, -(bl + c) / jl, k / jl], [1.0, -1.0, 0.0]])
    b = np.array([kt / jm, 0.0, 0.0])
    s = 2j * np.pi * np.asarray(f_hz)
    x = np.linalg.solve(s[:, None, None] * np.eye(3) - a, np.broadcast_to(b, (s.size, 3))[..., None])
    return x[:, 0, 0]


def test_a_sharp_resonance_smoothed_by_the_estimator_is_fitted_without_bias_only_with_the_stencil():
    # a lightly damped drive (torsional ζ ≈ 0.006): its -3 dB width (0.11 Hz) is below the line spacing
    params = {"jm": 1e-3, "jl": 1e-3, "bm": 0.03, "bl": 0.0, "k": 2.0, "c": 2e-4, "kt": 1.0}
    df = 0.25
    f = np.arange(1, 241) * df

    def true(fq):
        return _two_inertia_response(fq, **params)

    h = true(f - df) / 6 + 2 * true(f) / 3 + true(f + df) / 6  # the Hann-windowed H1's expectation
    rng = np.random.default_rng(17)
    std = 0.01 * np.abs(h)
    e = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / math.sqrt(2)
    frf = FRF(f_hz=f, h=h + std * e, std=std)
    fixed = {"torque_constant": 1.0, "damping_load": 0.0}
    plain = fit(frf, "two-inertia", fixed=fixed)
    smoothed = fit(frf, "two-inertia", fixed=fixed, stencil=EstimatorStencil.hann_h1(df))
    c_plain, c_smooth = plain.parameters["shaft_damping"], smoothed.parameters["shaft_damping"]
    # with the stencil: the truth within 3 σ and χ² per line within noise; without: the damping is biased
    # high (the smoothing widens the resonance) by a fifth and many σ — while χ² looks fine (issue 13, 4.)
    assert abs(c_smooth.value - params["c"]) < 3 * c_smooth.std
    assert smoothed.statistics.within_noise
    assert c_plain.value - params["c"] > max(5 * c_plain.std, 0.15 * params["c"])
    # the stencil travels to the refits of a diagnosis
    assert smoothed.prepared[0].stencil == EstimatorStencil.hann_h1(df)


def test_a_stencil_must_be_a_stencil():
    with pytest.raises(
        ParameterError,
        match=r"needs as many weights as offsets_hz \(at least one\), got 2 "
        r"offsets and 1 weights",
    ):
        EstimatorStencil(offsets_hz=(-1.0, 1.0), weights=(1.0,))
    with pytest.raises(ParameterError, match=r"the estimator stencil's weights must sum to 1, got 0.9"):
        EstimatorStencil(offsets_hz=(-1.0, 1.0), weights=(0.4, 0.5))
    with pytest.raises(ParameterError, match=r"line_spacing_hz=0.0 must be finite and > 0 Hz"):
        EstimatorStencil.hann_h1(0.0)
    frf = FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01))
    with pytest.raises(
        ParameterError,
        match=r"stencil must be an EstimatorStencil, None, or one of them for "
        r"each of the 2 FRFs",
    ):
        fit([frf, frf], "two-inertia", stencil=[EstimatorStencil.hann_h1(1.0)])


def test_stencil_points_at_or_below_0_hz_are_left_out_and_the_rest_renormalized():
    # a Welch estimate removes each segment's mean: the DC bin is zero, the first line averages the lines above
    frf = FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01))
    d = prepare([frf], stencil=EstimatorStencil.hann_h1(1.0))[0]
    low = d.f <= 1.0
    assert np.all(d.offsets_hz[low] == [0.0, 0.0, 1.0]) and np.allclose(d.weights[low], [0.0, 0.8, 0.2])
    assert np.all(d.offsets_hz[~low] == [-1.0, 0.0, 1.0]) and np.allclose(d.weights[~low], [1 / 6, 2 / 3, 1 / 6])


# ------------------------------------------------------- BLAS and threads
def test_blas_runs_on_one_thread_inside_the_fit_only():
    from threadpoolctl import threadpool_info

    def blas_threads():
        return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    before = blas_threads()
    with one_blas_thread():
        assert set(blas_threads().values()) == {1}
    assert blas_threads() == before


def test_the_parallel_diagnosis_equals_the_serial_one():
    rng = np.random.default_rng(18)
    mode = StructuralMode(f_hz=23.0, zeta=0.04, strength=0.2)
    f = F[::3]
    frfs = []
    for pct in (10.0, 40.0):
        h = BASE.frequency_response(f, output="motor-velocity").h * mode.factor(f)
        e = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / math.sqrt(2)
        frfs.append(FRF(f_hz=f, h=h + 0.02 * np.abs(h) * e, std=0.02 * np.abs(h), metadata=_level(pct)))
    base = fit(frfs, "two-inertia")
    specs = [resolve_effect(n) for n in candidate_effects(base)]
    assert len(specs) == 7
    serial = _refit_each(base, specs, 0.25, workers=1)
    parallel = _refit_each(base, specs, 0.25, workers=2)
    for a, b in zip(serial, parallel, strict=True):
        assert a.structure == b.structure
        assert a.values() == b.values()  # the same numbers, bit for bit
        assert a.statistics.chi2 == b.statistics.chi2


def test_lines_the_fit_does_not_use_may_hold_anything():
    # a zero estimate and a huge σ at lines the comparison leaves out: no warning, no effect on the fit
    h = UPPER.frequency_response(F, output="motor-velocity").h.copy()
    std = 0.01 * np.abs(h)
    h[5], std[5], std[9] = 0.0, 1.0, 1e3
    r = fit(FRF(f_hz=F, h=h, std=std), "two-inertia")
    assert r.statistics.n_excluded == 2
    assert r.statistics.chi2_per_line < 1e-6  # the other lines are the model itself


def test_where_friction_holds_the_drive_at_rest_the_nonlinear_residual_is_bad():
    # 50 N·m of Coulomb friction against ~1 N·m of random motor torque: no moving equivalent exists
    layout = make_layout("two-inertia", BASE.parameters(), [(CoulombFriction, {"torque_nm": 50.0}, "nonlinear")], {})
    frfs = [FRF(f_hz=F, h=np.ones(F.size), std=np.full(F.size, 0.01), metadata=_level(p)) for p in (5.0, 10.0)]
    problem = Problem(layout, prepare(frfs))
    u = layout.to_internal(layout.values)
    assert np.all(problem.residual(u) == 1e6) and not np.any(problem.jacobian(u))
    block = problem.blocks[0]
    with pytest.raises(FitError, match=r"no random-input equivalent at these parameters"):
        block._solve(problem.theta(u)[block.pos])
