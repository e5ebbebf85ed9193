"""The simulated world as a picture's input: rasters and shapes taken from a `World`.

Drawing (``thrunmap.render``) never imports the simulator; this is where the two meet.
"""

from __future__ import annotations

import numpy as np

from ..render.world import WorldPicture
from ..sim.raster import cspace_grid, obstacle_grid, world_grid_spec
from ..sim.world import World

__all__ = ["world_picture"]


def world_picture(world: World, *, resolution: float = 0.05, t: float = 0.0) -> WorldPicture:
    """Take the world at time ``t`` on a grid of ``resolution`` metres, for `render_world`.

    Parameters
    ----------
    world : World
        The simulated world.
    resolution : float
        Cell size of the raster in metres.
    t : float
        Simulated time in seconds (doors that follow a schedule, people).

    Returns
    -------
    WorldPicture
        Rasters on the world's grid at ``resolution`` and shapes in metres, world frame.
    """
    spec = world_grid_spec(world, resolution)
    xs, ys = spec.cell_centres()
    floor = np.zeros(spec.shape, dtype=bool)
    for patch in world.floor:
        floor |= (xs >= patch.xmin) & (xs <= patch.xmax) & (ys >= patch.ymin) & (ys <= patch.ymax)
    routes = []
    for person in world.people:
        pts = [tuple(p) for p in person.waypoints]
        if person.loop:
            pts.append(pts[0])
        routes.append(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
    return WorldPicture(
        spec=spec,
        obstacles=obstacle_grid(world, spec, t=t),
        cspace=cspace_grid(world, spec, t=t),
        floor=floor,
        doors=[(tuple(d.a), tuple(d.b), d.is_open(t)) for d in world.doors],  # type: ignore[misc]
        routes=routes,
        start=world.start,
        robot_radius=world.robot_radius,
    )
