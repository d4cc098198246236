"""A second process for the independent parts of the main job (private).

The process dies with the job: it is started with SIGINT blocked (Ctrl-C
reaches the whole process group; the job, not the worker, answers it), it
ends itself within :data:`_WATCH_S` seconds once its parent is gone (even
after a SIGKILL of the parent, which runs no clean-up), and a job that
ends by an exception (an error, an interrupt) terminates it instead of
waiting for its current task. The resource tracker that multiprocessing
starts beside it exits when both are gone.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from .._interrupts import held

__all__: list[str] = []

#: How often the worker checks that its parent is alive, s.
_WATCH_S = 0.2

#: Cores that must be free *now* for a second process to pay: one for this process and most of one for the
#: other (chosen). Measured on the shared 2-core machine (tests/bench/bench_bode.py): on idle cores a second
#: process takes the main job from 7.2 s to 5.7 s (2026-12-17, other work 0.02 cores); with other work on the
#: machine (load 2.4-3.5) it made the job 1.4-2.2x slower, since it takes the core the first process would
#: otherwise have.
FREE_CORES_NEEDED = 1.5

#: Where Linux says how many tasks are runnable at this instant: the 4th field of ``/proc/loadavg``,
#: ``runnable/total`` (the reading thread is one of the runnable).
_LOADAVG = "/proc/loadavg"

#: Reads of :data:`_LOADAVG` (the median is taken, so that a task woken for an instant is not counted) and the
#: pause between them, s: about 10 ms in all.
_SAMPLES, _GAP_S = 3, 0.005


def _read_loadavg() -> str:
    with open(_LOADAVG, encoding="ascii") as f:
        return f.read()


def busy_now() -> int | None:
    """Tasks of other processes runnable at this instant (Linux), None where the platform does not say.

    The median of :data:`_SAMPLES` reads of the runnable count in
    :data:`_LOADAVG`, less this reading thread. Unlike the 1-minute load
    average, it does not count work that has ended: on the 2-core machine
    the average stays at 0.8-1.6 for a minute after a main job (a user's
    previous command, a benchmark's previous run) while both cores are idle.
    A task that computes is runnable all the time, so each other
    computation counts (each thread of it).
    """
    counts = []
    for i in range(_SAMPLES):
        if i:
            time.sleep(_GAP_S)
        try:
            counts.append(int(_read_loadavg().split()[3].split("/")[0]))
        except (OSError, IndexError, ValueError):  # no such file (not Linux), or not its format
            return None
    return max(sorted(counts)[len(counts) // 2] - 1, 0)


def cores_free() -> tuple[float, int, str]:
    """``(cores free, cores, how it was read)``: the cores this process may run on (its affinity mask, where the
    platform has one) less those busy now (:func:`busy_now`), or, where the platform cannot say, less the
    1-minute load average (0 where there is none either)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    busy = busy_now()
    if busy is not None:
        return float(cores - busy), cores, "now"
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    return cores - load, cores, "of the 1-minute load average"


def second_process_pays() -> tuple[bool, str]:
    """Whether a second process would have a core of its own (:data:`FREE_CORES_NEEDED` of
    :func:`cores_free`), and why in words."""
    free, cores, how = cores_free()
    pays = free >= FREE_CORES_NEEDED
    return pays, f"{'a second process' if pays else 'one process'}: {max(free, 0.0):.1f} of {cores} cores free {how}"


class _Done:
    """A finished "future" (the inline fallback of :class:`_Worker`)."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def result(self) -> Any:
        return self._value


@contextmanager
def _starting() -> Iterator[None]:
    """Where the process is started: SIGINT blocked in this thread, so that the process inherits the mask
    (Ctrl-C reaches the whole group; the job answers it), and the command line's interrupts held
    (:func:`drivefreq._interrupts.held`: the bootstrap must not be cut in two)."""
    with held():
        if not hasattr(signal, "pthread_sigmask"):
            yield
            return
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _watch_parent(parent: int) -> None:
    """The worker's initializer: ignore SIGINT, and exit as soon as the parent process *parent* is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_WATCH_S)
        os._exit(1)  # orphaned: nobody waits for the result

    threading.Thread(target=watch, name="drivefreq-parent-watch", daemon=True).start()


class _Remote:
    """A job in the second process; when that process cannot deliver it (it could not start, or died), the
    job runs here instead, on :meth:`result`."""

    def __init__(self, future: Any, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        self._future, self._fn, self._args = future, fn, args

    def result(self) -> Any:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self._future.result()
        except BrokenProcessPool:  # e.g. a script without a main guard: the spawned process fails to import it
            return self._fn(*self._args)


class _Worker:
    """A second (spawned) process for independent parts of the job; inline when it cannot start.

    Jobs run in submission order, one at a time. The results are the same as
    inline (every random number comes from seeds passed along), and a job the
    process cannot deliver is run inline when its result is asked for. Use as
    a context manager: leaving it normally waits for the process to finish,
    leaving it by an exception terminates the process.
    """

    def __init__(self, enabled: bool) -> None:
        self._pool = None
        self._futures: list[Any] = []
        if enabled:
            try:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                with _starting():
                    self._pool = ProcessPoolExecutor(
                        max_workers=1,
                        mp_context=multiprocessing.get_context("spawn"),
                        initializer=_watch_parent,
                        initargs=(os.getpid(),),
                    )
            except (OSError, ImportError, RuntimeError, ValueError):  # no processes here: run inline
                self._pool = None

    def __enter__(self) -> _Worker:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` in the second process (a future-like with ``result()``), or here, now, without one."""
        if self._pool is None:
            return _Done(fn(*args))
        from concurrent.futures.process import BrokenProcessPool

        try:
            with _starting():  # the process is started here
                future = self._pool.submit(fn, *args)
        except BrokenProcessPool:  # broken by an earlier job: no more jobs there
            return _Done(fn(*args))
        self._futures.append(future)
        return _Remote(future, fn, args)

    def close(self) -> None:
        """Wait for the submitted jobs, then end the process.

        Once every result is here the process has nothing left to do or to
        write, so it is ended rather than waited for while its interpreter
        cleans up (0.3 s with matplotlib loaded, measured on the 2-core
        machine: on the main job's path, since the job returns after it).
        """
        if self._pool is not None:
            from concurrent.futures import wait

            try:
                wait(self._futures)
            finally:  # interrupted while waiting: the process ends all the same
                self.abort()

    def abort(self) -> None:
        """End the process now, without waiting for its current job."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
        if terminate is not None:
            terminate()
        else:  # what terminate_workers does
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                if process.pid is not None:  # started (an interrupt may come first)
                    process.terminate()
        try:
            pool.shutdown(wait=True, cancel_futures=True)
        except RuntimeError:  # interrupted before its manager thread started: nothing to wait for
            pass
