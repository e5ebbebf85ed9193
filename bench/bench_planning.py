"""Grid planning cost on map1's ground-truth C-space at 15 cm (about 27,000 free cells).

Value iteration from scratch against scipy's Dijkstra for the same values (the exact engine),
and the re-plan after a change in the map (a 1 m obstacle dropped in a corridor) with the
selective reset and the bounding box against value iteration from scratch on the changed map.
[Thr98]: 2-10 s from scratch on a 30 x 30 m map, under 0.1 s typically after a reset.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from thrunmap.planning.grid import ValueIteration, descend_path, shortest_costs
from thrunmap.sim.raster import reachable_free, world_grid_spec
from thrunmap.sim.worlds import load_world


def _timed(fn: object) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()  # type: ignore[operator]
    return time.perf_counter() - t0, out


def main() -> int:
    world = load_world("map1")
    spec = world_grid_spec(world, 0.15)
    free = reachable_free(world, spec)
    goals = np.zeros_like(free)
    cells = np.argwhere(free)
    goals[tuple(cells[len(cells) // 3])] = True
    t_dij, exact = _timed(lambda: shortest_costs(free, goals))

    vi = ValueIteration(free, goals)
    t_vi, scratch_stats = _timed(vi.solve)
    assert np.allclose(vi.values[np.isfinite(exact)], exact[np.isfinite(exact)])  # type: ignore[index]

    # A 1 m obstacle halfway along the path from the farthest cell.
    changed = free.copy()
    v = np.where(np.isfinite(vi.values), vi.values, -1.0)
    far = np.unravel_index(int(np.argmax(v)), v.shape)
    path = descend_path(vi.values, free, (int(far[0]), int(far[1])))
    r, c = path[len(path) // 2]
    changed[max(0, r - 3) : r + 4, max(0, c - 3) : c + 4] = False
    changed[goals] = True
    t_reset, reset_stats = _timed(lambda: vi.update_map(changed))
    again = ValueIteration(changed, goals)
    t_again, again_stats = _timed(again.solve)
    same = np.array_equal(np.isfinite(vi.values), np.isfinite(again.values)) and np.allclose(
        vi.values[np.isfinite(again.values)], again.values[np.isfinite(again.values)]
    )
    print(f"map1 C-space, 15 cm: {int(free.sum()):,} free cells, one goal")
    print(f"Dijkstra (scipy, with building the graph) {t_dij * 1000:7.1f} ms  (baseline)")
    print(
        f"value iteration from scratch             {t_vi * 1000:8.1f} ms  "
        f"{scratch_stats.sweeps} sweeps, {scratch_stats.backups:,} backups; "  # type: ignore[attr-defined]
        f"ratio to Dijkstra {t_vi / t_dij:.1f}"
    )
    print(
        f"after a change: selective reset + box    {t_reset * 1000:8.1f} ms  "
        f"{reset_stats.sweeps} sweeps, {reset_stats.backups:,} backups, "  # type: ignore[attr-defined]
        f"{reset_stats.resets:,} cells reset"  # type: ignore[attr-defined]
    )
    print(
        f"after a change: from scratch             {t_again * 1000:8.1f} ms  "
        f"{again_stats.sweeps} sweeps, {again_stats.backups:,} backups"  # type: ignore[attr-defined]
    )
    print(f"re-plan / from scratch time: {t_reset / t_again:.2f}; same values: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
