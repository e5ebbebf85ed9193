"""Topologies of procedural office floors against the truth they were drawn from.

``office_plan(seed)`` knows every room, door and corridor of ``office:SEED``, so these checks
know the right answer by construction. Free space is the floor's ground-truth C-space
(``reachable_free(world, world_grid_spec(world, res))``, robot radius r = 0.25 m), at
res = 0.10 and 0.15 m, and the topology is ``extract_topology`` with its default options.
World frame, metres; a line's *segment* is the straight segment between its two ``ends``
(the basis points' cell centres); T is a wall's thickness (0.15 m for every door's wall).
The code of the definitions is ``thrunmap.evaluation.topology_truth``.

a. **Doors.** A door's *axis* is the segment through the middle of its gap, perpendicular to
   its wall, reaching T/2 + r + 0.2 m (0.525 m) to either side of the wall's centre line; its
   *passage box* is the gap along the wall, widened by one cell at each end, times
   2 (T/2 + r + 0.2) m across. A line is *at* a door when its segment crosses or touches the
   axis and its critical point lies in the passage box. Every door has exactly one line at it.
   (A doorway's C-space channel is gap - 2r wide with its least clearance constant across the
   wall's thickness; a correct doorway line runs jamb to jamb within a cell of that plateau:
   measured on 710 doors at both resolutions, its critical point lies at most 0.125 m from
   the wall's centre line and 0.37 m or more inside the gap's ends.)
b. **No line crosses a room**: no segment meets a room's rectangle (its walls' faces) shrunk by
   0.6 m on every side; a doorway line stays in its passage box, at most r + 0.2 = 0.45 m from
   the face of the door's wall, and 0.6 m is that plus one cell at 0.15 m. **No line cuts a
   corridor**: no segment meets a corridor's long centre line, extended by half its width at
   both ends (so a line across the mouth of a link corridor counts): corridors have constant
   width and their junctions are no doorways.
c. **Rotations and mirrors**: np.rot90 by 1, 2, 3 and np.fliplr, np.flipud of the free mask, on
   a GridSpec of the transformed shape, give as many regions and lines, and their critical
   points, mapped back cell by cell, match the original's one to one within 1.5 cells (an
   assignment that first maximises the pairs within 1.5 cells; the worst distance of a pair
   is reported, and every point left without a partner is named).
d. **Regions are rooms**: truth labels on free cells, one per room (cells whose centres lie in
   its rectangle) and one for all corridors together (they join without a door: one piece of
   free space with no narrow place); door-passage cells have none. Recall = mean over truth
   labels of max overlap with a region / the label's cells; precision = mean over regions of
   max overlap with a truth label / all the region's cells (bench/bench_room_segmentation.py).
   Targets: recall and precision at least 0.98 on every floor (a correct topology scores 1.0
   and 0.99: only the door-passage cells fall outside the truth labels). No region, before or
   after ``prune``, holds more than half of the cells of two truth labels.
e. **Cycle-free floors** (``office_plan(seed, cycles=False)``) lose nothing to the topology:
   every pair's plan-constrained length equals its shortest length (Tables 2-3's topological
   loss is 0).

These checks judge the extraction: each failure names the floor, the resolution, the door or
line and where it is. At 0.15 m a few wide doors onto narrow corridors are missed (measured by
``make topology-truth``, docs/topology.md), so the random floors are drawn at 0.05 and 0.10 m.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from thrunmap.evaluation.topology_truth import (
    TRANSFORMS,
    FloorCheck,
    check_floor,
    check_map,
    corridor_centre_line,
    corridor_cuts,
    door_zone,
    fused_regions,
    labels_at,
    lines_at_door,
    room_crossings,
    room_scores,
    segment_meets_rect,
    segments_intersect,
    truth_labels,
)
from thrunmap.geometry import GridSpec, Pose
from thrunmap.planning.loss import evaluate_loss
from thrunmap.sim import Obstacles, OfficePlan, office_plan, office_world
from thrunmap.sim.raster import distance_field, independent_cycles, reachable_free, world_grid_spec
from thrunmap.sim.world import world_variant
from thrunmap.topology import CriticalLine, extract_topology, prune

# One corridor with a two-door room (0), a corridor ring (1, 8 taller than wide), two corridors
# and one link (4), a corridor with two two-door rooms (6), three corridors, taller than wide (11).
SEEDS = (0, 1, 4, 6, 8, 11)
EXACT_RESOLUTIONS = (0.05, 0.10)
RESOLUTIONS = (0.10, 0.15)
CASES = [pytest.param(s, r, id=f"office:{s}-{r:.2f}") for s in SEEDS for r in RESOLUTIONS]
RECALL_MIN = 0.98
PRECISION_MIN = 0.98
LOSS_SPACING = 20.0  # cells between sampled starts and goals (3 m at 0.15 m)


@cache
def floor(seed: int, resolution: float) -> FloorCheck:
    return check_floor(office_plan(seed), resolution)


def report(problems: list[str]) -> str:
    return "\n".join(problems)


# --- the truth itself ----------------------------------------------------------------------


def clearance(obstacles: Obstacles, points: list[tuple[float, float]]) -> list[float]:
    """Exact distance (m) from each point to the nearest obstacle."""
    out = []
    for x, y in points:
        spec = GridSpec(0.001, x - 0.0005, y - 0.0005, 1, 1)
        out.append(float(distance_field(spec, obstacles, max_distance=5.0)[0, 0]))
    return out


@pytest.mark.parametrize("seed", [0, 1, 8, 11, 12])
def test_the_plan_is_the_floor_the_world_is_drawn_from(seed: int) -> None:
    for cycles in (None, False, True):
        plan = office_plan(seed, cycles=cycles)
        assert plan.world.source == office_world(seed, cycles=cycles).source
        assert cycles is None or plan.cycles == cycles
    plan = office_plan(seed)
    obstacles = plan.world.obstacles(0.0)
    assert {d.room for d in plan.doors} == set(range(len(plan.rooms)))
    for door in plan.doors:
        (ax, ay), (bx, by) = door.ends
        gap = float(np.hypot(bx - ax, by - ay))
        assert 0.9 - 1e-9 <= gap <= 1.2 + 1e-9
        # the ends are the wall pieces' ends; the gap's middle is half a gap from any wall
        end_a, end_b, middle = clearance(
            obstacles, [(ax, ay), (bx, by), ((ax + bx) / 2, (ay + by) / 2)]
        )
        assert end_a < 1e-6 and end_b < 1e-6 and middle == pytest.approx(gap / 2, abs=1e-6)
        x0, y0, x1, y1 = plan.rooms[door.room]
        t = door.thickness / 2
        if ay == by:
            assert min(abs(ay - (y0 - t)), abs(ay - (y1 + t))) < 1e-6 and x0 <= ax < bx <= x1
        else:
            assert min(abs(ax - (x0 - t)), abs(ax - (x1 + t))) < 1e-6 and y0 <= ay < by <= y1
    for rect in plan.corridors:
        xmin, ymin, xmax, ymax = rect
        (centre,) = clearance(obstacles, [((xmin + xmax) / 2, (ymin + ymax) / 2)])
        assert centre >= min(xmax - xmin, ymax - ymin) / 2 - 1e-6
    # every room and the corridors hold free cells; the truth labels score themselves perfectly
    spec = world_grid_spec(plan.world, 0.15)
    free = reachable_free(plan.world, spec)
    truth = truth_labels(plan, spec, free)
    assert set(np.unique(truth[truth >= 0])) == set(range(len(plan.rooms) + 1))
    assert (truth[free] >= 0).mean() > 0.98
    assert room_scores(truth, truth) == (1.0, 1.0)
    assert fused_regions(truth, truth) == []


def ideal_door_lines(plan: OfficePlan, spec: GridSpec, free: np.ndarray) -> list[CriticalLine]:
    """The line a correct extraction draws at each door: jamb to jamb along the wall's centre."""
    out = []
    for door in plan.doors:
        (ax, ay), (bx, by) = door.ends
        r, c = spec.cell_from_point((ax + bx) / 2, (ay + by) / 2)
        assert free[r, c], door
        dr, dc = (0, 1) if ay == by else (1, 0)
        ends = []
        for sign in (-1, 1):
            k = 1
            while free[r + sign * k * dr, c + sign * k * dc]:
                k += 1
            ends.append((r + sign * k * dr, c + sign * k * dc))
        (p, q) = (spec.point_from_cell(*ends[0]), spec.point_from_cell(*ends[1]))
        width = float(np.hypot(q[0] - p[0], q[1] - p[1]))
        out.append(
            CriticalLine(
                (0, 1), (r, c), (ends[0], ends[1]), spec.point_from_cell(r, c), (p, q), width
            )
        )
    return out


