"""Benchmark: the main job `drivefreq bode --axis base`, stage by stage.

Usage::

    python tests/bench/bench_bode.py [--repeat 3] [--axis base]

Runs the whole command in fresh interpreters (so imports are paid each time,
as a user pays them), ``--repeat`` times, and prints the median time of each
stage (from ``--verbose``) and of the whole process. Side by side it runs
the baseline of issue 6 — the 10 s budget for the whole command on the
2-core machine — and, for scale, python-control's own Bode plot of the same
model written to SVG by matplotlib (one figure, imports included), in the
same way. Prints both times and the ratios.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUDGET_S = 10.0

_BASELINE = """
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import control
import drivefreq as df
g = df.get_axis("{axis}").model.transfer_function("motor-velocity", "current")
control.bode_plot(g, omega=2 * np.pi * np.logspace(np.log10(0.5), 2, 600), Hz=True, dB=True)
plt.savefig(r"{out}", format="svg")
"""


def _run(cmd: list[str], cwd: str) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=dict(os.environ, MPLBACKEND="Agg"))
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {proc.stderr.strip()}")
    return dt, proc.stderr


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each command (median reported)")
    parser.add_argument("--axis", default="base", help="axis of the report")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="drivefreq-bench-") as tmp:
        out = Path(tmp) / "report.html"
        ours, stages = [], {}
        for _ in range(args.repeat):
            dt, err = _run([sys.executable, "-m", "drivefreq", "bode", "--axis", args.axis, "--out", str(out),
                            "--verbose"], tmp)
            ours.append(dt)
            for name, sec in re.findall(r"^  (.+?)\s+(\d+\.\d+) s$", err, flags=re.M):
                stages.setdefault(name.strip(), []).append(float(sec))
        size = out.stat().st_size
        base = []
        code = _BASELINE.format(axis=args.axis, out=str(Path(tmp) / "baseline.svg"))
        for _ in range(args.repeat):
            base.append(_run([sys.executable, "-c", code], tmp)[0])
    t_ours, t_base = statistics.median(ours), statistics.median(base)
    print(f"drivefreq bode --axis {args.axis}: median of {args.repeat} runs, {os.cpu_count()} CPUs")
    for name, values in stages.items():
        print(f"  {name:<26} {statistics.median(values):6.2f} s")
    print(f"  {'process (wall clock)':<26} {t_ours:6.2f} s   report {size / 1e6:.2f} MB")
    print(f"baseline: issue-6 budget           {BUDGET_S:6.2f} s   ratio ours/budget {t_ours / BUDGET_S:.2f}")
    print(f"for scale: python-control bode_plot → SVG (1 figure) {t_base:6.2f} s   ratio ours/that "
          f"{t_ours / t_base:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
