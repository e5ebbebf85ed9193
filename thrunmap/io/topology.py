"""The topology folder format, writer and reader side by side (docs/topology.md).

A folder holds ``topology.json`` (networkx node-link data of an undirected multigraph),
``regions.npy`` (int32 region id per cell, row 0 at the lowest y, -1 outside free space) and
``plans.npz`` (every hop-count region plan and every triplet plan, ``thrunmap-plans/1``);
``--prune`` adds the same three with a ``_pruned`` suffix.

This module is below the topology and planning layers: it works on arrays and on the records
defined here (``NodeRecord``, ``LinkRecord``, ``TopologyStatistics``, ``PlanTables``);
critical lines come in through the ``LineLike`` protocol, which
``thrunmap.topology.CriticalLine`` satisfies.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol, TypedDict, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..geometry import MIN_MAP_RESOLUTION, GridSpec
from ._text import load_npy, load_npz

__all__ = [
    "PLANS_FORMAT",
    "GraphRecord",
    "LineLike",
    "LinkRecord",
    "NodeLinkDoc",
    "NodeRecord",
    "PlanTables",
    "Topology",
    "TopologyFormatError",
    "TopologyStatistics",
    "node_link_data",
    "read_plan_tables",
    "read_topology",
    "write_plan_tables",
    "write_topology",
]

PLANS_FORMAT = "thrunmap-plans/1"


class TopologyFormatError(ThrunmapError):
    """A topology folder or plan table is missing, malformed, or does not fit."""


class NodeRecord(TypedDict):
    """One region in ``topology.json``: id, cells, area (m^2), centroid (x, y) in metres."""

    id: int
    cells: int
    area: float
    centroid: list[float]


class LinkRecord(TypedDict):
    """One critical line in ``topology.json``, lengths in metres, world frame.

    Attributes
    ----------
    source, target : int
        The two regions it separates, ``source`` < ``target``.
    key : int
        The multigraph key (0, 1, ... for parallel lines between the same two regions).
    critical_point : list of float
        (x, y), metres.
    ends : list of list of float
        The line's two ends, ((x, y), (x, y)), metres.
    width : float
        Distance between the two basis points, metres.
    """

    source: int
    target: int
    key: int
    critical_point: list[float]
    ends: list[list[float]]
    width: float


class StatisticsRecord(TypedDict):
    """``graph.statistics`` of ``topology.json`` (see :class:`TopologyStatistics`)."""

    regions: int
    edges: int
    cycles: int
    components: int
    triplets: int
    critical_lines: int
    mean_plan_regions: float


class GraphRecord(TypedDict):
    """``graph`` of ``topology.json``: the grid, the figures and where they came from.

    Attributes
    ----------
    resolution : float
        Cell size, metres.
    origin : list of float
        (x, y) of cell (0, 0)'s lower-left corner, metres, world frame.
    statistics : StatisticsRecord
        The topology's figures.
    source : str
        The map it came from.
    options : dict of str to float
        The extraction options.
    """

    resolution: float
    origin: list[float]
    statistics: StatisticsRecord
    source: str
    options: dict[str, float]


class NodeLinkDoc(TypedDict):
    """All of ``topology.json``: ``networkx.node_link_graph(doc, edges="links")`` reads it."""

    directed: bool
    multigraph: bool
    graph: GraphRecord
    nodes: list[NodeRecord]
    links: list[LinkRecord]


@dataclass(frozen=True)
class TopologyStatistics:
    """The figures of a topology ([Thr98] Tables 2 and 3, docs/topology.md).

    Attributes
    ----------
    regions, edges, cycles, components : int
        Nodes, edges, independent cycles (edges - nodes + components) and connected
        components of the region graph.
    triplets : int
        Distinct triples <T_i, T_i+1, T_i+2> the hop-count plans between all pairs use.
    critical_lines : int
        Critical lines (equal to ``edges``).
    mean_plan_regions : float
        Mean hop-count plan length in regions over ordered pairs of distinct regions.
    """

    regions: int
    edges: int
    cycles: int
    components: int
    triplets: int
    critical_lines: int
    mean_plan_regions: float

    def as_dict(self) -> StatisticsRecord:
        """Return the record as written in ``graph.statistics`` and printed by ``--json``."""
        return cast(StatisticsRecord, asdict(self))


class LineLike(Protocol):
    """What the writer needs of a critical line (metres, world frame)."""

    @property
    def regions(self) -> tuple[int, int]:
        """The two regions the line separates, smaller id first."""
        ...

    @property
    def critical_point(self) -> tuple[float, float]:
        """The critical point (x, y), metres, world frame."""
        ...

    @property
    def ends(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The line's two ends, ((x, y), (x, y)), metres, world frame."""
        ...

    @property
    def width(self) -> float:
        """Distance between the two basis points, metres."""
        ...


