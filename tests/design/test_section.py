"""The loop-design report section: it renders inside a report with its three figures and the margins."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import get_axis
from drivefreq.design import analyze_loop, gains_for_phase_margin, suggest_notch
from drivefreq.errors import ParameterError
from tests._htmlcheck import parse

pytest.importorskip("drivefreq.report")
from drivefreq.report import Report, build_report, render_html  # noqa: E402
from drivefreq.report.section_design import design_section  # noqa: E402

STEPS = ["Measure the load-side FRF at 2 % and 5 % of the current limit.", "Try the notch <b>on the drive</b>."]


@pytest.fixture(scope="module")
def results(base, example_controller):
    motor = analyze_loop(base, example_controller, output="motor-velocity")
    notch = suggest_notch(base, example_controller, output="load-velocity")
    sparse = analyze_loop(base.frequency_response(np.logspace(-1, 3.3, 44), output="load-velocity"), example_controller)
    gains = gains_for_phase_margin(
        base, phase_margin_deg=60.0, crossover_hz=5.0, output="motor-velocity", delay=example_controller.delay
    )
    return motor, notch, sparse, gains


def _with_design(section):
    """A base-axis report with the design section before the parameters (how the job will wire it)."""
    r = build_report(get_axis("base"))
    return Report(
        title=r.title,
        subtitle=r.subtitle,
        sections=r.sections[:-1] + (section,) + r.sections[-1:],
        provenance=r.provenance,
    )


@pytest.fixture(scope="module")
def html_doc(results):
    motor, notch, sparse, gains = results
    section = design_section(
        [("motor loop", motor), ("load loop", notch.before), ("load loop, 10 lines/decade", sparse)],
        notch=notch,
        gains=gains,
        next_steps=STEPS,
    )
    return render_html(_with_design(section))


def test_design_section_renders_its_three_figures_in_place(html_doc):
    s = parse(html_doc)
    assert s.sections == ["summary", "bode", "design", "parameters"]
    assert {"design-open-loop", "design-nichols", "design-sensitivity"} <= set(s.figures)
    assert all(s.figures[k] == 1 for k in ("design-open-loop", "design-nichols", "design-sensitivity"))
    assert s.external_references() == [] and s.scripts == 0


def _svg_label(doc, key):
    """The aria-label of the <svg> inside the figure *key*."""
    tag = doc[doc.index("<svg", doc.index(f'<figure id="{key}">')) :]
    return tag[: tag.index(">")]


def test_the_figures_carry_the_margins_the_analysis_found(html_doc, results):
    motor, notch, _sparse, _gains = results
    # glyphs are paths, so the numbers are in each SVG's aria-label (and drawn in its legend)
    label = _svg_label(html_doc, "design-open-loop")
    assert f"load loop: GM {notch.before.gain_margin_db:.3g} dB at {notch.before.gain_margin_hz:.3g} Hz" in label
    assert f"PM {notch.before.phase_margin_deg:.3g}° at {notch.before.crossover_hz:.3g} Hz" in label
    assert f"with the suggested notch: GM {notch.after.gain_margin_db:.3g} dB" in label
    assert "motor loop: GM 32.9 dB at 504 Hz, PM 107° at 4.04 Hz" in label
    assert f"Ms {motor.ms_db:.3g} dB at {motor.ms_hz:.3g} Hz" in _svg_label(html_doc, "design-sensitivity")
    assert "Nichols chart of the open loop: motor loop: GM 32.9 dB" in _svg_label(html_doc, "design-nichols")


def test_the_tables_notch_gains_warnings_and_next_steps_are_in_the_text(html_doc, results):
    _motor, notch, _sparse, gains = results
    text = parse(html_doc).all_text
    assert "2.38" in text and "19.7" in text  # GM before and after the notch
    assert "9.607 Hz, width 19.2 Hz, depth −10.7 dB (ζz 0.29, ζp 1)" in text  # the notch as suggested
    assert "centre and zeros on the resonance" in text  # its rule
    assert "phase margin 60° at 5 Hz" in text and gains.pi.describe() in text
    assert "load loop, 10 lines/decade: gain crossover at" in text  # the sparse FRF's warning
    assert STEPS[0] in text
    assert "Try the notch &lt;b&gt;on the drive&lt;/b&gt;." in html_doc  # next steps are text, escaped


def test_notch_and_gain_loops_are_added_once(results):
    motor, notch, _sparse, gains = results
    sec = design_section([("load loop", notch.before)], notch=notch, gains=gains)
    assert [r[0] for r in sec.context["margins"].rows] == ["load loop", "with the suggested notch", "designed gains"]
    only = design_section(notch=notch)
    assert [r[0] for r in only.context["margins"].rows] == ["without the notch", "with the suggested notch"]
    assert only.context["notch"]["resonance"] == "torsional at 9.607 Hz, ζ 0.29"


def test_the_section_renders_the_same_twice(results):
    motor, notch, _sparse, _gains = results
    a = render_html(_with_design(design_section([("motor loop", motor)], notch=notch)))
    b = render_html(_with_design(design_section([("motor loop", motor)], notch=notch)))
    assert a == b


def test_a_section_without_loops_or_with_a_bad_next_step_is_rejected(results):
    with pytest.raises(ParameterError, match=r"design_section needs at least one loop analysis"):
        design_section([])
    with pytest.raises(ParameterError, match=r"next_steps must be strings, got int"):
        design_section([("motor loop", results[0])], next_steps=[3])
