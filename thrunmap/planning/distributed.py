"""The loss experiment's blocks as tasks on a Dask cluster (``evaluate-loss --scheduler``).

The experiment's tables (plans, triplet legs, region boundaries, the grid) are sent to every
worker once (``Client.scatter(..., broadcast=True)``); each block of starts is one task that
returns its sums (:func:`thrunmap.planning.loss.block_pairs`). The results come back in any
order and are merged in block order, so the report is the same to the bit as a local run.
The workers need the same thrunmap (and numpy, scipy, numba) as the client.

``--scheduler local`` runs the workers as threads of this process (``LocalCluster(processes=
False)``): a block spends most of its time in the compiled search and in numpy, which release
the GIL (two threads run the paper's map1 experiment 1.85 times faster than one), and a
cluster of threads starts in milliseconds where worker processes take more than a second to
import numpy, scipy and numba. ``local-processes`` starts worker processes instead, for many
cores, where the few per cent of a block that holds the GIL would limit threads.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..errors import ThrunmapError

if TYPE_CHECKING:
    from .loss import LossResult

__all__ = ["LOCAL_SCHEDULERS", "local_cluster", "run_blocks"]

# How long to wait for a scheduler given by address before giving up.
CONNECT_TIMEOUT = "20s"
_TRIM_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
# The --scheduler values that start a cluster here, and whether its workers are processes.
LOCAL_SCHEDULERS = {"local": False, "local-processes": True}


def _imports() -> Any:
    try:
        import distributed
    except ImportError:
        raise ThrunmapError(
            "--scheduler needs Dask's distributed scheduler, which is not installed: "
            "pip install 'thrunmap[dask]' (or pip install distributed)."
        ) from None
    return distributed


def local_cluster(workers: int, *, processes: bool = True) -> Any:
    """Start a LocalCluster of single-threaded workers for the blocks.

    With processes, Dask's nanny sets MALLOC_TRIM_THRESHOLD_ for its workers, which turns off
    glibc's adaptive mmap threshold: every block's arrays are then fresh pages, faulted in and
    zeroed, and the blocks ran 1.4 times slower. It is unset for the workers started here
    (docs/planning.md says how to do the same on a cluster).

    Parameters
    ----------
    workers : int
        Workers.
    processes : bool
        Worker processes; otherwise worker threads in this process.

    Returns
    -------
    distributed.LocalCluster
        Started; the caller closes it.
    """
    import dask

    distributed = _imports()
    with dask.config.set({_TRIM_KEY: None}):
        return distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=processes,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )


def run_blocks(
    ctx: Any,
    tasks: list[tuple[int, int, int]],
    scheduler: str,
    jobs: int,
    tick: Callable[[tuple[int, int, int]], None],
) -> list[LossResult]:
    """Measure the blocks on Dask and return their results in block order.

    Parameters
    ----------
    ctx : thrunmap.planning.loss._Context
        The experiment's tables.
    tasks : list of (int, int, int)
        The blocks: start region, first and one-past-last of its samples.
    scheduler : str
        ``"local"``: a LocalCluster of ``jobs`` worker threads, started and stopped here;
        ``"local-processes"``: the same with worker processes; otherwise the address of a
        running scheduler (``tcp://host:8786``).
    jobs : int
        Workers of the local cluster (a running cluster keeps its own).
    tick : callable
        Called with each block as it finishes.

    Returns
    -------
    list of LossResult
        One per block, in the order of ``tasks``.

    Raises
    ------
    ThrunmapError
        Dask is not installed, or the scheduler cannot be reached.
    """
    from .gridsearch import warm
    from .loss import block_pairs

    distributed = _imports()
    cluster = None
    client = None
    try:
        if scheduler in LOCAL_SCHEDULERS:
            cluster = local_cluster(jobs, processes=LOCAL_SCHEDULERS[scheduler])
            client = distributed.Client(cluster)
        else:
            try:
                client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ThrunmapError(
                    f"Cannot reach the Dask scheduler at '{scheduler}' ({exc}); start one "
                    "(dask scheduler, then dask worker ADDRESS on each machine) or give "
                    "--scheduler local."
                ) from None
        # The workers load the compiled kernel while the tables travel.
        warming = [
            client.submit(warm, workers=[w], pure=False) for w in client.scheduler_info()["workers"]
        ]
        shared = client.scatter(ctx, broadcast=True, hash=False)
        futures = client.map(block_pairs, [shared] * len(tasks), tasks, pure=False)
        index = {f.key: k for k, f in enumerate(futures)}
        out: list[LossResult | None] = [None] * len(tasks)
        for future in distributed.as_completed(futures):
            k = index[future.key]
            out[k] = future.result()
            tick(tasks[k])
        client.gather(warming)
        return [r for r in out if r is not None]
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
