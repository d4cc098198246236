"""The report says one thing one way (issue 16, "details a new user met"): colours, labels, the final model.

Data: the base-axis model with a hidden structural mode at 14 Hz, "measured" on
the motor velocity and the load angle at two excitation levels (5 % and 20 %
RMS of the current limit) with seeded complex Gaussian noise of known σ. The
levels carry no current limit, so the diagnosis tries only the linear
effects (fast); the two-inertia model fails and the hidden mode is the top
suggestion, the rung the comparison ends at.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.helpers import noisy_frf

pytest.importorskip("drivefreq.report")
from drivefreq import get_axis, jobs  # noqa: E402
from drivefreq.models import StructuralMode  # noqa: E402
from drivefreq.report import _svg, build_report, figures_analysis, palette  # noqa: E402
from drivefreq.report.format import level_text, measurement_label  # noqa: E402
from drivefreq.report.section_analysis import errors_section, final_rung, rungs  # noqa: E402

F_HZ = np.linspace(0.5, 50.0, 100)
STROKE = re.compile(r"stroke: (#[0-9a-f]{6})")


def _frf(output: str, level: str, seed: int):
    meta = {"label": "bench", "amplitude_pct": level, "excitation": "random"}
    truth = jobs.bode_model(get_axis("base"), effects=[StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)])
    return noisy_frf(truth, F_HZ, output=output, rel=0.01, seed=seed, metadata=meta)


@pytest.fixture(scope="module")
def compared():
    frfs = [
        _frf("motor-velocity", "5", 1),
        _frf("motor-velocity", "20", 2),
        _frf("load-angle", "5", 3),
        _frf("load-angle", "20", 4),
    ]
    ladder = jobs.compare(frfs, "two-inertia", refine=False).ladder  # one step: the top suggestion is shown
    assert ladder.diagnosis.suggestions and ladder.diagnosis.suggestions[0].effect == "structural-mode"
    return frfs, ladder


@pytest.fixture(scope="module")
def report(compared):
    frfs, ladder = compared
    return build_report(
        get_axis("base"), measurements=frfs, ladder=ladder, failing_lines=jobs.loop.failing_lines(ladder.steps[0].fit)
    )


def _strokes(figure) -> set[str]:
    return set(STROKE.findall(str(figure.svg)))


def test_the_palette_gives_each_colour_one_role():
    colours = [c for role in palette.ROLES.values() for c in role]
    assert len(colours) == len(set(colours)), "a colour has two roles"


def test_measurement_colours_follow_the_level_not_the_position(compared):
    frfs, _ = compared
    by_level = palette.level_colors(frfs)
    assert by_level[0] == by_level[2] == palette.MEASUREMENT[0]  # 5 %, motor and load
    assert by_level[1] == by_level[3] == palette.MEASUREMENT[1]  # 20 %
    assert palette.level_colors(frfs[::-1])[::-1] == by_level  # order does not matter


def test_a_level_is_labelled_the_same_way_everywhere(compared, report):
    frfs, ladder = compared
    assert level_text(frfs[0].entries()) == "5 % RMS of the current limit"
    assert measurement_label(frfs[1], 1) == "bench, 20 % RMS of the current limit"
    assert level_text({"amplitude_pct": "10.0", "excitation": "multisine"}) == "10 % peak of the current limit"
    assert level_text({"amplitude_pct": "10"}) == "10 % of the current limit" and level_text({}) == ""
    # section 3's legend and its band table speak of the same levels
    rows = report.section("errors").context["bands"].rows
    assert all(
        r[3]
        in (
            "5 % RMS of the current limit",
            "20 % RMS of the current limit",
            "5 % RMS of the current limit; 20 % RMS of the current limit",
        )
        for r in rows
    )
    assert "of limit" not in str(report.section("errors").context)


def test_the_final_rung_is_the_top_suggestion_and_section_7_lists_it(compared, report):
    _, ladder = compared
    desc, fit, k = final_rung(ladder)
    assert fit is ladder.diagnosis.suggestions[0].fit and k == len(rungs(ladder)) - 1 == 1
    assert desc == "two-inertia+structural-mode, the top suggestion"
    params = report.section("parameters").context["parameters"]
    names = [r[0] for r in params.rows]
    assert "structural-mode.f_hz" in names  # the model the diagnosis ends at, not the bare fit
    f_row = params.rows[names.index("structural-mode.f_hz")]
    assert float(f_row[1]) == pytest.approx(14.0, abs=0.3)  # the hidden mode, within a few of its σ
    assert desc in params.caption


def test_one_fit_has_one_colour_and_the_preset_is_only_in_section_2(compared, report):
    frfs, ladder = compared
    bode = {f.key: f for f in report.section("bode").figures}
    missing = {f.key: f for f in report.section("missing").figures}
    final_colour = palette.rung_color(1)
    for channel in ("motor-velocity-current", "load-angle-current"):
        sec2, sec4 = _strokes(bode[f"bode-{channel}"]), _strokes(missing[f"missing-steps-{channel}"])
        assert palette.PRESET in sec2 and palette.PRESET not in sec4
        assert final_colour in sec2 and final_colour in sec4  # the fit section 2 shows is rung 1's
        assert palette.rung_color(0) in sec4 and palette.rung_color(0) not in sec2
        # every FRF of the channel, both levels, in its level's colour, in both sections
        assert set(palette.MEASUREMENT[:2]) <= sec2 and set(palette.MEASUREMENT[:2]) <= sec4


def test_section_4_overlays_every_frf_it_compares(report):
    keys = [f.key for f in report.section("missing").figures]
    assert keys == ["missing-ladder", "missing-steps-motor-velocity-current", "missing-steps-load-angle-current"]


@pytest.fixture()
def drawn(monkeypatch):
    """The axes of the last error figure drawn (the reused figure of its layout keeps them after drawing)."""
    layouts = []
    original = figures_analysis.render_svg

    def spy(draw, **kw):
        layouts.append(kw["layout"])
        return original(draw, **kw)

    monkeypatch.setattr(figures_analysis, "render_svg", spy)
    return lambda: _svg._canvas(layouts[-1].grid_key)[1]


def test_the_error_plot_shows_magnitude_phase_and_normalized_errors(compared, drawn):
    frfs, ladder = compared
    fit = ladder.steps[0].fit
    errors_section(fit, ladder.first_bands)
    grid = drawn()
    assert grid.shape == (3, 2)  # dB, °, |z| × motor, load
    for col, output in enumerate(("motor-velocity", "load-angle")):
        ax_db, ax_deg, ax_z = grid[:, col]
        les = [le for le in fit.statistics.lines if le.output == output]
        data = [ln for ln in ax_db.get_lines() if len(ln.get_xdata()) > 2]
        assert len(data) == 2
        for ln, le in zip(data, les):  # the plotted data are the fit's errors
            np.testing.assert_array_equal(ln.get_ydata(), le.err_db)
        for ln, le in zip([x for x in ax_deg.get_lines() if len(x.get_xdata()) > 2], les):
            np.testing.assert_array_equal(ln.get_ydata(), le.err_deg)
        for ln, le in zip([x for x in ax_z.get_lines() if len(x.get_xdata()) > 2], les):
            np.testing.assert_array_equal(ln.get_ydata(), np.maximum(le.abs_z, 1e-3))
    assert "dB" in grid[0, 0].get_ylabel() and "°" in grid[1, 0].get_ylabel() and "|z|" in grid[2, 0].get_ylabel()


def test_failing_bands_mark_only_their_span_and_each_frf_its_own_lines(compared, drawn):
    frfs, ladder = compared
    fit = ladder.steps[0].fit
    failing = jobs.loop.failing_lines(fit)
    bands = ladder.first_bands
    errors_section(fit, bands, failing=failing)
    grid = drawn()
    for col, output in enumerate(("motor-velocity", "load-angle")):
        ax_db, _, ax_z = grid[:, col]
        assert not ax_db.patches and not ax_z.patches  # nothing is shaded across the panel
        spans = sorted(
            tuple(np.round(seg[:, 0], 9))
            for c in ax_db.collections
            if c.get_colors().shape[0] and _hex(c) == palette.DANGER
            for seg in c.get_segments()
        )
        mine = sorted((round(b.f_lo_hz, 9), round(b.f_hi_hz, 9)) for b in bands if output in b.outputs)
        assert spans == mine and mine
        bars = sorted(
            tuple(np.round(seg[:, 0], 9))
            for c in ax_z.collections
            if _hex(c) in palette.MEASUREMENT
            for seg in c.get_segments()
        )
        expected = sorted(
            (round(lo, 9), round(hi, 9))
            for le in fit.statistics.lines
            if le.output == output
            for lo, hi in failing[le.index]
        )
        assert bars == expected and expected


def _hex(collection) -> str:
    from matplotlib.colors import to_hex

    return to_hex(collection.get_colors()[0])
