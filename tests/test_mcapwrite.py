"""ChunkWriter writes the file mcap's own Writer writes, byte for byte, and mcap reads it back."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from thrunmap.io.mcapwrite import CHUNK_SIZE, ChunkWriter


def _calls(seed: int, n: int) -> list[tuple[str, tuple[Any, ...]]]:
    """A random sequence of writer calls: registrations, messages, metadata, attachments."""
    rng = np.random.default_rng(seed)
    calls: list[tuple[str, tuple[Any, ...]]] = []
    schemas = channels = 0
    t = 10**9
    for _ in range(n):
        u = rng.random()
        if u < 0.03 or channels == 0:
            if schemas == 0 or rng.random() < 0.4:
                text = bytes(rng.integers(32, 127, int(rng.integers(0, 80)), dtype=np.uint8))
                calls.append(("register_schema", (f"pkg/msg/T{schemas}", "ros2msg", text)))
                schemas += 1
            meta = {f"k{j}": "v" * int(rng.integers(0, 5)) for j in range(int(rng.integers(0, 3)))}
            schema = int(rng.integers(0, schemas + 1))  # 0: no schema
            calls.append(("register_channel", (f"/topic{channels}", "cdr", schema, meta)))
            channels += 1
        elif u < 0.04:
            calls.append(("add_metadata", (f"meta{len(calls)}", {"a": str(len(calls))})))
        elif u < 0.05:
            data = bytes(rng.integers(0, 256, int(rng.integers(0, 50)), dtype=np.uint8))
            calls.append(("add_attachment", (int(t), int(t) + 1, "a.yaml", "text/yaml", data)))
        else:
            t += int(rng.integers(-(10**6), 10**8))  # now and then backwards
            data = bytes(rng.integers(0, 256, int(rng.integers(0, 300)), dtype=np.uint8))
            channel = int(rng.integers(1, channels + 1))
            sequence = int(rng.integers(0, 2**32))
            calls.append(("add_message", (channel, t, data, t + 5, sequence)))
    return calls


def _write(writer_type: str, calls: list[tuple[str, tuple[Any, ...]]], chunk_size: int) -> bytes:
    stream = io.BytesIO()
    writer: Any
    if writer_type == "mcap":
        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    else:
        writer = ChunkWriter(stream, chunk_size=chunk_size)
    writer.start(profile="ros2", library="test")
    for name, args in calls:
        if name == "add_message":
            channel, t, data, publish, sequence = args
            writer.add_message(
                channel, log_time=t, data=data, publish_time=publish, sequence=sequence
            )
        else:
            getattr(writer, name)(*args)
    writer.finish()
    return stream.getvalue()


@pytest.mark.parametrize("chunk_size", [1, 300, 5000, CHUNK_SIZE])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_same_bytes_as_mcaps_writer(seed: int, chunk_size: int) -> None:
    calls = _calls(seed, 600)
    ours = _write("ours", calls, chunk_size)
    assert ours == _write("mcap", calls, chunk_size)
    # And mcap reads it back, CRCs checked, through the summary's indexes.
    reader = make_reader(io.BytesIO(ours), validate_crcs=True)
    read = [(c.id, m.log_time, m.data, m.sequence) for _, c, m in reader.iter_messages()]
    written = [(a[0], a[1], a[2], a[4]) for name, a in calls if name == "add_message"]
    assert sorted(read, key=lambda r: r[1]) == sorted(written, key=lambda r: r[1])
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(written)


def test_a_file_without_messages_is_mcaps_too() -> None:
    calls: list[tuple[str, tuple[Any, ...]]] = [
        ("register_schema", ("a/msg/B", "ros2msg", b"int32 x")),
        ("register_channel", ("/x", "cdr", 1, {})),
        ("add_metadata", ("m", {"k": "v"})),
    ]
    assert _write("ours", calls, CHUNK_SIZE) == _write("mcap", calls, CHUNK_SIZE)
    assert _write("ours", [], CHUNK_SIZE) == _write("mcap", [], CHUNK_SIZE)
