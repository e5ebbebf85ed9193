"""Routes for the simulated robot: a tour that covers the world, planned on ground truth.

The robot of the paper explored on its own; until the exploration driver exists, the simulator
drives a tour planned on the ground-truth configuration space: waypoints chosen so that every
reachable place lies within a few metres of one, visited in a short order, joined by shortest
paths that keep away from walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from ..errors import WorldError
from ..geometry import GridSpec
from .raster import distance_field, world_grid_spec
from .world import Obstacles, World

__all__ = ["PlanningGrid", "plan_tour"]

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class PlanningGrid:
    """A grid graph of the places the robot may drive through, for one obstacle state.

    ``clearance`` (rows, cols) metres to the nearest obstacle; ``index`` maps a cell to its node
    (-1 where the robot may not stand); ``length`` and ``cost`` are symmetric sparse graphs
    (8-connected, no corner cutting) weighted by metres and by metres times a wall penalty.

    Attributes
    ----------
    spec : GridSpec
        The grid, world frame, metres.
    clearance : (rows, cols) ndarray of float64
        Distance from each cell centre to the nearest obstacle, metres (capped).
    index : (rows, cols) ndarray of int64
        Node of each cell; -1 where the robot may not stand.
    cells : (N,) ndarray of int64
        Flat cell index of each node (the inverse of ``index``).
    length : (N, N) scipy.sparse.csr_matrix
        Step lengths between neighbouring nodes, metres.
    cost : (N, N) scipy.sparse.csr_matrix
        Step costs, metres times the wall penalty factor.
    """

    spec: GridSpec
    clearance: NDArray[np.float64]
    index: NDArray[np.int64]
    cells: NDArray[np.int64]
    length: sparse.csr_matrix
    cost: sparse.csr_matrix

    @classmethod
    def build(
        cls,
        world: World,
        obstacles: Obstacles,
        *,
        resolution: float,
        margin: float = 0.08,
        preferred: float = 0.7,
        penalty: float = 4.0,
    ) -> PlanningGrid:
        """Build the planning grid of a world for one obstacle state.

        Cells whose clearance is at least robot radius + ``margin`` are drivable; a step
        costs its length times ``1 + penalty * shortfall``, the shortfall being how far (as a
        fraction) the clearance falls below robot radius + ``preferred``.

        Parameters
        ----------
        world : World
            The world (its bounds and robot radius).
        obstacles : Obstacles
            Everything solid, world frame.
        resolution : float
            Cell size, metres.
        margin : float
            Least clearance beyond the robot radius for a drivable cell, metres.
        preferred : float
            Clearance beyond the robot radius below which steps cost more, metres.
        penalty : float
            Cost factor at zero clearance beyond the robot radius, minus one.

        Returns
        -------
        PlanningGrid
            The graph of drivable cells.
        """
        spec = world_grid_spec(world, resolution)
        r = world.robot_radius
        clearance = distance_field(spec, obstacles, max_distance=r + preferred + 1.0)
        ok = clearance >= r + margin
        index = np.full(spec.shape, -1, dtype=np.int64)
        cells = np.flatnonzero(ok)
        index.ravel()[cells] = np.arange(len(cells))
        factor = 1.0 + penalty * np.clip((r + preferred - clearance) / (r + preferred), 0.0, 1.0)
        rows_l, cols_l, w_len, w_cost = [], [], [], []
        h, w = spec.shape
        # Moves right, up, up-right and up-left; the graph is made symmetric afterwards.
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            src_c = slice(0, w - dc) if dc >= 0 else slice(1, w)
            dst_c = slice(dc, w) if dc >= 0 else slice(0, w - 1)
            src = (slice(0, h - dr), src_c)
            dst = (slice(dr, h), dst_c)
            a = ok[src] & ok[dst]
            if dr and dc:  # no corner cutting: both orthogonal neighbours must be free too
                a &= ok[(dst[0], src_c)] & ok[(src[0], dst_c)]
            step = _SQRT2 if dr and dc else 1.0
            i = index[src][a]
            j = index[dst][a]
            f = (factor[src][a] + factor[dst][a]) / 2
            rows_l.append(i)
            cols_l.append(j)
            w_len.append(np.full(len(i), step * resolution))
            w_cost.append(step * resolution * f)
        i = np.concatenate(rows_l)
        j = np.concatenate(cols_l)
        n = len(cells)

        def sym(weights: list[NDArray[np.float64]]) -> sparse.csr_matrix:
            wv = np.concatenate(weights)
            return sparse.csr_matrix(
                (np.concatenate([wv, wv]), (np.concatenate([i, j]), np.concatenate([j, i]))),
                shape=(n, n),
            )

        return cls(spec, clearance, index, cells, sym(w_len), sym(w_cost))

    def node_near(self, x: float, y: float, *, within: float = 1.0) -> int:
        """Return the drivable node nearest to the point, within ``within`` metres; -1 if none.

        Parameters
        ----------
        x, y : float
            The point, world frame, metres.
        within : float
            Search radius, metres (a square window of cells).

        Returns
        -------
        int
            The node, or -1 when no drivable cell lies in the window.
        """
        r, c = self.spec.cell_from_point(x, y)
        k = math.ceil(within / self.spec.resolution)
        r0, r1 = max(0, r - k), min(self.spec.rows, r + k + 1)
        c0, c1 = max(0, c - k), min(self.spec.cols, c + k + 1)
        window = self.index[r0:r1, c0:c1]
        if not (window >= 0).any():
            return -1
        rr, cc = np.nonzero(window >= 0)
        d = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
        best = int(np.argmin(d))
        return int(window[rr[best], cc[best]])

    def xy(self, nodes: NDArray[np.int64]) -> NDArray[np.float64]:
        """Return the world coordinates of node centres.

        Parameters
        ----------
        nodes : (K,) ndarray of int64
            Nodes of the graph.

        Returns
        -------
        (K, 2) ndarray of float64
            Their cell centres, world frame, metres.
        """
        flat = self.cells[nodes]
        rows, cols = np.divmod(flat, self.spec.cols)
        return self.spec.points_from_cells(np.stack([rows, cols], axis=1))

    def path(self, start: int, goal: int) -> NDArray[np.float64] | None:
        """Return the cheapest path between two nodes as (K, 2) points, or None if unreachable.

        Parameters
        ----------
        start, goal : int
            Nodes of the graph.

        Returns
        -------
        (K, 2) ndarray of float64 or None
            Cell centres from ``start`` to ``goal``, world frame, metres, by ``cost``.
        """
        # A search bounded by a few times the straight-line distance settles most legs in a
        # small part of a large grid; only when that fails does the search cover everything.
        a, b = self.xy(np.array([start, goal], dtype=np.int64))
        bound = 5.0 * (3.0 + float(np.hypot(*(a - b))))
        for limit in (bound, np.inf):
            # ``cost`` is symmetric: a directed search over it is the undirected one, without
            # the transposed copy scipy makes for an undirected search (most of a short leg's
            # time on a large grid).
            _, pred = dijkstra(
                self.cost, directed=True, indices=start, return_predecessors=True, limit=limit
            )
            if start == goal or pred[goal] >= 0:
                break
        else:
            return None
        nodes = [goal]
        while nodes[-1] != start:
            nodes.append(int(pred[nodes[-1]]))
        return self.xy(np.array(nodes[::-1], dtype=np.int64))


def _tour_order(dist: NDArray[np.float64]) -> list[int]:
    """Visiting order from waypoint 0: nearest neighbour, then 2-opt on the open path."""
    k = len(dist)
    order = [0]
    left = set(range(1, k))
    while left:
        last = order[-1]
        nxt = min(left, key=lambda j: (dist[last, j], j))
        order.append(nxt)
        left.remove(nxt)
    route = np.array(order)
    improved = True
    passes = 0
    while improved and passes < 50:
        improved = False
        passes += 1
        for a in range(1, k - 1):
            # Reverse route[a:b+1]: gain from replacing edges (a-1,a),(b,b+1) with (a-1,b),(a,b+1).
            b = np.arange(a + 1, k)
            p, q = route[a - 1], route[a]
            rb = route[b]
            nb = np.where(b + 1 < k, route[np.minimum(b + 1, k - 1)], -1)
            old = dist[p, q] + np.where(nb >= 0, dist[rb, np.maximum(nb, 0)], 0.0)
            new = dist[p, rb] + np.where(nb >= 0, dist[q, np.maximum(nb, 0)], 0.0)
            gain = old - new
            best = int(np.argmax(gain))
            if gain[best] > 1e-9:
                bb = b[best]
                route[a : bb + 1] = route[a : bb + 1][::-1].copy()
                improved = True
    return [int(v) for v in route]


def start_grid(world: World, *, resolution: float = 0.1) -> tuple[PlanningGrid, int]:
    """Build the planning grid of a world at time 0 and find the start's node in it.

    Parameters
    ----------
    world : World
        The world, planned on its ground truth at time 0.
    resolution : float
        Cell size, metres (raised for large worlds to keep the grid near 400,000 cells).

    Returns
    -------
    grid : PlanningGrid
        The planning grid.
    start : int
        The drivable node nearest the start.

    Raises
    ------
    WorldError
        When no drivable place lies within 1 m of the start.
    """
    area = (lambda b: (b[2] - b[0]) * (b[3] - b[1]))(world.bounds())
    resolution = max(resolution, math.sqrt(area / 400_000.0))
    grid = PlanningGrid.build(world, world.obstacles(0.0), resolution=resolution)
    start = grid.node_near(world.start.x, world.start.y, within=1.0)
    if start < 0:
        raise WorldError(
            f"World '{world.name}': no drivable place within 1 m of the start "
            f"({world.start.x:.2f}, {world.start.y:.2f}); move the start into open space."
        )
    return grid, start


def plan_tour(
    world: World,
    *,
    resolution: float = 0.1,
    cover: float = 2.5,
    waypoint_clearance: float = 0.35,
) -> tuple[PlanningGrid, list[int]]:
    """Plan a tour: waypoint nodes from the start, with the planning grid they live in.

    Waypoint nodes of a tour from the start that passes within ``cover`` metres (along the
    floor) of every reachable place, in visiting order, with the planning grid they live in.

    A world's own ``tour`` list, when given, is used as it stands.

    Parameters
    ----------
    world : World
        The world, planned on its ground truth at time 0.
    resolution : float
        Cell size, metres (raised for large worlds to keep the grid near 400,000 cells).
    cover : float
        Largest geodesic distance from a reachable place to the nearest waypoint, metres.
    waypoint_clearance : float
        Least clearance beyond the robot radius for a waypoint, metres.

    Returns
    -------
    grid : PlanningGrid
        The planning grid.
    nodes : list of int
        Waypoint nodes in visiting order, the start first.

    Raises
    ------
    WorldError
        When no drivable place lies within 1 m of the start or of a tour point.
    """
    # Strategy: farthest-point sampling by geodesic distance over the cells with comfortable
    # clearance, one Dijkstra per new waypoint, until every such cell is within `cover`; the
    # waypoints' pairwise geodesic distances then order the visit (nearest neighbour + 2-opt).
    grid, start = start_grid(world, resolution=resolution)
    if world.tour:
        nodes = [start]
        for x, y in world.tour:
            node = grid.node_near(x, y, within=1.0)
            if node < 0:
                raise WorldError(f"World '{world.name}': tour point ({x}, {y}) is not drivable.")
            nodes.append(node)
        return grid, nodes

    reach = dijkstra(grid.length, directed=False, indices=start)
    reachable = np.isfinite(reach)
    clear = grid.clearance.ravel()[grid.cells] >= world.robot_radius + waypoint_clearance
    candidates = reachable & clear
    if not candidates.any():
        candidates = reachable
    # Searches from new waypoints stop at `horizon`: beyond it they cannot change which cells are
    # covered, and waypoint pairs farther apart than that get a straight-line estimate, which is
    # all the visiting order needs.
    horizon = 4.0 * cover
    chosen = [start]
    to_earlier: list[NDArray[np.float64]] = [np.zeros(0)]
    nearest = reach.copy()
    while True:
        masked = np.where(candidates, nearest, -1.0)
        far = int(np.argmax(masked))
        if masked[far] <= cover:
            break
        d = dijkstra(grid.length, directed=False, indices=far, limit=horizon)
        to_earlier.append(d[np.array(chosen)])
        chosen.append(far)
        np.minimum(nearest, d, out=nearest)
    k = len(chosen)
    dist = np.zeros((k, k))
    for i in range(1, k):
        dist[i, :i] = to_earlier[i]
    dist = dist + dist.T
    xy = grid.xy(np.array(chosen, dtype=np.int64))
    straight = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    dist = np.where(np.isfinite(dist), dist, np.maximum(horizon, 1.4 * straight))
    order = _tour_order(dist)
    return grid, [chosen[i] for i in order]
