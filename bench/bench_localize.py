"""localize throughput: scans per second for a map1 sonar log at 15 cm with the network.

End to end (read the log, interpret, localize and map, write the folder with both maps and
the picture), against build-grid on the same log in the same process (the same interpretation
and integration without the search): the ratio is what position tracking costs. Also the
search alone per scan. Targets: at least 100 scans/s on 2 cores ([Thr98] took 0.3 s a match),
and localize within 1.5 times build-grid's time.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from thrunmap.pipeline import GridOptions, LocalizeJob, build_grid, localize_log, simulate_to_log
from thrunmap.sim.simulator import SimConfig

TARGET = 100.0
RATIO = 1.5  # localize time against build-grid's on the same log


def _best(run: object, repeat: int = 2) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    tmp = Path(tempfile.mkdtemp())
    log = tmp / "map1.mcap"
    simulate_to_log("map1", log, SimConfig(seed=1, duration=300.0))
    job = LocalizeJob(force=True, score=False)
    summary: dict[str, object] = {}

    def localize_once() -> None:
        summary.update(localize_log(log, tmp / "loc", job).as_dict())

    t_loc = _best(localize_once)
    t_grid = _best(
        lambda: build_grid(log, tmp / "grid", GridOptions(poses="odom", score=False, force=True))
    )
    n = int(summary["scans"])  # type: ignore[call-overload]
    search = float(summary["seconds"])  # type: ignore[arg-type]
    print(f"map1 log: {n} sonar scans (5 minutes), 15 cm, the shipped 24-sonar network")
    print(f"localize end to end        {n / t_loc:8,.0f} scans/s  ({t_loc:.2f} s)")
    print(f"build-grid (odometry)      {n / t_grid:8,.0f} scans/s  (baseline)")
    print(f"localize / build-grid time: {t_loc / t_grid:.2f}")
    print(f"tracking loop (interpretation, search, three maps): {1000 * search / n:.2f} ms")
    print(f"target {TARGET:,.0f} scans/s: {'met' if n / t_loc >= TARGET else 'NOT met'}")
    ok = t_loc / t_grid <= RATIO
    print(f"target localize / build-grid <= {RATIO}: {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
