"""Ground truth on a grid: obstacle grids, configuration-space grids and their statistics.

A cell is an *obstacle* cell when an obstacle comes within half a cell of its centre (so that
walls thinner than a cell still form an unbroken line), and a *C-space occupied* cell when the
robot's centre cannot be placed at the cell's centre: an obstacle lies closer than the robot
radius ([Thr98] section 2.1). Both come from one exact distance field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..geometry import GridSpec
from .world import Obstacles, World

__all__ = [
    "GridStats",
    "cspace_grid",
    "distance_field",
    "grid_stats",
    "independent_cycles",
    "obstacle_grid",
    "reachable_free",
    "world_grid_spec",
]

# 4-connectivity for free space (8-connected moves without corner cutting reach exactly the
# 4-connected component), and its dual, 8-connectivity, for what is not free.
_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)
_EPS = 1e-9


def world_grid_spec(world: World, resolution: float, *, margin: float = 0.5) -> GridSpec:
    """Return a grid at ``resolution`` m covering the world's bounds plus ``margin`` metres.

    Parameters
    ----------
    world : World
        The world whose :meth:`World.bounds` the grid covers.
    resolution : float
        Cell size, metres.
    margin : float
        Extra border on every side, metres.

    Returns
    -------
    GridSpec
        The grid's layout, world frame.
    """
    xmin, ymin, xmax, ymax = world.bounds()
    return GridSpec.covering(xmin - margin, ymin - margin, xmax + margin, ymax + margin, resolution)


def distance_field(
    spec: GridSpec, obstacles: Obstacles, *, max_distance: float
) -> NDArray[np.float64]:
    """Compute the exact distance (m) from each cell centre to the nearest obstacle.

    Capped at ``max_distance``.
    Returns (rows, cols) float64; 0 inside obstacles.

    Parameters
    ----------
    spec : GridSpec
        The grid, world frame, metres.
    obstacles : Obstacles
        Boxes and circles, world frame.
    max_distance : float
        Cap on the distance, metres; cells farther from every obstacle get this value.

    Returns
    -------
    (rows, cols) ndarray of float64
        Distance in metres from each cell centre to the nearest obstacle; 0 inside obstacles.
    """
    # Strategy: closed-form point-to-box and point-to-circle distances, each evaluated only on
    # the window of cells that can lie within max_distance of that primitive.
    out = np.full(spec.shape, max_distance, dtype=np.float64)
    xs = spec.xs_of_cols(np.arange(spec.cols))
    ys = spec.ys_of_rows(np.arange(spec.rows))
    boxes = obstacles.boxes
    reach = np.hypot(boxes.half[:, 0], boxes.half[:, 1]) + max_distance
    items = [(boxes.centre[i], reach[i], ("box", i)) for i in range(len(boxes))] + [
        (obstacles.circle_centre[j], obstacles.circle_radius[j] + max_distance, ("circle", j))
        for j in range(len(obstacles.circle_radius))
    ]
    for centre, r, (kind, i) in items:
        c0 = max(0, int(np.floor((centre[0] - r - spec.origin_x) / spec.resolution)))
        c1 = min(spec.cols, int(np.ceil((centre[0] + r - spec.origin_x) / spec.resolution)) + 1)
        r0 = max(0, int(np.floor((centre[1] - r - spec.origin_y) / spec.resolution)))
        r1 = min(spec.rows, int(np.ceil((centre[1] + r - spec.origin_y) / spec.resolution)) + 1)
        if c0 >= c1 or r0 >= r1:
            continue
        px = xs[None, c0:c1] - centre[0]
        py = ys[r0:r1, None] - centre[1]
        if kind == "box":
            c, s = np.cos(boxes.yaw[i]), np.sin(boxes.yaw[i])
            lx = np.abs(c * px + s * py) - boxes.half[i, 0]
            ly = np.abs(-s * px + c * py) - boxes.half[i, 1]
            d = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        else:
            d = np.maximum(np.hypot(px, py) - obstacles.circle_radius[i], 0.0)
        window = out[r0:r1, c0:c1]
        np.minimum(window, d, out=window)
    return out


def obstacle_grid(world: World, spec: GridSpec, *, t: float = 0.0) -> NDArray[np.bool_]:
    """Mark the cells that an obstacle comes within half a cell of.

    True where an obstacle (walls, furniture, closed doors at time ``t``) comes within half a
    cell of the cell's centre.

    Parameters
    ----------
    world : World
        The world.
    spec : GridSpec
        The grid, world frame, metres.
    t : float
        Time, seconds, for the doors' schedules.

    Returns
    -------
    (rows, cols) ndarray of bool
        True at obstacle cells.
    """
    # Strictly closer than half a cell (less a rounding tolerance), so that a wall face lying
    # exactly between two cell centres marks neither of them; any wall of positive thickness
    # still marks an unbroken line of cells.
    return distance_field(spec, world.obstacles(t), max_distance=spec.resolution) < (
        spec.resolution / 2.0 - _EPS
    )


def cspace_grid(
    world: World, spec: GridSpec, *, radius: float | None = None, t: float = 0.0
) -> NDArray[np.bool_]:
    """Mark where the robot (``radius`` m, default the world's) cannot stand: C-space occupied.

    This is the ground truth the sensor interpretation is trained on ([Thr98] section 2.1).

    Parameters
    ----------
    world : World
        The world.
    spec : GridSpec
        The grid, world frame, metres.
    radius : float, optional
        The robot's radius, metres (None: ``world.robot_radius``).
    t : float
        Time, seconds, for the doors' schedules.

    Returns
    -------
    (rows, cols) ndarray of bool
        True where an obstacle lies closer than ``radius`` to the cell's centre.
    """
    r = world.robot_radius if radius is None else radius
    return distance_field(spec, world.obstacles(t), max_distance=r + spec.resolution) < r - _EPS


def independent_cycles(free: NDArray[np.bool_]) -> int:
    """Count the independent cycles (first Betti number) of a free-space mask.

    The number of obstacle
    islands it encloses, counting 4-connected free space against 8-connected obstacles.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True at free cells.

    Returns
    -------
    int
        The number of independent cycles; 0 when there is no free cell.
    """
    blocked = np.pad(~free, 1, constant_values=True)
    _, n = ndimage.label(blocked, structure=_EIGHT)
    _, n_free = ndimage.label(free, structure=_FOUR)
    # Alexander duality in the plane: cycles of the free set = components of its complement
    # (padded, so the outside is one component) minus one.
    return int(n - 1) if n_free else 0


@dataclass(frozen=True)
class GridStats:
    """Ground-truth figures of a world at one resolution.

    Attributes
    ----------
    resolution : float
        Cell size, metres.
    rows, cols : int
        The grid's shape.
    free_cells : int
        Free C-space cells reachable from the robot's start.
    all_free_cells : int
        All free C-space cells, unreachable pockets included.
    components : int
        4-connected components of free C-space.
    cycles : int
        Independent cycles of the reachable free space.
    """

    resolution: float
    rows: int
    cols: int
    free_cells: int
    all_free_cells: int
    components: int
    cycles: int

    def as_dict(self) -> dict[str, float | int]:
        """Return the figures as a dict, field name to value."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def reachable_free(
    world: World, spec: GridSpec, *, radius: float | None = None, t: float = 0.0
) -> NDArray[np.bool_]:
    """Mark free C-space cells 4-connected to the robot's start: the places the robot can reach.

    Everything else (obstacles, their C-space margin, the outside, closed pockets) is the
    ground-truth *occupied* of mapping.

    Parameters
    ----------
    world : World
        The world; its ``start`` seeds the component.
    spec : GridSpec
        The grid, world frame, metres.
    radius : float, optional
        The robot's radius, metres (None: ``world.robot_radius``).
    t : float
        Time, seconds, for the doors' schedules.

    Returns
    -------
    (rows, cols) ndarray of bool
        True at reachable free cells; all False when the start is off the grid or not free.
    """
    free = ~cspace_grid(world, spec, radius=radius, t=t)
    return _component_at(free, spec, world.start.x, world.start.y)


