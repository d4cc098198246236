"""Benchmark: the main job `drivefreq bode --axis base` in fresh processes, phase by phase.

Usage::

    python tests/bench/bench_bode.py [--repeat 3] [--axis base]

Three kinds of run, each ``--repeat`` times, each in a fresh interpreter (so
a user's imports and the second process's start are paid every time):

- **ours**: the command as a user types it, ``python -m drivefreq bode
  --axis base --out … --verbose``; its wall clock (process start to exit)
  is the result, ``ours_s``; it uses a second process only when a core is
  free for it (``--verbose`` says which it chose, printed per run);
- **phases**: the same job (``drivefreq.jobs.bode_to_file`` with the
  command's options, a second process forced) under a driver that
  times the interpreter's start, the imports, each stage of the job's
  :class:`~drivefreq.jobs.StageTimer`, the fits and the diagnoses of the
  model ladder (``drivefreq.analysis.model_ladder``'s ``fit``/``refit`` and
  ``diagnose_fit``) and every figure of the main process
  (``drivefreq.report._svg.render_svg``); the second process's figures are
  its ``section 4``/``section 5``/``section 6`` and ``loop design`` stages;
- **baseline**: the same job in one process (no second process for
  sections 4–6 and the loop design), to see what the second process pays:
  ``baseline_s``.

Prints the median of each phase for both job variants, the cores that other
work on the machine kept busy during each run (``/proc/stat``: on a shared
machine a wall-clock figure means something only beside it), then the last
line ``RESULT bode ours_s=… baseline_s=… ratio=… target_s=4 …`` with the
phases of the ``ours`` variant and ``others_max=``, the most of those cores
in any run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 4.0
#: The checkout this script belongs to: its children import drivefreq from here (run from a temporary directory,
#: they would otherwise import whatever copy the interpreter's site-packages hold, which need not be this one).
REPO = Path(__file__).resolve().parents[2]

_DRIVER = r"""
import json, os, sys, time
t_python = time.time() - float(os.environ["BENCH_T0"])
t0, c0 = time.perf_counter(), time.process_time()
from drivefreq import jobs
import drivefreq.report._svg as svg          # matplotlib: the report modules are imported here, timed as imports
t_imports, c_imports = time.perf_counter() - t0, time.process_time() - c0
figures, wall, cpu = [], {}, {}

def timed(fn, name, key=None):
    def wrapper(*args, **kwargs):
        t, c = time.perf_counter(), time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            dt, dc = time.perf_counter() - t, time.process_time() - c
            wall[name], cpu[name] = wall.get(name, 0.0) + dt, cpu.get(name, 0.0) + dc
            if key is not None:
                figures.append((kwargs[key], dt, dc))
    return wrapper

svg.render_svg = timed(svg.render_svg, "figures", key="key")
for module in list(sys.modules.values()):   # figure modules imported with the package hold their own reference
    if getattr(module, "__name__", "").startswith("drivefreq.report.") and hasattr(module, "render_svg"):
        module.render_svg = svg.render_svg
import drivefreq.analysis.model_ladder as ml
import drivefreq.jobs.bode as bode
import drivefreq.jobs.bode_parts as parts
import drivefreq.report as report
for module, name, bucket in ((ml, "fit", "fit"), (ml, "refit", "fit"), (ml, "diagnose_fit", "diagnosis"),
                             (bode, "default_measurement", "simulated test"),
                             (parts, "default_describing", "describing functions"),
                             (parts, "loop_design", "loop design"), (report, "render_html", "html"),
                             (report, "write_html", "html")):
    if hasattr(module, name):
        setattr(module, name, timed(getattr(module, name), bucket))
timer = jobs.StageTimer()
jobs.bode_to_file(jobs.resolve_axis(sys.argv[1]), out=sys.argv[2], parallel=sys.argv[3] == "parallel",
                  timer=timer, command="drivefreq bode --axis " + sys.argv[1])
