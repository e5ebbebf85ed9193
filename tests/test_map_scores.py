"""The planner's map scores (false free beyond walls, wall and margin recall, false openings,
largest free component) on maps made from the truth of procedural office floors, whose
generator knows every room and door: a perfect map scores perfectly, and each kind of damage
moves exactly the score meant to catch it."""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from thrunmap.evaluation.scoring import MapScore, aligned_map_to_world, score_map
from thrunmap.geometry import GridSpec, Pose
from thrunmap.io.maps import MapData
from thrunmap.sim.generator import OfficePlan, office_plan
from thrunmap.sim.raster import reachable_free, world_grid_spec
from thrunmap.trajectory import Trajectory

RES = 0.15
TRUTH = Trajectory.of([0.0], [Pose(0.0, 0.0, 0.0)])


@cache
def _plan(seed: int) -> tuple[OfficePlan, GridSpec, NDArray[np.bool_]]:
    plan = office_plan(seed)
    spec = world_grid_spec(plan.world, RES)
    return plan, spec, reachable_free(plan.world, spec)


def _map(
    spec: GridSpec, free: NDArray[np.bool_], metadata: dict[str, Any] | None = None
) -> MapData:
    """A map that calls ``free`` free (P 0.02) and every other cell occupied (0.98)."""
    p = np.where(free, 0.02, 0.98).astype(np.float32)
    return MapData(
        spec,
        p,
        np.log(p / (1 - p)),
        np.ones(spec.shape, dtype=bool),
        metadata or {"poses": "truth"},
    )


def _score(plan: OfficePlan, spec: GridSpec, free: NDArray[np.bool_]) -> MapScore:
    """Score :func:`_map` of ``free``."""
    return score_map(_map(spec, free), plan.world, TRUTH)


def _box(spec: GridSpec, x0: float, y0: float, x1: float, y1: float) -> NDArray[np.bool_]:
    cols = spec.xs_of_cols(np.arange(spec.cols))
    rows = spec.ys_of_rows(np.arange(spec.rows))
    return ((rows >= y0) & (rows <= y1))[:, None] & ((cols >= x0) & (cols <= x1))[None, :]


def _neighbours(plan: OfficePlan) -> tuple[tuple[float, float, float, float], ...] | None:
    """Two rooms side by side sharing a wall: the hole through it (x0, y0, x1, y1)."""
    for a in plan.rooms:
        for b in plan.rooms:
            gap = b[0] - a[2]
            low, high = max(a[1], b[1]), min(a[3], b[3])
            if 0.0 < gap < 0.5 and high - low > 2.0:
                y = (low + high) / 2.0
                return ((a[2] - 0.6, y - 0.3, b[0] + 0.6, y + 0.3),)
    return None


def _seed_with_neighbours() -> tuple[int, tuple[float, float, float, float]]:
    for seed in range(20):
        holes = _neighbours(_plan(seed)[0])
        if holes:
            return seed, holes[0]
    raise AssertionError("no office floor among 20 has two rooms side by side")


def test_a_perfect_map_scores_perfectly() -> None:
    plan, spec, free = _plan(_seed_with_neighbours()[0])
    score = _score(plan, spec, free)
    assert score.false_free_beyond == 0
    assert score.false_openings == 0
    assert score.wall_recall == 1.0
    assert score.margin_recall > 0.99  # cell centres near the margin's edge may round apart
    assert score.largest_free_component == pytest.approx(score.grid_free_cells, rel=0.01)
    assert score.accuracy > 0.99


def test_a_hole_through_a_wall_between_rooms_is_one_false_opening() -> None:
    seed, hole = _seed_with_neighbours()
    plan, spec, free = _plan(seed)
    holed = free | _box(spec, *hole)
    score = _score(plan, spec, holed)
    assert score.false_openings == 1
    assert score.wall_recall < 1.0
    assert 0 < score.false_free_beyond < 30  # only the wall's own cells
    assert score.false_free_outside == 0  # inside the building


def test_free_space_beyond_the_outer_walls_is_false_free_but_no_opening() -> None:
    plan, spec, free = _plan(_seed_with_neighbours()[0])
    xmin, ymin, xmax, ymax = plan.world.bounds()
    outside = ~_box(spec, xmin - 0.05, ymin - 0.05, xmax + 0.05, ymax + 0.05)
    score = _score(plan, spec, free | outside)
    assert score.false_free_beyond == int(outside.sum())
    # All of it outside the building.
    assert score.false_free_outside == score.false_free_beyond
    assert score.false_free_beyond_fraction > 0.1
    assert score.false_openings == 0
    assert score.wall_recall == 1.0


def test_a_margin_drawn_a_cell_thin_is_no_opening_and_no_gap_in_a_wall() -> None:
    from scipy import ndimage

    plan, spec, free = _plan(_seed_with_neighbours()[0])
    thin = ndimage.binary_dilation(free)  # one cell into the C-space margin everywhere
    score = _score(plan, spec, thin)
    assert score.false_openings == 0
    assert score.false_free_beyond == 0
    assert score.wall_recall == 1.0
    assert score.margin_recall < 0.1


