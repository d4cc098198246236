"""The loop job: defaults, the controller of the options, the design, and the next steps' rules.

Oracles: python-control's ``stability_margins`` on the same loop (the plant's
transfer function times the controller's, the delay as a Padé approximation:
its phase error at the 3.6 Hz crossover is far below 0.01°), the design
library's own results for the example controller (issue 16: gain margin
2.4 dB → 19.7 dB on the load loop with the notch), and the base axis's
anti-resonance (paper eq. 3).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from drivefreq import get_axis
from drivefreq.design import Controller, TimeDelay, VelocityPI, analyze_loop
from drivefreq.errors import FitError, ParameterError
from drivefreq.jobs.loop_design import (
    DEFAULT_DELAY_S,
    DEFAULT_PHASE_MARGIN_DEG,
    controller_from_options,
    default_crossover_hz,
    filters_from_options,
    loop_design,
)
from drivefreq.jobs.next_steps import design_steps, next_steps

BASE = get_axis("base").model
#: The PI of examples/velocity_loop_design.py (5 Hz on the rigid model, corner at 1 Hz) and its 0.5 ms delay.
EXAMPLE = Controller(pi=VelocityPI(kp=0.07213, ti_s=5.0 / (2 * math.pi * 5.0)), delay=TimeDelay(delay_s=5e-4))


def test_the_default_crossover_is_half_the_lowest_anti_resonance_or_resonance():
    # motor side: the anti-resonance of Wm/Ic (7.11 Hz) lies below the torsional mode (9.61 Hz)
    assert default_crossover_hz(BASE) == pytest.approx(0.5 * BASE.antiresonance().f_hz, rel=1e-12)
    # load side: no anti-resonance, the torsional mode
    assert default_crossover_hz(BASE, output="load-velocity") == pytest.approx(
        0.5 * BASE.mode("torsional").f_hz, rel=1e-12
    )


def test_a_plant_without_a_resonance_needs_a_crossover():
    with pytest.raises(ParameterError, match=r"crossover_hz: no default for this plant .*; give crossover_hz"):
        default_crossover_hz(get_axis("wrist-twist").model)


def test_the_default_design_meets_its_phase_margin_as_python_control_measures_it():
    control = pytest.importorskip("control")
    d = loop_design(BASE)
    fc = 0.5 * BASE.antiresonance().f_hz
    assert d.controller_from == f"phase margin 60° at {fc:.4g} Hz"
    assert d.loop.phase_margin_deg == pytest.approx(DEFAULT_PHASE_MARGIN_DEG, abs=1e-6)
    assert d.loop.crossover_hz == pytest.approx(fc, rel=1e-6)
    assert d.loop.controller.delay.delay_s == DEFAULT_DELAY_S
    loop = d.loop.controller.to_control() * BASE.transfer_function("motor-velocity", "current")
    gm, pm, _, wpc, wgc, _ = control.stability_margins(loop)
    # Padé order 3 for the delay: phase error < 0.1° up to 637 Hz (drivefreq.design.PADE_ORDER)
    assert pm == pytest.approx(60.0, abs=0.1) and wgc / (2 * math.pi) == pytest.approx(fc, rel=1e-3)
    assert 20 * math.log10(gm) == pytest.approx(d.loop.gain_margin_db, abs=0.1)
    assert wpc / (2 * math.pi) == pytest.approx(d.loop.gain_margin_hz, rel=5e-3)
    assert d.gains is not None and d.gains.analysis is d.loop


def test_a_given_controller_is_analysed_as_given_and_the_notch_recovers_the_load_loop():
    d = loop_design(BASE, output="load-velocity", controller=EXAMPLE)
    ref = analyze_loop(BASE, EXAMPLE, output="load-velocity")
    assert d.controller_from == "given" and d.loop.controller is EXAMPLE
    assert d.loop.gain_margin_db == pytest.approx(ref.gain_margin_db, abs=1e-9)
    assert round(d.loop.gain_margin_db, 1) == 2.4  # issue 16: GM 2.4 dB …
    assert d.notch is not None and round(d.notch.after.gain_margin_db, 1) == 19.7  # … → 19.7 dB with the notch
    assert d.gains is not None and d.gains.controller.delay is EXAMPLE.delay  # gains keep the given filters


def test_options_make_the_controller_and_its_filters():
    c = controller_from_options(
        kp=0.05, ti_s=0.1, notch=["f_hz=9.6,width_hz=19.2,depth_db=-10.7"], current_loop_hz=300.0, delay_s=1e-3
    )
    assert c.pi.kp == 0.05 and c.pi.ti_s == 0.1
    assert [(n.f_hz, n.width_hz, n.depth_db) for n in c.notches] == [(9.6, 19.2, -10.7)]
    assert c.current_loop.fc_hz == 300.0 and c.delay.delay_s == 1e-3
    assert controller_from_options() is None  # no kp: the gain design
    assert filters_from_options(delay_s=0).delay is None and filters_from_options().delay.delay_s == DEFAULT_DELAY_S


@pytest.mark.parametrize(
    "options,error,match",
    [
        ({"ti_s": 0.1}, ParameterError, r"ti_s=0.1 needs kp=… too"),
        (
            {"kp": 0.05, "notch": ["f_hz=9.6,depth_db=-3"]},
            ParameterError,
            r"notch='f_hz=9.6,depth_db=-3' must give f_hz, "
            r"width_hz and depth_db",
        ),
        ({"kp": 0.05, "notch": ["f_hz=9.6,width_hz=2,depth_db=-3,q=1"]}, ParameterError, r"; unknown q"),
        ({"kp": 0.05, "notch": ["f_hz=9.6,width_hz=2,depth_db=3"]}, ParameterError, r"depth_db=3.0 must be <= 0 dB"),
        ({"kp": 0.05, "notch": ["f_hz=x,width_hz=2,depth_db=-3"]}, ParameterError, r"f_hz='x' is not a number"),
        ({"kp": -1.0}, ParameterError, r"kp=-1.0 must be finite and > 0"),
        ({"kp": 0.05, "current_loop_hz": 0.0}, ParameterError, r"fc_hz=0.0 must be"),
    ],
)
def test_bad_options_name_the_rule(options, error, match):
    with pytest.raises(error, match=match):
        controller_from_options(**options)


def test_a_phase_margin_no_pi_gives_is_a_fit_error_without_a_controller_and_a_note_with_one():
    with pytest.raises(FitError, match=r"phase margin 170° at 3\.557 Hz cannot be reached with a PI"):
        loop_design(BASE, phase_margin_deg=170.0)
    d = loop_design(BASE, phase_margin_deg=170.0, controller=EXAMPLE)
    assert d.gains is None and d.notes[0].startswith("gains: phase margin 170°")
    assert any("lower the crossover" in s for s in design_steps([("motor loop", d)]))
    with pytest.raises(ParameterError, match=r"phase_margin_deg=0.0 must"):
        loop_design(BASE, phase_margin_deg=0.0)


def test_a_controller_can_be_analysed_without_a_gain_design():
    d = loop_design(BASE, output="load-velocity", controller=EXAMPLE, with_gains=False)
    assert d.gains is None and d.notes == () and d.notch is not None
    with pytest.raises(ParameterError, match=r"with_gains=False needs a controller to analyse"):
        loop_design(BASE, with_gains=False)


def test_a_notch_that_buys_little_gain_margin_is_not_a_next_step():
    motor = loop_design(BASE)  # the motor loop's gain margin is set by the delay at 500 Hz, not the resonance
    assert motor.notch is not None
    assert motor.notch.after.gain_margin_db - motor.notch.before.gain_margin_db < 3.0
    assert not any(s.startswith("Try the suggested notch") for s in design_steps([("motor loop", motor)]))


def test_progress_is_reported_for_each_part_of_the_design():
    calls = []
    loop_design(BASE, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 3), (2, 3), (3, 3)]


# ---------------------------------------------------------------- next steps (the rules, on stand-in results)
def _fit(
    *, structure="two-inertia", within=False, chi2=19.6, excluded=0, effects=(), outputs=("motor-velocity",), f_top=50.0
):
    frfs = tuple(SimpleNamespace(output=o, f_hz=np.array([1.0, f_top])) for o in outputs)
    stats = SimpleNamespace(within_noise=within, chi2_per_line=chi2, n_excluded=excluded, n_lines=50)
    return SimpleNamespace(structure=structure, statistics=stats, effects=tuple(effects), frfs=frfs)


def _ladder(suggestions=(), message="nothing helps"):
    return SimpleNamespace(diagnosis=SimpleNamespace(suggestions=tuple(suggestions), message=message))


def _suggestion(effect):
    return SimpleNamespace(effect=effect, description=f"{effect} fitted", chi2_before=19.6, chi2_after=4.7)


def test_next_steps_say_what_to_add_and_which_test_to_run():
    steps = next_steps(_ladder([_suggestion("coulomb-friction")]), ("two-inertia", _fit()))
    assert steps[0].startswith("Add coulomb-friction to the model (coulomb-friction fitted): χ² per line 19.6 → 4.7")
    assert any(s.startswith("Measure at more excitation levels") and "coulomb-friction" in s for s in steps)
    assert any(s.startswith("Measure the load side as well") for s in steps)  # only the motor was measured
    assert not any("higher frequency" in s for s in steps)


def test_next_steps_of_a_model_within_noise_measured_on_both_sides():
    fit = _fit(
        structure="two-inertia+time-delay",
        within=True,
        chi2=1.02,
        effects=[SimpleNamespace(name="time-delay")],
        outputs=("motor-velocity", "load-angle"),
        excluded=3,
    )
    steps = next_steps(_ladder(), ("two-inertia+time-delay", fit))
    assert (
        steps[0] == "The two-inertia+time-delay model explains the measurement within its noise (χ² per line "
        "1.02): design on it."
    )
    assert any(s.startswith("Measure to a higher frequency than 50 Hz") for s in steps)
    assert any(s.startswith("3 line(s) were below the noise") for s in steps)  # 3 of 53: over 5 %
    assert not any("load side" in s or "excitation levels" in s for s in steps)
    one = next_steps(_ladder(), ("two-inertia", _fit(excluded=1, within=True)))
    assert not any("below the noise" in s for s in one)  # 1 of 51: not worth a test


def test_next_steps_name_the_filter_to_try_with_the_margin_it_buys():
    d = loop_design(BASE, output="load-velocity", controller=EXAMPLE)
    steps = next_steps(_ladder(message="No candidate helps."), ("two-inertia", _fit()), [("load loop", d)])
    assert steps[0].startswith("No candidate helps. Look at the failing bands of section 3")
    notch = [s for s in steps if s.startswith("Try the suggested notch on the load loop")]
    assert (
        len(notch) == 1
        and f"gain margin {d.notch.before.gain_margin_db:.3g} → {d.notch.after.gain_margin_db:.3g} dB" in notch[0]
    )


def test_the_design_section_draws_each_loop_once():
    from drivefreq.jobs.loop import design_section

    d = loop_design(BASE)  # the controller is the gain design
    section = design_section([("motor loop", d)])
    assert [r[0] for r in section.context["margins"].rows] == ["motor loop", "with the suggested notch"]
    assert section.context["notch"]["table"].rows[0][1] == f"{d.loop.gain_margin_db:.3g}"  # "without" = the loop
