"""The hierarchical planner of [Thr98] section 3.2 for one query: the topological plan (hop
count over the region graph), the triplet plans that drive the robot through it, and the
final-goal plan inside the last region; beside it the grid-optimal path.

For the plan T_1 .. T_n and each triple <T_i, T_i+1, T_i+2> (T_n+1 := T_n), a plan over the
cells of T_i, T_i+1 and T_i+2 leads to the cost-nearest cell of T_i+2; the robot follows it
(steepest descent) while in T_i and hands over to the next triple when it enters T_i+1. In
T_n a plan to the goal, moving only through T_n, takes it home. Ties go to the smallest
region id (plans) and the smallest row-major cell index (moves), as PAPER_NOTES 3.2 fixes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ThrunmapError
from .planning import MOVES, ValueIteration, shortest_costs

__all__ = ["HierarchicalPlan", "PlanError", "hop_plan", "path_length", "plan_query"]

# Moves by the row-major index of the cell they lead to: the tie-break of PAPER_NOTES 3.2.
_ROW_MAJOR = sorted(MOVES, key=lambda m: (m[0], m[1]))


class PlanError(ThrunmapError):
    """A query that cannot be planned (bad point, unreachable goal)."""


@dataclass
class HierarchicalPlan:
    regions: list[int]
    path: list[tuple[int, int]]
    optimal: list[tuple[int, int]]

    def as_dict(self, resolution: float) -> dict[str, Any]:
        hier = path_length(self.path) * resolution
        best = path_length(self.optimal) * resolution
        return {
            "regions": self.regions,
            "hierarchical_length": hier,
            "optimal_length": best,
            "loss": hier - best,
            "loss_percent": 100.0 * (hier - best) / best if best > 0 else 0.0,
            "hierarchical_cells": len(self.path) - 1,
            "optimal_cells": len(self.optimal) - 1,
        }


def path_length(path: list[tuple[int, int]]) -> float:
    """Length in cells of a path of 8-connected moves."""
    total = 0.0
    for (r0, c0), (r1, c1) in pairwise(path):
        total += math.sqrt(2.0) if (r0 != r1 and c0 != c1) else 1.0
    return total


def hop_plan(neighbours: list[list[int]], start: int, goal: int) -> list[int] | None:
    """The hop-count region sequence from ``start`` to ``goal``: from each region the
    neighbour one hop nearer with the smallest id; None when the goal is not connected."""
    dist = {goal: 0}
    frontier = [goal]
    while frontier:
        nxt = []
        for node in frontier:
            for m in neighbours[node]:
                if m not in dist:
                    dist[m] = dist[node] + 1
                    nxt.append(m)
        frontier = nxt
    if start not in dist:
        return None
    path = [start]
    while path[-1] != goal:
        here = path[-1]
        path.append(min(m for m in neighbours[here] if dist.get(m) == dist[here] - 1))
    return path


def _descend(
    values: NDArray[np.float64],
    passable: NDArray[np.bool_],
    start: tuple[int, int],
    stop: NDArray[np.bool_],
    free: NDArray[np.bool_],
) -> list[tuple[int, int]]:
    """Steepest descent in V from ``start`` until a cell of ``stop`` (or V = 0)."""
    rows, cols = values.shape
    path = [start]
    r, c = start
    for _ in range(rows * cols):
        if stop[r, c] or values[r, c] <= 0.0:
            break
        best, nxt = math.inf, None
        for dr, dc, step in _ROW_MAJOR:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < rows and 0 <= cc < cols and passable[rr, cc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            cand = values[rr, cc] + step
            if cand < best - 1e-9:
                best, nxt = cand, (rr, cc)
        if nxt is None or not values[nxt] < values[r, c]:
            raise PlanError(f"the plan is stuck at cell {r, c} (no descending move)")
        r, c = nxt
        path.append(nxt)
    return path


def _values(
    passable: NDArray[np.bool_], goals: NDArray[np.bool_], free: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Value iteration over the bounding box of ``passable`` (the rest stays infinite);
    diagonals may cut past any free cell."""
    out = np.full(passable.shape, np.inf)
    rr, cc = np.nonzero(passable)
    if len(rr) == 0:
        return out
    r0, r1 = max(0, rr.min() - 1), rr.max() + 2
    c0, c1 = max(0, cc.min() - 1), cc.max() + 2
    vi = ValueIteration(passable[r0:r1, c0:c1], goals[r0:r1, c0:c1], clear=free[r0:r1, c0:c1])
    vi.solve()
    out[r0:r1, c0:c1] = vi.values
    return out


def plan_query(
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    start: tuple[int, int],
    goal: tuple[int, int],
) -> HierarchicalPlan:
    """Plan from cell ``start`` to cell ``goal`` over the regions ``labels`` (-1: not free)."""
    free = labels >= 0
    a, b = int(labels[start]), int(labels[goal])
    regions = hop_plan(neighbours, a, b)
    if regions is None:
        raise PlanError(f"the goal's region {b} is not connected to the start's region {a}")
    goal_mask = np.zeros_like(free)
    goal_mask[goal] = True
    optimal_v = shortest_costs(free, goal_mask)
    if not np.isfinite(optimal_v[start]):
        raise PlanError("the goal cannot be reached from the start on the grid")
    optimal = _descend(optimal_v, free, start, goal_mask, free)
    path = [start]
    padded = [*regions, regions[-1]]
    i = 0
    while i < len(regions) - 1:
        here, nxt, then = padded[i], padded[i + 1], padded[i + 2]
        passable = np.isin(labels, [here, nxt, then])
        values = _values(passable, labels == then, free)
        leg = _descend(values, passable, path[-1], labels == nxt, free)
        path.extend(leg[1:])
        # Entered T_i+1 (or, cutting a corner, a region further along): the next triple.
        reached = int(labels[path[-1]])
        i = regions.index(reached, i + 1) if reached in regions[i + 1 :] else i + 1
    final = _values(labels == b, goal_mask, free)
    if not np.isfinite(final[path[-1]]):
        raise PlanError(f"the goal cannot be reached inside its region {b}")
    path.extend(_descend(final, labels == b, path[-1], goal_mask, free)[1:])
    return HierarchicalPlan(regions, path, optimal)
