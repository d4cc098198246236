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
from collections.abc import Callable
from contextlib import contextmanager
from typing import Any, Iterator

from .._interrupts import held

__all__: list[str] = []

#: How often the worker checks that its parent is alive, s.
_WATCH_S = 0.2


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
        os._exit(1)                      # orphaned: nobody waits for the result

    threading.Thread(target=watch, name="drivefreq-parent-watch", daemon=True).start()


class _Worker:
    """A second (spawned) process for independent parts of the job; inline when it cannot start.

    Jobs run in submission order, one at a time. The results are the same as
    inline (every random number comes from seeds passed along). Use as a
    context manager: leaving it normally waits for the process to finish,
    leaving it by an exception terminates the process.
    """

    def __init__(self, enabled: bool) -> None:
        self._pool = None
        if enabled:
            try:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                with _starting():
                    self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                                     initializer=_watch_parent, initargs=(os.getpid(),))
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
        if self._pool is None:
            return _Done(fn(*args))
        with _starting():                # the process is started here
            return self._pool.submit(fn, *args)

    def close(self) -> None:
        """Wait for the submitted jobs and end the process."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """End the process now, without waiting for its current job."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        terminate = getattr(pool, "terminate_workers", None)       # Python >= 3.14
        if terminate is not None:
            terminate()
        else:                                                      # what terminate_workers does
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                if process.pid is not None:                        # started (an interrupt may come first)
                    process.terminate()
        try:
            pool.shutdown(wait=True, cancel_futures=True)
        except RuntimeError:   # interrupted before its manager thread started: nothing to wait for
            pass
