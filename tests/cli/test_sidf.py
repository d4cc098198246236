"""CLI: `drivefreq sidf` — describing-function maps, JSON schema, one-line errors."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from drivefreq.nonlinear import describing_function_map, get_nonlinear_axis


def test_sidf_json_has_the_documented_schema_and_the_library_numbers(run_cli):
    code, out, err = run_cli(
        "sidf", "--axis", "base", "--json", "--n-freq", "5", "--f-min-hz", "1", "--f-max-hz", "100"
    )
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert doc["amplitudes_pct"] == [3.0, 10.0, 30.0, 100.0]
    assert len(doc["f_hz"]) == 5 and doc["f_hz"][0] == pytest.approx(1.0) and doc["f_hz"][-1] == pytest.approx(100.0)
    assert np.asarray(doc["mag_db"]).shape == (4, 5) and np.asarray(doc["phase_deg"]).shape == (4, 5)
    assert doc["thd"] is None and doc["method"] == "balance" and doc["loop"] == "open"
    m = describing_function_map(get_nonlinear_axis("base").drive, np.logspace(0, 2, 5), [3, 10, 30, 100])
    np.testing.assert_allclose(doc["mag_db"], m.mag_db, rtol=1e-12)


def test_sidf_default_band_and_amplitudes_are_the_reports(run_cli):
    from drivefreq.jobs import DEFAULT_DESCRIBING

    code, out, err = run_cli("sidf", "--axis", "base", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    # the same frequencies and amplitudes as section 5 of the report (60–1000 rad/s, the paper's Fig. 9)
    np.testing.assert_allclose(doc["f_hz"], DEFAULT_DESCRIBING["f_hz"], rtol=1e-12)
    assert doc["f_hz"][0] == pytest.approx(60 / (2 * np.pi)) and doc["f_hz"][-1] == pytest.approx(1000 / (2 * np.pi))
    assert doc["amplitudes_pct"] == list(DEFAULT_DESCRIBING["amplitudes_pct"])


def test_sidf_table_says_when_it_shows_a_subset_of_the_frequencies(run_cli):
    code, out, _ = run_cli("sidf", "--axis", "base")
    assert code == 0
    assert "9 of the 30 frequencies, evenly spread — --json gives all" in out
    header = out.splitlines()[1].split()
    assert len(header) == 2 + 9 + 1  # "a %", 9 frequencies, "(Hz)"
    code, out, _ = run_cli("sidf", "--axis", "base", "--n-freq", "4")
    assert "(magnitude dB / phase deg)" in out and "of the" not in out  # all four shown: no note


def test_sidf_simulate_closed_loop_reports_distortion(run_cli):
    code, out, err = run_cli(
        "sidf",
        "--axis",
        "base",
        "--method",
        "simulate",
        "--closed-loop",
        "--amplitudes",
        "10,200",
        "--f-min-hz",
        "20",
        "--f-max-hz",
        "80",
        "--n-freq",
        "3",
        "--json",
    )
    assert code == 0 and err == ""  # no progress bar when stderr is not a terminal
    doc = json.loads(out)
    thd = np.asarray(doc["thd"])
    assert thd.shape == (2, 3) and np.all(thd >= 0)
    assert doc["loop"] == "closed" and doc["input"] == "velocity-command"
    assert doc["mag_db"][1][-1] < doc["mag_db"][0][-1]  # limiter: lower gain at high frequency


def test_sidf_table_output(run_cli):
    code, out, _ = run_cli("sidf", "--axis", "base", "--n-freq", "4", "--amplitudes", "10")
    assert code == 0
    assert "describing function G(jw; a) by balance" in out and "(magnitude dB / phase deg)" in out
    assert out.splitlines()[2].split()[0] == "10"


@pytest.mark.parametrize(
    "args,match",
    [
        (["--amplitudes", "3,abc"], r"'--amplitudes': '3,abc': 'abc' is not a number"),
        (["--amplitudes", "3,-1"], r"--amplitudes=-1.0 must be > 0 \(percent of the current limit\)"),
        (["--amplitudes", "3,nan"], r"--amplitudes\[1\]=nan must be finite"),
        (["--amplitudes", ""], r"'' is not a number"),
        (["--f-min-hz", "50", "--f-max-hz", "10"], r"--f-min-hz=50 must be less than --f-max-hz=10"),
        (["--f-min-hz", "0"], r"--f-min-hz=0.0 must be a finite frequency > 0 Hz"),
        (["--f-max-hz", "nan"], r"--f-max-hz=nan must be a finite frequency > 0 Hz"),
        (["--n-freq", "1"], r"--n-freq=1 must be an integer >= 2"),
        (["--method", "exact"], r"Invalid value for '--method'"),
    ],
)
def test_sidf_bad_options_are_one_line_errors_with_exit_2(args, match, run_cli):
    code, out, err = run_cli("sidf", "--axis", "base", *args)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert re.search(match, err)


@pytest.mark.parametrize(
    "axis,match",
    [
        ("wrist-bend", r"axis='wrist-bend' \(an axis preset\) has no nonlinear preset"),
        ("nope", r"axis='nope' \(not a known axis\)"),
    ],
)
def test_sidf_axis_without_a_nonlinear_preset_is_exit_2(axis, match, run_cli):
    code, out, err = run_cli("sidf", "--axis", axis)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert re.search(match, err)


def test_sidf_runs_as_a_console_command():
    proc = subprocess.run(
        [sys.executable, "-m", "drivefreq", "sidf", "--axis", "base", "--n-freq", "3", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["axis"] == "base"
