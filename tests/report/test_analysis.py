"""Report sections 3-4, the verdict and the compare report, from real comparison results.

The data are the base-axis model's response with seeded circular Gaussian
noise of known standard deviation (the FRF's ``std``), so the truth is known:
with nothing hidden the two-inertia model is within noise; with a hidden
structural mode it is not, and the mode is the top suggestion.
"""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import get_axis
from tests._htmlcheck import parse

pytest.importorskip("drivefreq.report")
from drivefreq import jobs  # noqa: E402
from drivefreq.models import StructuralMode, WithEffects  # noqa: E402
from drivefreq.report import build_report, render_html, write_compare_report  # noqa: E402
from drivefreq.report.section_analysis import errors_section, fitted_parameter_rows, verdict  # noqa: E402
from drivefreq.report.sections import fmt  # noqa: E402


def _noisy(model, seed: int, rel_std: float = 0.01, metadata=None):
    f = np.linspace(1.0, 50.0, 99)
    frf = model.frequency_response(f, output="motor-velocity")
    rng = np.random.default_rng(seed)
    std = rel_std * np.abs(frf.h)
    noise = std / np.sqrt(2) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    return frf.replace(h=frf.h + noise, std=std, metadata=metadata or {"source": "synthetic", "label": "synthetic"})


@pytest.fixture(scope="module")
def hidden():
    """Data with a structural mode at 14 Hz that the two-inertia model lacks, and their comparison."""
    truth = WithEffects(model=get_axis("base").model, effects=(StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1),))
    frf = _noisy(truth, seed=11)
    return frf, jobs.compare([frf], "two-inertia", refine=False)  # one step: the bands and the suggestion


def test_errors_section_lists_every_failing_band_with_its_signature(hidden):
    frf, comparison = hidden
    fit0 = comparison.ladder.steps[0].fit
    bands = comparison.diagnosis.bands
    assert bands, "a hidden 14 Hz mode at 1 % noise must produce a failing band"
    sec = errors_section(fit0, bands)
    rows = sec.context["bands"].rows
    assert [r[4] for r in rows] == [b.signature for b in bands]
    assert any(b.f_lo_hz <= 14.0 <= b.f_hi_hz for b in bands)
    assert sec.figures[0].key == "errors-normalized"


def test_verdict_says_the_model_fails_and_names_the_structural_mode(hidden):
    _, comparison = hidden
    v = verdict(comparison.ladder)
    assert v["kind"] == "bad" and "does not explain" in v["text"]
    top = comparison.diagnosis.suggestions[0]
    assert top.effect == "structural-mode" and abs(top.parameters["f_hz"] - 14.0) < 0.3
    assert "Top suggestion: add structural-mode" in v["suggestion"]


def test_within_noise_data_give_a_good_verdict_and_no_band():
    frf = _noisy(get_axis("base").model, seed=5)
    comparison = jobs.compare([frf], "two-inertia")
    v = verdict(comparison.ladder)
    assert comparison.fit.statistics.within_noise
    assert v["kind"] == "ok" and " explains the measurement" in v["text"]
    sec = errors_section(comparison.ladder.steps[0].fit, comparison.diagnosis.bands)
    assert sec.context["bands"].rows == () and "No failing band" in sec.context["none"]


def test_fitted_parameter_rows_show_value_std_unit_and_the_model_value(hidden):
    _, comparison = hidden
    fit = comparison.fit
    preset = get_axis("base").model.parameters()
    rows = {r[0]: r for r in fitted_parameter_rows(fit, preset=preset)}
    assert set(rows) == set(fit.parameters)
    for name, p in fit.parameters.items():
        assert rows[name][1] == fmt(p.value) and rows[name][2] == fmt(p.std, 3) and rows[name][3] == p.unit
        assert rows[name][4] == fmt(preset.get(name))


def test_comparison_report_has_sections_1_to_4_and_7(hidden):
    frf, comparison = hidden
    doc = render_html(build_report(get_axis("base"), measurements=[frf], ladder=comparison.ladder))
    s = parse(doc)
    assert s.sections == ["summary", "bode", "errors", "missing", "parameters"]
    assert {
        "bode-motor-velocity-current",
        "errors-normalized",
        "missing-ladder",
        "missing-steps-motor-velocity-current",
    } <= set(s.figures)
    assert all(n == 1 for n in s.figures.values())


def test_write_compare_report_protects_and_hashes_the_frf_file(tmp_path, hidden):
    _, comparison = hidden
    data = tmp_path / "bench.csv"
    data.write_text("not really an FRF file, but an input all the same\n")
    out = write_compare_report(comparison, tmp_path / "cmp.html", input_files=[data], command="drivefreq compare")
    text = out.read_text(encoding="utf-8")
    import hashlib

    assert hashlib.sha256(data.read_bytes()).hexdigest() in text
    assert "drivefreq comparison — two-inertia model vs 1 measured FRF(s)" in text
    from drivefreq.errors import ParameterError

    with pytest.raises(ParameterError, match="refusing to overwrite"):
        write_compare_report(comparison, data, input_files=[data])


def test_a_ladder_without_its_measurements_is_rejected(hidden):
    from drivefreq.errors import ParameterError

    _, comparison = hidden
    with pytest.raises(ParameterError, match="a ladder \\(comparison\\) needs the measurements"):
        build_report(get_axis("base"), ladder=comparison.ladder)
