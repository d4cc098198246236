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
