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


class _Worker:
    """A second (spawned) process for independent parts of the job; inline when it cannot start.

    Jobs run in submission order, one at a time. The results are the same as
    inline (every random number comes from seeds passed along).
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
        if self._pool is None:
            return _Done(fn(*args))
        return self._pool.submit(fn, *args)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