@pytest.mark.parametrize(("seed", "resolution"), CASES)
def test_a_correct_doorway_line_meets_the_definitions(seed: int, resolution: float) -> None:
    plan = office_plan(seed)
    spec = world_grid_spec(plan.world, resolution)
    free = reachable_free(plan.world, spec)
    lines = ideal_door_lines(plan, spec, free)
    for k, door in enumerate(plan.doors):
        zone = door_zone(door, k, resolution=resolution, radius=plan.world.robot_radius)
        assert lines_at_door(lines, zone) == [k], (seed, resolution, k, zone)
    assert room_crossings(lines, plan.rooms) == []
    assert corridor_cuts(lines, plan.corridors) == []


def test_segment_helpers() -> None:
    assert segments_intersect(((0, 0), (2, 2)), ((0, 2), (2, 0)))
    assert segments_intersect(((0, 0), (1, 0)), ((1, 0), (1, 1)))  # touching
    assert not segments_intersect(((0, 0), (1, 0)), ((0, 0.1), (1, 0.1)))
    assert segment_meets_rect(((-1, 0.5), (2, 0.5)), (0, 0, 1, 1))
    assert not segment_meets_rect(((-1, 2), (2, 2)), (0, 0, 1, 1))
    assert not segment_meets_rect(((0, 0), (1, 1)), None)
    assert corridor_centre_line((0.0, 4.0, 20.0, 6.0)) == ((-1.0, 5.0), (21.0, 5.0))
    assert corridor_centre_line((0.0, 6.0, 2.0, 16.0)) == ((1.0, 5.0), (1.0, 17.0))