def node_link_data(
    labels: NDArray[np.int32],
    spec: GridSpec,
    lines: Sequence[LineLike],
    *,
    statistics: TopologyStatistics,
    source: str,
    options: dict[str, float],
) -> NodeLinkDoc:
    """Describe a topology as networkx node-link data (an undirected multigraph).

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space; regions are numbered densely from 0.
    spec : GridSpec
        The grid's geometry (metres, world frame).
    lines : sequence of LineLike
        The critical lines, one link each, in order (parallel lines get keys 0, 1, ...).
    statistics : TopologyStatistics
        Stored as ``graph.statistics``.
    source : str
        The map the topology came from.
    options : dict of str to float
        The extraction options.

    Returns
    -------
    NodeLinkDoc
        Nodes with ``cells``, ``area`` (m^2) and ``centroid`` (m, the mean of the region's
        cell centres); links with ``critical_point``, ``ends`` and ``width`` (m).
    """
    n = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
    cells = np.bincount(labels[labels >= 0], minlength=n)
    inside = labels >= 0
    rows, cols = np.nonzero(inside)
    sum_r = np.bincount(labels[inside], weights=rows, minlength=n)
    sum_c = np.bincount(labels[inside], weights=cols, minlength=n)
    centre = spec.points_from_cells(
        np.stack([sum_r[:n] / np.maximum(cells[:n], 1), sum_c[:n] / np.maximum(cells[:n], 1)], 1)
    ).tolist()
    nodes = [
        NodeRecord(
            id=i,
            cells=int(cells[i]),
            area=float(cells[i] * spec.resolution**2),
            centroid=centre[i],
        )
        for i in range(n)
    ]
    keys: dict[tuple[int, int], int] = {}
    links = []
    for line in lines:
        a, b = line.regions
        k = keys.get((a, b), 0)
        keys[(a, b)] = k + 1
        links.append(
            LinkRecord(
                source=a,
                target=b,
                key=k,
                critical_point=list(line.critical_point),
                ends=[list(e) for e in line.ends],
                width=line.width,
            )
        )
    graph = GraphRecord(
        resolution=spec.resolution,
        origin=[spec.origin_x, spec.origin_y],
        statistics=statistics.as_dict(),
        source=source,
        options=options,
    )
    return NodeLinkDoc(directed=False, multigraph=True, graph=graph, nodes=nodes, links=links)


def _names(pruned: bool) -> tuple[str, str, str]:
    """File names of the graph, the regions and the plan tables."""
    suffix = "_pruned" if pruned else ""
    return f"topology{suffix}.json", f"regions{suffix}.npy", f"plans{suffix}.npz"


def write_topology(
    folder: Path,
    doc: NodeLinkDoc,
    labels: NDArray[np.int32],
    tables: PlanTables,
    *,
    pruned: bool = False,
) -> None:
    """Write ``topology.json``, ``regions.npy`` and ``plans.npz`` into ``folder``.

    With ``pruned``, the ``_pruned`` ones.

    Parameters
    ----------
    folder : Path
        An existing folder (the caller makes the write atomic).
    doc : NodeLinkDoc
        From :func:`node_link_data`.
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    tables : PlanTables
        The topology's hop-count plans and triplet plans.
    pruned : bool
        Write the pruned files.
    """
    graph, regions, _ = _names(pruned)
    (folder / graph).write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    np.save(folder / regions, labels)
    write_plan_tables(folder, tables, pruned=pruned)


@dataclass(frozen=True)
class PlanTables:
    """Every region plan and every triplet plan of a topology, pre-computed.

    A query is then a table look-up ([Thr98] section 3.2).

    Attributes
    ----------
    plans : dict of (int, int) to list of int
        ``plans[(a, b)]``: the region sequence from region a to region b.
    moves : dict of (int, int, int) to ((K,) ndarray of int64, (K,) ndarray of int64)
        For each triple of those plans: the cells of its first region (row-major indices,
        ascending) and the cell steepest descent moves to from each (itself where none
        descends).
    """

    plans: dict[tuple[int, int], list[int]]
    moves: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.int64]]]


