"""The notch suggested at the base axis's torsional resonance, checked with python-control; the FRF route."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivefreq import FRF, Rational
from drivefreq.design import NOTCH_RULE, Controller, Notch, TimeDelay, analyze_loop, find_resonance, suggest_notch
from drivefreq.design.notch import N_NOTCH_CANDIDATES
from drivefreq.errors import DataError, FitError, ParameterError
from tests.design.conftest import EXAMPLE_KP, EXAMPLE_TI_S

control = pytest.importorskip("control")

#: Padé order of the delay in the python-control oracle (phase error < 1e-7 rad up to ωτ = 5, see test_loop).
ORACLE_PADE = 8


def _ct_margins(base, output, notch, *, delay_s):
    """Worst GM (dB, Hz) and PM (°, Hz) of PI (+ notch) (+ delay) · plant, all built with python-control."""
    loop = control.tf([EXAMPLE_KP * EXAMPLE_TI_S, EXAMPLE_KP], [EXAMPLE_TI_S, 0.0]) * base.transfer_function(
        output, "current"
    )
    if notch is not None:
        w = 2 * math.pi * notch.f_hz
        loop = loop * control.tf([1.0, 2 * notch.zeta_zero * w, w * w], [1.0, 2 * notch.zeta_pole * w, w * w])
    if delay_s:
        loop = loop * control.tf(*control.pade(delay_s, ORACLE_PADE))
    gm, pm, _wcg, _wcp = control.margin(loop)[:4]
    _gm, _pm, _sm, wpc, wgc, _wms = control.stability_margins(loop)
    return 20 * math.log10(gm), wpc / (2 * math.pi), pm, wgc / (2 * math.pi)


@pytest.mark.parametrize("delay_s", [0.0, 5e-4])
def test_notch_raises_the_load_loop_gain_margin_as_python_control_computes_it(base, example_pi, delay_s):
    controller = Controller(pi=example_pi, delay=TimeDelay(delay_s=delay_s) if delay_s else None)
    s = suggest_notch(base, controller, output="load-velocity")
    tors = base.mode("torsional")
    # the rule puts the zeros on the mode (ζz = ζ) and, with the PM not lost here, the widest poles ζp = 1:
    # the notch of examples/velocity_loop_design.py
    assert s.notch.f_hz == pytest.approx(tors.f_hz, rel=1e-12)
    assert s.notch.zeta_zero == pytest.approx(tors.zeta, rel=1e-12)
    assert s.notch.zeta_pole == pytest.approx(1.0, rel=1e-12)
    before = _ct_margins(base, "load-velocity", None, delay_s=delay_s)
    after = _ct_margins(base, "load-velocity", s.notch, delay_s=delay_s)
    for ours, oracle in ((s.before, before), (s.after, after)):
        assert ours.gain_margin_db == pytest.approx(oracle[0], abs=1e-6)  # exact both ways (see test_loop)
        assert ours.gain_margin_hz == pytest.approx(oracle[1], rel=1e-6)
        assert ours.phase_margin_deg == pytest.approx(oracle[2], abs=1e-6)
        assert ours.crossover_hz == pytest.approx(oracle[3], rel=1e-6)
    assert after[0] > before[0] + 10.0  # the notch buys more than 10 dB of gain margin
    if delay_s:
        # the numbers of examples/velocity_loop_design.py (its table prints one decimal)
        assert round(before[0], 1) == 2.4 and round(after[0], 1) == 19.7


def test_motor_loop_gets_the_widest_notch_within_the_phase_margin_budget(base, example_controller):
    s = suggest_notch(base, example_controller, output="motor-velocity", max_pm_loss_deg=5.0)
    assert s.antiresonance is not None and s.antiresonance.f_hz == pytest.approx(base.antiresonance().f_hz)
    assert s.after.gain_margin_db > s.before.gain_margin_db
    assert s.after.phase_margin_deg >= s.before.phase_margin_deg - 5.0
    # one candidate wider (the next ζp of the geometric ladder) would lose more than the budget: checked
    # with python-control on that wider notch
    zr, n = s.resonance.zeta, N_NOTCH_CANDIDATES
    k = round(n * math.log(s.notch.zeta_pole / zr) / math.log(1.0 / zr))
    assert k < n
    wider = Notch.from_damping(s.notch.f_hz, zeta_zero=zr, zeta_pole=zr * (1.0 / zr) ** ((k + 1) / n))
    pm_wider = _ct_margins(base, "motor-velocity", wider, delay_s=5e-4)[2]
    pm_before = _ct_margins(base, "motor-velocity", None, delay_s=5e-4)[2]
    gm_wider = _ct_margins(base, "motor-velocity", wider, delay_s=5e-4)[0]
    assert pm_wider < pm_before - 5.0 or gm_wider <= s.before.gain_margin_db


def test_suggestion_reports_progress_and_serializes(base, example_controller):
    import json

    calls = []
    s = suggest_notch(base, example_controller, output="load-velocity", progress=lambda d, t: calls.append((d, t)))
    assert calls == [(1, N_NOTCH_CANDIDATES)]  # the widest candidate is accepted at once
    doc = json.loads(json.dumps(s.as_dict(), allow_nan=False))
    assert doc["rule"] == NOTCH_RULE and doc["notch"]["f_hz"] == pytest.approx(s.notch.f_hz)
    assert doc["after"]["gain_margin_db"] == pytest.approx(s.after.gain_margin_db)


def _second_order_frf(f_n, zeta, f_hz):
    """Velocity per current whose acceleration |2πf·H| is exactly 1/|1 - r² + 2jζr| (r = f/f_n)."""
    r = f_hz / f_n
    return FRF(
        f_hz=f_hz, h=1.0 / ((1 - r * r + 2j * zeta * r) * 2j * np.pi * f_hz), input="current", output="load-velocity"
    )


@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.3])
def test_frf_resonance_is_exact_for_a_second_order_peak(zeta):
    f = np.logspace(0, 3, 3001)  # 1000 lines per decade: interpolation errors ~1e-5
    res, anti = find_resonance(_second_order_frf(40.0, zeta, f))
    assert res.f_hz == pytest.approx(40.0, rel=2e-4)
    assert res.zeta == pytest.approx(zeta, rel=2e-3)
    assert anti is None


def test_a_heavily_damped_second_order_peak_has_no_half_power_points():
    # ζ = 0.6: the peak is 1/(2ζ√(1-ζ²)) = 1.04, 0.36 dB above the flat low-frequency side
    with pytest.raises(DataError, match=r"on its low-frequency side within the lines"):
        find_resonance(_second_order_frf(40.0, 0.6, np.logspace(0, 3, 3001)))


def test_frf_notch_on_the_load_loop_is_close_to_the_models_and_raises_the_gain_margin(base, example_controller):
    measured = base.frequency_response(np.logspace(-1, 3.3, 1721), output="load-velocity")
    s = suggest_notch(measured, example_controller)
    model = suggest_notch(base, example_controller, output="load-velocity")
    assert s.before.plant_kind == "measurement"
    assert s.resonance.f_hz == pytest.approx(base.mode("torsional").f_hz, rel=0.005)
    # the half-power estimate assumes a flat background; the rigid-body pole and the shaft-damping zero of
    # Wl/Ic tilt it, which biases ζ by about 10 % at ζ = 0.29
    assert s.resonance.zeta == pytest.approx(base.mode("torsional").zeta, rel=0.15)
    assert s.after.gain_margin_db > s.before.gain_margin_db + 10.0
    assert s.after.gain_margin_db == pytest.approx(model.after.gain_margin_db, abs=2.0)


def test_a_rational_plant_resonance_is_its_least_damped_pole_pair(base):
    res, anti = find_resonance(base.rational("motor-velocity", "current"))
    assert res.f_hz == pytest.approx(base.mode("torsional").f_hz, rel=1e-9)
    assert res.zeta == pytest.approx(base.mode("torsional").zeta, rel=1e-9)
    assert anti.f_hz == pytest.approx(base.antiresonance().f_hz, rel=1e-9)


def test_the_motor_frf_resonance_is_too_heavily_damped_to_read_and_says_to_fit(base):
    measured = base.frequency_response(np.logspace(-1, 3.3, 1721), output="motor-velocity")
    with pytest.raises(DataError, match=r"does not fall 3 dB below the resonance peak .* fit a model"):
        find_resonance(measured)


def test_an_frf_without_peak_or_lines_is_rejected(base):
    rigid = base.rigid().frequency_response(np.logspace(-1, 3, 401), output="motor-velocity")
    with pytest.raises(DataError, match=r"has no resonance peak \(no interior local maximum of \|2πf·H\|\)"):
        find_resonance(rigid)
    with pytest.raises(DataError, match=r"the FRF has 2 lines above 0 Hz; a resonance peak needs at least 3"):
        find_resonance(FRF(f_hz=[0.0, 1.0, 2.0], h=[1.0, 1.0, 1.0], input="current", output="motor-velocity"))


def test_bad_resonance_requests_are_rejected(base):
    with pytest.raises(ParameterError, match=r"the model has no mode 'sway'; it has rigid-body, torsional"):
        find_resonance(base, mode="sway")
    with pytest.raises(ParameterError, match=r"the rigid-body mode is not oscillatory"):
        find_resonance(base, mode="rigid-body")
    with pytest.raises(ParameterError, match=r"the transfer function has no complex pole pair"):
        find_resonance(Rational([1.0], [1.0, 3.0, 2.0]))
    with pytest.raises(ParameterError, match=r"plant must be a model with modes\(\), a Rational or an FRF, got str"):
        find_resonance("plant")


def test_bad_notch_options_are_rejected(base, example_controller):
    with pytest.raises(ParameterError, match=r"max_pm_loss_deg=-1.0 must be finite and >= 0 °"):
        suggest_notch(base, example_controller, max_pm_loss_deg=-1.0)
    with pytest.raises(ParameterError, match=r"max_zeta_pole=0.0 must be finite and > 0"):
        suggest_notch(base, example_controller, max_zeta_pole=0.0)
    with pytest.raises(ParameterError, match=r"has ζ = 0.29 >= max_zeta_pole=0.2"):
        suggest_notch(base, example_controller, max_zeta_pole=0.2)


def test_a_loop_without_phase_crossover_has_nothing_for_a_notch_to_raise(base, example_pi):
    # the collocated motor loop with a PI and no delay: its phase stays above -180° (python-control agrees:
    # test_loop's "motor, PI" case has no phase crossover)
    assert math.isinf(analyze_loop(base, Controller(pi=example_pi)).gain_margin_db)
    with pytest.raises(FitError, match=r"the loop has no phase crossover, so its gain margin is infinite"):
        suggest_notch(base, Controller(pi=example_pi), output="motor-velocity")


def test_no_notch_within_a_zero_phase_budget_is_an_error_naming_the_best(base, example_controller):
    with pytest.raises(
        FitError,
        match=r"no notch at 9.607 Hz \(ζp 0.29–1\) raises the gain margin of 32.9 dB "
        r"\(at 504.1 Hz\) while losing at most 0° of the 107° phase margin",
    ):
        suggest_notch(base, example_controller, output="motor-velocity", max_pm_loss_deg=0.0)
