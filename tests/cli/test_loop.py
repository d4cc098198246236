"""CLI: `drivefreq loop` — the plant from an axis, FRF files or a measured FRF; text, JSON, report, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drivefreq import FRF, get_axis
from drivefreq.design import Controller, TimeDelay, VelocityPI, analyze_loop
from drivefreq.measure import write_frf
from tests._htmlcheck import parse
from tests.helpers import noisy_frf

BASE = get_axis("base").model
KP, TI_S = 0.07213, 5.0 / (2 * math.pi * 5.0)  # the PI of examples/velocity_loop_design.py


@pytest.fixture(scope="module")
def frf_path(tmp_path_factory):
    """The base model's motor-velocity FRF with seeded 1 % noise of known σ (the two-inertia model fits it)."""
    frf = noisy_frf(BASE, np.linspace(0.5, 50.0, 120), rel=0.01, seed=5)
    return write_frf(frf, tmp_path_factory.mktemp("loop") / "motor.csv")


def test_loop_on_an_axis_prints_margins_ms_bandwidth_notch_and_gains(run_cli):
    code, out, err = run_cli("loop", "--axis", "base")
    assert code == 0 and err == ""
    fc = 0.5 * BASE.antiresonance().f_hz
    assert out.splitlines()[0] == "velocity loop on motor-velocity: axis base, two-inertia model (preset)"
    assert f"controller (phase margin 60° at {fc:.4g} Hz)" in out
    for key in (
        "gain margin   ",
        f"phase margin  60° at {fc:.4g} Hz",
        "Ms            ",
        "bandwidth     ",
        "suggested notch: notch 9.607 Hz",
        "    without: GM",
        "    with:    GM",
        f"gains for phase margin 60° at {fc:.4g} Hz",
    ):
        assert key in out, key


def test_loop_json_with_the_examples_controller_on_the_load_side(run_cli):
    code, out, err = run_cli(
        "loop", "--axis", "base", "--output", "load-velocity", "--kp", KP, "--ti-s", TI_S, "--json"
    )
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert {"plant", "controller_from", "loop", "gains", "notch", "notes", "next_steps", "report"} <= set(doc)
    ref = analyze_loop(
        BASE, Controller(pi=VelocityPI(kp=KP, ti_s=TI_S), delay=TimeDelay(delay_s=5e-4)), output="load-velocity"
    )
    assert doc["controller_from"] == "given" and doc["loop"]["output"] == "load-velocity"
    assert doc["loop"]["gain_margin_db"] == pytest.approx(ref.gain_margin_db, abs=1e-9)
    assert doc["loop"]["gain_margin_hz"] == pytest.approx(ref.gain_margin_hz, rel=1e-9)
    assert doc["loop"]["ms"] == pytest.approx(ref.ms, rel=1e-9)
    assert (
        round(doc["notch"]["before"]["gain_margin_db"], 1) == 2.4
        and round(doc["notch"]["after"]["gain_margin_db"], 1) == 19.7
    )
    assert doc["gains"]["loop"]["phase_margin_deg"] == pytest.approx(60.0, abs=1e-6)
    assert doc["next_steps"] == [] and doc["report"] is None


def test_loop_options_build_the_controller(run_cli):
    code, out, err = run_cli(
        "loop",
        "--axis",
        "base",
        "--kp",
        "0.03",
        "--notch",
        "f_hz=9.6,width_hz=19.2,depth_db=-10",
        "--current-loop-hz",
        "250",
        "--delay-s",
        "0",
        "--json",
    )
    assert code == 0, err
    c = json.loads(out)["loop"]["controller"]
    assert c["pi"]["kp"] == 0.03 and c["pi"]["ti_s"] is None  # a P controller
    assert c["notches"][0]["f_hz"] == 9.6 and c["notches"][0]["depth_db"] == -10.0
    assert c["current_loop_hz"] == 250.0 and c["delay_s"] is None


def test_loop_on_frf_files_designs_on_the_fitted_model_and_writes_the_report(tmp_path, frf_path, run_cli):
    out_file = tmp_path / "loop.html"
    code, out, err = run_cli("loop", frf_path, "--json", "--out", out_file)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["plant"] == "the fitted two-inertia model of 1 FRF file(s)"
    assert doc["next_steps"][0].startswith("The two-inertia model explains the measurement within its noise")
    assert any(s.startswith("Measure the load side as well") for s in doc["next_steps"])
    assert doc["report"] == str(out_file)
    s = parse(out_file.read_text(encoding="utf-8"))
    assert s.sections == ["summary", "bode", "errors", "missing", "design", "parameters"]
    assert {"design-open-loop", "design-nichols", "design-sensitivity"} <= set(s.figures)
    assert "The two-inertia model explains the measurement within its noise" in s.all_text  # the next steps


