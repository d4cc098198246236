"""Loop analysis against python-control: margins, crossings, Ms and bandwidth on the base axis; FRF warnings.

The oracle is python-control's ``stability_margins`` on the same loop built
independently from transfer functions (``TwoInertiaDrive.transfer_function``
times a controller written here with ``control.tf``): polynomial roots for a
``TransferFunction``, spline interpolation for an ``FRD``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import drivefreq as df
from drivefreq import FRF, Rational
from drivefreq.design import Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI, analyze_loop
from drivefreq.errors import ParameterError
from tests.design.conftest import EXAMPLE_KP, EXAMPLE_TI_S

control = pytest.importorskip("control")

#: Padé order of the delay in the python-control oracle: order 8 is exact to
#: 1e-7 rad in phase for ωτ <= 5 (1.6 kHz at 0.5 ms; the delay's first phase
#: crossover is at ωτ = π/2); crossings above that are not compared.
ORACLE_PADE = 8
ORACLE_F_MAX_HZ = 5.0 / (2 * math.pi * 5e-4)


def _ct_pi(kp, ti):
    return control.tf([kp * ti, kp], [ti, 0.0])


def _ct_notch(f_hz, zeta_zero, zeta_pole):
    w = 2 * math.pi * f_hz
    return control.tf([1.0, 2 * zeta_zero * w, w * w], [1.0, 2 * zeta_pole * w, w * w])


def _cases():
    """(name, output, drivefreq controller, python-control controller) on the base axis."""
    pi = VelocityPI(kp=EXAMPLE_KP, ti_s=EXAMPLE_TI_S)
    ct_pi = lambda: _ct_pi(EXAMPLE_KP, EXAMPLE_TI_S)  # noqa: E731 - built lazily, after importorskip
    tors_f, tors_z = 9.606711645950199, 0.2903823552399751  # base axis torsional mode (TwoInertiaDrive.modes)
    notch = Notch.from_damping(tors_f, zeta_zero=tors_z, zeta_pole=1.0)
    return [
        ("motor, PI", "motor-velocity", Controller(pi=pi), lambda: ct_pi()),
        ("load, PI", "load-velocity", Controller(pi=pi), lambda: ct_pi()),
        (
            "load, PI + notch",
            "load-velocity",
            Controller(pi=pi, notches=(notch,)),
            lambda: ct_pi() * _ct_notch(tors_f, tors_z, 1.0),
        ),
        (
            "motor, PI + current loop",
            "motor-velocity",
            Controller(pi=pi, current_loop=CurrentLoopLag(fc_hz=150.0)),
            lambda: ct_pi() * control.tf([1.0], [1 / (2 * math.pi * 150.0), 1.0]),
        ),
        (
            "motor, PI + delay",
            "motor-velocity",
            Controller(pi=pi, delay=TimeDelay(delay_s=5e-4)),
            lambda: ct_pi() * control.tf(*control.pade(5e-4, ORACLE_PADE)),
        ),
        (
            "load, PI + delay",
            "load-velocity",
            Controller(pi=pi, delay=TimeDelay(delay_s=5e-4)),
            lambda: ct_pi() * control.tf(*control.pade(5e-4, ORACLE_PADE)),
        ),
        (
            "load, PI + notch + delay",
            "load-velocity",
            Controller(pi=pi, notches=(notch,), delay=TimeDelay(delay_s=5e-4)),
            lambda: ct_pi() * _ct_notch(tors_f, tors_z, 1.0) * control.tf(*control.pade(5e-4, ORACLE_PADE)),
        ),
    ]


CASES = _cases()
IDS = [c[0] for c in CASES]


def _oracle_loop(base, output, ct_controller):
    return ct_controller() * base.transfer_function(output, "current")


@pytest.mark.parametrize(("name", "output", "controller", "ct_controller"), CASES, ids=IDS)
def test_worst_margins_equal_python_controls_on_transfer_functions(base, name, output, controller, ct_controller):
    ours = analyze_loop(base, controller, output=output)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(_oracle_loop(base, output, ct_controller))
    # both find the crossings on the exact loop (root finding to 1e-12 in ln f vs polynomial roots):
    # far inside the 0.1 dB / 0.5° / 0.5 % the issue asks for
    assert ours.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
    assert ours.gain_margin_hz == pytest.approx(wpc / (2 * math.pi), rel=1e-6, nan_ok=True)  # nan: none
    assert ours.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert ours.crossover_hz == pytest.approx(wgc / (2 * math.pi), rel=1e-6)
    if ours.ms_hz < ours.f_hz[-1]:
        assert ours.ms == pytest.approx(1.0 / sm, rel=1e-6)
        assert ours.ms_hz == pytest.approx(wms / (2 * math.pi), rel=1e-3)  # a flat maximum: its place is less sharp
        assert ours.warnings == ()
    else:
        # without delay or lag |L| → 0 with phase -90°: sup |S| = 1 is approached at infinite frequency;
        # python-control's sm is its largest local maximum (here below 1), ours the top of the band, with a warning
        assert 1.0 / sm < ours.ms < 1.0
        assert ours.warnings == (
            "peak sensitivity: |S| is largest at the top of the band, 1e+04 Hz; Ms may be larger outside it",
        )


@pytest.mark.parametrize(("name", "output", "controller", "ct_controller"), CASES, ids=IDS)
def test_every_crossing_equals_python_controls_in_the_band(base, name, output, controller, ct_controller):
    ours = analyze_loop(base, controller, output=output)
    gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(_oracle_loop(base, output, ct_controller), returnall=True)
    lo, hi = ours.f_hz[0], (ORACLE_F_MAX_HZ if controller.delay is not None else ours.f_hz[-1])
    keep_p = (wpc / (2 * math.pi) > lo) & (wpc / (2 * math.pi) < hi)
    keep_g = (wgc / (2 * math.pi) > lo) & (wgc / (2 * math.pi) < hi)
    phase = [c for c in ours.phase_crossovers if c.f_hz < hi]
    gain = [c for c in ours.gain_crossovers if c.f_hz < hi]
    np.testing.assert_allclose([c.f_hz for c in phase], wpc[keep_p] / (2 * math.pi), rtol=1e-6)
    np.testing.assert_allclose([c.margin for c in phase], 20 * np.log10(gm[keep_p]), atol=1e-6)
    np.testing.assert_allclose([c.f_hz for c in gain], wgc[keep_g] / (2 * math.pi), rtol=1e-6)
    np.testing.assert_allclose([c.margin for c in gain], pm[keep_g], atol=1e-6)


@pytest.mark.parametrize(("name", "output", "controller", "ct_controller"), CASES, ids=IDS)
def test_margins_from_a_dense_frf_agree_with_python_controls_frd(base, name, output, controller, ct_controller):
    # 400 lines per decade from 0.1 Hz to 2 kHz: dense enough for both interpolations (ours linear in ln f,
    # python-control's splines) to meet the 0.1 dB / 0.5° / 0.5 %
    f = np.logspace(-1.0, np.log10(2000.0), 1722)
    measured = base.frequency_response(f, output=output)
    ours = analyze_loop(measured, controller)
    frd = control.frd(_oracle_loop(base, output, ct_controller), 2 * np.pi * f)
    gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(frd)
    if math.isfinite(gm):
        assert ours.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=0.1)
        assert ours.gain_margin_hz == pytest.approx(wpc / (2 * math.pi), rel=0.005)
    else:
        assert ours.gain_margin_db == math.inf and "no phase crossover" in " ".join(ours.warnings)
    assert ours.phase_margin_deg == pytest.approx(pm, abs=0.5)
    assert ours.crossover_hz == pytest.approx(wgc / (2 * math.pi), rel=0.005)
    exact = analyze_loop(base, controller, output=output)
    assert ours.ms_db == pytest.approx(exact.ms_db, abs=0.1)


@pytest.mark.parametrize(("name", "output", "controller", "ct_controller"), CASES, ids=IDS)
def test_bandwidth_equals_python_controls_closed_loop_bandwidth(base, name, output, controller, ct_controller):
    ours = analyze_loop(base, controller, output=output)
    closed = control.feedback(_oracle_loop(base, output, ct_controller), 1)
    # control.bandwidth: first frequency where |T| drops 3 dB below its DC gain, 1 here (integral action)
    assert ours.bandwidth_hz == pytest.approx(control.bandwidth(closed, dbdrop=-3) / (2 * math.pi), rel=1e-5)


@pytest.mark.parametrize(("name", "output", "controller", "ct_controller"), CASES, ids=IDS)
def test_sensitivities_add_to_one_and_ms_obeys_the_margin_bounds(base, name, output, controller, ct_controller):
    a = analyze_loop(base, controller, output=output)
    np.testing.assert_allclose(a.sensitivity + a.complementary, 1.0, atol=1e-12)
    np.testing.assert_allclose(a.sensitivity, 1.0 / (1.0 + a.open_loop), rtol=1e-12)
    # |1 + L| >= 1/Ms everywhere; at a gain crossover |1 + L| = 2 sin(|PM|/2), at a phase crossover 1 - 1/GM
    for c in a.gain_crossovers:
        assert a.ms >= 1.0 / (2.0 * math.sin(math.radians(abs(c.margin)) / 2.0)) - 1e-9
    for c in a.phase_crossovers:
        gm = 10 ** (c.margin / 20)
        assert a.ms >= gm / (gm - 1.0) - 1e-9


def test_a_rational_plant_gives_the_models_margins(base, example_controller):
    from_model = analyze_loop(base, example_controller, output="load-velocity")
    from_rational = analyze_loop(base.rational("load-velocity", "current"), example_controller)
    assert from_rational.plant_kind == "transfer function"
    assert from_rational.gain_margin_db == pytest.approx(from_model.gain_margin_db, abs=1e-9)
    assert from_rational.phase_margin_deg == pytest.approx(from_model.phase_margin_deg, abs=1e-9)


def test_a_fitted_model_with_effects_is_a_plant(base, example_pi):
    from drivefreq.models import WithEffects

    lagged = WithEffects(model=base, effects=(TimeDelay(delay_s=5e-4),))
    a = analyze_loop(lagged, Controller(pi=example_pi))
    b = analyze_loop(base, Controller(pi=example_pi, delay=TimeDelay(delay_s=5e-4)))
    # the delay in the plant or in the controller is the same loop
    assert a.gain_margin_db == pytest.approx(b.gain_margin_db, abs=1e-9)
    assert "two-inertia+time-delay" in a.plant_label


def test_sparse_lines_give_warnings_where_the_interpolation_is_off(base, example_controller):
    exact = analyze_loop(base, example_controller, output="load-velocity")
    sparse = analyze_loop(base.frequency_response(np.logspace(-1, 3.3, 44), output="load-velocity"), example_controller)
    text = " | ".join(sparse.warnings)
    assert "gain crossover at" in text and "phase crossover at" in text and "peak sensitivity" in text
    assert "measure with denser lines there" in text
    # the warnings are right: at 10 lines per decade the margins really are off by more than the tolerance
    assert abs(sparse.gain_margin_db - exact.gain_margin_db) > 0.1
    assert abs(sparse.phase_margin_deg - exact.phase_margin_deg) > 0.5
    assert abs(sparse.ms_db - exact.ms_db) > 0.1


def test_dense_lines_give_no_warning_and_the_exact_margins(base, example_controller):
    exact = analyze_loop(base, example_controller, output="load-velocity")
    dense = analyze_loop(
        base.frequency_response(np.logspace(-1, 3.3, 1721), output="load-velocity"), example_controller
    )
    assert dense.warnings == ()
    assert dense.gain_margin_db == pytest.approx(exact.gain_margin_db, abs=0.1)
    assert dense.phase_margin_deg == pytest.approx(exact.phase_margin_deg, abs=0.5)
    assert dense.crossover_hz == pytest.approx(exact.crossover_hz, rel=0.005)


def test_a_measured_band_without_phase_crossover_says_the_gain_margin_is_unknown_beyond_it(base, example_controller):
    a = analyze_loop(base.frequency_response(np.logspace(-1, 2, 1201), output="motor-velocity"), example_controller)
    assert a.gain_margin_db == math.inf and math.isnan(a.gain_margin_hz)
    assert any("no phase crossover within the measured lines (0.1–100 Hz)" in w for w in a.warnings)


def test_a_band_that_stops_above_0_db_says_a_crossover_may_lie_above(base, example_controller):
    a = analyze_loop(base, example_controller, output="motor-velocity", f_hz=np.logspace(-2, 0.3, 200))
    assert math.isinf(a.phase_margin_deg)
    assert any("|L| is still >= 1 at 1.995 Hz" in w for w in a.warnings)
    assert any("bandwidth: |T| stays above -3 dB" in w for w in a.warnings)


def test_a_phase_crossover_above_0_db_is_a_warning_even_when_another_margin_is_the_worst(example_pi):
    # rigid plant behind a lightly damped load-side mode (20 Hz, ζ 0.01): its peak lifts |L| above 1 where the
    # phase passes -180°, so the curve crosses the negative real axis left of -1
    wr = 2 * math.pi * 20.0
    plant = Rational([100 * wr**2], np.polymul([1.0, 2 * math.pi * 2.0], [1.0, 2 * 0.01 * wr, wr**2]))
    a = analyze_loop(plant, Controller(pi=VelocityPI(kp=0.2, ti_s=0.025)))
    assert any(c.margin < 0 for c in a.phase_crossovers)
    assert any(w.startswith("negative gain margin (") and "left of -1" in w for w in a.warnings)


def test_as_dict_is_strict_json(base, example_controller):
    import json

    a = analyze_loop(base.frequency_response(np.logspace(-1, 2, 301), output="motor-velocity"), example_controller)
    doc = json.loads(json.dumps(a.as_dict(), allow_nan=False))
    assert doc["gain_margin_db"] is None and doc["phase_margin_deg"] == pytest.approx(a.phase_margin_deg)
    assert doc["controller"]["delay_s"] == 5e-4 and len(doc["gain_crossovers"]) == len(a.gain_crossovers)


def test_arrays_of_the_result_are_read_only(base, example_controller):
    a = analyze_loop(base, example_controller)
    with pytest.raises(ValueError, match="read-only"):
        a.open_loop[0] = 0.0


@pytest.mark.parametrize(
    ("plant", "kwargs", "match"),
    [
        (
            FRF(f_hz=[1.0, 2.0], h=[1.0, 1.0], input="current", output="motor-angle"),
            {},
            r"needs an FRF from current to a rotational velocity \(rad/s per A\), got current → motor-angle",
        ),
        (
            FRF(f_hz=[1.0], h=[1.0], input="current", output="motor-velocity"),
            {},
            r"the FRF has 1 line; the loop analysis needs at least 2",
        ),
        (
            FRF(f_hz=[1.0, 2.0], h=[1.0, 1.0], input="current", output="motor-velocity"),
            {"f_hz": [1.0, 2.0, 3.0]},
            r"f_hz is for models: a measured FRF is analysed at its own lines",
        ),
        (
            Rational([1.0], [1.0, 1.0]),
            {"f_hz": [1.0, 2.0]},
            r"f_hz must hold at least 3 strictly increasing frequencies > 0 Hz",
        ),
        (
            Rational([1.0], [1.0, 1.0]),
            {"f_hz": [1.0, 3.0, 2.0]},
            r"f_hz must hold at least 3 strictly increasing frequencies > 0 Hz",
        ),
        (
            "plant",
            {},
            r"plant must be a model with frequency_response\(f_hz, output=, input=\), a Rational or an FRF, "
            r"got str",
        ),
    ],
)
def test_bad_plants_and_grids_are_rejected(example_controller, plant, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        analyze_loop(plant, example_controller, **kwargs)


def test_a_python_control_system_is_rejected_with_the_conversion_to_use(example_controller):
    with pytest.raises(
        ParameterError,
        match=r"python-control TransferFunction: convert it with "
        r"drivefreq.Rational.from_control",
    ):
        analyze_loop(control.tf([1.0], [1.0, 1.0]), example_controller)


def test_a_fit_result_is_rejected_with_a_hint_to_pass_its_model(example_controller):
    class FitLike:
        model = None

    with pytest.raises(ParameterError, match=r"got FitLike \(for a fit, pass its .model\)"):
        analyze_loop(FitLike(), example_controller)


def test_a_model_without_current_input_or_a_non_velocity_output_is_rejected(base, example_controller):
    with pytest.raises(ParameterError, match=r"has no current input \(inputs base-angle\)"):
        analyze_loop(df.FOREARM_SWAY_YAW, example_controller)
    with pytest.raises(ParameterError, match=r"output='motor-angle' is not a rotational velocity"):
        analyze_loop(base, example_controller, output="motor-angle")


def test_a_controller_of_another_type_is_rejected(base, example_pi):
    with pytest.raises(ParameterError, match=r"controller must be a drivefreq.design.Controller, got VelocityPI"):
        analyze_loop(base, example_pi)


def test_a_line_at_0_hz_with_an_integrating_pi_is_rejected(example_controller):
    frf = FRF(f_hz=[0.0, 1.0, 2.0], h=[1.0, 1.0, 1.0], input="current", output="motor-velocity")
    with pytest.raises(ParameterError, match=r"f_hz must not contain 0 Hz"):
        analyze_loop(frf, example_controller)
