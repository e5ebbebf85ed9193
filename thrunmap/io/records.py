"""The typed records of a log, as every stage reads them.

Scans, odometry and truth poses, people, the topic names, and what one pass over a log
gathers (`LogData`).

They are independent of the file format: `thrunmap.io.logs` reads and writes them as MCAP
logs of ROS 2 messages, `thrunmap.io.carmen` reads them from CARMEN text logs, and the
simulator produces them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose
from ..trajectory import Trajectory

__all__ = [
    "LogData",
    "OdomRecord",
    "PeopleRecord",
    "Record",
    "ScanKind",
    "ScanRecord",
    "TopicNames",
]

ScanKind = Literal["sonar", "laser"]


@dataclass(frozen=True)
class TopicNames:
    """Where each stream lives in a log.

    Attributes
    ----------
    sonar, laser : str
        Topics of the sonar and laser scans (sensor_msgs/msg/LaserScan).
    odom : str
        Topic of wheel odometry (nav_msgs/msg/Odometry, frame ``odom``).
    truth : str
        Topic of the simulator's true poses (nav_msgs/msg/Odometry, frame ``map``).
    tf : str
        Topic of the transforms (tf2_msgs/msg/TFMessage).
    people : str
        Topic of the simulated people (geometry_msgs/msg/PoseArray, frame ``map``).
    """

    sonar: str = "/sonar"
    laser: str = "/scan"
    odom: str = "/odom"
    truth: str = "/ground_truth"
    tf: str = "/tf"
    people: str = "/people"


@dataclass(frozen=True)
class ScanRecord:
    """One range scan.

    ``ranges`` (N,) float32 metres from the sensor centre. A reading at ``range_max`` means
    no echo (nothing came back: for a sonar most often a smooth surface met at a shallow angle,
    for a laser a dropout or nothing in range; the older logs' convention). A laser reading of
    +inf means no return within range (REP 117's +Inf: likely nothing within ``range_max``).
    NaN marks a reading the log held as invalid, too close to measure or out of the sensor's
    limits. Beam i points at ``angle_min + i * angle_increment`` radians from the robot heading.

    Attributes
    ----------
    t : float
        Time of the scan, seconds: the header stamp, when the scan was measured.
    kind : {"sonar", "laser"}
        The sensor that took it.
    ranges : (N,) ndarray of float32
        One range per beam, metres from the sensor centre; ``range_max`` for no echo, +inf
        (laser) for no return within range, NaN where invalid.
    angle_min : float
        Direction of beam 0, radians from the robot heading (robot frame).
    angle_increment : float
        Angle between neighbouring beams, radians.
    range_min, range_max : float
        The sensor's range limits, metres; ``range_max`` means no echo.
    scan_time : float
        Time from one scan to the next, seconds (the message's ``scan_time``; 0 when unknown).
    """

    t: float
    kind: ScanKind
    ranges: NDArray[np.float32]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    scan_time: float = 0.0

    @property
    def angles(self) -> NDArray[np.float64]:
        """(N,) float64 beam directions, radians from the robot heading (robot frame)."""
        return self.angle_min + np.arange(len(self.ranges), dtype=np.float64) * self.angle_increment


@dataclass(frozen=True)
class OdomRecord:
    """A pose with velocities, and how uncertain they are.

    Wheel odometry (``source='odom'``, frame odom) or simulator
    truth (``source='truth'``, frame map). ``v`` m/s forward, ``omega`` rad/s.

    Attributes
    ----------
    t : float
        Time, seconds: the header stamp, when the pose was measured.
    source : {"odom", "truth"}
        Wheel odometry or the simulator's true pose.
    pose : Pose
        The robot's pose, frame ``odom`` or ``map`` by ``source``, metres and radians.
    v : float
        Forward speed, m/s.
    omega : float
        Turn rate, rad/s counter-clockwise.
    pose_variance : tuple of 3 float
        Variances of x, y (m^2) and heading (rad^2), the diagonal of the message's pose
        covariance; zeros when exact (truth) or not known.
    twist_variance : tuple of 2 float
        Variances of ``v`` (m^2/s^2) and ``omega`` (rad^2/s^2), from the twist covariance;
        zeros when exact or not known.
    """

    t: float
    source: Literal["odom", "truth"]
    pose: Pose
    v: float = 0.0
    omega: float = 0.0
    pose_variance: tuple[float, float, float] = (0.0, 0.0, 0.0)
    twist_variance: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PeopleRecord:
    """Positions (P, 2) metres, map frame, of the simulated people at time ``t``.

    Attributes
    ----------
    t : float
        Time, seconds: the header stamp.
    xy : (P, 2) ndarray of float64
        One (x, y) per person, map frame, metres.
    """

    t: float
    xy: NDArray[np.float64]


Record = ScanRecord | OdomRecord | PeopleRecord


@dataclass(frozen=True)
class LogData:
    """What :meth:`LogReader.read` gathers from a log in one pass.

    Attributes
    ----------
    scans : tuple of ScanRecord
        The scans of the kind asked for, in time order (empty when none was asked for or the
        log holds none).
    odometry : Trajectory or None
        Wheel odometry (frame ``odom``, metres and radians, seconds), from nav_msgs/Odometry
        or the odom -> base_link transform on a TF topic; None when it was not asked for or
        the log holds no odometry messages.
    truth : Trajectory or None
        The simulator's true poses (frame ``map``); None when not asked for or absent.
    """

    scans: tuple[ScanRecord, ...]
    odometry: Trajectory | None
    truth: Trajectory | None
