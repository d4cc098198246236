"""The package's worker threads for the long-record numerics (private).

numpy's FFTs, ufuncs and ``einsum``, scipy's ``lfilter`` and numpy's random
fills release the GIL, so two threads use both cores of the target machine.
The threads are created once, on first use, and then kept (idle threads cost
nothing): creating them per call costs thread start-up and fresh stack
mappings, and on the 2-core VM every change of the memory map while
another thread runs costs an inter-processor interrupt.
The caller's own thread works too, and does every task the worker has not
claimed; a worker that has not started by then is cancelled rather than
waited for, so shares inside shares (a task that shares its own work) and
callers in several threads cannot deadlock on a busy pool.
"""

from __future__ import annotations

import os
import threading
from typing import Any

__all__: list[str] = []

#: Worker threads (the target machine has 2 cores).
WORKERS = 2

_lock = threading.Lock()
_pool: Any = None
_pid: int | None = None


def pool() -> Any:
    """The shared :class:`concurrent.futures.ThreadPoolExecutor` (created on first use).

    A process forked from one that had the pool gets a new one: the parent's
    worker threads do not exist in the child, and tasks sent to the copied
    pool would never run.
    """
    global _pool, _pid
    with _lock:
        if _pool is None or _pid != os.getpid():
            from concurrent.futures import ThreadPoolExecutor  # here: a 10 ms import

            _pool = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="drivefreq")
            _pid = os.getpid()
        return _pool


class Shared:
    """Tasks ``fn(0) … fn(n-1)`` shared by the calling thread and one pool worker.

    Each task is claimed by whichever thread is free (so neither waits
    while the other still has work), and ``finish`` returns the results in
    task order: the outcome does not depend on scheduling as long as each
    task depends only on its index. ``start`` lets the worker begin while
    the caller does something else; ``finish`` makes the caller help, then
    waits. If a task fails, the tasks not yet claimed are dropped, the
    worker is waited for, and the error is raised.
    """

    def __init__(self, n: int, fn: Any) -> None:
        self._n = n
        self._fn = fn
        self._next = 0
        self._lock = threading.Lock()
        self._results: list[Any] = [None] * n
        self._helper: Any = None

    def start(self) -> Shared:
        if self._n > 1:
            self._helper = pool().submit(self._work)
        return self

    def cancel(self) -> None:
        """Drop the tasks not yet claimed."""
        with self._lock:
            self._next = self._n

    def abandon(self) -> None:
        """Drop the tasks not yet claimed and wait for the worker (its errors ignored)."""
        self.cancel()
        self._wait(quiet=True)

    def finish(self) -> list[Any]:
        try:
            self._work()
        except BaseException:
            self.abandon()
            raise
        self._wait(quiet=False)
        return self._results

    def _wait(self, *, quiet: bool) -> None:
        if self._helper is None or self._helper.cancel():
            return                  # the worker never started (busy, or slow to wake): nothing to wait for
        try:
            self._helper.result()
        except Exception:
            if not quiet:
                raise

    def _work(self) -> None:
        while True:
            with self._lock:
                i = self._next
                self._next += 1
            if i >= self._n:
                return
            try:
                self._results[i] = self._fn(i)
            except BaseException:
                self.cancel()
                raise


def share(n: int, fn: Any) -> list[Any]:
    """``[fn(0), …, fn(n-1)]``, computed by this thread and a worker (:class:`Shared`)."""
    return Shared(n, fn).start().finish()


def share_ranges(size: int, fn: Any, *, min_part: int) -> list[Any]:
    """``fn(start, stop)`` over up to four consecutive parts of ``range(size)``, by :func:`share`.

    Parts hold at least *min_part* items (a shorter range is one part, done
    by this thread); for elementwise work the result does not depend on
    which thread does which part.
    """
    parts = max(1, min(4, size // min_part))
    return share(parts, lambda j: fn(j * size // parts, (j + 1) * size // parts))
