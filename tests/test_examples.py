"""Smoke tests: every script in examples/ runs to completion in under 20 s."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONWARNINGS="error", MPLBACKEND="Agg")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True,
                          timeout=60, cwd=cwd or ROOT, env=env)
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert elapsed < 20.0, f"{name} took {elapsed:.1f} s (limit 20 s)"
    return proc


def test_velocity_loop_design_shows_the_rigid_model_hides_the_load_side_problem():
    pytest.importorskip("control")
    out = run_example("velocity_loop_design.py").stdout
    rows = {line[:34].strip(): line[34:].split() for line in out.splitlines() if line.startswith(("motor loop", "load loop"))}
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
