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
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol, TypedDict, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..geometry import GridSpec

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
    """

    spec: GridSpec
    labels: NDArray[np.int32]
    nodes: tuple[NodeRecord, ...]
    links: tuple[LinkRecord, ...]
    statistics: TopologyStatistics

    @property
    def regions(self) -> int:
        """Number of regions (graph nodes)."""
        return len(self.nodes)

    @property
    def neighbours(self) -> list[list[int]]:
        """Adjacent regions of every region, each list sorted ascending."""
        out: list[set[int]] = [set() for _ in range(len(self.nodes))]
        for link in self.links:
            a, b = int(link["source"]), int(link["target"])
            out[a].add(b)
            out[b].add(a)
        return [sorted(s) for s in out]


def read_topology(folder: Path, *, pruned: bool = False) -> Topology:
    """Read a topology folder written by ``thrunmap extract-topology``.

    Parameters
    ----------
    folder : Path
        The topology folder.
    pruned : bool
        Read the pruned topology (``topology_pruned.json``, ``regions_pruned.npy``).

    Returns
    -------
    Topology

    Raises
    ------
    TopologyFormatError
        The files are missing, unreadable, or the regions do not match the graph.
    """
    graph_name, regions_name, _ = _names(pruned)
    meta_path, labels_path = folder / graph_name, folder / regions_name
    if not meta_path.exists() or not labels_path.exists():
        hint = " (extract it with --prune)" if pruned else ""
        raise TopologyFormatError(
            f"'{folder}' has no {meta_path.name} and {labels_path.name}; give a folder written "
            f"by 'thrunmap extract-topology'{hint}."
        )
    try:
        meta = json.loads(meta_path.read_text())
        labels = np.load(labels_path)
        resolution = float(meta["graph"]["resolution"])
        origin = (float(meta["graph"]["origin"][0]), float(meta["graph"]["origin"][1]))
        nodes = tuple(meta["nodes"])
        links = tuple(meta["links"])
        n = len(nodes)
        for link in links:
            a, b = int(link["source"]), int(link["target"])
            if not (0 <= a < n and 0 <= b < n):
                raise IndexError(f"link {a}-{b} beyond the {n} nodes")
        statistics = TopologyStatistics(**meta["graph"]["statistics"])
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise TopologyFormatError(f"Topology '{folder}' cannot be read ({err}).") from err
    if labels.ndim != 2 or int(labels.max(initial=-1)) >= n:
        raise TopologyFormatError(
            f"Topology '{folder}': {labels_path.name} does not match {meta_path.name} "
            "(regions beyond the graph's nodes); extract the topology again."
        )
    spec = GridSpec(resolution, origin[0], origin[1], labels.shape[0], labels.shape[1])
    return Topology(spec, labels.astype(np.int32), nodes, links, statistics)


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


def read_plan_tables(folder: Path, *, pruned: bool = False) -> PlanTables | None:
    """Read ``plans.npz`` (``plans_pruned.npz`` with ``pruned``) from a topology folder.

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
        The file is no thrunmap plan table.
    """
    path = folder / _names(pruned)[2]
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            if str(z["format"]) != PLANS_FORMAT:
                raise TopologyFormatError(f"'{path}' is not a thrunmap plan table ({PLANS_FORMAT})")
            po, pr = z["plan_offsets"], z["plan_regions"]
            plans = {
                (int(a), int(b)): pr[po[i] : po[i + 1]].tolist()
                for i, (a, b) in enumerate(z["pairs"])
            }
            co, cells, nxt = z["cell_offsets"], z["cells"], z["next"]
            moves = {
                (int(t[0]), int(t[1]), int(t[2])): (
                    cells[co[i] : co[i + 1]],
                    nxt[co[i] : co[i + 1]],
                )
                for i, t in enumerate(z["triples"])
            }
    except (OSError, ValueError, KeyError) as err:
        raise TopologyFormatError(f"Plan table '{path}' cannot be read ({err}).") from err
    return PlanTables(plans, moves)
