"""Stages around topological maps: extract-topology, ground-truth map export."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import ThrunmapError
from ..mapping.occupancy import OccupancyGrid, read_map, read_map_server
from ..sim.world import World
from ..topology.extract import TopologyOptions, extract_topology, prune, statistics, to_node_link
from ._files import output_folder, write_map_folder


@dataclass(frozen=True)
class FreeSpace:
    """A free-space mask (True = free, row 0 at the lowest y) with its grid geometry."""

    free: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float]
    source: str


def load_free_space(
    path: Path,
    *,
    threshold: float = 0.5,
    resolution: float | None = None,
    free_level: int = 250,
) -> FreeSpace:
    """Free space of a map folder (explored cells with P(occupied) below ``threshold``), a
    map_server yaml (its free cells; unknown counts as occupied), or an image (grey value of at
    least ``free_level`` is free; ``resolution`` m per pixel must be given)."""
    from PIL import Image, UnidentifiedImageError

    if not path.exists():
        raise ThrunmapError(
            f"Map '{path}' does not exist; give a map folder, a map_server yaml or an image."
        )
    if path.is_dir():
        data = read_map(path)
        free = data.explored & (data.probabilities < threshold)
        return FreeSpace(
            free, data.spec.resolution, (data.spec.origin_x, data.spec.origin_y), str(path)
        )
    if path.suffix in (".yaml", ".yml"):
        spec, tri = read_map_server(path)
        return FreeSpace(tri == 0, spec.resolution, (spec.origin_x, spec.origin_y), str(path))
    if resolution is None:
        raise ThrunmapError(f"Map '{path}' is an image: pass --resolution (metres per pixel).")
    try:
        with Image.open(path) as img:
            grey = np.asarray(img.convert("L"))
    except (UnidentifiedImageError, OSError) as err:
        raise ThrunmapError(f"Map '{path}' is not a readable image or map ({err}).") from err
    return FreeSpace(
        np.ascontiguousarray(grey[::-1] >= free_level), resolution, (0.0, 0.0), str(path)
    )


def extract_topology_files(
    space: FreeSpace,
    out: Path,
    options: TopologyOptions,
    *,
    prune_graph: bool,
    force: bool,
    largest_only: bool = True,
) -> dict[str, Any]:
    """Extract the topology of ``space`` and write ``out``: topology.json (node-link),
    regions.npy, topology.png (Fig. 13 a-f), and with ``prune_graph`` the pruned pair too.
    With ``largest_only`` only the largest connected part of free space is kept (a built map's
    specks of free space beyond its walls are no places to plan through)."""
    from scipy import ndimage

    from ..render import render_topology_panels

    free = space.free
    if largest_only and free.any():
        labels, n = ndimage.label(free)
        if n > 1:
            sizes = np.bincount(labels.ravel())[1:]
            free = labels == 1 + int(np.argmax(sizes))
    topo = extract_topology(free, space.resolution, options=options, origin=space.origin)
    pruned = prune(topo) if prune_graph else None
    extra = {"source": space.source, "options": asdict(options)}
    result: dict[str, Any] = {"topology": str(out), "unpruned": statistics(topo)}
    from ..planning.hierarchy import build_tables

    def tables(t: Any) -> Any:
        return build_tables(t.labels, [sorted(s) for s in t.neighbours()])

    with output_folder(out, force=force) as part:
        _write_json(part / "topology.json", to_node_link(topo, extra=extra))
        np.save(part / "regions.npy", topo.labels)
        tables(topo).save(part / "plans.npz")
        render_topology_panels(topo, pruned=pruned).save(part / "topology.png", format="PNG")
        if pruned is not None:
            _write_json(part / "topology_pruned.json", to_node_link(pruned, extra=extra))
            np.save(part / "regions_pruned.npy", pruned.labels)
            tables(pruned).save(part / "plans_pruned.npz")
            result["pruned"] = statistics(pruned)
    return result


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def export_ground_truth_map(world: World, out: Path, *, resolution: float, force: bool) -> Path:
    """Write a world's ground-truth C-space as a map folder (free where the robot can reach
    and stand, occupied elsewhere; everything explored), for extract-topology and Nav2."""
    from ..render import render_map
    from ..sim.raster import reachable_free, world_grid_spec

    spec = world_grid_spec(world, resolution)
    free = reachable_free(world, spec)
    grid = OccupancyGrid(spec, gamma=1.0)
    grid.set_log_odds(np.where(free, -12.0, 12.0), np.ones(spec.shape, dtype=bool))
    metadata = {
        "world": world.name,
        "poses": "ground truth",
        "sensor": "ground truth",
        "resolution": resolution,
        "thrunmap": __version__,
    }
    picture = render_map(grid.probabilities, grid.explored)
    write_map_folder(out, grid, metadata, picture, None, force=force)
    return out
