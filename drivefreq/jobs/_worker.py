"""A second process for the independent parts of the main job (private)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__: list[str] = []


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
