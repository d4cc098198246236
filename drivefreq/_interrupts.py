"""Sections that a signal must not cut in two (private; docs/limits.md, "Signals").

The command line turns SIGINT, SIGTERM and SIGHUP into an exception
(:mod:`drivefreq.__main__`), raised wherever the main thread is. A few
steps must not be cut in two by it — starting the second process of
``drivefreq bode``, whose bootstrap reads what the parent sends right after
starting it, and which prints a traceback when the parent stops half-way —
so they run in :func:`held`: the handler holds the signal until the
section ends and raises it then. Outside the command line (no handler of
ours) :func:`held` changes nothing.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__: list[str] = []

_depth = 0


@contextmanager
def held() -> Iterator[None]:
    """Run the block with interrupts held (module docstring)."""
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1


def holding() -> bool:
    """True inside :func:`held`."""
    return _depth > 0
