"""Benchmark: a 408-item simulated fleet through the local Dask cluster against the same items in a plain loop.

The job (issue 17): ``drivefreq fleet-sim`` makes 34 robots × (base, upper-arm,
forearm) × 2 measurements × 2 levels = 408 recordings (8 s at 500 Hz each),
10 of the 102 axes degrading. Then, in one process:

- ours: :func:`drivefreq.jobs.fleet_run` on an embedded local cluster of
  ``WORKERS`` processes (one thread each) — cluster start, every item (FRF +
  comparison, written atomically), the Parquet/CSV table and the drift; no
  HTML report;
- serial (the baseline): the same items in a plain loop in this process, as
  a competent user writes it without Dask — a loop over the manifest calling
  the per-item job the library exposes, :func:`drivefreq.jobs.fleet_item`
  (key, FRF, comparison, atomic write), at its default settings: the
  diagnosis's candidates refitted on threads over the cores
  (``workers=None``), so the loop is not single-threaded where the library
  itself is not; into another results folder;
- serial, candidates one after another (for scale, not a target): the same
  loop with ``workers=1``, what each Dask task runs — on a loaded machine
  the default's threads may gain nothing (their second core is taken), and
  this is then the faster loop;
- pool (for scale, not a target): the same items on a plain
  ``ProcessPoolExecutor`` of ``WORKERS`` spawned processes, half each, with
  ``workers=1`` like the Dask tasks — what the machine gives any run of that
  many processes at the time (on a shared machine this, not Dask, can be
  the limit).

The client's resident memory is sampled as items complete; bounded means no
growth from the first quarter of the items to the end (the client holds a
bounded window of items and reads the manifest line by line).

The 1-minute load average at the start and at the end is printed and in the
RESULT line: other work on this machine (2 shared cores) takes cores from
every measurement here; a run at load < 1 is the one to quote.

Reported: both wall times and their ratio; the overhead per item, the worker
time not spent in the items' analyses, ``(workers × ours_s − Σ item seconds) /
items`` (cluster start, scheduling, transfers, idle workers at the end), and
beside it ``(workers × ours_s − serial_s) / items``; the client's resident
memory sampled as the items complete (peak, and its growth from the first
quarter of the items to the end — bounded memory means no growth with the
number of items); the drift on this fleet against its truth.

Run: ``python tests/bench/bench_fleet.py [--robots 34] [--degraded 10] [--drift-only]`` (``--drift-only``:
no serial loop, for the drift of a larger fleet). The last line is
``RESULT fleet items= ours_s= serial_s= ratio= overhead_ms_per_item= peak_client_mb= mem_growth_mb= serial1_s=
pool_s= load_start= load_end=``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

WORKERS = 2


def _from_log(path: Path, wall0: float) -> tuple[float, list[float]]:
    """``(seconds from the run's start to the first item started, gaps end → next start on a worker in ms)``."""
    events: dict[int, list[tuple[float, str]]] = {}
    for line in path.read_text().splitlines():
        stamp, event, _key, pid = line.split()[:4]
        events.setdefault(int(pid.removeprefix("pid=")), []).append((float(stamp), event))
    first = min(t for evs in events.values() for t, _ in evs)
    gaps = []
    for evs in events.values():
        evs.sort()
        gaps += [1e3 * (t1 - t0) for (t0, e0), (t1, e1) in zip(evs, evs[1:]) if e0 == "end" and e1 == "start"]
    return first - wall0, gaps


def _half(args: tuple[str, int, str]) -> float:
    """The items of every other manifest line from *start*, with :func:`fleet_item` (a pool process's share),
    its candidates one after another (one process a core already)."""
    from drivefreq._version import __version__
    from drivefreq.fleet import ResultStore, item_key, read_manifest
    from drivefreq.jobs import fleet_item

    manifest, start, root = args
    store = ResultStore(root)
    return sum(
        fleet_item(it, item_key(it, version=__version__)[0], str(store.root), workers=1)["seconds"]
        for i, it in enumerate(read_manifest(manifest))
        if i % WORKERS == start
    )


def _pool(manifest: Path, root: Path) -> tuple[float, float]:
    """``(wall, Σ item seconds)`` of the items on a plain pool of WORKERS spawned processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    root.mkdir()
    t = time.perf_counter()
    with ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("spawn")) as pool:
        seconds = sum(pool.map(_half, [(str(manifest), i, str(root)) for i in range(WORKERS)]))
    return time.perf_counter() - t, seconds


def main() -> None:
    import psutil

    from drivefreq._version import __version__
    from drivefreq.fleet import ResultStore, item_key, read_manifest
    from drivefreq.jobs import fleet_item, fleet_run, fleet_sim

    parser = argparse.ArgumentParser()
    parser.add_argument("--robots", type=int, default=34)
    parser.add_argument("--degraded", type=int, default=10)
    parser.add_argument("--drift-only", action="store_true", help="skip the serial loop (a large fleet's drift)")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench-fleet-"))
    try:
        load0 = os.getloadavg()
        t = time.perf_counter()
        sim = fleet_sim(robots=args.robots, out=root / "sim", measurements=2, degraded=args.degraded, seed=17)
        print(f"fleet-sim: {sim.n_recordings} recordings of {len(sim.axes)} axes in {time.perf_counter() - t:.1f} s")

        proc = psutil.Process()
        samples: list[tuple[int, float]] = []

        def progress(done: int, total: int) -> None:
            samples.append((done, proc.memory_info().rss / 2**20))

        loads = {"ours": os.getloadavg()[0]}
        t, wall0 = time.perf_counter(), time.time()
        job = fleet_run(sim.manifest, out=root / "ours", workers=WORKERS, report=False, progress=progress)
        ours_s = time.perf_counter() - t
        startup_s, gaps_ms = _from_log(root / "ours" / "log" / "attempts.log", wall0)
        n = job.n_items
        assert job.n_computed == n and job.n_errors == 0, (job.n_computed, job.n_errors)

        def serial_loop(folder: str, workers: int | None) -> tuple[float, float]:
            """``(wall, Σ item seconds)`` of a plain loop of :func:`fleet_item` over the manifest."""
            if args.drift_only:
                return math.nan, math.nan
            store = ResultStore(root / folder)
            t = time.perf_counter()
            compute = 0.0
            for item in read_manifest(sim.manifest):
                key, _ = item_key(item, version=__version__)
                compute += fleet_item(item, key, str(store.root), workers=workers)["seconds"]
            return time.perf_counter() - t, compute

        loads["serial"] = os.getloadavg()[0]
        serial_s, serial_compute = serial_loop("serial", None)  # the library's defaults
        loads["serial1"] = os.getloadavg()[0]
        serial1_s, serial1_compute = serial_loop("serial1", 1)
        loads["pool"] = os.getloadavg()[0]
        pool_s, pool_compute = (math.nan, math.nan) if args.drift_only else _pool(sim.manifest, root / "pool")
        load1 = os.getloadavg()

        quarter = [mb for done, mb in samples if done <= n // 4]
        peak = max(mb for _, mb in samples)
        overhead = (WORKERS * ours_s - job.compute_seconds) / n * 1e3
        overhead_vs_serial = (WORKERS * ours_s - serial_s) / n * 1e3
        truth = {(a.robot, a.axis.name): a.degradation for a in sim.axes}
        causes = job.drift.causes()
        degraded = {k: d for k, d in truth.items() if d != "none"}
        right = sum(causes.get(k) == d for k, d in degraded.items())
        false = sum(k in causes for k, d in truth.items() if d == "none")
        print(
            f"ours:   {ours_s:.1f} s on {WORKERS} workers (Σ item seconds on the workers {job.compute_seconds:.1f} s)"
        )
        print(
            f"serial: {serial_s:.1f} s (Σ item seconds {serial_compute:.1f} s), the default settings (the "
            f"candidates on threads); with workers=1: {serial1_s:.1f} s (Σ {serial1_compute:.1f} s), "
            f"ours {serial1_s / ours_s:.2f}x faster than that"
        )
        print(
            f"plain process pool ({WORKERS} spawned processes, half the items each, no Dask): {pool_s:.1f} s "
            f"(Σ item seconds {pool_compute:.1f} s): what this machine gives any {WORKERS}-process run now"
        )
        print(
            f"overhead per item: {overhead:.1f} ms of worker time outside the items; "
            f"{overhead_vs_serial:.1f} ms against the serial loop"
        )
        print(
            f"  of which: the first item started {startup_s:.1f} s after the run began (cluster start, "
            f"workers importing drivefreq); between an item's end and the next start on a worker: median "
            f"{statistics.median(gaps_ms):.1f} ms, mean {statistics.mean(gaps_ms):.1f} ms (scheduling, the result's "
            "atomic write and fsync, the next item's files hashed by the client)"
        )
        print(
            f"client memory (RSS, sampled as items complete): peak {peak:.0f} MB; after the first quarter "
            f"{max(quarter):.0f} MB, growth to the end {peak - max(quarter):+.0f} MB"
        )
        print(
            f"drift: {right}/{len(degraded)} degraded axes flagged with their cause, {false}/"
            f"{len(truth) - len(degraded)} healthy axes flagged; wrong: "
            + (
                ", ".join(f"{k[0]} {k[1]} {d}→{causes.get(k)}" for k, d in degraded.items() if causes.get(k) != d)
                or "none"
            )
        )
        for a in job.drift.flagged:
            if truth[(a.robot, a.axis)] == "none":
                print(f"  healthy but flagged: {a.line()}")
        print(
            f"machine: {platform.python_version()}, {os.cpu_count()} cpus; 1-minute load average {load0[0]:.2f} "
            f"at the start, {load1[0]:.2f} at the end, at the start of each part: "
            + ", ".join(f"{k} {v:.2f}" for k, v in loads.items())
        )
        print(
            f"RESULT fleet items={n} ours_s={ours_s:.1f} serial_s={serial_s:.1f} ratio={serial_s / ours_s:.2f} "
            f"overhead_ms_per_item={overhead:.1f} peak_client_mb={peak:.0f} mem_growth_mb={peak - max(quarter):.0f} "
            f"serial1_s={serial1_s:.1f} pool_s={pool_s:.1f} load_start={load0[0]:.2f} load_end={load1[0]:.2f}"
        )
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