def write_plan_tables(folder: Path, tables: PlanTables, *, pruned: bool = False) -> None:
    """Write ``plans.npz`` (``plans_pruned.npz`` with ``pruned``) into ``folder``.

    Parameters
    ----------
    folder : Path
        An existing folder.
    tables : PlanTables
        The tables, stored flat (``thrunmap-plans/1``: pairs, plan regions and offsets;
        triples, cells, next cells and offsets).
    pruned : bool
        Write the pruned file.
    """
    pairs = sorted(tables.plans)
    flat = [r for p in pairs for r in tables.plans[p]]
    offsets = np.cumsum([0] + [len(tables.plans[p]) for p in pairs])
    triples = sorted(tables.moves)
    cells = [tables.moves[t][0] for t in triples]
    nexts = [tables.moves[t][1] for t in triples]
    cell_offsets = np.cumsum([0] + [len(c) for c in cells])
    np.savez_compressed(
        folder / _names(pruned)[2],
        format=np.array(PLANS_FORMAT),
        pairs=np.array(pairs, dtype=np.int32).reshape(-1, 2),
        plan_regions=np.array(flat, dtype=np.int32),
        plan_offsets=offsets.astype(np.int64),
        triples=np.array(triples, dtype=np.int32).reshape(-1, 3),
        cells=np.concatenate(cells).astype(np.int64) if cells else np.zeros(0, np.int64),
        next=np.concatenate(nexts).astype(np.int64) if nexts else np.zeros(0, np.int64),
        cell_offsets=cell_offsets.astype(np.int64),
    )


@dataclass(frozen=True)
class Topology:
    """A topology folder read back (:func:`read_topology`).

    Attributes
    ----------
    spec : GridSpec
        The grid's geometry (metres, world frame); its shape is that of ``labels``.
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    nodes : tuple of NodeRecord
        One per region, in id order.
    links : tuple of LinkRecord
        One per critical line.
    statistics : TopologyStatistics
        As stored by extract-topology.
    tables : PlanTables or None
        The plan tables of ``plans.npz`` (``plans_pruned.npz``), checked against the regions
        and the graph; None when the folder has none.
    """

    spec: GridSpec
    labels: NDArray[np.int32]
    nodes: tuple[NodeRecord, ...]
    links: tuple[LinkRecord, ...]
    statistics: TopologyStatistics
    tables: PlanTables | None = field(default=None, repr=False, compare=False)

    @property
    def regions(self) -> int:
        """Number of regions (graph nodes)."""
        return len(self.nodes)

    @property
    def neighbours(self) -> list[list[int]]:
        """Adjacent regions of every region, each list sorted ascending."""
        return _neighbours(len(self.nodes), self.links)


def _neighbours(n: int, links: Sequence[LinkRecord]) -> list[list[int]]:
    """Adjacent regions of every region, each list sorted ascending."""
    out: list[set[int]] = [set() for _ in range(n)]
    for link in links:
        a, b = int(link["source"]), int(link["target"])
        out[a].add(b)
        out[b].add(a)
    return [sorted(s) for s in out]


_AGAIN = "extract the topology again with 'thrunmap extract-topology'"


def read_topology(folder: Path, *, pruned: bool = False) -> Topology:
    """Read a topology folder written by ``thrunmap extract-topology``, every file checked.

    The folder's unpruned files (``topology.json``, ``regions.npy``, ``plans.npz``) are
    always checked, with ``pruned`` the pruned ones too and that they cover the same grid.

    Parameters
    ----------
    folder : Path
        The topology folder.
    pruned : bool
        Read the pruned topology (``topology_pruned.json``, ``regions_pruned.npy``,
        ``plans_pruned.npz``).

    Returns
    -------
    Topology
        With the plan tables when the folder has them.

    Raises
    ------
    TopologyFormatError
        A file is missing, unreadable or damaged; ``topology.json`` lacks a key or holds a
        value of the wrong type, a number that is not finite or a region id out of range;
        ``regions.npy`` is not a 2-D integer array, has ids beyond the graph's nodes, or
        does not match the nodes' cells, areas and centroids; the plan tables do not fit the
        regions and the graph; the pruned regions do not cover the unpruned ones' grid.
    """
    folder = Path(folder)
    base = _read_part(folder, pruned=False)
    if not pruned:
        return base
    graph_name, regions_name, _ = _names(True)
    if not (folder / graph_name).exists() or not (folder / regions_name).exists():
        raise TopologyFormatError(
            f"'{folder}' has no {graph_name} and {regions_name}; extract it with --prune "
            "('thrunmap extract-topology --prune')."
        )
    top = _read_part(folder, pruned=True)
    _check_pruned(folder, base, top)
    return top