def _component_at(free: NDArray[np.bool_], spec: GridSpec, x: float, y: float) -> NDArray[np.bool_]:
    labels, _ = ndimage.label(free, structure=_FOUR)
    r, c = spec.cell_from_point(x, y)
    if not spec.contains(r, c) or not labels[r, c]:
        return np.zeros_like(free)
    return np.asarray(labels == labels[r, c])


def grid_stats(world: World, resolution: float, *, radius: float | None = None) -> GridStats:
    """Compute the ground-truth figures of a world at one resolution.

    Free C-space cells reachable from the start (``free_cells``), all free cells including
    unreachable pockets (``all_free_cells``), and the independent cycles of the reachable part.

    Parameters
    ----------
    world : World
        The world, on the grid of :func:`world_grid_spec`.
    resolution : float
        Cell size, metres.
    radius : float, optional
        The robot's radius, metres (None: ``world.robot_radius``).

    Returns
    -------
    GridStats
        The figures at time 0.
    """
    spec = world_grid_spec(world, resolution)
    free = ~cspace_grid(world, spec, radius=radius)
    _, n = ndimage.label(free, structure=_FOUR)
    reachable = _component_at(free, spec, world.start.x, world.start.y)
    return GridStats(
        resolution,
        spec.rows,
        spec.cols,
        int(reachable.sum()),
        int(free.sum()),
        int(n),
        independent_cycles(reachable),
    )
