"""evaluate-loss: streamed blocks, the compiled grid search, Dask; ratios to scipy's Dijkstra.

The baseline of every ratio is one scipy Dijkstra from one cell over the same move graph,
timed in the same process (the work the experiment would do per start with scipy alone).

1. map1's ground truth at 15 cm, the paper's count (starts and goals every 2.34 cells,
   24.4 million pairs), 2 processes: end to end / (starts x one Dijkstra), target <= 0.4;
   the grid search per start against one Dijkstra.
2. All pairs of map1 (7.5e8): wall / (cells x one Dijkstra), target <= 0.6; peak memory, target
   <= 1 GB: the parent's peak RSS plus 2 x the largest worker's (an upper bound: forked
   workers share the parent's pages).
3. Dask: a LocalCluster of 2 single-threaded workers against the 2-process run, at the
   paper's count: worker processes already started (as a running cluster is), and started and
   stopped in the run: worker threads (--scheduler local) and worker processes
   (--scheduler local-processes, no target); target <= 1.3; the reports must be identical.
4. campus at 15 cm, all pairs (4.6e10): a sample of blocks timed in one process, then the
   whole extrapolated (starts x per-start cost / 2 workers), beside the same sample measured
   on the 2-worker LocalCluster and its own extrapolation.

Parts 2 and 4 run in a child process each, so that each peak RSS is the part's own. The campus
topology takes minutes to extract; it is kept under build/bench-cache/.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "build" / "bench-cache"
PAPER_SPACING = 2.34
JOBS = 2
CAMPUS_SAMPLE = 16  # blocks


def _topology(world: str, folder: Path) -> Any:
    from thrunmap.io.topology import read_topology
    from thrunmap.pipeline import export_ground_truth_map, extract_topology_files, load_free_space
    from thrunmap.sim.worlds import load_world
    from thrunmap.topology import TopologyOptions

    if not (folder / "t").exists():
        gt = export_ground_truth_map(load_world(world), folder / "gt", resolution=0.15, force=True)
        extract_topology_files(
            load_free_space(gt), folder / "t", TopologyOptions(), prune_graph=False, force=True
        )
    return read_topology(folder / "t")


def _one_dijkstra(labels: np.ndarray) -> float:
    """Seconds of one scipy Dijkstra from a free cell over the move graph (best of 3 x 10)."""
    from scipy.sparse.csgraph import dijkstra

    from thrunmap.planning.grid import move_graph

    free = labels >= 0
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    cells = np.flatnonzero(free.ravel())
    sources = cells[np.linspace(0, len(cells) - 1, 10).astype(int)]
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        for s in sources:
            dijkstra(graph, directed=True, indices=int(s))
        best = min(best, (time.perf_counter() - t) / len(sources))
    return float(best)


def _peak_gb() -> float:
    """This process's peak RSS plus JOBS x its largest finished child's, GB."""
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return (me + JOBS * kids) / 1e6  # kB on Linux


def _report_json(report: Any) -> str:
    return json.dumps(report.as_dict(seconds=False), sort_keys=True)


def part_paper() -> dict[str, Any]:
    from distributed import Client

    from thrunmap.planning.distributed import local_cluster
    from thrunmap.planning.gridsearch import warm
    from thrunmap.planning.loss import evaluate_loss

    topo = _topology("map1", Path(tempfile.mkdtemp()))
    args = (topo.labels, topo.neighbours, topo.spec.resolution)
    kw = {"spacing": PAPER_SPACING, "tables": topo.tables}
    single = _one_dijkstra(topo.labels)
    t = time.perf_counter()
    local = evaluate_loss(*args, jobs=JOBS, **kw)
    local_s = time.perf_counter() - t
    cluster = local_cluster(JOBS)
    try:
        address = cluster.scheduler_address
        with Client(cluster) as client:  # the workers warm (imports, the compiled kernel)
            client.run(warm)
        t = time.perf_counter()
        running = evaluate_loss(*args, jobs=JOBS, scheduler=address, **kw)
        running_s = time.perf_counter() - t
    finally:
        cluster.close()
    t = time.perf_counter()
    started = evaluate_loss(*args, jobs=JOBS, scheduler="local", **kw)
    started_s = time.perf_counter() - t
    t = time.perf_counter()
    processes = evaluate_loss(*args, jobs=JOBS, scheduler="local-processes", **kw)
    processes_s = time.perf_counter() - t
    return {
        "samples": local.samples,
        "experiments": local.experiments,
        "seconds": local.seconds,
        "local_s": local_s,
        "single_s": single,
        "running_s": running_s,
        "started_s": started_s,
        "processes_s": processes_s,
        "identical": len({_report_json(r) for r in (local, running, started, processes)}) == 1,
    }


def part_all_pairs() -> dict[str, Any]:
    from thrunmap.planning.loss import evaluate_loss

    topo = _topology("map1", Path(tempfile.mkdtemp()))
    single = _one_dijkstra(topo.labels)
    t = time.perf_counter()
    report = evaluate_loss(
        topo.labels,
        topo.neighbours,
        topo.spec.resolution,
        spacing=1.0,
        jobs=JOBS,
        tables=topo.tables,
    )
    wall = time.perf_counter() - t
    return {
        "cells": report.grid_cells,
        "experiments": report.experiments,
        "wall_s": wall,
        "single_s": single,
        "peak_gb": _peak_gb(),
    }


def part_campus() -> dict[str, Any]:
    from distributed import Client

    from thrunmap.planning.distributed import local_cluster
    from thrunmap.planning.gridsearch import warm
    from thrunmap.planning.loss import block_pairs, prepare_blocks

    CACHE.mkdir(parents=True, exist_ok=True)
    topo = _topology("campus", CACHE / "campus-0.15")
    single = _one_dijkstra(topo.labels)
    t = time.perf_counter()
    prepared = prepare_blocks(
        topo.labels, topo.neighbours, topo.spec.resolution, spacing=1.0, tables=topo.tables
    )
    prepare_s = time.perf_counter() - t
    tasks = prepared.tasks
    pick = [tasks[k] for k in np.linspace(0, len(tasks) - 1, CAMPUS_SAMPLE).astype(int)]
    starts = sum(hi - lo for _, lo, hi in pick)
    t = time.perf_counter()
    pairs = sum(block_pairs(prepared.ctx, task).experiments for task in pick)
    serial_s = time.perf_counter() - t
    cluster = local_cluster(JOBS)
    try:
        with Client(cluster) as client:
            client.run(warm)
            shared = client.scatter(prepared.ctx, broadcast=True, hash=False)
            # Warm: every worker unpickles the tables (0.6 GB for campus) on its first task.
            workers = list(client.scheduler_info()["workers"])
            client.gather(
                [client.submit(block_pairs, shared, pick[0], workers=[w], pure=False)
                 for w in workers]
            )  # fmt: skip
            t = time.perf_counter()
            futures = client.map(block_pairs, [shared] * len(pick), pick, pure=False)
            dask_pairs = sum(r.experiments for r in client.gather(futures))
            dask_s = time.perf_counter() - t
    finally:
        cluster.close()
    total_starts = len(prepared.ctx.samples)
    return {
        "cells": total_starts,
        "regions": len(topo.neighbours),
        "triplets": prepared.triplets,
        "blocks": len(tasks),
        "prepare_s": prepare_s,
        "sample_starts": starts,
        "sample_pairs": pairs,
        "dask_pairs": dask_pairs,
        "serial_s": serial_s,
        "dask_s": dask_s,
        "single_s": single,
        "peak_gb": _peak_gb(),
    }


def _child(part: str) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, __file__, "--part", part], check=True, capture_output=True, text=True
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "--part":
        part = {"paper": part_paper, "all-pairs": part_all_pairs, "campus": part_campus}
        print(json.dumps(part[sys.argv[2]]()))
        return 0
    p = _child("paper")
    ratio = p["local_s"] / (p["samples"] * p["single_s"])
    print(f"map1, paper's count: {p['samples']:,} starts, {p['experiments']:,} pairs")
    for stage, sec in p["seconds"].items():
        print(f"  {stage:<20} {sec:6.2f} s")
    print(
        f"  end to end {p['local_s']:.1f} s, {JOBS} processes; starts x one scipy Dijkstra "
        f"({1000 * p['single_s']:.2f} ms) = {p['samples'] * p['single_s']:.1f} s; ratio "
        f"{ratio:.2f} (target <= 0.4: {'met' if ratio <= 0.4 else 'NOT met'})"
    )
    per_start = p["seconds"]["grid search"] * JOBS / p["samples"]
    print(
        f"  grid search {1000 * per_start:.2f} ms per start on one core; ratio to one scipy "
        f"Dijkstra {per_start / p['single_s']:.2f}"
    )
    runs = (
        ("worker processes already running", "running_s", True),
        ("worker threads started in the run (--scheduler local)", "started_s", True),
        ("worker processes started in the run (local-processes)", "processes_s", False),
    )
    for name, key, target in runs:
        r = p[key] / p["local_s"]
        verdict = f" (target <= 1.3: {'met' if r <= 1.3 else 'NOT met'})" if target else ""
        print(
            f"  Dask LocalCluster, {JOBS} workers, {name}: {p[key]:.1f} s, ratio to the "
            f"{JOBS}-process run {r:.2f}{verdict}"
        )
    print(f"  reports identical (local and the three Dask runs): {p['identical']}")

    a = _child("all-pairs")
    ratio = a["wall_s"] / (a["cells"] * a["single_s"])
    print(f"map1, all pairs: {a['cells']:,} cells, {a['experiments']:,} pairs")
    print(
        f"  {a['wall_s']:.1f} s; cells x one scipy Dijkstra ({1000 * a['single_s']:.2f} ms) = "
        f"{a['cells'] * a['single_s']:.1f} s; ratio {ratio:.2f} "
        f"(target <= 0.6: {'met' if ratio <= 0.6 else 'NOT met'})"
    )
    print(
        f"  peak memory {a['peak_gb']:.2f} GB (parent + {JOBS} x largest worker; target <= 1: "
        f"{'met' if a['peak_gb'] <= 1.0 else 'NOT met'})"
    )

    c = _child("campus")
    per_start = c["serial_s"] / c["sample_starts"]
    whole = c["cells"] * per_start / JOBS
    dask_per_start = c["dask_s"] * JOBS / c["sample_starts"]
    print(
        f"campus, all pairs: {c['cells']:,} cells ({c['cells'] ** 2:.2e} pairs), "
        f"{c['regions']} regions, {c['triplets']:,} triples, {c['blocks']:,} blocks; "
        f"tables {c['prepare_s']:.1f} s; peak {c['peak_gb']:.2f} GB"
    )
    print(
        f"  sample: {CAMPUS_SAMPLE} blocks, {c['sample_starts']} starts, "
        f"{c['sample_pairs']:,} pairs; one process {c['serial_s']:.1f} s "
        f"({1000 * per_start:.0f} ms per start, {per_start / c['single_s']:.1f} scipy "
        f"Dijkstras); LocalCluster {JOBS} workers {c['dask_s']:.1f} s (extrapolated from one "
        f"process: {c['serial_s'] / JOBS:.1f} s)"
    )
    print(
        f"  whole run extrapolated: starts x per-start cost / {JOBS} workers = "
        f"{whole / 3600:.1f} h here ({whole / 3600 * JOBS / 64:.2f} h on 64 workers); from "
        f"the cluster's own sample: {c['cells'] * dask_per_start / JOBS / 3600:.1f} h"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
