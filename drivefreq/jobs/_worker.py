"""A second process for the independent parts of the main job (private)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__: list[str] = []

#: Cores that must be free (of the 1-minute load average) for a second process to pay: one for this process
#: and most of one for the other (chosen). Measured on the shared 2-core machine with other work on it (load
#: 2.4-3.5): a second process made the main job 1.4-2.2x slower, since it takes the core the first process and
#: the diagnosis's threads would otherwise have (tests/bench/bench_bode.py).
FREE_CORES_NEEDED = 1.5


def cores_free() -> tuple[float, int]:
    """``(cores free, cores)``: the cores this process may run on (its affinity mask, where the platform has
    one) less the 1-minute load average (0 where the platform has none)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    return cores - load, cores


def second_process_pays() -> tuple[bool, str]:
    """Whether a second process would have a core of its own (:data:`FREE_CORES_NEEDED`), and why in words."""
    free, cores = cores_free()
    pays = free >= FREE_CORES_NEEDED
    return pays, f"{'a second process' if pays else 'one process'}: {max(free, 0.0):.1f} of {cores} cores free"


class _Done:
    """A finished "future" (the inline fallback of :class:`_Worker`)."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def result(self) -> Any:
        return self._value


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
    process cannot deliver is run inline when its result is asked for.
    """

    def __init__(self, enabled: bool) -> None:
        self._pool = None
        if enabled:
            try:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
            except (OSError, ImportError, RuntimeError, ValueError):  # no processes here: run inline
                self._pool = None

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` in the second process (a future-like with ``result()``), or here, now, without one."""
        if self._pool is None:
            return _Done(fn(*args))
        from concurrent.futures.process import BrokenProcessPool

        try:
            return _Remote(self._pool.submit(fn, *args), fn, args)
        except BrokenProcessPool:  # broken by an earlier job: no more jobs there
            return _Done(fn(*args))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
