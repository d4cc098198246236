"""jobs.comparison: the compare job around the model ladder, its JSON document and text."""

from __future__ import annotations

import json

import numpy as np
import pytest

import drivefreq as df
from drivefreq.analysis import failing_bands
from drivefreq.jobs import compare, compare_files, compare_model, read_frf_files
from drivefreq.measure import write_frf
from drivefreq.models import TimeDelay, WithEffects
from tests.helpers import noisy_frf

BASE = df.get_axis("base").model
F = np.linspace(0.5, 50.0, 200)


@pytest.fixture(scope="module")
def delayed():
    """The base model with a hidden 2 ms delay, 3 % circular Gaussian noise of known std (the truth is known)."""
    return noisy_frf(BASE, F, effects=(TimeDelay(delay_s=2e-3),), seed=1, metadata={"source": "synthetic"})


def test_compare_without_refinement_is_the_bare_ladder_with_its_ranked_suggestions(delayed):
    c = compare([delayed], "two-inertia", refine=False)
    assert [s.how for s in c.ladder.steps] == ["start"]
    assert c.fit is c.ladder.steps[0].fit and c.diagnosis.suggestions[0].effect == "time-delay"
    assert c.ladder.first_bands == tuple(c.diagnosis.bands)  # one step: the diagnosis's own bands


def test_compare_refines_by_default_until_within_noise(delayed):
    c = compare([delayed], "two-inertia")
    assert [s.how for s in c.ladder.steps] == ["start", "greedy"] and c.ladder.stopped == "within noise"
    assert c.fit.structure == "two-inertia+time-delay" and c.fit.statistics.within_noise
    # the final model's parameters with their standard errors: the truth 2 ms within 3σ
    p = c.fit.parameters["time-delay.delay_s"]
    assert abs(p.value - 2e-3) < 3 * p.std


def test_the_first_bands_of_a_longer_ladder_are_those_of_the_model_under_test(delayed):
    c = compare([delayed], "two-inertia", add=["time-delay"])
    assert [s.how for s in c.ladder.steps] == ["start", "user"] and c.fit.statistics.within_noise
    expected = failing_bands(c.ladder.steps[0].fit.statistics.lines)
    assert [(b.f_lo_hz, b.f_hi_hz, b.signature) for b in c.ladder.first_bands] == [
        (b.f_lo_hz, b.f_hi_hz, b.signature) for b in expected
    ] and expected


def test_compare_model_holds_the_scale_the_model_knows_and_adds_its_effects(delayed):
    c = compare_model([delayed], WithEffects(model=BASE, effects=(TimeDelay(delay_s=1e-3),)))
    assert [s.added for s in c.ladder.steps] == [None, "time-delay"]
    kt = c.fit.parameters["torque_constant"]
    assert kt.fixed and kt.value == BASE.torque_constant
    # the delay is found from its 1 ms start: the truth 2 ms within 10 % (3 % noise on 200 lines)
    assert c.fit.parameters["time-delay.delay_s"].value == pytest.approx(2e-3, rel=0.1)


def test_the_json_document_and_the_text_say_the_same(delayed):
    c = compare([delayed], "two-inertia", add=["time-delay"])
    doc = json.loads(c.json())
    assert doc["model"] == "two-inertia+time-delay" and doc["error"]["within_noise"] is True
    assert doc["error"]["chi2_per_line"] == pytest.approx(c.fit.statistics.chi2_per_line, rel=1e-15)
    lines = c.lines()
    assert lines[0].startswith(f"model two-inertia+time-delay: χ² per line {doc['error']['chi2_per_line']:.3g}")
    assert "  ladder:" in lines


def test_compare_files_reads_names_and_reports(tmp_path, delayed):
    path = write_frf(delayed.replace(metadata={}), tmp_path / "d.csv")
    assert read_frf_files([path])[0].metadata["source"] == str(path)
    out = tmp_path / "cmp.html"
    c = compare_files([path], add=["time-delay"], out=out)
    assert c.fit.statistics.within_noise and "two-inertia+time-delay" in out.read_text(encoding="utf-8")
    with pytest.raises(df.ParameterError, match="is an input file"):
        compare_files([path], out=path)


def test_read_frf_files_reads_magnitude_phase_csv_and_uff_with_the_quantities_and_record(tmp_path, delayed):
    from drivefreq.measure import write_magphase, write_uff_frf

    mp = write_magphase(delayed, tmp_path / "d.txt")
    uff = write_uff_frf(delayed, tmp_path / "d.uff")
    a, b = read_frf_files([mp, uff], input_quantity="current", output_quantity="motor-velocity", record=None)
    for frf in (a, b):
        # magnitude/phase in dB and degrees, UFF with 12 significant digits: both to 1e-9
        np.testing.assert_allclose(frf.h, delayed.h, rtol=1e-9)
        assert (frf.input, frf.output) == ("current", "motor-velocity")
    with pytest.raises(df.ParameterError, match=r"input_quantity"):
        read_frf_files([mp])
    with pytest.raises(df.ParameterError, match=r"record=2 selects a record of a universal file"):
        read_frf_files([mp], input_quantity="current", output_quantity="motor-velocity", record=2)
