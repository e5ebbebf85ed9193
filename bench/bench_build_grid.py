"""build-grid throughput: scans per second for a map1 sonar log at 15 cm with the network.

End to end (read the log, interpret, integrate, write the map folder) with the default "walls"
integration and with the paper's, and the inner stages measured apart in the same run:
interpretation alone (the network's local maps) is the baseline the integration adds to.
Peak memory of the whole run by tracemalloc.
Targets: at least 500 scans/s on 2 cores (100 times real time at 5 scans/s), and end to end at
least 0.8 of the interpretation alone.
"""

from __future__ import annotations

import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from thrunmap.geometry import GridSpec
from thrunmap.io.logs import LogReader
from thrunmap.io.records import OdomRecord, ScanRecord
from thrunmap.mapping.occupancy import occupancy_grid
from thrunmap.pipeline import GridOptions, build_grid, simulate_to_log
from thrunmap.sensing.network import SonarNetwork
from thrunmap.sim.simulator import SimConfig

TARGET = 500.0
RATIO = 0.8  # end to end against interpretation alone


def main() -> int:
    tmp = Path(tempfile.mkdtemp())
    log = tmp / "map1.mcap"
    simulate_to_log("map1", log, SimConfig(seed=1, duration=600.0))
    scans = [r for r in LogReader(log).records(include=("sonar",)) if isinstance(r, ScanRecord)]
    truth = {
        round(r.t, 6): r.pose
        for r in LogReader(log).records(include=("truth",))
        if isinstance(r, OdomRecord)
    }
    n = len(scans)

    options = GridOptions(poses="truth", score=False, force=True)
    paper = GridOptions(poses="truth", score=False, force=True, integration="paper")
    t_all = t_paper = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        build_grid(log, tmp / "map", options)
        t_all = min(t_all, time.perf_counter() - t0)
        t0 = time.perf_counter()
        build_grid(log, tmp / "map_paper", paper)
        t_paper = min(t_paper, time.perf_counter() - t0)
    # Memory in a separate run: tracing allocations slows numpy down several times.
    tracemalloc.start()
    build_grid(log, tmp / "map", options)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    net = SonarNetwork.load(count=24, resolution=0.15)
    ranges = np.stack([s.ranges for s in scans])
    t_interp = float("inf")
    for _ in range(3):  # the fastest of three: a shared machine's noise only adds time
        t0 = time.perf_counter()
        maps = net.local_maps(ranges)
        t_interp = min(t_interp, time.perf_counter() - t0)
    poses = [truth[round(s.t, 6)] for s in scans]
    t_integrate = {"walls": float("inf"), "paper": float("inf")}
    for _ in range(2):
        for integration in t_integrate:
            grid = occupancy_grid(GridSpec(0.15, -8.0, -8.0, 260, 330), integration=integration)
            t0 = time.perf_counter()
            for local, pose in zip(maps, poses, strict=True):
                grid.integrate(local, pose, local_resolution=0.15)
            grid.flush()
            t_integrate[integration] = min(t_integrate[integration], time.perf_counter() - t0)

    print(f"map1 log: {n} sonar scans (10 minutes), 15 cm, the shipped 24-sonar network")
    print(f"build-grid end to end      {n / t_all:8,.0f} scans/s  ({t_all:.2f} s)")
    print(f"  --integration paper      {n / t_paper:8,.0f} scans/s  ({t_paper:.2f} s)")
    print(f"interpretation alone       {n / t_interp:8,.0f} scans/s  (baseline)")
    for integration, t in t_integrate.items():
        print(f"integration alone, {integration:6s}  {n / t:8,.0f} scans/s")
    print(f"end to end / interpretation alone: {t_interp / t_all:.2f}")
    print(f"  --integration paper: {t_interp / t_paper:.2f}")
    print(f"walls / paper, end to end: {t_paper / t_all:.2f}")
    print(f"peak traced memory of an end-to-end run: {peak / 1e6:.1f} MB")
    print(f"target {TARGET:,.0f} scans/s: {'met' if n / t_all >= TARGET else 'NOT met'}")
    verdict = "met" if t_interp / t_all >= RATIO else "NOT met"
    print(f"target end to end >= {RATIO} of interpretation alone: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
