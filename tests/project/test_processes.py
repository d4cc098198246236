"""``drivefreq bode`` as a process: no orphans, clean interrupts (issue 18, cases 15-17).

The command runs as a user runs it — the console script, in a session of
its own (its process group is its pid, and the worker and the resource
tracker it starts join that group) — on a small FRF (``--data``), so a run
takes a few seconds. The tests look at the process group through
``/proc`` (Linux): after the command ends, however it ends, no process of
its group may be left after 5 s.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/status").exists() or sys.platform == "win32", reason="reads processes from /proc (Linux)"
)

OLD = "<html>the previous report</html>"
#: How long the group may take to vanish after the command has ended.
GRACE_S = 5.0


def _command() -> list[str]:
    script = Path(sys.executable).with_name("drivefreq")
    return [str(script)] if script.exists() else [sys.executable, "-m", "drivefreq"]


def _group(pgid: int) -> list[str]:
    """``pid command`` of the live processes of process group *pgid*."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")[:120]
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) ": state, ppid, pgrp, ...
        if fields[0] != "Z" and int(fields[2]) == pgid:
            out.append(f"{entry.name} {cmd}")
    return out


def _worker_busy(pgid: int) -> bool:
    """True once the group's spawned worker has imported drivefreq and works (over 60 MB resident)."""
    for line in _group(pgid):
        pid, cmd = line.split(" ", 1)
        if "spawn_main" not in cmd:
            continue
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            continue
        rss_kb = next((int(ln.split()[1]) for ln in status.splitlines() if ln.startswith("VmRSS:")), 0)
        if rss_kb > 60_000:
            return True
    return False