def test_a_closed_door_shrinks_the_largest_free_component() -> None:
    plan, spec, free = _plan(_seed_with_neighbours()[0])
    door = plan.doors[0]
    (x0, y0), (x1, y1) = door.ends
    pad = 0.6
    shut = free & ~_box(spec, x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    score = _score(plan, spec, shut)
    assert score.largest_free_component < 0.97 * score.grid_free_cells
    assert score.false_openings == 0


def test_aligning_on_the_trajectory_takes_out_a_frame_error_the_anchor_carries() -> None:
    # A perfect map (built in the world frame) whose anchor says the first pose lay 0.4 m and
    # 3 degrees off: placed by the anchor, it is turned against the truth; placed by the best
    # rigid fit of its own trajectory onto the true poses, it scores perfectly again.
    plan, spec, free = _plan(_seed_with_neighbours()[0])
    anchor = Pose(0.4, -0.2, math.radians(3.0))
    placed = {"t": 0.0, "pose": [anchor.x, anchor.y, anchor.theta]}
    data = _map(spec, free, {"poses": "localized", "anchor": placed})
    (x0, y0, x1, y1) = plan.rooms[0]
    times = [0.0, 1.0, 2.0, 3.0]
    poses = [Pose(x0 + 1, y0 + 1, 0.0), Pose(x1 - 1, y0 + 1, 0.0), Pose(x1 - 1, y1 - 1, 0.0)]
    poses.append(Pose(x0 + 1, y1 - 1, 0.0))
    walked = Trajectory.of(times, poses)
    # The truth: the same poses, with the anchor's first pose at the world's origin pose.
    truth = Trajectory.of(
        times, [Pose(0.0, 0.0, 0.0).compose(anchor.inverse()).compose(q) for q in poses]
    )
    turned = score_map(data, plan.world, Trajectory.of(times, poses))
    assert turned.false_free_beyond > 0 and turned.wall_recall < 0.9
    aligned = score_map(data, plan.world, walked, trajectory=walked)
    perfect = _score(plan, spec, free)
    assert aligned.map_to_world == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert aligned.false_free_beyond == perfect.false_free_beyond == 0
    assert aligned.wall_recall == perfect.wall_recall == 1.0
    assert aligned.accuracy == pytest.approx(perfect.accuracy)
    # The fit does not depend on the anchor: the same trajectory against a moved truth
    # gives the motion between them.
    moved = score_map(data, plan.world, truth, trajectory=walked)
    assert moved.map_to_world == pytest.approx(
        (anchor.inverse().x, anchor.inverse().y, anchor.inverse().theta), abs=1e-9
    )


def test_aligning_needs_a_trajectory_that_meets_the_truth_in_time() -> None:
    walked = Trajectory.of([100.0, 101.0], [Pose(0.0, 0.0, 0.0), Pose(1.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="only 0 of the trajectory's 2 poses"):
        aligned_map_to_world(walked, TRUTH)


def test_the_error_picture_marks_false_free_cells_red_and_wall_gaps_orange() -> None:
    from thrunmap.evaluation.scoring import score_and_errors
    from thrunmap.render.maps import render_map_errors

    seed, hole = _seed_with_neighbours()
    plan, spec, free = _plan(seed)
    data = _map(spec, free | _box(spec, *hole))
    score, errors = score_and_errors(data, plan.world, TRUTH)
    assert score == score_map(data, plan.world, TRUTH)
    assert errors.false_free_beyond.sum() == score.false_free_beyond > 0
    wall_gaps = round((1.0 - score.wall_recall) * score.wall_cells)
    assert errors.wall_gaps.sum() == wall_gaps > 0
    # The true free space is the world's, not the map's: the hole is not in it.
    assert (errors.true_free == free).mean() > 0.99
    assert not (errors.true_free & errors.false_free_beyond).any()
    rgb = np.asarray(render_map_errors(data.probabilities, data.explored, errors, scale=1))[::-1]
    assert (rgb[errors.false_free_beyond] == (220, 0, 0)).all()
    assert (rgb[errors.wall_gaps & ~errors.false_free_beyond] == (255, 150, 0)).all()
    assert not (rgb[~errors.false_free_beyond] == (220, 0, 0)).all(axis=-1).any()


def test_a_map_whose_first_scan_lies_outside_the_truth_is_refused() -> None:
    # Placed by its anchor at a time the truth does not cover, a map has no frame: it was
    # made from another log. (It used to be scored as if its frame were the world's.)
    plan, spec, free = _plan(_seed_with_neighbours()[0])
    data = _map(spec, free, {"poses": "localized", "anchor": {"t": 50.0, "pose": [0.0, 0.0, 0.0]}})
    with pytest.raises(ValueError, match=r"t = 50\.000 s, lies outside the ground truth"):
        score_map(data, plan.world, TRUTH)


def test_truth_rasters_made_once_score_as_those_made_for_each_map() -> None:
    from thrunmap.evaluation.scoring import TruthRasters

    seed, hole = _seed_with_neighbours()
    plan, spec, free = _plan(seed)
    data = _map(spec, free | _box(spec, *hole))
    rasters = TruthRasters.of(plan.world, RES)
    assert score_map(data, plan.world, TRUTH, rasters=rasters) == score_map(data, plan.world, TRUTH)
    with pytest.raises(ValueError, match=r"cannot score a map of 0\.15 m cells"):
        score_map(data, plan.world, TRUTH, rasters=TruthRasters.of(plan.world, 0.3))
