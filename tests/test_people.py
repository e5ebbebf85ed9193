"""People walking through the world (moving obstacles) must not wreck the map: the cells a
person walked through end up free, and the map scores nearly as well as without the person.
A person who stands still, measured the same way, is mapped as an obstacle (so the measure
can fail)."""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import NDArray

from thrunmap.evaluation.scoring import MapScore, score_map
from thrunmap.io.maps import MapData
from thrunmap.io.records import OdomRecord, PeopleRecord, ScanRecord
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.sensing.network import SonarNetwork
from thrunmap.sim.raster import distance_field, world_grid_spec
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.world import World, world_from_text
from thrunmap.trajectory import Trajectory

# A 12 x 4.4 m corridor: the robot drives back and forth along y = 1.2, a person walks along
# y = 3.2, in full view of the robot's side sonars, 2 m from the robot's lane.
CORRIDOR = """format: thrunmap-world/1
name: corridor
robot: {start: {x: 1.5, y: 1.2, heading_deg: 0}}
walls:
  - {points: [[0, 0], [12, 0], [12, 4.4], [0, 4.4]], closed: true, thickness: 0.15}
tour: [[10.5, 1.2], [1.5, 1.2]]
"""
WALKER = {"waypoints": [[2.5, 3.2], [9.5, 3.2]], "speed": 0.6, "pause": 0.5}
# The same person hardly moving: 1 cm in the whole run, a standing obstacle.
STANDER = {"waypoints": [[6.0, 3.2], [6.01, 3.2]], "speed": 0.0001, "pause": 0.5}
RESOLUTION = 0.15
DURATION = 60.0
SCAN_RATE = 2.5  # half the default: fewer scans, a faster test


def _world(person: dict[str, object] | None) -> World:
    text = CORRIDOR
    if person is not None:
        text += (
            f"people:\n  - {{waypoints: {person['waypoints']}, speed: {person['speed']}, "
            f"pause: {person['pause']}}}\n"
        )
    return world_from_text(text, origin="corridor.yaml")


@cache
def _mapped(kind: str) -> tuple[World, MapData, MapScore, int]:
    """Simulate the corridor with no person, the walker or the stander, and map it with the
    shipped network from the true poses. Returns the world, the map, its score, and how many
    sonar readings ended on the person (within 0.1 m of its circle)."""
    person = {"none": None, "walker": WALKER, "stander": STANDER}[kind]
    world = _world(person)
    records: list[object] = []
    run_simulation(world, SimConfig(seed=3, duration=DURATION, scan_rate=SCAN_RATE), records.append)
    truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    at = {r.t: r.pose for r in truth}
    scans = [r for r in records if isinstance(r, ScanRecord) and r.kind == "sonar"]
    people = {r.t: r.xy for r in records if isinstance(r, PeopleRecord)}
    on_person = 0
    for scan in scans:
        if scan.t in people:
            pose = at[scan.t]
            angles = pose.theta + scan.angles
            ends = np.stack(
                [pose.x + scan.ranges * np.cos(angles), pose.y + scan.ranges * np.sin(angles)], 1
            )
            gap = np.hypot(*(ends[:, None, :] - people[scan.t][None, :, :]).transpose(2, 0, 1))
            on_person += int((np.abs(gap - 0.25) < 0.1).any(axis=1).sum())
    net = SonarNetwork.load(count=24, resolution=RESOLUTION)
    spec = world_grid_spec(world, RESOLUTION, margin=1.0)
    grid = OccupancyGrid(spec)
    local = net.local_maps(np.stack([s.ranges for s in scans]))
    for m, scan in zip(local, scans, strict=True):
        grid.integrate(m, at[scan.t], local_resolution=net.grid.resolution)
    data = MapData(
        spec,
        grid.probabilities.astype(np.float32),
        grid.log_odds.astype(np.float32),
        grid.explored.copy(),
        {"poses": "truth"},
    )
    track = Trajectory.of([r.t for r in truth], [r.pose for r in truth])
    return world, data, score_map(data, world, track), on_person


def _cells(
    world: World, data: MapData, person: dict[str, object], radius: float = 0.25
) -> NDArray[np.bool_]:
    """Cells within ``radius`` (the person's, 0.25 m) of its route and 0.5 m from walls."""
    spec = data.spec
    xs, ys = spec.cell_centres()
    (ax, ay), (bx, by) = np.asarray(person["waypoints"], dtype=float)
    px, py = np.broadcast_to(xs, spec.shape), np.broadcast_to(ys, spec.shape)
    dx, dy = bx - ax, by - ay
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    near = np.hypot(px - (ax + t * dx), py - (ay + t * dy)) <= radius
    walls = distance_field(spec, world.obstacles(0.0), max_distance=1.0)
    return np.asarray(near & (walls >= 0.5))


def test_cells_a_person_walked_through_end_up_free() -> None:
    world, data, _, seen = _mapped("walker")
    assert seen > 50  # the sonar saw the person again and again (measured: 104 readings)
    cells = _cells(world, data, WALKER)
    assert cells.sum() > 100  # 7 m of route, about 3 cells wide (measured: 149)
    assert data.explored[cells].all()
    p = data.probabilities[cells]
    # Measured: every route cell at P = 1e-6, the floor: wherever the person was seen, later
    # readings passed through where it had been, and they outweigh it.
    assert p.max() < 0.5, f"{int((p >= 0.5).sum())} route cells look occupied"
    assert float(np.mean(p)) < 0.05


def test_a_person_walking_costs_the_map_little() -> None:
    _, _, without, _ = _mapped("none")
    _, _, walker, _ = _mapped("walker")
    # Measured: accuracy 0.703 without the person, 0.699 with it; cross-entropy 1.86 / 1.85
    # (most wrong cells of this small map lie outside the corridor, as in docs/occupancy.md).
    assert walker.accuracy > without.accuracy - 0.02
    assert walker.cross_entropy < without.cross_entropy + 0.1
    assert walker.free_explored_fraction > without.free_explored_fraction - 0.01


def test_a_person_standing_still_is_mapped_so_the_measure_can_fail() -> None:
    world, data, _, seen = _mapped("stander")
    assert seen > 50  # measured: 80 readings
    # The person's C-space footprint: its body grown by the robot's radius.
    cells = _cells(world, data, STANDER, radius=0.25 + world.robot_radius)
    # The same measure on a person who does not move: the side of it the robot sees is mapped
    # as an obstacle (measured: P 0.97), where the walker's route came out free. (The body
    # itself lies behind the face the sonar sees; the network says little of it.)
    assert data.explored[cells].any()
    assert float(data.probabilities[cells].max()) > 0.9