# --- a-d on fixed floors -------------------------------------------------------------------


@pytest.mark.parametrize(("seed", "resolution"), CASES)
def test_every_door_has_exactly_one_line(seed: int, resolution: float) -> None:
    check = floor(seed, resolution)
    found, doors = check.doors_found, check.doors
    assert found == doors, (
        f"{check.where()}: {found} / {doors} doors have exactly one line\n"
        + report(check.door_problems())
    )


@pytest.mark.parametrize(("seed", "resolution"), CASES)
def test_no_line_crosses_a_room_or_a_corridor(seed: int, resolution: float) -> None:
    check = floor(seed, resolution)
    problems = check.crossing_problems()
    assert not problems, report(problems)


@pytest.mark.parametrize(("seed", "resolution"), CASES)
def test_rotations_and_mirrors_give_the_same_lines(seed: int, resolution: float) -> None:
    check = floor(seed, resolution)
    assert len(check.transforms) == len(TRANSFORMS)
    worst = max(t.worst_cells for t in check.transforms)
    agree = check.transforms_agree
    assert agree, f"{check.where()}: worst matched critical point {worst:.2f} cells\n" + report(
        check.transform_problems()
    )


@pytest.mark.parametrize(("seed", "resolution"), CASES)
def test_regions_are_rooms(seed: int, resolution: float) -> None:
    check = floor(seed, resolution)
    pruned = prune(check.topo)
    fused_after = fused_regions(pruned.labels, check.truth)
    problems = check.fusion_problems() + [
        "after pruning: " + p for p in check.fusion_problems(fused_after)
    ]
    assert not problems, report(problems)
    recall, precision = check.recall, check.precision
    assert recall >= RECALL_MIN and precision >= PRECISION_MIN, (
        f"{check.where()}: recall {check.recall:.4f}, precision {check.precision:.4f} "
        f"({check.topo.regions} regions for {len(check.plan.rooms)} rooms and the corridors)"
    )


# --- e: no topological loss without cycles -------------------------------------------------


@pytest.mark.parametrize("seed", [0, 6, 11])
def test_cycle_free_floors_have_no_topological_loss(seed: int) -> None:
    plan = office_plan(seed, cycles=False)
    resolution = 0.15
    spec = world_grid_spec(plan.world, resolution)
    free = reachable_free(plan.world, spec)
    assert independent_cycles(free) == 0, f"{plan.world.name} (cycles=False) has a cycle"
    topo = extract_topology(free, spec)
    rep = evaluate_loss(
        topo.labels,
        [sorted(s) for s in topo.neighbours()],
        resolution,
        spacing=LOSS_SPACING,
        detail=True,
    )
    assert rep.experiments > 0 and rep.not_reached == 0
    assert rep.pairs is not None
    lost = [(s, g, c - d) for s, g, d, c, _ in rep.pairs if c != d]
    assert not lost and rep.loss_topological_percent == 0.0, (
        f"{plan.world.name} (cycles=False) at {resolution} m: {topo.regions} regions, "
        f"{len(topo.lines)} lines, graph cycles {topo.cycles}; topological loss "
        f"{rep.loss_topological_percent!r} %, {len(lost)} of {rep.experiments} pairs lose; "
        f"worst (start cell, goal cell, cells lost): "
        f"{max(lost, key=lambda x: x[2]) if lost else None}"
    )


# --- f: random floors ----------------------------------------------------------------------


# Fixed examples (derandomize) and no shrinking: a failure names the floor it was drawn on.
@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    database=None,
    phases=(Phase.explicit, Phase.generate),
)
@given(
    st.integers(0, 10_000),
    st.sampled_from(EXACT_RESOLUTIONS),
    st.sampled_from(sorted(TRANSFORMS)),
)
def test_random_floors(seed: int, resolution: float, transform: str) -> None:
    # At 0.15 m a door of 1.2 m onto a corridor of 1.6 m is, on the grid, hardly narrower
    # than the corridor: `make topology-truth` measures those (docs/topology.md); at 0.10 m
    # and finer every door must be found.
    check = check_floor(office_plan(seed), resolution, transforms=(transform,))
    problems = check.door_problems() + check.crossing_problems() + check.transform_problems()
    assert not problems, report(problems)


