"""Print the map scores of `make map-scores` as a Markdown table (network against classic)."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main() -> int:
    runs = Path(sys.argv[1])
    print(
        "| world | resolution | interpreter | explored cells | cross-entropy | accuracy | AUC "
        "| free C-space explored |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for world in sys.argv[2:]:
        for sensor in ("network", "classic"):
            folder = runs / f"{world}_{sensor}"
            score = json.loads((folder / "map_score.json").read_text())
            meta = folder / "map.yaml"
            res = next(
                line.split(":")[1].strip()
                for line in meta.read_text().splitlines()
                if line.startswith("resolution")
            )
            print(
                f"| {world} | {res} m | {sensor} | {score['explored_cells']:,} | "
                f"{score['cross_entropy']:.3f} | {score['accuracy']:.3f} | {score['auc']:.3f} | "
                f"{score['free_explored_fraction']:.1%} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
