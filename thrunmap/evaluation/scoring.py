"""Scoring a map against ground truth: the world a simulated log carries, and its true poses.

A map built from odometry or estimated poses lives in its own frame; it is tied to the world
by its anchor (the first integrated scan's time and pose, recorded in map.npz) and the true
pose at that time, or, given the map's own trajectory, by the best rigid fit of that trajectory
onto the true poses (:func:`aligned_map_to_world`, ``score-map --align``): the map's shape
apart from its frame's error. Every explored cell is compared with the ground-truth C-space at its
centre (occupied unless the robot can reach it and stand there).

Beside the per-cell scores, four figures say what matters to a planner (docs/occupancy.md,
"Map scores"):

- **false free beyond walls**: cells the map calls free (P < 0.5) whose centre lies farther
  than the robot's radius (plus half a map cell) from the true free C-space: inside or beyond
  a wall, outside the building, in a closed pocket; a C-space margin drawn a little thin does
  not count. Given as a count and as a share of the map's free cells.
- **false free outside the building**: of those, the cells outside the region the walls
  enclose: free space claimed through the outer walls.
- **wall recall**: of the faces of the walls the map has seen (cells of a physical obstacle,
  less than the robot's radius plus a cell from the true free C-space, and that close to a
  cell both the truth and the map call free), the share the map calls occupied (P > 0.5). A
  face cell the map leaves unknown or free is a gap in the wall.
- **margin recall**: the same for the C-space boundary: of the true occupied cells bordering
  (8-neighbourhood) a cell both the truth and the map call free, the share the map calls
  occupied. A map whose C-space margin is a cell thinner than the truth's scores low here and
  may still have every wall whole.
- **false openings**: connected pieces (8-neighbourhood) of the map's free cells that are not
  truly free, which give the map a shortcut between true free cells: their shortest path
  through the true free space is longer than 1.5 times their shortest path through the map's
  free space plus 1 m. A hole through a wall between two rooms is one; a margin drawn thin
  is not.
- **largest free component**: cells of the largest 4-connected piece of the map's free cells,
  beside the true reachable free C-space at the map's resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..geometry import GridSpec, Pose
from ..io.maps import MapData
from ..planning.grid import move_graph
from ..sim.raster import distance_field, reachable_free, world_grid_spec
from ..sim.world import World
from ..trajectory import Trajectory
from .metrics import accuracy, auc, cross_entropy
from .trajectory import rigid_fit

__all__ = [
    "MapErrors",
    "MapScore",
    "TruthRasters",
    "UnplacedMap",
    "aligned_map_to_world",
    "anchored_map_to_world",
    "score_and_errors",
    "score_if_placed",
    "score_map",
]


class UnplacedMap(ValueError):
    """A map cannot be placed in the world: the truth does not cover its anchor or trajectory."""


@dataclass(frozen=True)
class TruthRasters:
    """A world's ground truth on a fine grid, for scoring maps of one cell size.

    What :func:`score_map` needs of the world whatever the map says or where it lies, computed
    once (:meth:`of`) for the several maps a command scores (localize: the map, aligned, the
    forward and the dead-reckoning maps).

    Attributes
    ----------
    resolution : float
        The maps' cell size these are for, metres.
    fine : GridSpec
        The fine grid: the world's bounds at ``min(0.05, resolution / 3)``.
    gap : ndarray of float64
        Distance of each fine cell from the true reachable free C-space, metres (0 on it).
    solid : ndarray of float64
        Distance of each fine cell from the obstacles, metres, up to ``resolution``.
    enclosed : ndarray of bool
        Fine cells within the region the walls enclose (the obstacles, holes filled).
    truth_free_cells : int
        Reachable free cells of the world at ``resolution``.
    """

    resolution: float
    fine: GridSpec
    gap: NDArray[np.float64]
    solid: NDArray[np.float64]
    enclosed: NDArray[np.bool_]
    truth_free_cells: int

    @classmethod
    def of(cls, world: World, resolution: float) -> TruthRasters:
        """Rasterise ``world``'s truth for maps of ``resolution`` metres.

        Parameters
        ----------
        world : World
            The world.
        resolution : float
            The maps' cell size, metres.

        Returns
        -------
        TruthRasters
            The fine grids.
        """
        fine = world_grid_spec(world, min(0.05, resolution / 3.0))
        free_fine = reachable_free(world, fine)
        solid = distance_field(fine, world.obstacles(0.0), max_distance=resolution)
        # The building: what its walls enclose (a 4-connected flood from the grid's edge
        # cannot pass a wall drawn 8-connected).
        enclosed = ndimage.binary_fill_holes(solid < fine.resolution / 2.0)
        return cls(
            resolution=resolution,
            fine=fine,
            gap=ndimage.distance_transform_edt(~free_fine) * fine.resolution,
            solid=solid,
            enclosed=np.asarray(enclosed, dtype=bool),
            truth_free_cells=int(reachable_free(world, world_grid_spec(world, resolution)).sum()),
        )


@dataclass(frozen=True)
class MapScore:
    """A map against the ground truth, as ``map_score.json`` and ``score-map --json`` hold it.

    Attributes
    ----------
    explored_cells : int
        Explored cells of the map, all of them scored.
    cross_entropy : float
        Mean cross-entropy of P(occupied) against the true C-space, nats per cell.
    accuracy : float
        Fraction of explored cells on the right side of P = 0.5.
    auc : float
        Area under the ROC curve of P(occupied) for the true occupancy.
    free_explored_fraction : float
        Explored free cells over the reachable free cells of the world at the map's
        resolution.
    truth_free_cells : int
        Reachable free cells of the world at the map's resolution.
    map_to_world : tuple of float
        (x, y, theta), metres and radians: the map frame in the world frame.
    map_free_cells : int
        Explored cells the map calls free (P < 0.5).
    false_free_beyond : int
        Of those, cells farther than the robot radius plus half a cell from the true free
        C-space (inside or beyond walls).
    false_free_outside : int
        Of ``false_free_beyond``, the cells outside the building: not within the region its
        walls enclose (the true obstacles with their holes filled). Free space claimed
        through the outer walls, as specular readings do; a world whose outer walls are open
        encloses nothing, and then every false free cell counts.
    wall_cells : int
        Cells of the faces of the walls bordering the free space the map knows.
    wall_recall : float
        The share of ``wall_cells`` the map calls occupied (P > 0.5); 1 when there is none.
    margin_cells : int
        True occupied cells bordering a cell that both the truth and the map call free.
    margin_recall : float
        The share of ``margin_cells`` the map calls occupied; 1 when there is none.
    false_openings : int
        Pieces of false free space that join true free cells the truth keeps apart.
    largest_free_component : int
        Cells of the map's largest 4-connected piece of free cells.
    grid_free_cells : int
        Cells of the map's own grid whose centre lies in the reachable free C-space: what
        ``largest_free_component`` is compared with. (``truth_free_cells`` counts a grid laid
        on the world's bounds; where walls are thin against the cell size the two grids'
        offsets alone move the count: 20,594 against 19,650 for map2 at 10 cm.)
    """

    explored_cells: int
    cross_entropy: float
    accuracy: float
    auc: float
    free_explored_fraction: float
    truth_free_cells: int
    map_to_world: tuple[float, float, float]
    map_free_cells: int = 0
    false_free_beyond: int = 0
    false_free_outside: int = 0
    wall_cells: int = 0
    wall_recall: float = 1.0
    margin_cells: int = 0
    margin_recall: float = 1.0
    false_openings: int = 0
    largest_free_component: int = 0
    grid_free_cells: int = 0

    @property
    def false_free_beyond_fraction(self) -> float:
        """``false_free_beyond`` over ``map_free_cells`` (0 when the map has no free cell)."""
        return self.false_free_beyond / self.map_free_cells if self.map_free_cells else 0.0

    @property
    def false_free_outside_fraction(self) -> float:
        """``false_free_outside`` over ``map_free_cells`` (0 when the map has no free cell)."""
        return self.false_free_outside / self.map_free_cells if self.map_free_cells else 0.0

    def as_dict(self) -> dict[str, Any]:
        """Return the score as JSON values (the field names as keys; ``map_to_world`` a list).

        Returns
        -------
        dict of str to Any
            One entry per field.
        """
        return {
            "explored_cells": self.explored_cells,
            "cross_entropy": self.cross_entropy,
            "accuracy": self.accuracy,
            "auc": self.auc,
            "free_explored_fraction": self.free_explored_fraction,
            "truth_free_cells": self.truth_free_cells,
            "map_to_world": list(self.map_to_world),
            "map_free_cells": self.map_free_cells,
            "false_free_beyond": self.false_free_beyond,
            "false_free_beyond_fraction": self.false_free_beyond_fraction,
            "false_free_outside": self.false_free_outside,
            "false_free_outside_fraction": self.false_free_outside_fraction,
            "wall_cells": self.wall_cells,
            "wall_recall": self.wall_recall,
            "margin_cells": self.margin_cells,
            "margin_recall": self.margin_recall,
            "false_openings": self.false_openings,
            "largest_free_component": self.largest_free_component,
            "grid_free_cells": self.grid_free_cells,
        }


def anchored_map_to_world(data: MapData, truth: Trajectory) -> Pose:
    """Return the map frame in the world frame, from the map's anchor and the true poses.

    The map's first scan (its metadata's ``anchor``) is laid on the true pose at its time; a
    map made from the true poses is in the world frame already.

    Parameters
    ----------
    data : MapData
        The map.
    truth : Trajectory
        The true poses of the log it was made from.

    Returns
    -------
    Pose
        The map frame in the world frame.

    Raises
    ------
    UnplacedMap
        When the truth does not cover the anchor's time (within 0.5 s).
    """
    anchor = data.metadata.get("anchor")
    if data.metadata.get("poses") == "truth" or not anchor:
        return Pose(0.0, 0.0, 0.0)
    true = truth.at(float(anchor["t"]), tolerance=0.5)
    if true is None:
        raise UnplacedMap(
            f"its first scan, at t = {float(anchor['t']):.3f} s, lies outside the ground truth "
            f"(t = {truth.times[0]:.3f} .. {truth.times[-1]:.3f} s)"
        )
    x, y, theta = anchor["pose"]
    return true.compose(Pose(x, y, theta).inverse())


def aligned_map_to_world(trajectory: Trajectory, truth: Trajectory) -> Pose:
    """Return the map frame in the world frame that best lays the map's trajectory on the truth.

    The least-squares rigid motion of the trajectory's positions onto the true ones at the
    same times (:func:`thrunmap.evaluation.trajectory.rigid_fit`), as an aligned ATE aligns:
    the map frame's error as a whole (a start's heading off, a turned wall direction) taken
    out, so that what is left is the map's own shape.

    Parameters
    ----------
    trajectory : Trajectory
        The poses the map was built from, map frame.
    truth : Trajectory
        The true poses.

    Returns
    -------
    Pose
        The map frame in the world frame.

    Raises
    ------
    UnplacedMap
        When fewer than two of the trajectory's times lie within 0.5 s of a true pose.
    """
    est, ref = [], []
    for t, p in zip(trajectory.times, trajectory.poses, strict=True):
        true = truth.at(float(t), tolerance=0.5)
        if true is not None:
            est.append((p.x, p.y))
            ref.append((true.x, true.y))
    if len(est) < 2:
        raise UnplacedMap(
            f"only {len(est)} of the trajectory's {len(trajectory.times)} poses lie within 0.5 s "
            "of a true pose; a frame cannot be fitted"
        )
    return rigid_fit(np.asarray(est), np.asarray(ref))


@dataclass(frozen=True)
class MapErrors:
    """Where a map is wrong for a planner, cell by cell on the map's own grid (for pictures).

    Attributes
    ----------
    true_free : (rows, cols) ndarray of bool
        Cells whose centre lies in the true reachable free C-space, the map placed as scored.
    false_free_beyond : (rows, cols) ndarray of bool
        Cells the map calls free that lie beyond walls (:class:`MapScore`'s
        ``false_free_beyond``).
    wall_gaps : (rows, cols) ndarray of bool
        Faces of the walls the map has seen that it does not call occupied (the cells
        ``wall_recall`` misses).
    """

    true_free: NDArray[np.bool_]
    false_free_beyond: NDArray[np.bool_]
    wall_gaps: NDArray[np.bool_]


def score_map(
    data: MapData,
    world: World,
    truth: Trajectory,
    *,
    trajectory: Trajectory | None = None,
    rasters: TruthRasters | None = None,
) -> MapScore:
    """Score a map's explored cells against the ground-truth C-space at their centres.

    Parameters
    ----------
    data : MapData
        The map; its metadata's ``anchor`` (first scan's time and pose) ties its frame to the
        world unless its ``poses`` are "truth".
    world : World
        The log's world.
    truth : Trajectory
        The true poses, map frame.
    trajectory : Trajectory, optional
        The poses the map was built from (map frame): when given, the map frame is tied to
        the world by the best rigid fit of these poses onto the truth
        (:func:`aligned_map_to_world`) instead of by the anchor.
    rasters : TruthRasters, optional
        ``world``'s truth at the map's resolution, when several maps are scored (computed
        here otherwise).

    Returns
    -------
    MapScore
        Cross-entropy, accuracy (threshold 0.5) and AUC on explored cells, the fraction of
        the ground-truth free C-space (at the map's resolution) that the map explored, and
        the planner's figures of the module docstring.

    Raises
    ------
    UnplacedMap
        When the truth does not cover the map's anchor (or ``trajectory``).
    ValueError
        When ``rasters`` are for another cell size.
    """
    return score_and_errors(data, world, truth, trajectory=trajectory, rasters=rasters)[0]


def score_if_placed(
    data: MapData,
    world: World,
    truth: Trajectory,
    *,
    trajectory: Trajectory | None = None,
    rasters: TruthRasters | None = None,
) -> MapScore | None:
    """:func:`score_map`, or None where the truth cannot place the map (:class:`UnplacedMap`).

    For the commands that score what they build when they can: a log whose truth starts
    after its first scan gives a map but no score.

    Parameters
    ----------
    data, world, truth, trajectory, rasters
        As :func:`score_map`.

    Returns
    -------
    MapScore or None
        The score; None when the map cannot be placed.
    """
    try:
        return score_map(data, world, truth, trajectory=trajectory, rasters=rasters)
    except UnplacedMap:
        return None


def score_and_errors(
    data: MapData,
    world: World,
    truth: Trajectory,
    *,
    trajectory: Trajectory | None = None,
    rasters: TruthRasters | None = None,
) -> tuple[MapScore, MapErrors]:
    """:func:`score_map`, and where the map is wrong (:class:`MapErrors`), from one pass.

    Parameters
    ----------
    data, world, truth, trajectory, rasters
        As :func:`score_map`.

    Returns
    -------
    score : MapScore
        As :func:`score_map` returns it.
    errors : MapErrors
        The cells behind its planner's figures.
    """
    spec = data.spec
    if rasters is None:
        rasters = TruthRasters.of(world, spec.resolution)
    elif not math.isclose(rasters.resolution, spec.resolution):
        raise ValueError(
            f"rasters for {rasters.resolution:g} m cells cannot score a map of "
            f"{spec.resolution:g} m cells"
        )
    fine = rasters.fine
    transform = (
        anchored_map_to_world(data, truth)
        if trajectory is None
        else aligned_map_to_world(trajectory, truth)
    )
    rows_all, cols_all = np.indices(spec.shape)
    mx = spec.xs_of_cols(cols_all)
    my = spec.ys_of_rows(rows_all)
    c, s = math.cos(transform.theta), math.sin(transform.theta)
    wx = transform.x + c * mx - s * my
    wy = transform.y + s * mx + c * my
    gap = fine.lookup(rasters.gap, wx, wy, outside=math.inf)
    true_free = gap == 0.0
    explored = data.explored
    prob = data.probabilities
    occupied = ~true_free[explored]
    p = prob[explored].astype(np.float64)
    truth_free_cells = rasters.truth_free_cells
    explored_free = int((~occupied).sum())
    target = occupied.astype(np.float64)
    map_free = explored & (prob < 0.5)
    map_occupied = explored & (prob > 0.5)
    beyond = gap > world.robot_radius + spec.resolution / 2.0
    eight = np.ones((3, 3), dtype=bool)
    known_free = true_free & map_free
    margin = ~true_free & ndimage.binary_dilation(known_free, structure=eight)
    margin_cells = int(margin.sum())
    # Faces of the physical walls: obstacle cells within a radius and a cell of the true free
    # space, and that close to free space the map knows.
    reach = world.robot_radius + spec.resolution
    solid = fine.lookup(rasters.solid, wx, wy, outside=math.inf) < spec.resolution / 2.0
    enclosed = fine.lookup(rasters.enclosed.astype(np.float64), wx, wy, outside=0.0) > 0.5
    k = math.ceil(reach / spec.resolution)
    yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
    disc = np.hypot(yy, xx) * spec.resolution <= reach + 1e-9
    walls = solid & (gap <= reach) & ndimage.binary_dilation(known_free, structure=disc)
    wall_cells = int(walls.sum())
    components, _ = ndimage.label(map_free)
    sizes = np.bincount(components.ravel())[1:]
    score = MapScore(
        explored_cells=int(explored.sum()),
        cross_entropy=cross_entropy(p, target),
        accuracy=accuracy(p, target),
        auc=auc(p, target),
        free_explored_fraction=explored_free / truth_free_cells if truth_free_cells else 0.0,
        truth_free_cells=truth_free_cells,
        map_to_world=(transform.x, transform.y, transform.theta),
        map_free_cells=int(map_free.sum()),
        false_free_beyond=int((map_free & beyond).sum()),
        false_free_outside=int((map_free & beyond & ~enclosed).sum()),
        wall_cells=wall_cells,
        wall_recall=float((walls & map_occupied).sum()) / wall_cells if wall_cells else 1.0,
        margin_cells=margin_cells,
        margin_recall=(
            float((margin & map_occupied).sum()) / margin_cells if margin_cells else 1.0
        ),
        false_openings=false_openings(map_free, gap, spec),
        largest_free_component=int(sizes.max()) if len(sizes) else 0,
        grid_free_cells=int(true_free.sum()),
    )
    return score, MapErrors(true_free, map_free & beyond, walls & ~map_occupied)


# A piece of false free space is an opening when it joins true free cells whose shortest path
# through the true free space is longer than _DETOUR_FACTOR times their shortest path through
# the map's free space plus _DETOUR_SLACK metres: the map offers a shortcut.
_DETOUR_FACTOR = 1.5
_DETOUR_SLACK = 1.0


def false_openings(map_free: NDArray[np.bool_], gap: NDArray[np.float64], spec: GridSpec) -> int:
    """Count the pieces of a map's false free space that join parts the truth keeps apart.

    Parameters
    ----------
    map_free : (rows, cols) ndarray of bool
        Cells the map calls free.
    gap : (rows, cols) ndarray of float64
        Distance of each map cell's centre from the true free C-space, metres (0 on it).
    spec : GridSpec
        The map's grid.

    Returns
    -------
    int
        The number of 8-connected pieces of map-free cells lying more than half a cell from
        the true free space whose true-free neighbours (map-free too) include two cells
        whose path through the true free space is longer than ``1.5 x`` their path through
        the map's free space ``+ 1 m``.
    """
    # Strategy: per piece, two grid searches (the planner's 8-connected move graph, scipy's
    # Dijkstra cut off where no shortcut could remain) from one of the cells it touches:
    # through the map's free space and through the true free space. No library counts
    # shortcuts through walls.
    from scipy.sparse.csgraph import dijkstra

    half = spec.resolution / 2.0
    true_free = gap <= half
    eight = np.ones((3, 3), dtype=bool)
    pieces, count = ndimage.label(map_free & ~true_free, structure=eight)
    if count == 0:
        return 0
    touching = true_free & map_free
    graphs: tuple[Any, Any] | None = None
    openings = 0
    for k, box in enumerate(ndimage.find_objects(pieces), start=1):
        r0, r1 = max(0, box[0].start - 1), min(spec.rows, box[0].stop + 1)
        c0, c1 = max(0, box[1].start - 1), min(spec.cols, box[1].stop + 1)
        piece = pieces[r0:r1, c0:c1] == k
        near = ndimage.binary_dilation(piece, structure=eight) & touching[r0:r1, c0:c1]
        rr, cc = np.nonzero(near)
        if len(rr) < 2:
            continue
        rr, cc = rr + r0, cc + c0
        if graphs is None:
            graphs = (move_graph(map_free), move_graph(true_free))
        source = int(rr[0] * spec.cols + cc[0])
        cells = rr * spec.cols + cc
        # The map's way from one touching cell to the others (through the piece or not),
        # then the true way, searched only as far as could still make a shortcut.
        reach = 3.0 * float(np.hypot(rr - rr[0], cc - cc[0]).max()) + 2.0 / spec.resolution
        on_map = dijkstra(graphs[0], directed=True, indices=source, limit=reach)[cells]
        near = np.isfinite(on_map)
        if near.sum() < 2:
            continue
        allowed = _DETOUR_FACTOR * on_map[near] + _DETOUR_SLACK / spec.resolution
        true_way = dijkstra(
            graphs[1], directed=True, indices=source, limit=float(allowed.max()) + 1.0
        )[cells[near]]
        if np.any(true_way > allowed):
            openings += 1
    return openings
