"""The interpreter a log's scans call for, checked against the log's sensor layout.

The sonar network, the classic sonar model or the laser beam model. Shared by every stage
that maps.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import ThrunmapError
from ..io.records import ScanRecord
from ..sensing.classic import ClassicSonarModel
from ..sensing.laser import LaserBeamModel
from ..sensing.local_grid import Interpreter
from ..sensing.network import SonarNetwork

__all__ = ["check_sonar_layout", "interpreter_for"]


def interpreter_for(
    log: Path, first: ScanRecord, *, sensor: str, model: Path | None, resolution: float
) -> Interpreter:
    """Choose and set up the interpreter for a log's scans.

    Parameters
    ----------
    log : Path
        The log, named in errors.
    first : ScanRecord
        A scan of the log: its beam layout configures the interpreter.
    sensor : {"network", "classic", "laser"}
        The sonar network, the classic inverse sonar model, or the laser beam model.
    model : Path or None
        A sonar network file; None for the one shipped for the ring's size.
    resolution : float
        Cell size of the local maps, metres.

    Returns
    -------
    Interpreter
        Its local grid at ``resolution``, robot frame.

    Raises
    ------
    ModelError
        The sonar network file is missing, unreadable, or for another ring size.
    ThrunmapError
        The sonar scans do not come from the ring the network was trained for.
    """
    if sensor == "laser":
        return LaserBeamModel(
            first.angle_min,
            first.angle_increment,
            len(first.ranges),
            max_range=first.range_max,
            resolution=resolution,
        )
    net = SonarNetwork.load(model, resolution=resolution, count=len(first.ranges))
    check_sonar_layout(log, first, net)
    if sensor == "classic":
        return ClassicSonarModel(count=net.count, max_range=net.max_range, resolution=resolution)
    return net


def check_sonar_layout(log: Path, scan: ScanRecord, net: SonarNetwork) -> None:
    """Check that the scans come from the ring the network was trained for.

    Parameters
    ----------
    log : Path
        The log, named in errors.
    scan : ScanRecord
        A sonar scan of the log.
    net : SonarNetwork
        The network that will interpret the scans.

    Raises
    ------
    ThrunmapError
        The maximum range or the beam spacing differ from the network's.
    """
    count = len(scan.ranges)
    if abs(scan.range_max - net.max_range) > 1e-3:
        raise ThrunmapError(
            f"Log '{log}': the sonar reports ranges up to {scan.range_max:g} m but the model was "
            f"trained for {net.max_range:g} m; train one for this sonar with 'thrunmap train-net'."
        )
    if abs(scan.angle_min) > 1e-3 or abs(scan.angle_increment - 2 * math.pi / count) > 1e-3:
        raise ThrunmapError(
            f"Log '{log}': the sonar scans start at {math.degrees(scan.angle_min):.1f} deg with "
            f"{math.degrees(scan.angle_increment):.2f} deg spacing; the sonar models expect an "
            f"even ring from 0 deg ({360 / count:.2f} deg spacing)."
        )
