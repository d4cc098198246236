"""Progress bars of the jobs' long stages (private).

A job takes a *progress factory*: ``progress(label)`` gives a context
manager yielding a ``(done, total)`` callback (the CLI's bar on stderr, live
only on a terminal without ``--quiet``), or None for no bars.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

__all__: list[str] = []

#: ``progress(label)`` → context manager yielding a ``(done, total)`` callback, or None.
ProgressFactory = Callable[[str], Any]


def bar(progress: ProgressFactory | None, label: str) -> Any:
    """The factory's bar for *label*, or a context yielding None without a factory."""
    return progress(label) if progress is not None else nullcontext(None)


@contextmanager
def whole(progress: ProgressFactory | None, label: str) -> Iterator[None]:
    """A bar for a stage that reports no progress of its own: 0 of 1 when it starts, 1 of 1 when it ends."""
    with bar(progress, label) as cb:
        if cb is not None:
            cb(0, 1)
        yield
        if cb is not None:
            cb(1, 1)
