"""The picture of docs/real_logs.md's REP 117 section: what +Inf laser readings are worth.

A laser robot drives 4 m down the middle of a 6 m wide, 24 m long hall; its scanner reaches
8 m, so the hall's far end is out of range and every beam that looks along the hall reads +Inf
(REP 117: no return within range). The bag is written the way other tools write one, with
rosbags (rosbag2, MCAP storage): /scan (sensor_msgs/LaserScan) and /odom (nav_msgs/Odometry,
exact). It is mapped twice with the project's own build-grid (laser beam model, odometry
poses): as recorded, and with every +Inf replaced by NaN (what a reader that drops non-finite
ranges sees). Left: +Inf kept, the hall ahead is free; right: +Inf dropped, it stays unknown.

    python tools/rep117_figure.py [--out docs/img/rep117_free_space.png]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from thrunmap.io.maps import read_map
from thrunmap.pipeline import GridOptions, build_grid
from thrunmap.render import atomic_save_image, render_map

ROOT = Path(__file__).resolve().parents[1]
STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
LASER = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
BEAMS = 180
INC = math.pi / BEAMS
ANGLE_MIN = -math.pi / 2 + INC / 2
RANGE_MAX = 8.0
HALL = (-2.0, -3.0, 22.0, 3.0)  # xmin, ymin, xmax, ymax of the walls, metres


def _header(t: float, frame: str) -> Any:
    sec = int(t)
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def hall_ranges(x: float, rng: np.random.Generator) -> np.ndarray:
    """One scan from (x, 0) facing +x: distances to the hall's walls, +Inf beyond 8 m."""
    angles = ANGLE_MIN + np.arange(BEAMS) * INC
    c, s = np.cos(angles), np.sin(angles)
    xmin, ymin, xmax, ymax = HALL
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (xmax - x) / c, np.where(c < 0, (xmin - x) / c, np.inf))
        ty = np.where(s > 0, ymax / s, np.where(s < 0, ymin / s, np.inf))
    d = np.minimum(tx, ty) + rng.normal(0.0, 0.01, BEAMS)
    return np.where(d < RANGE_MAX, d, np.inf).astype(np.float32)


def write_bag(path: Path, *, drop_inf: bool) -> Path:
    """The hall drive as a rosbag2 bag; with ``drop_inf`` every +Inf is written as NaN."""
    rng = np.random.default_rng(0)
    vec = T["geometry_msgs/msg/Vector3"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        scan_conn = w.add_connection("/scan", LASER, typestore=STORE)
        odom_conn = w.add_connection("/odom", ODOMETRY, typestore=STORE)
        for k in range(81):  # 8 s at 10 Hz, 0.5 m/s; a scan every other step
            t = 0.1 * k
            x = 0.5 * t
            odom = T[ODOMETRY](
                header=_header(t, "odom"),
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                    covariance=np.zeros(36),
                ),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=vec(x=0.5, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
                    ),
                    covariance=np.zeros(36),
                ),
            )
            ns = round(t * 1e9)
            w.write(odom_conn, ns, STORE.serialize_cdr(odom, ODOMETRY))
            if k % 2:
                continue
            ranges = hall_ranges(x, rng)
            if drop_inf:
                ranges[np.isposinf(ranges)] = np.nan
            scan = T[LASER](
                header=_header(t, "laser"),
                angle_min=ANGLE_MIN,
                angle_max=ANGLE_MIN + (BEAMS - 1) * INC,
                angle_increment=INC,
                time_increment=0.0,
                scan_time=0.2,
                range_min=0.05,
                range_max=RANGE_MAX,
                ranges=ranges,
                intensities=np.zeros(0, dtype=np.float32),
            )
            w.write(scan_conn, ns + 1, STORE.serialize_cdr(scan, LASER))
    return path


def panel(bag: Path, out: Path, title: str) -> Image.Image:
    """build-grid on the bag (laser beam model, odometry poses), drawn with a title."""
    options = GridOptions(
        poses="odom", sensor="laser", extent=(-2.5, -3.5, 14.0, 3.5), force=True, score=False
    )
    build_grid(bag, out, options)
    m = read_map(out)
    image = render_map(m.probabilities, m.explored, scale=5)
    framed = Image.new("RGB", (image.width, image.height + 28), "white")
    framed.paste(image, (0, 28))
    ImageDraw.Draw(framed).text((6, 8), title, fill=(0, 0, 0))
    return framed


def main(argv: list[str] | None = None) -> int:
    """Write the picture; the path is printed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "rep117_free_space.png")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        kept = panel(
            write_bag(work / "kept", drop_inf=False),
            work / "kept_map",
            "+Inf read as no return within range: the hall ahead is free",
        )
        dropped = panel(
            write_bag(work / "dropped", drop_inf=True),
            work / "dropped_map",
            "+Inf dropped (read as NaN): the hall ahead stays unknown",
        )
    sheet = Image.new("RGB", (kept.width, kept.height + dropped.height + 10), "white")
    sheet.paste(kept, (0, 0))
    sheet.paste(dropped, (0, kept.height + 10))
    atomic_save_image(sheet, args.out)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