def _gone(pgid: int) -> list[str]:
    """The processes of *pgid* still alive after :data:`GRACE_S` (empty: all gone)."""
    deadline = time.monotonic() + GRACE_S
    while (left := _group(pgid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _caught(pid: int, sig: int) -> bool:
    """True once process *pid* has a handler for *sig* (the command line's handlers are installed)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt:")), 16)
    return bool(mask >> (sig - 1) & 1)


def _wait_for(predicate, timeout: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


@pytest.fixture(scope="module")
def small_frf(tmp_path_factory) -> Path:
    import drivefreq as df

    f = np.linspace(1.0, 100.0, 60)
    h = df.get_axis("base").model.frequency_response(f, output="motor-velocity", input="current").h
    path = tmp_path_factory.mktemp("data") / "small.csv"
    df.write_frf(
        df.FRF(f_hz=f, h=h * (1 + 0.01j), std=0.03 * np.abs(h), input="current", output="motor-velocity"), path
    )
    return path


class _Bode:
    """``drivefreq bode`` on *data* in *cwd* (over an old report), its output in files.

    Files, not pipes: a child the command leaves behind would hold a pipe
    open, and reading it would wait for that child. On leaving, whatever
    is left of the process group is killed (what a failing test left).
    """

    def __init__(self, cwd: Path, data: Path, axis: str = "base") -> None:
        (cwd / "r.html").write_text(OLD)
        self.cwd = cwd
        # closed in __exit__ (the process writes to them while the test runs)
        self._out, self._err = open(cwd / "out.txt", "w+"), open(cwd / "err.txt", "w+")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [*_command(), "bode", "--axis", axis, "--data", str(data), "--out", "r.html", "--processes", "2"],
            cwd=cwd,
            stdout=self._out,
            stderr=self._err,
            text=True,
            start_new_session=True,
        )
        self.pid = self.proc.pid

    def __enter__(self) -> _Bode:
        return self

    def wait(self) -> tuple[int, str]:
        """``(exit code, stderr)`` once the command has ended."""
        code = self.proc.wait(timeout=120)
        self._err.seek(0)
        return code, self._err.read()

    def left_files(self) -> list[str]:
        return sorted(p.name for p in self.cwd.iterdir() if p.name not in ("r.html", "out.txt", "err.txt"))

    def __exit__(self, *exc: object) -> None:
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.wait()
        self._out.close()
        self._err.close()


def test_sigkill_of_bode_leaves_no_child_behind(tmp_path, small_frf):
    with _Bode(tmp_path, small_frf) as bode:
        # the parent, the resource tracker and the worker, which computes the describing functions now
        assert _wait_for(lambda: _worker_busy(bode.pid)), _group(bode.pid)
        os.kill(bode.pid, signal.SIGKILL)  # no clean-up runs in the parent
        bode.wait()
        assert _gone(bode.pid) == []


def test_sigterm_of_bode_is_exit_143_with_one_line_and_nothing_left(tmp_path, small_frf):
    with _Bode(tmp_path, small_frf) as bode:
        assert _wait_for(lambda: _worker_busy(bode.pid)), _group(bode.pid)
        os.kill(bode.pid, signal.SIGTERM)
        assert bode.wait() == (143, "drivefreq: terminated\n")
        assert _gone(bode.pid) == [] and bode.left_files() == [] and (tmp_path / "r.html").read_text() == OLD


def _one_interrupt(cwd: Path, data: Path, delay: float) -> tuple[float, int, str, str, list[str], list[str]]:
    with _Bode(cwd, data, axis="wrist-twist") as bode:  # no describing functions: a run of a few seconds
        assert _wait_for(lambda: _caught(bode.pid, signal.SIGTERM) or bode.proc.poll() is not None)
        time.sleep(delay)
        os.killpg(bode.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole group
        code, err = bode.wait()
        return delay, code, err, (cwd / "r.html").read_text(), bode.left_files(), _gone(bode.pid)


def _timed_run(cwd: Path, data: Path) -> float:
    """Seconds from the handlers' installation to the end of an uninterrupted run (which must succeed)."""
    cwd.mkdir()
    with _Bode(cwd, data, axis="wrist-twist") as bode:
        assert _wait_for(lambda: _caught(bode.pid, signal.SIGTERM) or bode.proc.poll() is not None)
        t0 = time.monotonic()
        code, err = bode.wait()
        assert code == 0, err[-2000:]
        return time.monotonic() - t0


def test_ctrl_c_at_random_moments_is_exit_130_no_traceback_no_temp_file_old_report_intact(tmp_path, small_frf):
    # moments from the handlers' installation (a few ms after the start) over the job's whole run, as long
    # as it takes on this machine (a run two at a time, timed first): the imports, the second process
    # starting, reading, the fit, the figures, the write; two trials at a time
    with ThreadPoolExecutor(max_workers=2) as pool:
        timed = list(pool.map(lambda d: _timed_run(d, small_frf), [tmp_path / "timed0", tmp_path / "timed1"]))
    span = 0.85 * min(timed)
    rng = random.Random(18)
    delays = [rng.uniform(0.0, span) for _ in range(20)]
    dirs = [tmp_path / f"t{i}" for i in range(len(delays))]
    for d in dirs:
        d.mkdir()
    with ThreadPoolExecutor(max_workers=2) as pool:
        trials = list(pool.map(lambda a: _one_interrupt(a[0], small_frf, a[1]), zip(dirs, delays)))
    finished = 0
    for delay, code, err, report, files, left in trials:
        assert files == [] and left == [], (delay, files, left)
        if code == 0 and report != OLD:  # the run ended before the signal: a whole new report
            assert report.rstrip().endswith("</html>"), delay
            finished += 1
            continue
        assert (code, err) == (130, "drivefreq: interrupted\n"), (delay, code, err[-2000:])
        assert report == OLD, delay
    assert finished <= 5, f"{finished} of {len(trials)} runs ended before the signal; interrupt earlier"


def test_a_job_that_ends_by_an_exception_ends_its_second_process_at_once():
    import multiprocessing

    from drivefreq.jobs._worker import _Worker

    with pytest.raises(RuntimeError, match="the job failed"), _Worker(True) as worker:
        assert worker.parallel
        worker.submit(time.sleep, 600)  # a task that would keep it busy for 10 minutes
        assert _wait_for(lambda: len(multiprocessing.active_children()) == 1)
        raise RuntimeError("the job failed")
    assert multiprocessing.active_children() == []


def test_closing_waits_for_every_job_then_ends_the_second_process():
    import multiprocessing

    from drivefreq.jobs._worker import _Worker

    with _Worker(True) as worker:
        where = worker.submit(os.getpid)
        worker.submit(time.sleep, 0.5)  # still running when the block is left
        assert _wait_for(lambda: len(multiprocessing.active_children()) == 1)
        (process,) = multiprocessing.active_children()
        t0 = time.perf_counter()
    waited = time.perf_counter() - t0
    assert where.result() == process.pid != os.getpid()
    # close() waited for the sleeping job (a lower bound: the job was submitted before t0) ...
    assert waited >= 0.4
    # ... and then ended the process rather than waiting for its interpreter's clean-up
    assert process.exitcode == -signal.SIGTERM
    assert multiprocessing.active_children() == []


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs SIGALRM")
def test_an_interrupt_while_closing_still_ends_the_second_process():
    import multiprocessing

    from drivefreq.jobs._worker import _Worker

    def interrupt(signum, frame):
        raise RuntimeError("interrupted while closing")

    worker = _Worker(True)
    worker.submit(time.sleep, 600)  # close() would wait 10 minutes for it
    assert _wait_for(lambda: len(multiprocessing.active_children()) == 1)
    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.5)
        with pytest.raises(RuntimeError, match="interrupted while closing"):
            worker.close()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
    assert multiprocessing.active_children() == []


def test_processes_1_runs_the_job_in_one_process(tmp_path, small_frf):
    proc = subprocess.run(
        [
            *_command(),
            "bode",
            "--axis",
            "wrist-twist",
            "--data",
            str(small_frf),
            "--out",
            str(tmp_path / "r.html"),
            "--processes",
            "1",
            "--verbose",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    # stage times of parts run in the second process are marked "(parallel)"; with one process there are none
    assert "(parallel)" not in proc.stderr and "total" in proc.stderr
    bad = subprocess.run(
        [*_command(), "bode", "--axis", "wrist-twist", "--processes", "3"], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "--processes" in bad.stderr and "Traceback" not in bad.stderr
