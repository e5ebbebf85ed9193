"""thrunmap: metric-topological maps from sonar and odometry logs, after S. Thrun (1998).

.. [Thr98] S. Thrun, "Learning Maps for Indoor Mobile Robot Navigation",
   Artificial Intelligence 99(1), 1998.
"""

from __future__ import annotations

from .errors import LogError, LogFormatError, ThrunmapError, WorldError
from .geometry import GridSpec, Pose
from .world import World, bundled_world_names, load_world

__version__ = "0.1.0"

__all__ = [
    "GridSpec",
    "LogError",
    "LogFormatError",
    "Pose",
    "ThrunmapError",
    "World",
    "WorldError",
    "__version__",
    "bundled_world_names",
    "load_world",
]
