"""The one exception hierarchy of thrunmap.

Every expected failure raises a subclass of :class:`ThrunmapError`; the CLI turns it into a
one-line ``Error: ...`` message and exit code 1. Messages say what failed, the bad value, and
what was expected or what to do.
"""

from __future__ import annotations

__all__ = [
    "GridError",
    "LogError",
    "LogFormatError",
    "MapError",
    "ModelError",
    "ThrunmapError",
    "ThrunmapWarning",
    "WorldError",
]


class ThrunmapError(Exception):
    """Base class of all expected failures."""


class WorldError(ThrunmapError):
    """A world file or world name is invalid."""


class LogError(ThrunmapError):
    """A log cannot be opened or lacks what a stage needs."""


class LogFormatError(LogError):
    """A log's bytes or messages are malformed (truncated, corrupt, wrong types)."""


class ModelError(ThrunmapError):
    """A sensor model file is missing, damaged, or does not fit the scans."""


class GridError(ThrunmapError):
    """A grid's geometry is invalid (resolution, origin, shape) or too large to allocate."""


class MapError(ThrunmapError):
    """A map folder or file is missing, malformed, or does not fit."""


class ThrunmapWarning(UserWarning):
    """Base class of the warnings: the input is usable but unusual.

    The CLI prints each as one ``Warning: ...`` line on stderr.
    """
