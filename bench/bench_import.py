"""import carmen throughput on the Intel Research Lab log ($THRUNMAP_DATA/real_logs/intel_lab).

End to end (read the gzip, parse, write the MCAP log) against reading and splitting the lines
alone in the same process (the floor any parser stands on). Skipped when the data is absent
(THRUNMAP_DATA, default ../shared/data: bench/_data.py).
"""

from __future__ import annotations

import gzip
import sys
import tempfile
import time
from pathlib import Path

from _data import data_dir, skipped

from thrunmap.pipeline import CarmenImport, import_carmen
from thrunmap.pipeline.importers import CarmenSummary

LOG = "real_logs/intel_lab/intel-corrected.log.gz"


def main() -> int:
    log = data_dir() / LOG
    if not log.exists():
        return skipped(LOG)
    out = Path(tempfile.mkdtemp()) / "intel.mcap"
    best = float("inf")
    summary: CarmenSummary | None = None
    for _ in range(3):
        t0 = time.perf_counter()
        summary = import_carmen(
            log, out, CarmenImport(drift=1.0, odometry_from="laser", force=True)
        )
        best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    with gzip.open(log, "rt") as f:
        n = sum(1 for line in f if line.split())
    t_split = time.perf_counter() - t0
    assert summary is not None
    print(f"Intel lab CARMEN log: {n:,} lines, {summary.scans} scans")
    print(f"import carmen end to end   {n / best:10,.0f} lines/s  ({best:.2f} s)")
    print(f"gunzip and split alone     {n / t_split:10,.0f} lines/s  (baseline)")
    print(f"import / baseline time: {best / t_split:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