# --- built maps: a topology in its own frame, laid into the world ---------------------------


def test_labels_at_points_are_the_grid_labels() -> None:
    plan = office_plan(4)
    spec = world_grid_spec(plan.world, 0.15)
    free = reachable_free(plan.world, spec)
    rows, cols = np.indices(spec.shape)
    at = labels_at(plan, spec.xs_of_cols(cols), spec.ys_of_rows(rows))
    at[~free] = -1
    assert np.array_equal(at, truth_labels(plan, spec, free))
    assert labels_at(plan, np.array([-50.0]), np.array([-50.0]))[0] == -1


@pytest.mark.parametrize("degrees", [0.0, 30.0, 90.0])
def test_a_map_in_its_own_frame_is_judged_where_it_lies_in_the_world(degrees: float) -> None:
    # The floor's C-space rasterised in a frame turned by `degrees` (as a map whose first pose
    # was turned): laid back into the world by the inverse turn, every door has its one line,
    # no line crosses a room or a corridor, and the regions are the rooms.
    plan = office_plan(0)
    world = world_variant(plan.world, turn_deg=degrees)
    spec = world_grid_spec(world, 0.10)
    topo = extract_topology(reachable_free(world, spec), spec)
    back = Pose(0.0, 0.0, math.radians(-degrees))
    check = check_map(plan, topo, back)
    problems = check.door_problems() + check.crossing_problems() + check.fusion_problems()
    assert not problems, report(problems)
    assert check.doors == len(plan.doors) and check.recall > 0.98 and check.precision > 0.98
    # Laid 0.8 m off (a map placed by a wrong anchor), the lines miss their doors.
    off = check_map(plan, topo, Pose(0.8, 0.8, 0.0).compose(back))
    assert off.doors_found < off.doors and off.recall < check.recall
    # Laid beside the floor, nothing is found and the room scores are 0 (not NaN).
    away = check_map(plan, topo, Pose(500.0, 0.0, 0.0).compose(back))
    assert (away.doors_found, away.recall, away.precision) == (0, 0.0, 0.0)


@pytest.mark.parametrize("seed", [0, 4, 6])
@pytest.mark.parametrize("degrees", [2.0, 30.0])
def test_floors_turned_off_the_axes_keep_their_doors_at_ten_centimetres(
    seed: int, degrees: float
) -> None:
    # Turned off the grid's axes, walls rasterise as staircases. At 0.10 m these floors keep
    # every door's line and no cut. Not every floor does: `make topology-truth` measures 60
    # floors at nine angles (at 0.10 m one door missed and one corridor cut in all; at 0.15 m
    # the staircases' steps cost 1-2 % of the doors and cut up to 15 corridors;
    # docs/topology.md).
    plan = office_plan(seed)
    world = world_variant(plan.world, turn_deg=degrees)
    spec = world_grid_spec(world, 0.10)
    topo = extract_topology(reachable_free(world, spec), spec)
    check = check_map(plan, topo, Pose(0.0, 0.0, math.radians(-degrees)))
    problems = check.door_problems() + check.crossing_problems() + check.fusion_problems()
    assert not problems, report(problems)


@pytest.mark.parametrize("degrees", [1.0, 3.0])
def test_a_corridor_with_staircase_walls_is_not_cut(degrees: float) -> None:
    # office:4 turned by 1 or 3 degrees at 0.15 m: its 1.5 m corridors run 6 cells wide for a
    # stretch and 7 for the next. Measured by clearance, the 6-cell stretch was a cell narrower
    # and its line cut the corridor; by half-width it is half a cell narrower, no passage.
    plan = office_plan(4)
    world = world_variant(plan.world, turn_deg=degrees)
    spec = world_grid_spec(world, 0.15)
    topo = extract_topology(reachable_free(world, spec), spec)
    check = check_map(plan, topo, Pose(0.0, 0.0, math.radians(-degrees)))
    assert not check.crossing_problems(), report(check.crossing_problems())


# --- a broader sweep -----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("resolution", RESOLUTIONS)
def test_forty_floors(resolution: float) -> None:
    problems: list[str] = []
    for seed in range(40):
        check = floor(seed, resolution)
        problems += check.problems()
        if check.recall < RECALL_MIN or check.precision < PRECISION_MIN:
            problems.append(
                f"{check.where()}: recall {check.recall:.4f}, precision {check.precision:.4f}"
            )
    assert not problems, report(problems)
