"""thrunmap: metric-topological maps from sonar and odometry logs, after S. Thrun (1998).

The subpackages are the pipeline's stages (docs/architecture.md): ``sim`` (the simulator and
its worlds), ``io`` (every file format), ``sensing`` (sonar and laser interpretation),
``mapping`` (occupancy grids, walls, position tracking), ``topology``, ``planning``,
``exploration``, ``evaluation`` (scores against ground truth), ``render`` (pictures) and
``pipeline`` (what the command line calls: files in, files out).

.. [Thr98] S. Thrun, "Learning Maps for Indoor Mobile Robot Navigation",
   Artificial Intelligence 99(1), 1998.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import LogError, LogFormatError, ThrunmapError, WorldError
from .geometry import GridSpec, Pose

__all__ = [
    "GridSpec",
    "LogError",
    "LogFormatError",
    "Pose",
    "ThrunmapError",
    "WorldError",
    "__version__",
]
