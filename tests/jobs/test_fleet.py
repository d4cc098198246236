"""jobs.fleet on a real local Dask cluster (loopback only): a 40-item simulated fleet, a worker killed mid-run,
a rerun that recomputes nothing, corrupt and missing files as error rows.

The cluster (2 worker processes, one thread each) and the simulated fleet are
made once for the module; the cluster is closed at its end and no process of it
may outlive the tests.
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import psutil
import pytest

from drivefreq.errors import ParameterError
from drivefreq.fleet import read_manifest
from drivefreq.jobs import analyse_item, fleet_run, fleet_sim
from drivefreq.jobs.fleet import EMBEDDED_CLUSTER_CONFIG

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    import dask
    from distributed import LocalCluster

    before = {p.pid for p in psutil.Process().children(recursive=True)}
    # the embedded cluster's settings (one item per worker at a time, 3 allowed failures)
    with (
        dask.config.set(EMBEDDED_CLUSTER_CONFIG),
        LocalCluster(
            host="127.0.0.1",
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
            # its HTTP server on a free port: 8787 may be another cluster's (a warning, an error here)
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        ) as c,
    ):
        yield c
    # every worker process the cluster started is gone (no orphaned workers); multiprocessing's resource
    # tracker, started with the first spawned process, is this process's and ends with it
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        left = [
            p
            for p in psutil.Process().children(recursive=True)
            if p.pid not in before and _alive(p) and "multiprocessing.resource_tracker" not in " ".join(p.cmdline())
        ]
        if not left:
            break
        time.sleep(0.2)
    assert not left, f"processes left behind by the cluster: {[(p.pid, p.cmdline()) for p in left]}"


def _alive(p: psutil.Process) -> bool:
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """5 robots × (base, upper-arm) × 2 measurements × 2 levels = 40 recordings, 3 axes degraded."""
    root = tmp_path_factory.mktemp("fleet")
    return fleet_sim(robots=5, out=root / "sim", axes=("base", "upper-arm"), measurements=2, degraded=3, seed=3)


def _log(out: Path) -> list[tuple[str, str, int]]:
    """``(event, key, pid)`` of every line of the attempts log."""
    rows = []
    for line in (out / "log" / "attempts.log").read_text().splitlines():
        parts = line.split()
        rows.append((parts[1], parts[2], int(parts[3].removeprefix("pid="))))
    return rows


def _kill_a_worker_mid_item(out: Path, killed: list, stop: threading.Event) -> None:
    """Once a few items are done, SIGKILL a worker process while it is analysing an item."""
    while not stop.is_set():
        try:
            events = _log(out)
        except (FileNotFoundError, IndexError, ValueError):
            events = []
        ends = sum(e == "end" for e, _, _ in events)
        open_items = {}
        for event, key, pid in events:
            if event == "start":
                open_items[pid] = key
            elif open_items.get(pid) == key:
                del open_items[pid]
        if ends >= 4 and open_items:
            pid, key = next(iter(open_items.items()))
            os.kill(pid, signal.SIGKILL)
            killed.append((pid, key))
            return
        time.sleep(0.02)


def test_a_fleet_survives_a_killed_worker_ends_every_item_once_and_a_rerun_recomputes_nothing(cluster, fleet, tmp_path):
    out = tmp_path / "results"
    killed: list = []
    stop = threading.Event()
    killer = threading.Thread(target=_kill_a_worker_mid_item, args=(out, killed, stop), daemon=True)
    killer.start()
    try:
        job = fleet_run(fleet.manifest, out=out, scheduler=cluster.scheduler_address)
    finally:
        stop.set()
        killer.join()
    assert killed, "no worker was killed: the run ended before one was caught mid-item"
    ((pid, key),) = killed
    items = list(read_manifest(fleet.manifest))
    assert len(items) == 40 and job.n_items == 40 and job.n_computed == 40 and job.n_skipped == 0
    # the table: one row per manifest line, every one analysed, none twice
    with open(job.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(int(r["line"]) for r in rows) == [it.line for it in items]
    assert {r["status"] for r in rows} == {"ok"}, [r["error"] for r in rows if r["status"] != "ok"]
    keys = [r["key"] for r in rows]
    assert len(set(keys)) == 40
    assert sorted(p.stem for p in (out / "items").glob("*/*.json")) == sorted(keys)
    # the log: every item ended exactly once; only the killed worker's item was started twice
    events = _log(out)
    ends = Counter(k for e, k, _ in events if e == "end")
    starts = Counter(k for e, k, _ in events if e == "start")
    assert set(ends) == set(keys) and set(ends.values()) == {1}
    assert {k for k, n in starts.items() if n > 1} == {key}
    assert ("start", key, pid) in events and ("end", key, pid) not in events
    # the drift of the simulated fleet: the degraded axes flagged with their causes, no healthy axis flagged
    truth = {(a.robot, a.axis.name): a.degradation for a in fleet.axes}
    assert job.drift.causes() == {k: d for k, d in truth.items() if d != "none"}
    assert job.report is not None and job.report.read_text().count("⚑") >= 3

    # a rerun finds every result stored: nothing is analysed (no cluster needed), the table is the same
    before = (out / "log" / "attempts.log").read_text()
    again = fleet_run(fleet.manifest, out=out, scheduler=cluster.scheduler_address)
    assert (again.n_computed, again.n_skipped, again.workers) == (0, 40, 0)
    assert (out / "log" / "attempts.log").read_text() == before
    with open(again.csv, newline="") as fh:
        assert list(csv.DictReader(fh)) == rows


def _manifest(path: Path, lines: list[list[str]]) -> Path:
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["robot", "axis", "date", "file", "kind", "input", "output", "nperseg"])
        writer.writerows(lines)
    return path


def test_corrupt_and_missing_files_and_bad_lines_are_error_rows_and_never_stop_the_batch(cluster, fleet, tmp_path):
    good = list(read_manifest(fleet.manifest))[:2]
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(np.random.default_rng(0).bytes(3000))  # not a zip archive
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good[0].files[0].read_bytes()[:5000])  # half a recording
    text = tmp_path / "not-a-recording.csv"
    text.write_text("hello,world\n1,2\n")

    def rec(it):
        return [it.robot, it.axis, it.date, str(it.files[0]), "recording", "i_cmd", "tach", "512"]

    lines = [
        rec(good[0]),
        rec(good[1]),
        ["R9", "base", "2025-02-01", str(corrupt), "recording", "i_cmd", "tach", "512"],
        ["R9", "base", "2025-02-02", str(truncated), "recording", "i_cmd", "tach", "512"],
        ["R9", "base", "2025-02-03", str(tmp_path / "missing.npz"), "recording", "i_cmd", "tach", "512"],
        ["R9", "base", "2025-02-04", str(text), "recording", "i_cmd", "tach", "512"],
        ["R9", "base", "2025-13-05", str(good[0].files[0]), "recording", "i_cmd", "tach", "512"],
        ["R9", "no-such-axis", "2025-02-06", str(good[0].files[0]), "recording", "i_cmd", "tach", "512"],
        ["R9", "base", "2025-02-07", str(good[0].files[0]), "recording", "i_cmd", "no-channel", "512"],
    ]
    manifest = _manifest(tmp_path / "manifest.csv", lines)
    job = fleet_run(manifest, out=tmp_path / "out", scheduler=cluster.scheduler_address, report=False)
    with open(job.csv, newline="") as fh:
        rows = {int(r["line"]): r for r in csv.DictReader(fh)}
    assert job.n_items == 9 and job.n_errors == 7 and job.report is None
    assert [rows[i]["status"] for i in (2, 3)] == ["ok", "ok"]
    expected = {
        4: "corrupt.npz",
        5: "truncated.npz",
        6: r"missing.npz: no such input file",
        7: "not-a-recording.csv",
        8: r"line 8: date='2025-13-05' is not an ISO 8601 date",
        9: r"axis='no-such-axis' is not known",
        10: r"no-channel",
    }
    for line, text in expected.items():
        assert rows[line]["status"] == "error" and text in rows[line]["error"], (line, rows[line]["error"])
        assert "\n" not in rows[line]["error"] and "Traceback" not in rows[line]["error"]
        assert "internal error" not in rows[line]["error"]

    # with redo_errors the error items are analysed again (they fail again, the good ones are not redone)
    log = tmp_path / "out" / "log" / "attempts.log"
    started = log.read_text().count(" start ")
    redo = fleet_run(
        manifest, out=tmp_path / "out", scheduler=cluster.scheduler_address, redo_errors=True, report=False
    )
    assert redo.n_skipped == 2 and redo.n_errors == 7
    assert log.read_text().count(" start ") - started == 5  # the 5 file errors; the 2 bad lines need no worker


def test_an_frf_file_item_and_a_line_repeated_are_one_analysis_each(cluster, fleet, tmp_path):
    item = list(read_manifest(fleet.manifest))[0]
    from drivefreq.fleet import ResultStore, item_key

    store = ResultStore(tmp_path / "direct")
    result = analyse_item(item, key=item_key(item, version="test")[0], store=store)
    copy = shutil.copy(next((tmp_path / "direct" / "frf").glob("*/*.csv")), tmp_path / "item.frf.csv")
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"robot,axis,date,file,kind\nR1,base,2025-01-01,{copy},frf\nR2,base,2025-01-01,{copy},frf\n")
    job = fleet_run(manifest, out=tmp_path / "out", scheduler=cluster.scheduler_address, report=False)
    with open(job.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["robot"] for r in rows] == ["R1", "R2"] and rows[0]["key"] == rows[1]["key"]
    assert job.n_computed == 1 and (tmp_path / "out" / "log" / "attempts.log").read_text().count(" end ") == 1
    # the FRF file gives the fit of the recording it was estimated from (written at full precision)
    assert float(rows[0]["stiffness"]) == pytest.approx(result["results"]["stiffness"], rel=1e-9)


def test_an_unreachable_scheduler_is_a_parameter_error(fleet, tmp_path, monkeypatch):
    import drivefreq.jobs.fleet as job

    monkeypatch.setattr(job, "_CONNECT_TIMEOUT", "1s")
    with pytest.raises(ParameterError, match=r"^scheduler='tcp://127.0.0.1:9': cannot connect to a Dask scheduler"):
        fleet_run(fleet.manifest, out=tmp_path / "out", scheduler="tcp://127.0.0.1:9")


@pytest.mark.parametrize(
    "options,message",
    [
        ({"workers": 0}, r"^workers=0 must be an integer >= 1"),
        ({"window": 0}, r"^window=0 must be an integer >= 1"),
        ({"margin": -1.0}, r"^margin=-1.0 must be"),
    ],
)
def test_bad_options_are_parameter_errors_before_any_work(fleet, tmp_path, options, message):
    with pytest.raises(ParameterError, match=message):
        fleet_run(fleet.manifest, out=tmp_path / "out", **options)
    assert not (tmp_path / "out").exists()


def test_out_must_be_a_folder(fleet, tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match=r"^out='.*file' is a file; give a folder"):
        fleet_run(fleet.manifest, out=tmp_path / "file")


def test_without_dask_the_fleet_says_what_installs_it(fleet, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    with pytest.raises(
        ParameterError,
        match=r"needs Dask distributed and pyarrow \(distributed is not installed\); "
        r"install them with: pip install 'drivefreq\[fleet\]'$",
    ):
        fleet_run(fleet.manifest, out=tmp_path / "out")


def test_import_drivefreq_loads_neither_dask_nor_pyarrow():
    code = (
        "import sys, drivefreq, drivefreq.jobs, drivefreq.fleet\n"
        "print([m for m in ('dask', 'distributed', 'pyarrow') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


#: A worker preload (Dask's ``distributed.worker.preload``, run in every worker process the nanny starts,
#: restarts too): an item of robot POISON kills its worker process (SIGKILL, as the kernel's OOM killer
#: does) every time it is analysed; every comparison records the diagnosis's ``workers`` it was given.
_POISON_PRELOAD = """
import os, signal
import drivefreq.jobs.fleet as fleet