def read_plan_tables(folder: Path, *, pruned: bool = False) -> PlanTables | None:
    """Read ``plans.npz`` (``plans_pruned.npz`` with ``pruned``) from a topology folder.

    The tables are checked against the folder's regions and graph (:func:`read_topology`
    reads them; its ``tables`` are the same).

    Parameters
    ----------
    folder : Path
        The topology folder.
    pruned : bool
        Read the pruned tables.

    Returns
    -------
    PlanTables or None
        None when the folder has no such file (written before the tables existed).

    Raises
    ------
    TopologyFormatError
        The folder is no topology (see :func:`read_topology`), or the file is no thrunmap
        plan table or does not fit the regions and the graph.
    """
    return read_topology(folder, pruned=pruned).tables


def _read_part(folder: Path, *, pruned: bool) -> Topology:
    """Read and check one topology of a folder (the unpruned or the pruned one)."""
    graph_name, regions_name, plans_name = _names(pruned)
    meta_path, labels_path, plans_path = (
        folder / graph_name,
        folder / regions_name,
        folder / plans_name,
    )
    if not meta_path.exists() or not labels_path.exists():
        raise TopologyFormatError(
            f"'{folder}' has no {meta_path.name} and {labels_path.name}; give a folder written "
            "by 'thrunmap extract-topology'."
        )
    resolution, origin, nodes, links, stats = _read_graph(meta_path)
    labels = _read_labels(labels_path)
    spec = GridSpec(resolution, origin[0], origin[1], labels.shape[0], labels.shape[1])
    _check_labels(labels, spec, nodes, links, labels_path, meta_path)
    neighbours = _neighbours(len(nodes), links)
    tables = (
        _read_tables(plans_path, labels, labels_path, neighbours) if plans_path.exists() else None
    )
    return Topology(spec, labels, nodes, links, stats, tables)


def _graph_error(path: Path, why: str) -> TopologyFormatError:
    return TopologyFormatError(f"Topology '{path}' {why}; {_AGAIN}.")


