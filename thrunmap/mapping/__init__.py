"""Metric maps from interpreted scans ([Thr98] section 2).

Occupancy grids with Bayesian integration in log-odds and decay (``occupancy``), wall directions and
the wall term (``walls``), and position tracking interleaved with mapping: the objective J, anytime
descent and the tracking loop (``localization``, section 2.3). It reads logs, never the simulator.
"""

from __future__ import annotations

from .localization import (
    LocalizeOptions,
    LocalizeResult,
    MatchField,
    Objective,
    Tracker,
    descend,
    localize,
)
from .occupancy import OccupancyGrid
from .walls import fold, scan_lines, wall_direction, wall_term

__all__ = [
    "LocalizeOptions",
    "LocalizeResult",
    "MatchField",
    "Objective",
    "OccupancyGrid",
    "Tracker",
    "descend",
    "fold",
    "localize",
    "scan_lines",
    "wall_direction",
    "wall_term",
]
