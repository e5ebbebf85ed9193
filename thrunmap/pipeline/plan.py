"""The plan stage: one hierarchical query on a topology folder."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ThrunmapError
from ..hierarchy import plan_query


def _load(
    folder: Path, pruned: bool
) -> tuple[np.ndarray, list[list[int]], float, tuple[float, float]]:
    name = "topology_pruned" if pruned else "topology"
    meta_path, labels_path = (
        folder / f"{name}.json",
        folder / f"regions{'_pruned' if pruned else ''}.npy",
    )
    if not meta_path.exists() or not labels_path.exists():
        hint = " (extract it with --prune)" if pruned else ""
        raise ThrunmapError(
            f"'{folder}' has no {meta_path.name} and {labels_path.name}; give a folder written "
            f"by 'thrunmap extract-topology'{hint}."
        )
    try:
        meta = json.loads(meta_path.read_text())
        labels = np.load(labels_path)
        resolution = float(meta["graph"]["resolution"])
        origin = (float(meta["graph"]["origin"][0]), float(meta["graph"]["origin"][1]))
        n = len(meta["nodes"])
        neighbours: list[set[int]] = [set() for _ in range(n)]
        for link in meta["links"]:
            a, b = int(link["source"]), int(link["target"])
            neighbours[a].add(b)
            neighbours[b].add(a)
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise ThrunmapError(f"Topology '{folder}' cannot be read ({err}).") from err
    if labels.ndim != 2 or int(labels.max(initial=-1)) >= n:
        raise ThrunmapError(
            f"Topology '{folder}': {labels_path.name} does not match {meta_path.name} "
            "(regions beyond the graph's nodes); extract the topology again."
        )
    return labels.astype(np.int32), [sorted(s) for s in neighbours], resolution, origin


def _cell(
    name: str, xy: tuple[float, float], labels: np.ndarray, res: float, origin: tuple[float, float]
) -> tuple[int, int]:
    """The free cell at a world point, or an error naming the nearest free cell."""
    from scipy import ndimage

    rows, cols = labels.shape
    r = int(np.floor((xy[1] - origin[1]) / res))
    c = int(np.floor((xy[0] - origin[0]) / res))
    free = labels >= 0
    if 0 <= r < rows and 0 <= c < cols and free[r, c]:
        return r, c
    _, (ir, ic) = ndimage.distance_transform_edt(~free, return_indices=True)
    rr, cc = min(max(r, 0), rows - 1), min(max(c, 0), cols - 1)
    nr, nc = int(ir[rr, cc]), int(ic[rr, cc])
    where = "outside the map" if not (0 <= r < rows and 0 <= c < cols) else "not in free space"
    nx, ny = origin[0] + (nc + 0.5) * res, origin[1] + (nr + 0.5) * res
    raise ThrunmapError(
        f"The {name} point {xy[0]:g},{xy[1]:g} is {where}; the nearest free cell is at "
        f"{nx:.2f},{ny:.2f}."
    )


def plan_files(
    topology: Path,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    *,
    pruned: bool = False,
    picture: Path | None = None,
) -> dict[str, Any]:
    """Plan between two world points on a topology folder; optionally draw both paths."""
    labels, neighbours, res, origin = _load(topology, pruned)
    start = _cell("start", start_xy, labels, res, origin)
    goal = _cell("goal", goal_xy, labels, res, origin)
    plan = plan_query(labels, neighbours, start, goal)

    def world(cells: list[tuple[int, int]]) -> list[list[float]]:
        return [[origin[0] + (c + 0.5) * res, origin[1] + (r + 0.5) * res] for r, c in cells]

    result: dict[str, Any] = {
        "topology": str(topology),
        "pruned": pruned,
        "from": world([start])[0],
        "to": world([goal])[0],
        **plan.as_dict(res),
        "hierarchical_path": world(plan.path),
        "optimal_path": world(plan.optimal),
    }
    if picture is not None:
        from ..render import atomic_save_image, render_plan

        atomic_save_image(render_plan(labels, plan.path, plan.optimal), picture)
    return result