def _read_graph(
    path: Path,
) -> tuple[
    float, tuple[float, float], tuple[NodeRecord, ...], tuple[LinkRecord, ...], TopologyStatistics
]:
    """Read and check ``topology.json``: types, finiteness, ids and the figures' counts."""

    def bad(why: str) -> TopologyFormatError:
        return _graph_error(path, why)

    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise bad(f"is not JSON (line {err.lineno}: {err.msg})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise bad(f"cannot be read ({err})") from None

    def obj(value: Any, what: str, keys: Sequence[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise bad(f"has {what} that is not a JSON object")
        for key in keys:
            if key not in value:
                raise bad(f"has no '{key}' in {what}")
        return value

    def integer(value: Any, what: str, low: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(f"has {what} {value!r}, not an integer")
        if value < low:
            raise bad(f"has {what} {value}, below {low}")
        return value

    def number(value: Any, what: str, low: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad(f"has {what} {value!r}, not a number")
        if not math.isfinite(value):
            raise bad(f"has {what} {value!r}, not finite")
        if low is not None and value < low:
            raise bad(f"has {what} {value:g}, below {low:g}")
        return float(value)

    def point(value: Any, what: str) -> list[float]:
        if not isinstance(value, list) or len(value) != 2:
            raise bad(f"has {what} {value!r}, not a point [x, y]")
        return [number(v, what) for v in value]

    def array(value: Any, what: str) -> list[Any]:
        if not isinstance(value, list):
            raise bad(f"has '{what}' that is not a list")
        return value

    doc = obj(doc, "the document", ("directed", "multigraph", "graph", "nodes", "links"))
    if doc["directed"] is not False or doc["multigraph"] is not True:
        raise bad(
            f"is not an undirected multigraph (directed {doc['directed']!r}, multigraph "
            f"{doc['multigraph']!r})"
        )
    graph = obj(doc["graph"], "'graph'", ("resolution", "origin", "statistics"))
    resolution = number(graph["resolution"], "graph resolution")
    if resolution < MIN_MAP_RESOLUTION:
        raise bad(f"has graph resolution {resolution:g} m, below {MIN_MAP_RESOLUTION:g} m")
    ox, oy = point(graph["origin"], "graph origin")
    stat_fields = [f.name for f in fields(TopologyStatistics)]
    raw_stats = obj(graph["statistics"], "'graph.statistics'", stat_fields)
    counts = {
        name: integer(raw_stats[name], f"statistics {name}")
        for name in stat_fields
        if name != "mean_plan_regions"
    }
    stats = TopologyStatistics(
        regions=counts["regions"],
        edges=counts["edges"],
        cycles=counts["cycles"],
        components=counts["components"],
        triplets=counts["triplets"],
        critical_lines=counts["critical_lines"],
        mean_plan_regions=number(
            raw_stats["mean_plan_regions"], "statistics mean_plan_regions", 0.0
        ),
    )
    nodes: list[NodeRecord] = []
    for i, raw in enumerate(array(doc["nodes"], "nodes")):
        node = obj(raw, f"node {i}", ("id", "cells", "area", "centroid"))
        if integer(node["id"], f"node {i} id") != i:
            raise bad(f"has node {i} with id {node['id']}; nodes must be numbered 0, 1, ...")
        nodes.append(
            NodeRecord(
                id=i,
                cells=integer(node["cells"], f"node {i} cells"),
                area=number(node["area"], f"node {i} area", 0.0),
                centroid=point(node["centroid"], f"node {i} centroid"),
            )
        )
    n = len(nodes)
    links: list[LinkRecord] = []
    for i, raw in enumerate(array(doc["links"], "links")):
        link = obj(raw, f"link {i}", ("source", "target", "key", "critical_point", "ends", "width"))
        a = integer(link["source"], f"link {i} source")
        b = integer(link["target"], f"link {i} target")
        if a >= n or b >= n or a == b:
            raise bad(f"has link {i} between regions {a} and {b}, not two of its {n} nodes")
        ends = link["ends"]
        if not isinstance(ends, list) or len(ends) != 2:
            raise bad(f"has link {i} ends {ends!r}, not two points")
        links.append(
            LinkRecord(
                source=a,
                target=b,
                key=integer(link["key"], f"link {i} key"),
                critical_point=point(link["critical_point"], f"link {i} critical point"),
                ends=[point(e, f"link {i} end") for e in ends],
                width=number(link["width"], f"link {i} width", 0.0),
            )
        )
    if stats.regions != n or stats.edges != len(links) or stats.critical_lines != len(links):
        raise bad(
            f"has statistics for {stats.regions} regions and {stats.edges} edges but "
            f"{n} nodes and {len(links)} links"
        )
    return resolution, (ox, oy), tuple(nodes), tuple(links), stats


def _read_labels(path: Path) -> NDArray[np.int32]:
    """Read ``regions.npy``: a 2-D integer array of at most MAX_GRID_CELLS cells."""

    def bad(why: str) -> TopologyFormatError:
        return _graph_error(path, why)

    labels = load_npy(path, bad)
    if labels.dtype.kind not in "iu":
        raise bad(f"holds {labels.dtype} values, expected integer region ids")
    if labels.ndim != 2 or labels.shape[0] < 1 or labels.shape[1] < 1:
        raise bad(f"has shape {labels.shape}, expected (rows, cols)")
    low, high = int(labels.min()), int(labels.max())
    if low < -1 or high > np.iinfo(np.int32).max:
        raise bad(f"holds region id {low if low < -1 else high}; ids are -1 (not free) or from 0")
    return labels.astype(np.int32)


def _check_labels(
    labels: NDArray[np.int32],
    spec: GridSpec,
    nodes: Sequence[NodeRecord],
    links: Sequence[LinkRecord],
    labels_path: Path,
    meta_path: Path,
) -> None:
    """Check that the regions are the graph's: ids, cell counts, areas, centroids, lines."""

    def bad(why: str) -> TopologyFormatError:
        return TopologyFormatError(
            f"Topology '{labels_path}' does not match '{meta_path}' ({why}); {_AGAIN}."
        )

    n = len(nodes)
    top = int(labels.max())
    if top >= n:
        raise bad(f"region id {top} beyond the graph's {n} nodes")
    inside = labels >= 0
    counts = np.bincount(labels[inside], minlength=n)
    for i, node in enumerate(nodes):
        if int(counts[i]) != node["cells"]:
            raise bad(f"region {i} has {int(counts[i])} cells, the graph says {node['cells']}")
        if not math.isclose(node["area"], node["cells"] * spec.resolution**2, rel_tol=1e-6):
            raise bad(f"region {i} has area {node['area']:g} m^2 for {node['cells']} cells")
    rows, cols = np.nonzero(inside)
    sums = np.stack(
        [
            np.bincount(labels[inside], weights=rows, minlength=n),
            np.bincount(labels[inside], weights=cols, minlength=n),
        ],
        axis=1,
    )
    centres = spec.points_from_cells(sums / np.maximum(counts, 1)[:, None])
    given = np.array([node["centroid"] for node in nodes], dtype=np.float64).reshape(-1, 2)
    off = np.abs(centres - given).max(axis=1) if n else np.zeros(0)
    if n and float(off.max()) > 1e-6 + 1e-9 * float(np.abs(given).max()):
        i = int(np.argmax(off))
        raise bad(
            f"region {i}'s centroid is {given[i].tolist()}, its cells' is {centres[i].tolist()}"
        )
    r = spec.resolution
    x0, y0 = spec.origin_x - r, spec.origin_y - r
    x1, y1 = spec.origin_x + (spec.cols + 1) * r, spec.origin_y + (spec.rows + 1) * r
    for i, link in enumerate(links):
        for x, y in [link["critical_point"], *link["ends"]]:
            if not (x0 <= x <= x1 and y0 <= y <= y1):
                raise bad(f"link {i} has point ({x:g}, {y:g}) m outside the regions' grid")


def _check_pruned(folder: Path, base: Topology, top: Topology) -> None:
    """Check that the pruned regions merge the unpruned ones on the same grid."""
    names = _names(False)[1], _names(True)[1]

    def bad(why: str) -> TopologyFormatError:
        return TopologyFormatError(
            f"Topology '{folder}': {names[1]} does not match {names[0]} ({why}); {_AGAIN} "
            "with --prune."
        )

    if top.labels.shape != base.labels.shape:
        raise bad(f"{top.labels.shape} cells against {base.labels.shape}")
    a, b = base.spec, top.spec
    if not (
        math.isclose(a.resolution, b.resolution, rel_tol=1e-9)
        and math.isclose(a.origin_x, b.origin_x, rel_tol=1e-9, abs_tol=1e-9)
        and math.isclose(a.origin_y, b.origin_y, rel_tol=1e-9, abs_tol=1e-9)
    ):
        raise bad("another resolution or origin")
    inside = base.labels >= 0
    if not np.array_equal(inside, top.labels >= 0):
        raise bad("other free cells")
    # Each unpruned region lies inside one pruned region.
    first = np.full(base.regions, -1, dtype=np.int64)
    first[base.labels[inside]] = top.labels[inside]
    if not np.array_equal(first[base.labels[inside]], top.labels[inside]):
        raise bad("a region split between two pruned regions")


def _read_tables(
    path: Path, labels: NDArray[np.int32], labels_path: Path, neighbours: list[list[int]]
) -> PlanTables:
    """Read ``plans.npz`` and check it against the regions and the graph.

    Every plan runs from its pair's first region to its second through adjacent regions;
    every triple the plans use has a table; each table covers exactly the cells of its first
    region, and moves each to itself or to one of its eight neighbours in free space.
    """

    def bad(why: str) -> TopologyFormatError:
        return TopologyFormatError(f"Plan table '{path}' {why}; {_AGAIN}.")

    def mismatch(why: str) -> TopologyFormatError:
        return TopologyFormatError(
            f"Plan table '{path}' does not match '{labels_path}' ({why}); {_AGAIN}."
        )

    z = load_npz(path, bad)
    keys = ("format", "pairs", "plan_regions", "plan_offsets", "triples", "cells", "next")
    for key in (*keys, "cell_offsets"):
        if key not in z:
            raise bad(f"has no '{key}' array")
    fmt = z["format"]
    if fmt.dtype.kind != "U" or fmt.shape != () or str(fmt) != PLANS_FORMAT:
        raise bad(f"is not a thrunmap plan table ({PLANS_FORMAT})")
    shapes = {
        "pairs": (None, 2),
        "plan_regions": (None,),
        "plan_offsets": (None,),
        "triples": (None, 3),
        "cells": (None,),
        "next": (None,),
        "cell_offsets": (None,),
    }
    arrays: dict[str, NDArray[np.int64]] = {}
    for key, shape in shapes.items():
        a = z[key]
        if a.dtype.kind not in "iu":
            raise bad(f"has '{key}' of dtype {a.dtype}, expected integers")
        if a.ndim != len(shape) or any(
            s is not None and s != d for s, d in zip(shape, a.shape, strict=True)
        ):
            raise bad(f"has '{key}' of shape {a.shape}")
        arrays[key] = a.astype(np.int64)
    pairs, pr, po = arrays["pairs"], arrays["plan_regions"], arrays["plan_offsets"]
    triples, cells, nxt, co = (
        arrays["triples"],
        arrays["cells"],
        arrays["next"],
        arrays["cell_offsets"],
    )
    n, size, cols = len(neighbours), labels.size, labels.shape[1]

    def offsets(o: NDArray[np.int64], what: str, rows: int, total: int, least: int) -> None:
        if len(o) != rows + 1 or o[0] != 0 or o[-1] != total or (np.diff(o) < least).any():
            raise bad(f"has damaged {what} offsets")

    offsets(po, "plan", len(pairs), len(pr), 1)
    offsets(co, "cell", len(triples), len(cells), 0)
    for key, a in (("pairs", pairs), ("plan_regions", pr), ("triples", triples)):
        if a.size and (int(a.min()) < 0 or int(a.max()) >= n):
            raise bad(f"has '{key}' with regions beyond the graph's {n}")
    if len({(int(a), int(b)) for a, b in pairs}) != len(pairs):
        raise bad("has a region pair twice")
    # Plans: from a to b, each step between adjacent regions.
    if len(pairs) and ((pr[po[:-1]] != pairs[:, 0]).any() or (pr[po[1:] - 1] != pairs[:, 1]).any()):
        raise bad("has a plan that does not run from its first region to its second")
    adjacent = np.zeros((n, n), dtype=bool)
    for region, near in enumerate(neighbours):
        adjacent[region, near] = True
    step = np.ones(len(pr), dtype=bool)
    step[po[:-1]] = False  # the first region of each plan has no step into it
    where = np.flatnonzero(step)
    if where.size and not adjacent[pr[where - 1], pr[where]].all():
        raise bad("has a plan that steps between regions that share no critical line")
    plans = {(int(a), int(b)): pr[po[i] : po[i + 1]].tolist() for i, (a, b) in enumerate(pairs)}
    table_keys = [(int(t[0]), int(t[1]), int(t[2])) for t in triples]
    if len(set(table_keys)) != len(table_keys):
        raise bad("has a triple twice")
    used: set[tuple[int, int, int]] = set()
    for p in plans.values():
        padded = [*p, p[-1]]
        used.update((padded[i], padded[i + 1], padded[i + 2]) for i in range(len(p) - 1))
    missing = used - set(table_keys)
    if missing:
        raise bad(f"has no triplet plan for {min(missing)}, which a plan uses")
    # Tables: each covers its first region's cells, ascending, and moves to neighbours.
    for key, a in (("cells", cells), ("next", nxt)):
        if a.size and (int(a.min()) < 0 or int(a.max()) >= size):
            raise mismatch(f"'{key}' beyond its {size} cells")
    flat = labels.ravel()
    counts = np.bincount(flat[flat >= 0], minlength=n)
    owner = np.repeat(triples[:, 0], np.diff(co))
    rising = np.ones(len(cells), dtype=bool)
    rising[co[:-1][np.diff(co) > 0]] = False  # the first cell of each table
    if (
        (flat[cells] != owner).any()
        or (np.diff(co) != counts[triples[:, 0]]).any()
        or (cells[1:][rising[1:]] <= cells[:-1][rising[1:]]).any()
    ):
        raise mismatch("a triplet plan does not cover the cells of its first region")
    dr = np.abs(nxt // cols - cells // cols)
    dc = np.abs(nxt % cols - cells % cols)
    if (dr > 1).any() or (dc > 1).any() or (flat[nxt] < 0).any():
        raise mismatch("a triplet plan moves to a cell that is no free neighbour")
    moves = {
        t: (cells[co[i] : co[i + 1]], nxt[co[i] : co[i + 1]]) for i, t in enumerate(table_keys)
    }
    return PlanTables(plans, moves)
