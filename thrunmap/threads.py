"""Threads for the pipelines' numpy work, and the BLAS threads that must not compete with them.

The sonar network's layers are small matrix products (thousands of cells by 32 or 16 units).
OpenBLAS splits each over every core and gains nothing on them: on two cores the network
interprets a log in the same wall time with one BLAS thread as with two, while the second
thread spins a whole core. And the split changes the sums' order: the local maps differed in
the last bits of float32 with the number of cores. So the network always interprets with
BLAS at one thread (threadpoolctl, the library made for this), the same bits on every
machine, and a pipeline that interprets blocks of scans in threads of its own (one per core)
holds that limit around them and gains the cores back.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

__all__ = ["ahead", "cores", "one_blas_thread"]

_In = TypeVar("_In")
_Out = TypeVar("_Out")


def cores() -> int:
    """Return the cores this process may run on (its CPU affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@functools.cache
def _controller() -> Any:
    """Return the BLAS libraries loaded (found once: looking them up costs milliseconds).

    None without threadpoolctl (an install with ``--no-deps``): BLAS then keeps its own
    setting, and only the last bits of the local maps and the speed of the pipelines'
    threads depend on it.
    """
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return None
    return ThreadpoolController()


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Hold the BLAS libraries numpy loaded to one thread each while the block runs.

    The limit is the process's (BLAS keeps one setting), and the setting it found comes back
    at the end of the block; blocks nest. Threads that each enter it must run inside an
    outer block that holds the limit for them all, or one thread's end of the block lifts
    the limit under another.
    """
    controller = _controller()
    if controller is None:
        yield
        return
    with controller.limit(limits=1, user_api="blas"):
        yield


def ahead(fn: Callable[[_In], _Out], items: Iterable[_In], *, name: str) -> Iterator[_Out]:
    """Yield ``fn(item)`` for each item in order, computed ahead in one thread per core.

    At most four threads, and one item more than threads in flight; BLAS is held at one
    thread (:func:`one_blas_thread`) until the last result is taken, so ``fn`` must be safe to
    call from threads. The consumer works on a result while the next ones are computed.

    Parameters
    ----------
    fn : callable
        The work per item (numpy or compiled code, which lets go of the interpreter lock).
    items : iterable
        Its inputs.
    name : str
        Prefix of the threads' names.

    Yields
    ------
    object
        ``fn``'s results, in the order of ``items``.
    """
    workers = min(4, cores())
    with (
        one_blas_thread(),
        ThreadPoolExecutor(max_workers=workers, thread_name_prefix=name) as pool,
    ):
        pending: deque[Future[_Out]] = deque()
        for item in items:
            pending.append(pool.submit(fn, item))
            if len(pending) > workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