_analyse, _compare = fleet.analyse_item, fleet.compare_model

def analyse_item(item, **kw):
    if item.robot == "POISON":
        os.kill(os.getpid(), signal.SIGKILL)
    return _analyse(item, **kw)

def compare_model(frfs, model, **kw):
    with open({seen!r}, "a") as fh:
        fh.write(f"{{kw.get('workers')!r}}\\n")
    return _compare(frfs, model, **kw)

def dask_setup(worker):
    fleet.analyse_item, fleet.compare_model = analyse_item, compare_model
"""


def test_an_item_that_kills_every_worker_it_runs_on_is_an_error_row_after_the_allowed_failures(fleet, tmp_path):
    import dask

    good = list(read_manifest(fleet.manifest))[:3]

    def rec(robot, it):
        return [robot, it.axis, it.date, str(it.files[0]), "recording", "i_cmd", "tach", "512", "100"]

    manifest = tmp_path / "manifest.csv"
    with open(manifest, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["robot", "axis", "date", "file", "kind", "input", "output", "nperseg", "f_max_hz"])
        writer.writerows([rec(good[0].robot, good[0]), rec("POISON", good[1]), rec(good[2].robot, good[2])])
    seen = tmp_path / "seen.txt"
    preload = tmp_path / "poison_preload.py"
    preload.write_text(_POISON_PRELOAD.format(seen=str(seen)))
    allowed = EMBEDDED_CLUSTER_CONFIG["distributed.scheduler.allowed-failures"]
    out = tmp_path / "out"
    # the embedded cluster (no scheduler given), whatever this process's Dask configuration says otherwise
    with dask.config.set({"distributed.worker.preload": [str(preload)], "distributed.scheduler.allowed-failures": 0}):
        job = fleet_run(manifest, out=out, workers=2, report=False)
    with open(job.csv, newline="") as fh:
        rows = {int(r["line"]): r for r in csv.DictReader(fh)}
    assert job.n_items == 3 and job.n_computed == 3 and job.n_errors == 1
    assert rows[2]["status"] == rows[4]["status"] == "ok"
    assert rows[3]["status"] == "error"
    assert rows[3]["error"] == (
        f"the worker analysing this item died on each of its {allowed + 1} attempts (the "
        f"cluster's distributed.scheduler.allowed-failures is {allowed}): the analysis "
        "kills its process (out of memory, a crash in a library); the workers' logs say "
        "more"
    )
    # the poison item was started 1 + allowed-failures times, on as many worker processes, and never ended;
    # the good items ended once each and were started once (a worker's death took only the poison item)
    events = _log(out)
    poison = rows[3]["key"]
    assert len({pid for e, k, pid in events if e == "start" and k == poison}) == allowed + 1
    assert not any(e == "end" and k == poison for e, k, _ in events)
    for line in (2, 4):
        assert [e for e, k, _ in events if k == rows[line]["key"]] == ["start", "end"]
    # the fleet's workers refit the diagnosis's candidates one after another (one item per core already)
    assert seen.read_text().split() == ["1", "1"]
