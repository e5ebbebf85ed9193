"""Stages around topological maps: extract-topology, ground-truth map export."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import ThrunmapError
from ..geometry import MIN_MAP_RESOLUTION, GridSpec
from ..io.maps import read_grey_image, read_map, read_map_server
from ..io.topology import TopologyStatistics, node_link_data, write_topology
from ..mapping.occupancy import OccupancyGrid
from ..sim.world import World
from ..topology import TopologyOptions, TopoMap, extract_topology, prune, statistics
from ._files import check_outputs, output_folder, write_map_folder


@dataclass(frozen=True)
class FreeSpace:
    """A free-space mask with its grid geometry.

    Attributes
    ----------
    free : (rows, cols) ndarray of bool
        True = free, row 0 at the lowest y.
    spec : GridSpec
        The grid's geometry (metres, world frame), of the mask's shape.
    source : str
        The map it was read from.
    """

    free: NDArray[np.bool_]
    spec: GridSpec
    source: str


@dataclass(frozen=True)
class TopologyReport:
    """What extract-topology made: the folder and the statistics of each topology.

    Attributes
    ----------
    topology : str
        The folder written.
    unpruned : TopologyStatistics
        The figures of the topology as extracted.
    pruned : TopologyStatistics or None
        The figures of the pruned one, with ``--prune``.
    """

    topology: str
    unpruned: TopologyStatistics
    pruned: TopologyStatistics | None = None

    def as_dict(self) -> dict[str, Any]:
        """Return the report as a JSON object (``extract-topology --json``).

        Returns
        -------
        dict of str to Any
            ``topology``, ``unpruned`` and (with ``--prune``) ``pruned``, the statistics
            serialised as in ``topology.json``.
        """
        out: dict[str, Any] = {"topology": self.topology, "unpruned": self.unpruned.as_dict()}
        if self.pruned is not None:
            out["pruned"] = self.pruned.as_dict()
        return out


def load_free_space(
    path: Path,
    *,
    threshold: float = 0.5,
    resolution: float | None = None,
    free_level: int = 250,
) -> FreeSpace:
    """Read the free space of a map folder, a map_server yaml or an image.

    In a map folder, the explored cells with P(occupied) below ``threshold`` are free (a folder
    with only ``map.yaml`` and its image is read as map_server files); in a map_server yaml,
    its free cells (unknown counts as occupied); in an image, grey values of at least
    ``free_level`` (``resolution`` m per pixel must be given).

    Parameters
    ----------
    path : Path
        A map folder, a map_server yaml, or an image.
    threshold : float
        A map folder's explored cells below this P(occupied) are free.
    resolution : float, optional
        Metres per pixel of an image (its origin is (0, 0)).
    free_level : int
        An image's grey values of at least this are free.

    Returns
    -------
    FreeSpace
        The mask (row 0 at the lowest y), its grid geometry and the path it came from.

    Raises
    ------
    ThrunmapError
        The path does not exist; the map folder or yaml is damaged (see
        :func:`~thrunmap.io.maps.read_map`, :func:`~thrunmap.io.maps.read_map_server`); an
        image has no ``resolution``, one finer than
        :data:`~thrunmap.geometry.MIN_MAP_RESOLUTION`, or is unreadable, empty or larger than
        :data:`~thrunmap.geometry.MAX_GRID_CELLS` pixels.
    """
    if not path.exists():
        raise ThrunmapError(
            f"Map '{path}' does not exist; give a map folder, a map_server yaml or an image."
        )
    if path.is_dir():
        if not (path / "map.npz").exists() and (path / "map.yaml").exists():
            spec, tri = read_map_server(path / "map.yaml")  # a map_server folder (map_saver)
            return FreeSpace(tri == 0, spec, str(path))
        data = read_map(path)
        free = data.explored & (data.probabilities < threshold)
        return FreeSpace(free, data.spec, str(path))
    if path.suffix.lower() in (".yaml", ".yml"):
        spec, tri = read_map_server(path)
        return FreeSpace(tri == 0, spec, str(path))
    if resolution is None:
        raise ThrunmapError(f"Map '{path}' is an image: pass --resolution (metres per pixel).")
    if not (math.isfinite(resolution) and resolution >= MIN_MAP_RESOLUTION):
        raise ThrunmapError(
            f"Map '{path}': --resolution {resolution:g} m per pixel is finer than "
            f"{MIN_MAP_RESOLUTION:g} m; give the image's metres per pixel (e.g. 0.05)."
        )
    grey = read_grey_image(path)
    free = np.ascontiguousarray(grey[::-1] >= free_level)
    return FreeSpace(free, GridSpec(resolution, 0.0, 0.0, *free.shape), str(path))


def extract_topology_files(
    space: FreeSpace,
    out: Path,
    options: TopologyOptions,
    *,
    prune_graph: bool,
    force: bool,
    largest_only: bool = True,
    progress: Callable[[float], None] | None = None,
) -> TopologyReport:
    """Extract the topology of ``space`` and write the topology folder ``out``.

    Writes topology.json (node-link), regions.npy, plans.npz (the plan tables),
    topology.png (Fig. 13 a-f), and with ``prune_graph`` the pruned ones too
    (:mod:`thrunmap.io.topology`).

    Parameters
    ----------
    space : FreeSpace
        The free space and its grid.
    out : Path
        The folder to write (atomically).
    options : TopologyOptions
        The extraction options.
    prune_graph : bool
        Also prune ([Thr98] Table 3).
    force : bool
        Replace ``out`` if it exists.
    largest_only : bool
        Keep only the largest connected part of free space (a built map's specks of free
        space beyond its walls are no places to plan through).
    progress : callable, optional
        Called with the fraction done (0 to 1) after each step: the extraction, the
        pruning, the plan tables and pictures.

    Returns
    -------
    TopologyReport
    """
    from ..planning.hierarchy import build_tables
    from ..render import render_topology_panels

    def tick(done: float) -> None:
        if progress is not None:
            progress(done)

    check_outputs(out, force=force)
    topo = extract_topology(space.free, space.spec, options=options, largest_only=largest_only)
    tick(0.6)
    pruned = prune(topo, room_area=options.room_area) if prune_graph else None
    tick(0.7)
    option_values = asdict(options)

    def write(folder: Path, t: TopoMap, stats: TopologyStatistics, *, is_pruned: bool) -> None:
        doc = node_link_data(
            t.labels, t.spec, t.lines, statistics=stats, source=space.source, options=option_values
        )
        tables = build_tables(t.labels, [sorted(s) for s in t.neighbours()])
        write_topology(folder, doc, t.labels, tables, pruned=is_pruned)

    stats = statistics(topo)
    pruned_stats = statistics(pruned) if pruned is not None else None
    with output_folder(out, force=force) as part:
        write(part, topo, stats, is_pruned=False)
        render_topology_panels(topo, pruned=pruned).save(part / "topology.png", format="PNG")
        tick(0.9)
        if pruned is not None and pruned_stats is not None:
            write(part, pruned, pruned_stats, is_pruned=True)
        tick(1.0)
    return TopologyReport(str(out), stats, pruned_stats)


def export_ground_truth_map(world: World, out: Path, *, resolution: float, force: bool) -> Path:
    """Write a world's ground-truth C-space as a map folder, for extract-topology and Nav2.

    Free where the robot can reach and stand, occupied elsewhere; everything explored.

    Parameters
    ----------
    world : World
        The simulated world.
    out : Path
        The map folder to write.
    resolution : float
        Cell size, metres.
    force : bool
        Replace an existing ``out``.

    Returns
    -------
    Path
        ``out``.
    """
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
