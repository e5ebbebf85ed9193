"""Randomly damaged copies of a valid log: every outcome is valid records or the clean error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from thrunmap.errors import LogError
from thrunmap.io.logs import LogReader
from thrunmap.io.records import OdomRecord, PeopleRecord, ScanRecord


def _read_all(path: Path) -> None:
    try:
        reader = LogReader(path)
        reader.metadata()
        reader.world_text()
        for rec in reader.records():
            assert isinstance(rec, (ScanRecord, OdomRecord, PeopleRecord))
            if isinstance(rec, ScanRecord):
                finite = rec.ranges[np.isfinite(rec.ranges)]
                assert (finite >= 0).all()
    except LogError as err:
        message = str(err)
        assert message and "\n" not in message and str(path) in message


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_mutated_logs_fail_cleanly(small_log: Path, tmp_path: Path, data: st.DataObject) -> None:
    raw = bytearray(small_log.read_bytes())
    edits = data.draw(
        st.lists(
            st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)), min_size=1, max_size=8
        )
    )
    for pos, value in edits:
        raw[pos] = value
    path = tmp_path / "mutated.mcap"
    path.write_bytes(bytes(raw))
    _read_all(path)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_truncated_logs_fail_cleanly(small_log: Path, tmp_path: Path, data: st.DataObject) -> None:
    raw = small_log.read_bytes()
    cut = data.draw(st.integers(0, len(raw) - 1))
    keep_tail = data.draw(st.booleans())
    # Keeping the tail magic makes the reader go past the magic check into the records.
    damaged = raw[:cut] + (raw[-8:] if keep_tail else b"")
    path = tmp_path / "truncated.mcap"
    path.write_bytes(damaged)
    _read_all(path)
