"""evaluate-loss cost on map1's ground-truth topology at 15 cm, at the paper's experiment count
(about 23.9 million start/goal pairs; starts and goals every 2.34 cells).

Prints each stage's wall-clock, the total against the 20 s target, the hierarchical stage's
nanoseconds per pair, and our per-start grid search against one scipy Dijkstra on the same
graph (the baseline). All pairs of cells (7.4e8) are not run: the sample-by-sample matrix of
grid lengths alone would take 6 GB.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from thrunmap.io.topology import read_topology
from thrunmap.pipeline import export_ground_truth_map, extract_topology_files, load_free_space
from thrunmap.planning.grid import move_graph
from thrunmap.planning.loss import evaluate_loss
from thrunmap.sim.worlds import load_world
from thrunmap.topology import TopologyOptions

TARGET = 20.0


def main() -> int:
    from scipy.sparse.csgraph import dijkstra

    tmp = Path(tempfile.mkdtemp())
    gt = export_ground_truth_map(load_world("map1"), tmp / "gt", resolution=0.15, force=True)
    extract_topology_files(
        load_free_space(gt), tmp / "t", TopologyOptions(), prune_graph=False, force=True
    )
    topo = read_topology(tmp / "t")
    labels = topo.labels
    t0 = time.perf_counter()
    report = evaluate_loss(labels, topo.neighbours, topo.spec.resolution, spacing=2.34, jobs=2)
    total = time.perf_counter() - t0
    graph = move_graph(labels >= 0).tocsr()  # type: ignore[attr-defined]
    source = int(np.flatnonzero((labels >= 0).ravel())[len(labels) // 2])
    t1 = time.perf_counter()
    for _ in range(20):
        dijkstra(graph, directed=True, indices=source)
    single = (time.perf_counter() - t1) / 20
    s = report.seconds
    n = report.experiments
    per_start = s["grid search"] / report.samples
    print(f"map1 topology: {report.regions} regions, {report.samples:,} sample cells")
    print(f"experiments {n:,} (not reaching the goal: {report.not_reached})")
    for stage, sec in s.items():
        print(f"  {stage:<20} {sec:6.2f} s")
    verdict = "met" if total <= TARGET else "NOT met"
    print(f"end to end {total:.1f} s; target {TARGET:.0f} s: {verdict}")
    hier = s["triplet tables"] + s["pairs"] + s["constrained search"]
    print(f"hierarchical stages {1e9 * hier / n:.0f} ns per pair")
    print(
        f"grid search {1000 * per_start:.2f} ms per start over 2 processes; one scipy Dijkstra "
        f"{1000 * single:.2f} ms (baseline); ratio {per_start / single:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
