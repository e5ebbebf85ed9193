"""Laser tracking and smoothing speed (``localize --smooth``), as ratios to build-grid.

- Forward laser tracking on simulated loop logs with 180 beams (180 degrees) and 360 beams
  (360 degrees): the search per scan (point-to-line ICP against the point map, its rebuilds
  included) timed alone over precomputed local maps, with the map integration beside it, and
  localize end to end against build-grid end to end on the same log. Targets: 200 scans/s
  (180 beams) and 100 scans/s (360 beams) for the tracking (search and integration).
- Smoothing the Intel Research Lab log ($THRUNMAP_DATA/real_logs/intel_lab, imported with
  drift as ``make intel`` does): the pose graph alone (keyframes, closure matching, GTSAM)
  against build-grid on the same log. Target: 30 s.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _data import data_dir

from thrunmap.io.logs import LogReader
from thrunmap.io.records import TopicNames
from thrunmap.mapping.localization import LocalizeOptions, Tracker
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.pipeline import (
    CarmenImport,
    GridOptions,
    LocalizeJob,
    build_grid,
    import_carmen,
    localize_log,
    simulate_to_log,
)
from thrunmap.pipeline.grid import grid_spec_for
from thrunmap.pipeline.sensors import interpreter_for
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.sonar import LaserModel


def _timed(run: object) -> float:
    t0 = time.perf_counter()
    run()  # type: ignore[operator]
    return time.perf_counter() - t0


def _tracking(log: Path) -> tuple[int, float, float]:
    """Scans, seconds of search + integration, seconds of integration alone."""
    data = LogReader(log, TopicNames()).read("laser", odometry=True, truth=False)
    scans = data.scans
    assert data.odometry is not None
    odom = [data.odometry.at(s.t, tolerance=0.25) for s in scans]
    interp = interpreter_for(log, scans[0], sensor="laser", model=None, resolution=0.15)
    locals_ = interp.local_maps(np.stack([s.ranges for s in scans]))
    xy = np.array([[p.x, p.y] for p in odom if p is not None])
    spec = grid_spec_for(GridOptions(extent_margin=5.0), xy, interp.grid.max_range, None)
    res = interp.grid.resolution

    def integrate_only() -> None:
        grid = OccupancyGrid(spec)
        for local, pose in zip(locals_, odom, strict=True):
            assert pose is not None
            grid.integrate(local, pose, local_resolution=res)

    def track() -> None:
        tracker = Tracker(
            angles=scans[0].angles,
            max_range=scans[0].range_max,
            grid=OccupancyGrid(spec),
            options=LocalizeOptions.tuned("laser"),
            local_resolution=res,
        )
        for scan, local, pose in zip(scans, locals_, odom, strict=True):
            tracker.step(scan.ranges, local, scan.t, pose)

    t_int = min(_timed(integrate_only) for _ in range(2))
    t_track = min(_timed(track) for _ in range(2))
    return len(scans), t_track, t_int


def main() -> int:
    tmp = Path(tempfile.mkdtemp())
    for beams, fov, target in ((180, 180.0, 200.0), (360, 360.0, 100.0)):
        log = tmp / f"loop_{beams}.mcap"
        simulate_to_log(
            "loop",
            log,
            SimConfig(seed=1, duration=120.0, laser=LaserModel(beams=beams, fov_deg=fov)),
        )
        n, t_track, t_int = _tracking(log)
        t_loc = _timed(
            lambda log=log: localize_log(
                log, tmp / "loc", LocalizeJob(sensor="laser", force=True, score=False)
            )
        )
        t_grid = _timed(
            lambda log=log: build_grid(
                log,
                tmp / "grid",
                GridOptions(poses="odom", sensor="laser", score=False, force=True),
            )
        )
        rate = n / t_track
        print(f"loop, {n} laser scans of {beams} beams over {fov:.0f} deg, 15 cm")
        print(f"  tracking (search + integration) {rate:8,.0f} scans/s")
        print(f"  search alone                    {n / max(t_track - t_int, 1e-9):8,.0f} scans/s")
        print(f"  integration alone               {n / t_int:8,.0f} scans/s")
        print(f"  localize / build-grid, end to end: {t_loc / t_grid:.2f}")
        print(f"  target {target:,.0f} scans/s: {'met' if rate >= target else 'NOT met'}")
    source = data_dir() / "real_logs" / "intel_lab" / "intel-corrected.log.gz"
    if not source.exists():
        print(f"skipped: Intel smoothing ({source} not found; set THRUNMAP_DATA)")
        return 0
    log = tmp / "intel.mcap"
    import_carmen(
        source,
        log,
        CarmenImport(drift=1.0, seed=1, odometry_from="laser", truth_from_scans=True, force=True),
    )
    run = localize_log(
        log,
        tmp / "intel_smooth",
        LocalizeJob(sensor="laser", resolution=0.1, force=True, score=False, smooth=True),
    )
    t_grid = _timed(
        lambda: build_grid(
            log,
            tmp / "intel_grid",
            GridOptions(poses="odom", sensor="laser", resolution=0.1, score=False, force=True),
        )
    )
    sm = run.report.smoothing or {}
    print(f"Intel, {run.report.scans} scans, 10 cm, drift seed 1")
    print(
        f"  smoothing alone {run.smooth_seconds:.1f} s ({sm.get('keyframes')} keyframes, "
        f"{sm.get('candidates')} candidates, {sm.get('closures_accepted')} closures)"
    )
    print(f"  forward tracking {run.seconds:.1f} s, build-grid end to end {t_grid:.1f} s")
    print(f"  smoothing / build-grid: {run.smooth_seconds / t_grid:.2f}")
    print(f"  target 30 s: {'met' if run.smooth_seconds <= 30.0 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
