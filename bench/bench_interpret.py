"""Local interpretation throughput: local maps per second for 24-beam sonar scans at 15 cm.

The shipped network (layer one precomputed per cell and per sensor group) against the same
network evaluated plainly on every cell's six inputs (the baseline), and the classic inverse
sonar model beside them; scans from a simulated map1 run. Target: at least 1,000 local maps
per second on 2 cores.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from thrunmap.io.records import ScanRecord
from thrunmap.sensing.classic import ClassicSonarModel
from thrunmap.sensing.network import SonarNetwork, sonar_features
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.worlds import load_world

TARGET = 1000.0


def rate(fn, scans: np.ndarray, repeats: int = 3) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(scans)
        best = min(best, time.perf_counter() - t0)
    return len(scans) / best


def main() -> int:
    records: list = []
    run_simulation(load_world("map1"), SimConfig(seed=2, duration=120.0), records.append)
    scans = np.stack([r.ranges for r in records if isinstance(r, ScanRecord)])[:512]
    net = SonarNetwork.load(count=24, resolution=0.15)
    classic = ClassicSonarModel(resolution=0.15)
    g = net.grid

    def plain(batch: np.ndarray) -> np.ndarray:
        out = []
        for i in range(0, len(batch), 8):
            x, _ = sonar_features(
                g.bearing, g.distance, batch[i : i + 8], count=24, max_range=net.max_range
            )
            out.append(g.unflatten(net.predict(x)))
        return np.concatenate(out)

    np.testing.assert_allclose(plain(scans[:16]), net.local_maps(scans[:16]), atol=1e-5)
    r_net = rate(net.local_maps, scans)
    r_plain = rate(plain, scans[:128])
    r_classic = rate(classic.local_maps, scans)
    print(
        f"{len(scans)} scans from map1, local grid {g.size} x {g.size} at 0.15 m "
        f"({len(g.distance)} cells in range)"
    )
    print(f"network (precomputed layer one) {r_net:8,.0f} maps/s")
    print(f"network evaluated plainly       {r_plain:8,.0f} maps/s   ratio {r_net / r_plain:.2f}")
    print(
        f"classic inverse model           {r_classic:8,.0f} maps/s   ratio {r_net / r_classic:.2f}"
    )
    print(f"target {TARGET:,.0f} maps/s: {'met' if r_net >= TARGET else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
