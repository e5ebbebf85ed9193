"""rosbag2 folders as one MCAP file each, so that one log reader serves them.

The one MCAP file a folder's metadata.yaml names, or, for sqlite3 storage, a temporary MCAP
copy, so that :class:`thrunmap.io.logs.LogReader` reads both. The copy keeps the messages in
the order they were recorded (as the MCAP file of an MCAP bag holds them), not re-sorted by
their log time, so that both storages read the same when the recorder's clock stepped back.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import LogError

__all__ = ["bag_file"]


def bag_file(folder: Path) -> Path:
    """Return the MCAP file of a rosbag2 folder.

    Parameters
    ----------
    folder : Path
        A rosbag2 bag: metadata.yaml plus its storage file.

    Returns
    -------
    Path
        The folder's one MCAP file, or, for sqlite3 storage, a temporary MCAP copy (removed
        when the program ends).

    Raises
    ------
    LogError
        The folder has no readable metadata.yaml, stores its messages other than in MCAP or
        sqlite3, is split into several files, or its sqlite3 bag cannot be read.
    """
    import yaml

    meta = folder / "metadata.yaml"
    if not meta.exists():
        raise LogError(
            f"Log '{folder}' is a folder without metadata.yaml (not a rosbag2 bag); give the "
            ".mcap file inside it."
        )
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        storage = str(info.get("storage_identifier", ""))
        files = [str(f) for f in info.get("relative_file_paths", [])]
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise LogError(
            f"Bag '{folder}': metadata.yaml is not valid YAML (syntax error{where}); give the "
            "metadata.yaml rosbag2 wrote."
        ) from err
    except (OSError, KeyError, TypeError, AttributeError) as err:
        raise LogError(
            f"Bag '{folder}': metadata.yaml cannot be read ({type(err).__name__}: {err}); give "
            "the metadata.yaml rosbag2 wrote."
        ) from err
    if storage == "sqlite3":
        return _mcap_copy(folder, files)
    if storage != "mcap":
        raise LogError(
            f"Bag '{folder}' stores its messages in '{storage}', which is not read; convert "
            "it with 'ros2 bag convert' (storage_id: mcap) and pass the result."
        )
    if len(files) != 1:
        raise LogError(
            f"Bag '{folder}' is split into {len(files)} files; merge them into one MCAP file "
            "with 'ros2 bag convert'."
        )
    return folder / files[0]


def _recorded(folder: Path, files: list[str], src: Any) -> Iterator[tuple[Any, int, bytes]]:
    """Yield (connection, log time ns, data) of a sqlite3 bag in the order they were recorded.

    rosbags reads a bag in log-time order; the messages table keeps the recording order in its
    ids. Compressed bags are read through rosbags.
    """
    import sqlite3

    if src.compression_mode or not all(name.endswith(".db3") for name in files):
        yield from src.messages()
        return
    by_name = {c.topic: c for c in src.connections}
    for name in files:
        db = sqlite3.connect(f"file:{folder / Path(name).name}?mode=ro", uri=True)
        try:
            topics = dict(db.execute("SELECT id, name FROM topics"))
            rows = db.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id")
            for topic_id, stamp, data in rows:
                yield by_name[topics[topic_id]], int(stamp), bytes(data)
        finally:
            db.close()


def _mcap_copy(folder: Path, files: list[str]) -> Path:
    """Copy a sqlite3 rosbag2 bag, message by message, into a temporary MCAP bag; its file."""
    import atexit
    import shutil
    import tempfile

    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    tmp = Path(tempfile.mkdtemp(prefix="thrunmap-bag-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    target = tmp / "bag"
    try:
        with (
            Reader(folder) as src,
            Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as dst,
        ):
            out = {
                c.id: dst.add_connection(
                    c.topic,
                    c.msgtype,
                    msgdef=c.msgdef.data if c.msgdef else None,
                    rihs01=c.digest,
                )
                for c in src.connections
            }
            for conn, stamp, data in _recorded(folder, files, src):
                dst.write(out[conn.id], stamp, data)
    except Exception as err:  # a damaged bag fails somewhere in rosbags or sqlite
        raise LogError(f"Bag '{folder}' cannot be read: {type(err).__name__}: {err}.") from err
    return next(target.glob("*.mcap"))