def test_loop_on_a_measured_frf_uses_its_lines(tmp_path, run_cli):
    # the exact model response on dense lines: the margins on the lines are the model's (design tolerances)
    frf = BASE.frequency_response(np.logspace(-1, 3.3, 1200), output="motor-velocity")
    path = write_frf(FRF(f_hz=frf.f_hz, h=frf.h, output="motor-velocity"), tmp_path / "exact.csv")
    out_file = tmp_path / "measured.html"
    code, out, err = run_cli("loop", path, "--measured", "--kp", KP, "--ti-s", TI_S, "--json", "--out", out_file)
    assert code == 0, err
    doc = json.loads(out)
    ref = analyze_loop(BASE, Controller(pi=VelocityPI(kp=KP, ti_s=TI_S), delay=TimeDelay(delay_s=5e-4)))
    assert doc["plant"].startswith(f"measured FRF {path} (current → motor-velocity, 1200 lines)")
    assert doc["loop"]["phase_margin_deg"] == pytest.approx(ref.phase_margin_deg, abs=0.5)  # 0.5°, 0.1 dB:
    assert doc["loop"]["gain_margin_db"] == pytest.approx(ref.gain_margin_db, abs=0.1)  # the design tests'
    assert parse(out_file.read_text(encoding="utf-8")).sections == ["summary", "bode", "design", "parameters"]


def test_loop_on_an_axis_writes_a_model_report_with_the_design(tmp_path, run_cli):
    out_file = tmp_path / "axis.html"
    code, out, err = run_cli("loop", "--axis", "base", "--out", out_file)
    assert code == 0, err and out.strip().endswith(f"report: {out_file}")
    s = parse(out_file.read_text(encoding="utf-8"))
    assert s.sections == ["summary", "bode", "design", "parameters"]


@pytest.mark.parametrize(
    "args,match",
    [
        (("loop",), r"give FRF files or --axis=… \(one of them\)"),
        (("loop", "FILE", "--axis", "base"), r"give FRF files or --axis=… \(one of them\)"),
        (("loop", "FILE", "FILE", "--measured"), r"--measured=True analyses the loop on one measured FRF; 2 files"),
        (("loop", "FILE", "--measured", "--model", "two-inertia"), r"--measured=True analyses one FRF file as it is"),
        (("loop", "--axis", "base", "--notch", "f_hz=9"), r"--notch='f_hz=9' must give f_hz, width_hz and depth_db"),
        (("loop", "--axis", "base", "--ti-s", "0.1"), r"--ti-s=0.1 needs --kp=… too"),
        (("loop", "--axis", "base", "--crossover-hz", "-1"), r"--crossover-hz=-1.0 must be finite and > 0"),
        (("loop", "--axis", "base", "--phase-margin-deg", "200"), r"--phase-margin-deg=200.0 must"),
        (("loop", "--axis", "wrist-twist"), r"--crossover-hz: no default for this plant .*; give --crossover-hz"),
        (("loop", "--axis", "base", "--out", "/nonexistent-dir/r.html"), r"does not exist"),
    ],
)
def test_loop_bad_input_is_one_line_with_exit_2(args, match, frf_path, run_cli):
    code, out, err = run_cli(*[frf_path if a == "FILE" else a for a in args])
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    import re

    assert re.search(match, err), err


def test_a_phase_margin_no_pi_can_give_is_a_failed_computation(run_cli):
    code, out, err = run_cli("loop", "--axis", "base", "--phase-margin-deg", "170")
    assert code == 1 and out == "" and "cannot be reached with a PI" in err and len(err.strip().splitlines()) == 1


def test_progress_bars_are_drawn_on_a_terminal_and_silent_otherwise(monkeypatch, frf_path, run_cli):
    import sys

    code, _, err = run_cli("loop", frf_path)  # stderr is not a terminal here
    assert code == 0 and err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # now it is
    code, _, err = run_cli("loop", frf_path)
    assert code == 0 and "fitting and diagnosing" in err and "loop design" in err
    code, _, err = run_cli("--quiet", "loop", frf_path)
    assert code == 0 and err == ""


def test_a_notch_that_buys_little_says_so(run_cli):
    code, out, _ = run_cli("loop", "--axis", "base")  # the motor loop's gain margin is the delay's, at 500 Hz
    assert code == 0 and "(it raises the gain margin by only" in out and "less than the 3 dB" in out
    code, out, _ = run_cli("loop", "--axis", "base", "--output", "load-velocity", "--kp", KP, "--ti-s", TI_S)
    assert code == 0 and "raises the gain margin by only" not in out  # 2.4 → 19.7 dB
