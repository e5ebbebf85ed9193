"""Threads for the pipelines' numpy work, and the BLAS threads that must not compete with them.

The sonar network's layers are small matrix products (thousands of cells by 32 or 16 units).
OpenBLAS splits each over every core and gains nothing on them: on two cores the network
interprets a log in the same wall time with one BLAS thread as with two, while the second
thread spins a whole core. A pipeline that interprets blocks of scans in threads of its own
(one per core) therefore runs with BLAS at one thread (threadpoolctl's ``threadpool_limits``),
and gains the cores back.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

__all__ = ["cores", "one_blas_thread"]


def cores() -> int:
    """Return the cores this process may run on (its CPU affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Hold the BLAS libraries numpy loaded to one thread each while the block runs.

    The limit is the process's (BLAS keeps one setting), and the previous one comes back at
    the end of the block.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
