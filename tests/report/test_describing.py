"""Report section 5 (describing functions), built from a real describing-function map."""

from __future__ import annotations

import numpy as np
import pytest

from tests._htmlcheck import parse

pytest.importorskip("drivefreq.report")
nonlinear = pytest.importorskip("drivefreq.nonlinear")
from drivefreq.report import Provenance, Report, render_html  # noqa: E402
from drivefreq.report.section_describing import describing_section, element_panels  # noqa: E402


@pytest.fixture(scope="module")
def preset():
    return nonlinear.get_nonlinear_axis("base")


@pytest.fixture(scope="module")
def balance_map(preset):
    # harmonic balance: fast, no distortion
    return nonlinear.describing_function_map(preset.servo, np.logspace(1, 2, 12), [3, 30, 100], method="balance")


def test_section_shows_the_family_and_the_elements_but_no_distortion_without_simulation(balance_map, preset):
    sec = describing_section(balance_map, preset.drive)
    keys = [f.key for f in sec.figures]
    assert keys == ["describing-family", "describing-elements"]
    doc = render_html(Report(title="t", sections=(sec,), provenance=Provenance(version="0")))
    s = parse(doc)
    assert s.sections == ["describing"] and all(n == 1 for n in s.figures.values())


def test_gain_table_peaks_match_the_map(balance_map, preset):
    sec = describing_section(balance_map, preset.drive)
    rows = sec.context["gains"].rows
    assert [r[0] for r in rows] == ["3", "30", "100"]
    for i, row in enumerate(rows):
        mag = np.abs(balance_map.g[i])
        # the table rounds to 3 significant digits
        assert float(row[1].replace("−", "-")) == pytest.approx(20 * np.log10(mag.max()), abs=0.06)
        assert float(row[2]) == pytest.approx(balance_map.f_hz[int(np.argmax(mag))], rel=5e-3)
        # |G| at the lowest frequency in dB too: the table has one unit for gains
        assert float(row[3].replace("−", "-")) == pytest.approx(20 * np.log10(mag[0]), abs=0.06)
        assert row[4] == "—"  # no distortion from harmonic balance
    table = sec.context["gains"]
    gains = [c for c in table.columns if "|G|" in c]
    assert len(gains) == 2 and all(c.endswith("(dB)") for c in gains)
    assert table.caption.startswith("|G| in dB (|G| of 1 = 0 dB)")  # the reference of the dB, stated once


def test_distortion_figure_appears_for_a_simulated_map(preset):
    m = nonlinear.describing_function_map(preset.servo, [12.0, 40.0], [10, 100], method="simulate")
    sec = describing_section(m, preset.drive)
    assert "describing-distortion" in [f.key for f in sec.figures]
    worst = [float(r[4]) for r in sec.context["gains"].rows]
    np.testing.assert_allclose(worst, 100 * np.nanmax(m.thd, axis=1), rtol=5e-3)  # 3-digit rounding


def test_element_panels_cover_limiter_friction_and_spring(preset):
    panels = element_panels(preset.drive)
    assert [p[1] for p in panels] == [preset.drive.limiter, preset.drive.friction_motor, preset.drive.spring]
    lim = preset.drive.limiter.limit
    a = panels[0][2]
    assert a[0] == pytest.approx(0.1 * lim) and a[-1] == pytest.approx(10 * lim)
    # the spring's range ends past the twist where the SIDF stiffness doubles: k1 + ¾ k3 x² = 2 k1
    spring = preset.drive.spring
    x = panels[2][2]
    assert np.abs(spring.sidf(x[-1])) > 2 * spring.linear_stiffness
