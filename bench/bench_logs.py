"""Log write and read throughput, against baselines run in the same process.

Write: thrunmap's LogWriter (packing ROS 2 messages as CDR, MCAP chunks) against
the mcap Writer alone given the same CDR bytes pre-serialised (the floor any writer pays).
Read: LogReader.records() (typed, validated, time-ordered records) against rosbags' own Reader
with deserialize_cdr on the same file (an independent, widely used reader).
Target: at least 50,000 messages per second each way.
"""

from __future__ import annotations

import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from mcap.writer import Writer

from thrunmap.io.logs import LogReader, LogWriter
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.worlds import load_world

TARGET = 50_000
WRITE_RATIO = 0.7  # against the bare mcap writer
READ_RATIO = 0.8  # against rosbags' Reader with its CDR decoding


def best_of(runs: int, fn) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    world = load_world("map1")
    records: list = []
    run_simulation(world, SimConfig(seed=1, duration=600.0), records.append)
    tmp = Path(tempfile.mkdtemp())
    log = tmp / "bench.mcap"
    counts: dict[str, int] = {}

    def write_ours() -> None:
        with LogWriter(log, metadata={"bench": "1"}) as w:
            for r in records:
                w.write(r)
        counts["messages"] = w.count

    t_write = best_of(3, write_ours)
    n = counts["messages"]

    # Baseline writer: the same messages as CDR bytes, straight into an MCAP writer.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    raw: list[tuple[str, str, int, bytes]] = []
    with Reader(log) as reader:
        for conn, stamp, data in reader.messages():
            raw.append((conn.topic, conn.msgtype, stamp, bytes(data)))

    def write_raw() -> None:
        with open(tmp / "raw.mcap", "wb") as f:
            w = Writer(f)
            w.start(profile="ros2")
            schemas: dict[str, int] = {}
            channels: dict[str, int] = {}
            for topic, msgtype, stamp, data in raw:
                if topic not in channels:
                    text, _ = store.generate_msgdef(msgtype, ros_version=2)
                    schemas.setdefault(
                        msgtype, w.register_schema(msgtype, "ros2msg", text.encode())
                    )
                    channels[topic] = w.register_channel(topic, "cdr", schemas[msgtype])
                w.add_message(channels[topic], log_time=stamp, data=data, publish_time=stamp)
            w.finish()

    t_write_raw = best_of(3, write_raw)

    def read_ours() -> None:
        counts["read"] = sum(1 for _ in LogReader(log).records())

    def read_rosbags() -> None:
        k = 0
        with Reader(log) as reader:
            for conn, _, data in reader.messages():
                if conn.topic != "/tf":
                    store.deserialize_cdr(data, conn.msgtype)
                    k += 1
        counts["read_rosbags"] = k

    t_read = best_of(3, read_ours)
    t_read_rb = best_of(3, read_rosbags)
    n_read = counts["read"]
    assert n_read == counts["read_rosbags"], (n_read, counts["read_rosbags"])

    tracemalloc.start()
    read_ours()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    w_rate, r_rate = n / t_write, n_read / t_read
    print(
        f"log: {n} messages ({n_read} records without /tf), {log.stat().st_size / 1e6:.1f} MB, "
        "a 10-minute map1 run"
    )
    print(
        f"write  thrunmap  {w_rate:10,.0f} msg/s   mcap alone (pre-serialised) "
        f"{n / t_write_raw:10,.0f} msg/s   ratio {t_write_raw / t_write:.2f}"
    )
    print(
        f"read   thrunmap  {r_rate:10,.0f} msg/s   rosbags Reader + CDR       "
        f"{n_read / t_read_rb:10,.0f} msg/s   ratio {t_read_rb / t_read:.2f}"
    )
    print(f"read peak Python memory: {peak / 1e6:.1f} MB")
    ok = w_rate >= TARGET and r_rate >= TARGET
    print(f"target {TARGET:,} msg/s each way: {'met' if ok else 'NOT met'}")
    for what, ratio, want in (
        ("write", t_write_raw / t_write, WRITE_RATIO),
        ("read", t_read_rb / t_read, READ_RATIO),
    ):
        print(f"target {what} ratio >= {want}: {'met' if ratio >= want else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
