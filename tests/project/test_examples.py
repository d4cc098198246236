"""Smoke tests: every script in examples/ runs to completion and prints what it says.

Speed is not judged here (benchmarks under tests/bench do that); the subprocess timeout only
stops a hang.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONWARNINGS="error", MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd or ROOT,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


def test_velocity_loop_design_shows_the_rigid_model_hides_the_load_side_problem():
    pytest.importorskip("control")
    out = run_example("velocity_loop_design.py").stdout
    rows = {
        line[:34].strip(): line[34:].split()
        for line in out.splitlines()
        if line.startswith(("motor loop", "load loop"))
    }
    gm_rigid = float(rows["load loop, rigid model"][0])
    gm_real = float(rows["load loop, two-inertia model"][0])
    gm_notch = float(rows["load loop, two-inertia + notch"][0])
    # the paper's point: the rigid model promises far more margin than the resonant drive has,
    # and the notch at the torsional mode recovers much of it
    assert gm_rigid > 30 and gm_real < 6 and gm_notch > 15


def test_velocity_loop_pi_design_meets_its_crossover():
    control = pytest.importorskip("control")
    sys.path.insert(0, str(EXAMPLES))
    try:
        import velocity_loop_design as vld
    finally:
        sys.path.remove(str(EXAMPLES))
    import drivefreq as df

    plant = df.get_axis("base").model.rigid().transfer_function("motor-velocity", "current")
    c, kp = vld.pi_controller(plant, 5.0)
    _, _, _, wc = control.margin(c * plant)
    # |C P(j wc)| = 1 by construction; margin() finds the crossover by root finding (1e-6 relative)
    assert abs(wc / (2 * 3.141592653589793) - 5.0) < 1e-3


def _needs(*modules: str) -> None:
    for m in modules:
        pytest.importorskip(m)


def test_base_axis_bode_example_writes_the_report(tmp_path):
    _needs("drivefreq.measure", "drivefreq.analysis", "drivefreq.nonlinear")
    out = tmp_path / "r.html"
    text = run_example("base_axis_bode.py", "--out", str(out), cwd=tmp_path).stdout
    assert out.is_file() and out.stat().st_size < 3_000_000
    assert "6. 8 sections" in text  # every section, the loop design too: nothing is missing for the base axis
    # the example strings the job's own calls: its Coulomb friction is the README's (tests/jobs/test_bode.py
    # ties the README to the job's report)
    import re

    printed = re.search(r"Coulomb friction ([\d.]+) N·m at the motor", text).group(1)
    readme = re.search(
        r"Coulomb\s+friction\s+of\s+the\s+nonlinear\s+drive\s+\(([\d.]+)\s+N·m",
        (ROOT / "docs" / "user-guide.md").read_text(encoding="utf-8"),
    ).group(1)
    assert printed == readme


def test_hidden_effect_walkthrough_finds_the_hidden_mode_and_the_error_falls():
    _needs("drivefreq.measure", "drivefreq.analysis")
    text = run_example("hidden_effect_walkthrough.py", "--f-hz", "14").stdout
    lines = text.splitlines()
    top = next(ln for ln in lines if ln.strip().startswith("1. ") and "chi2/line" in ln)
    assert "structural-mode" in top and "(suggested)" in top  # the top-ranked candidate is the hidden mode
    fitted_f = float(top.split("structural mode at")[1].split("Hz")[0])
    assert abs(fitted_f - 14.0) < 0.5  # found near the 14 Hz hidden in the truth plant
    final = next(ln for ln in lines if ln.startswith("4. "))
    before, after = (float(x) for x in final.split("chi2 per line")[1].split(",")[0].split("->"))
    # the hidden mode explains the data: the error falls by more than 10x, to the noise level
    assert after < before / 10 and "within noise" in final


def test_real_bench_example_runs_on_the_shipped_recording(tmp_path):
    out = tmp_path / "bench.html"
    proc = run_example("real_bench.py", "--out", str(out), cwd=tmp_path)
    assert out.is_file() and "3. report ->" in proc.stdout
    # issue 13's real-bench verdict: the delay first, the modes, and what the data say of the distortion (a
    # full multisine of one realization cannot tell it)
    assert "2. two-inertia+time-delay " in proc.stdout
    assert "nonlinear distortion not measurable from these data" in proc.stdout


def test_real_bench_example_names_a_missing_data_file_and_exits_2(tmp_path):
    missing = tmp_path / "missing.mat"
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "real_bench.py"), "--data", str(missing)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip() == f"real_bench.py: error: --data {missing}: no such recording file"