print(json.dumps({"python": t_python, "imports": t_imports, "stages": [(s.name, s.seconds) for s in timer.times],
                  "figures": figures, "fit": wall.get("fit", 0.0), "diagnosis": wall.get("diagnosis", 0.0),
                  "cpu": {"imports": c_imports, **cpu, "all": time.process_time()},
                  "end": time.time() - float(os.environ["BENCH_T0"]), "package": os.path.dirname(jobs.__path__[0])}))
"""


def _cpu() -> float:
    """CPU seconds (user + system) of the finished child processes, the second process of the job included."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _pythonpath() -> list[str]:
    """:data:`REPO` first on the children's ``PYTHONPATH``, then what the caller had there."""
    return [str(REPO), *(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)]


def _busy_core_s() -> float:
    """Busy core-seconds of the whole machine since boot (``/proc/stat``; NaN where there is none)."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            ticks = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return float("nan")
    return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")  # all but idle and iowait


def _run(cmd: list[str], cwd: str) -> tuple[float, float, str, str, float]:
    """``(wall s, CPU s, stdout, stderr, others)`` of *cmd* in a fresh process; *others* is the cores the rest of
    the machine kept busy meanwhile, on average (its busy time less the run's CPU, over the run's wall clock)."""
    c0, t0, b0 = _cpu(), time.time(), _busy_core_s()
    proc = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        cwd=cwd,
        env=dict(os.environ, MPLBACKEND="Agg", BENCH_T0=repr(t0), PYTHONPATH=os.pathsep.join(_pythonpath())),
        check=False,
    )
    dt, cpu = time.time() - t0, _cpu() - c0
    others = max((_busy_core_s() - b0 - cpu) / dt, 0.0)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} … failed: {proc.stderr.strip()[-2000:]}")
    return dt, cpu, proc.stdout, proc.stderr, others


#: The phases of the table: RESULT key and row label.
PHASES = {
    "python_start": "python start",
    "imports": "imports (drivefreq, jobs, report, matplotlib)",
    "simulated_test": "simulated test",
    "fit": "fit",
    "diagnosis": "diagnosis",
    "loop_design": "loop design (in the 2nd process: with its figures)",
    "describing_functions": "describing functions",
    "figures_1_4": "figures 1-4 and loop design (2nd: section 4 too)",
    "figures_5_6": "sections 5-6 (figures, tables)",
    "html": "html + write",
    "wait_5_6": "wait for the 2nd process",
    "wall": "process (wall clock)",
    "cpu": "CPU time, all processes (user + system)",
}


def phases(doc: dict, wall: float) -> dict[str, float]:
    """The phase table of one instrumented run (seconds, keys of :data:`PHASES`)."""
    st: dict[str, float] = {}
    for name, seconds in doc["stages"]:
        key = name.replace(" (parallel)", "")
        st[key] = st.get(key, 0.0) + seconds
    figures_1_4 = sum(dt for key, dt, _ in doc["figures"] if not key.startswith(("describing-", "structural-")))
    design_figures = sum(dt for key, dt, _ in doc["figures"] if key.startswith("design-"))
    return {
        "python_start": doc["python"],
        "imports": doc["imports"] + st.get("import report modules", 0.0),
        "simulated_test": st.get("simulated test", 0.0),
        "fit": doc["fit"],
        "diagnosis": doc["diagnosis"],
        "loop_design": st.get("loop design", 0.0) - design_figures,
        "describing_functions": st.get("describing functions", 0.0),
        "figures_1_4": figures_1_4 + st.get("section 4", 0.0),  # section 4 in the 2nd process: its stage
        "figures_5_6": st.get("section 5", 0.0) + st.get("section 6", 0.0),
        "html": st.get("html", 0.0) + st.get("write", 0.0),
        "wait_5_6": st.get("of which waiting for the second process", 0.0),
        "wall": wall,
    }


#: The CPU phases of the one-process run (this process's threads included): key and row label.
CPU_PHASES = {
    "imports": "imports",
    "simulated test": "simulated test",
    "fit": "fit",
    "diagnosis": "diagnosis",
    "loop design": "loop design (without its figures)",
    "describing functions": "describing functions",
    "figures": "figures (all 16)",
    "html": "html + write",
    "other": "everything else",
    "all": "the process",
}


def cpu_phases(doc: dict) -> dict[str, float]:
    """CPU seconds of the one-process run, phase by phase (the loop design's figures counted as figures)."""
    c = dict(doc["cpu"])
    c["other"] = c["all"] - sum(c.get(k, 0.0) for k in CPU_PHASES if k not in ("other", "all"))
    return {k: c.get(k, 0.0) for k in CPU_PHASES}


def _median_table(runs: list[dict[str, float]]) -> dict[str, float]:
    keys = list(dict.fromkeys(k for r in runs for k in r))
    return {k: statistics.median(r.get(k, 0.0) for r in runs) for k in keys}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind (medians reported)")
    parser.add_argument("--axis", default="base", help="axis of the report")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    with tempfile.TemporaryDirectory(prefix="drivefreq-bench-") as tmp:
        out = str(Path(tmp) / "report.html")
        ours, ours_cpu, chose, tables, cpu_tables, package = [], [], [], {"parallel": [], "one process": []}, [], ""
        others: dict[str, list[float]] = {"ours": [], "parallel": [], "one process": []}
        for _ in range(args.repeat):
            wall, cpu, _, err, busy = _run(
                [sys.executable, "-m", "drivefreq", "bode", "--axis", args.axis, "--out", out, "--verbose"], tmp
            )
            ours.append(wall)
            ours_cpu.append(cpu)
            others["ours"].append(busy)
            chose.append(next((ln.strip().rsplit(None, 2)[0] for ln in err.splitlines() if "cores free" in ln), "?"))
            for mode, label in (("parallel", "parallel"), ("sequential", "one process")):
                wall, cpu, text, _, busy = _run([sys.executable, "-c", _DRIVER, args.axis, out, mode], tmp)
                others[label].append(busy)
                doc = json.loads(text.strip().splitlines()[-1])
                package = doc["package"]
                tables[label].append({**phases(doc, wall), "cpu": cpu})
                if mode == "sequential":
                    cpu_tables.append(cpu_phases(doc))
        size = Path(out).stat().st_size
    t_ours = statistics.median(ours)
    med = {label: _median_table(runs) for label, runs in tables.items()}
    t_base = med["one process"]["wall"]
    print(
        f"drivefreq bode --axis {args.axis}: median of {args.repeat} runs, {os.cpu_count()} CPUs, "
        f"load average {load:.1f} at the start; report {size / 1e6:.2f} MB; drivefreq from {package}"
    )
    print(f"  {'phase (s)':<46}{'2nd process':>12}{'one process':>12}")
    for key, label in PHASES.items():
        print(f"  {label:<46}{med['parallel'][key]:>12.2f}{med['one process'][key]:>12.2f}")
    cpu_med = _median_table(cpu_tables)
    print(f"  {'CPU (s) of the one-process run, its threads too':<46}")
    for key, label in CPU_PHASES.items():
        print(f"    {label:<44}{cpu_med[key]:>12.2f}")
    print(f"  {'the command (ours), every run: wall':<46}{'  '.join(f'{x:.2f}' for x in ours)}")
    print(f"  {'                               CPU':<46}{'  '.join(f'{x:.2f}' for x in ours_cpu)}")
    print(f"  {'                               chose':<46}{'; '.join(chose)}")
    print("  cores other work kept busy during each run (/proc/stat):")
    for label, values in others.items():
        print(f"    {label:<44}{'  '.join(f'{x:.2f}' for x in values)}")
    fields = " ".join(f"{k}_s={v:.2f}" for k, v in med["parallel"].items() if k != "wall")
    print(
        f"RESULT bode ours_s={t_ours:.2f} ours_cpu_s={statistics.median(ours_cpu):.2f} baseline_s={t_base:.2f} "
        f"ratio={t_base / t_ours:.2f} "
        f"target_s={TARGET_S:g} meets_target={'yes' if t_ours < TARGET_S else 'no'} {fields} "
        f"others_max={max(x for values in others.values() for x in values):.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
