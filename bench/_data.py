"""Where the data from outside the repository lies: the setting THRUNMAP_DATA.

THRUNMAP_DATA names the data folder (real_logs/, room_segmentation/); a relative value is taken
from the working directory. Unset, it is ../shared/data beside the repository, as make sets it.
"""

from __future__ import annotations

import os
from pathlib import Path

DEFAULT = "../shared/data"
_ROOT = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    """The data folder: $THRUNMAP_DATA, else ../shared/data from the repository root."""
    value = os.environ.get("THRUNMAP_DATA")
    return Path(value).expanduser().resolve() if value else (_ROOT / DEFAULT).resolve()


def skipped(what: str) -> int:
    """Say that the benchmark is skipped for want of ``what``; the exit status (0) to return."""
    print(f"skipped: {what} not found under {data_dir()}; set THRUNMAP_DATA")
    return 0
