"""Pictures for people, one module per stage.

Worlds and grids as PNG images (row 0 at the bottom, as in the map, written flipped so north
is up).
"""

from __future__ import annotations

from .common import atomic_save_image
from .exploration import render_exploration
from .maps import render_localization, render_map, render_relief
from .planning import render_loss_plot, render_plan
from .sensing import render_interpretation_sheet, render_scan_panel
from .topology import render_topology_panels
from .world import WorldPicture, render_run, render_world

__all__ = [
    "WorldPicture",
    "atomic_save_image",
    "render_exploration",
    "render_interpretation_sheet",
    "render_localization",
    "render_loss_plot",
    "render_map",
    "render_plan",
    "render_relief",
    "render_run",
    "render_scan_panel",
    "render_topology_panels",
    "render_world",
]
