"""The package's worker threads for the long-record numerics (private).

numpy's FFTs, ufuncs and ``einsum``, scipy's ``lfilter`` and numpy's random
fills release the GIL, so two threads use both cores of the target machine.
The threads are created once, on first use, and then kept (idle threads cost
nothing): creating them per call costs thread start-up and fresh stack
mappings, and on the 2-core VM every change of the memory map while
another thread runs costs an inter-processor interrupt.
Tasks never wait for other tasks, so callers sharing the pool cannot
deadlock; the caller's own thread works too (see the callers).
"""

from __future__ import annotations

import threading
from typing import Any

__all__: list[str] = []

#: Worker threads (the target machine has 2 cores).
WORKERS = 2

_lock = threading.Lock()
_pool: Any = None


def pool() -> Any:
    """The shared :class:`concurrent.futures.ThreadPoolExecutor` (created on first use)."""
    global _pool
    with _lock:
        if _pool is None:
            from concurrent.futures import ThreadPoolExecutor  # here: a 10 ms import

            _pool = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="drivefreq")
        return _pool
