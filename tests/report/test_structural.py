"""Report section 6 (structural modes)."""

from __future__ import annotations

import pytest

from drivefreq import get_axis
from drivefreq.errors import ParameterError
from tests._htmlcheck import parse

pytest.importorskip("drivefreq.report")
from drivefreq.models import FOREARM_SWAY_YAW  # noqa: E402
from drivefreq.models.four_dof import base_four_dof  # noqa: E402
from drivefreq.report import build_report, render_html  # noqa: E402
from drivefreq.report.section_structural import structural_section  # noqa: E402


@pytest.fixture(scope="module")
def section():
    return structural_section(FOREARM_SWAY_YAW, base_four_dof())


def test_structural_section_has_the_papers_four_views(section):
    keys = [f.key for f in section.figures]
    assert keys == ["structural-stations", "structural-mode-shapes", "structural-accelerance", "structural-motor"]


def test_structural_modes_table_shows_the_papers_sway_and_yaw(section):
    rows = {r[0]: r for r in section.context["sway_yaw_modes"].rows}
    # reference sheet: 0.9 and 2.7 times f0 = 88 rad/s / 2π = 14.0 Hz → 12.6 and 37.8 Hz, ζ 0.045 and 0.14
    assert float(rows["sway"][1]) == pytest.approx(0.9 * 88 / (2 * 3.141592653589793), rel=2e-3)
    assert float(rows["yaw"][1]) == pytest.approx(2.7 * 88 / (2 * 3.141592653589793), rel=2e-3)
    assert float(rows["sway"][2]) == pytest.approx(0.045, abs=1e-3)
    assert float(rows["yaw"][2]) == pytest.approx(0.14, abs=1e-3)
    # sway: lateral motion dominates (x/(aθ) = +1.61); yaw: rotation dominates (−0.585), reference sheet
    assert float(rows["sway"][4]) == pytest.approx(1.61, abs=0.01)
    assert float(rows["yaw"][4].replace("−", "-")) == pytest.approx(-0.585, abs=0.005)
    names = [r[0] for r in section.context["four_dof_modes"].rows]
    assert names == ["rigid-body", "torsional", "sway", "yaw"]


def test_base_report_has_the_structural_section_and_the_four_dof_modes_in_the_summary():
    doc = render_html(build_report(get_axis("base"), sway_yaw=FOREARM_SWAY_YAW, four_dof=base_four_dof()))
    s = parse(doc)
    assert "structural" in s.sections
    assert {"structural-stations", "structural-mode-shapes", "structural-accelerance"} <= set(s.figures)
    summary_modes = (
        build_report(get_axis("base"), sway_yaw=FOREARM_SWAY_YAW, four_dof=base_four_dof())
        .section("summary")
        .context["modes"]
        .rows
    )
    assert {r[0] for r in summary_modes} == {"rigid-body", "torsional", "sway", "yaw"}


def test_structural_section_needs_both_models():
    with pytest.raises(ParameterError, match="sway_yaw and four_dof go together"):
        build_report(get_axis("base"), sway_yaw=FOREARM_SWAY_YAW)
