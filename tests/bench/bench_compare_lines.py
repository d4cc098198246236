"""Benchmark: ``drivefreq compare`` on long FRFs, with the band averaging against the fit of every line.

Job (issue 18, case 19): the base axis's FRF (motor velocity per current, 1–200
Hz, linearly spaced, 3 % circular noise with its std) of N lines, written as
FRF CSV; the comparison with the two-inertia structure.

- ours: :func:`drivefreq.jobs.compare_files` — the file read, then above
  ``MAX_FIT_LINES`` lines the FRF averaged into ``FIT_BANDS`` log-spaced
  bands (:func:`drivefreq.measure.averaging.band_average`) before the fit
  and the diagnosis; its time is the reading's plus a bounded fit.
- baseline: the same comparison of every line (:func:`drivefreq.analysis.ladder`
  on the FRF as read, what the job did before), up to ``--baseline-max`` lines
  (beyond, it takes minutes to hours: the issue measured no result after
  25 minutes at 10^6 lines).

Run: ``python tests/bench/bench_compare_lines.py [--sizes 2000,5000,20000,100000,1000000]
[--baseline-max 20000]``. One line per size, then ``RESULT compare-lines …``
with the largest size's times.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

import drivefreq as df
from drivefreq.analysis import ladder
from drivefreq.jobs import Comparison, compare_files, read_frf_files
from drivefreq.jobs.comparison import FIT_BANDS, MAX_FIT_LINES


def _write(n: int, path: Path) -> None:
    f = np.linspace(1.0, 200.0, n)
    h = df.get_axis("base").model.frequency_response(f, output="motor-velocity", input="current").h
    rng = np.random.default_rng(0)
    std = 0.03 * np.abs(h)
    h = h + std * (rng.normal(size=n) + 1j * rng.normal(size=n)) / np.sqrt(2)
    df.write_frf(df.FRF(f_hz=f, h=h, std=std, input="current", output="motor-velocity"), path)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2000,5000,20000,100000,1000000")
    ap.add_argument("--baseline-max", type=int, default=20000)
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.1f}; reduce above {MAX_FIT_LINES} lines into {FIT_BANDS} bands"
    )
    last = ""
    with tempfile.TemporaryDirectory() as tmp:
        for n in map(int, args.sizes.split(",")):
            path = Path(tmp) / f"f{n}.csv"
            _write(n, path)
            t0 = time.perf_counter()
            frfs = read_frf_files([path])
            read_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            ours = compare_files([path])
            ours_s = time.perf_counter() - t0
            full_s, full_chi2 = float("nan"), float("nan")
            if n <= args.baseline_max:
                t0 = time.perf_counter()
                full = Comparison(ladder=ladder(frfs, "two-inertia"))
                full_s = time.perf_counter() - t0
                full_chi2 = full.fit.statistics.chi2_per_line
            print(
                f"  {n:>8} lines: read {read_s:7.2f} s, compare (ours, read included) {ours_s:7.2f} s "
                f"on {ours.fit.statistics.n_lines} lines, χ²/line {ours.fit.statistics.chi2_per_line:.3f}; "
                f"every line {full_s:7.2f} s, χ²/line {full_chi2:.3f}"
            )
            last = (
                f"RESULT compare-lines lines={n} read_s={read_s:.2f} ours_s={ours_s:.2f} "
                f"full_s={full_s:.2f} fitted_lines={ours.fit.statistics.n_lines}"
            )
    print(last)


if __name__ == "__main__":
    main()
