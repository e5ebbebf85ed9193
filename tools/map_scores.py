"""Map scores of the network against the classic model, true poses (``make map-scores``).

One tour (seed 1) of each world, mapped at the paper's resolution (map2 at 10 cm, the rest at
15 cm) with both interpreters and both integrations ("walls", the default, and "paper"), and
scored against the ground truth (docs/occupancy.md, "Scoring"). The office worlds given are
held out: training uses office:0..31 and validation office:1000..1007.

Prints a Markdown table and writes OUT/map_scores.json; the logs and maps go under RUNS.
With --figure, also draws the first world's maps side by side: the network with the paper's
integration, the network with "walls", the classic model with "walls" (docs/occupancy.md).

    python tools/map_scores.py [--runs results/runs] [--out results] [--figure PNG]
        [--worlds map1,map2,map3,office:2000,office:2001,office:2002,office:2003,office:2004]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from thrunmap.pipeline import GridOptions, build_grid, simulate_to_log
from thrunmap.sim.simulator import SimConfig

WORLDS = "map1,map2,map3,office:2000,office:2001,office:2002,office:2003,office:2004"
RESOLUTION = {"map2": 0.10}  # the paper's; every other world 15 cm
SENSORS = ("network", "classic")
INTEGRATIONS = ("walls", "paper")
MEASURES = (
    ("cross_entropy", "cross-entropy", "{:.3f}"),
    ("accuracy", "accuracy", "{:.3f}"),
    ("auc", "AUC", "{:.3f}"),
    ("false_free_beyond_fraction", "false free beyond walls", "{:.1%}"),
    ("false_free_outside_fraction", "of which outside the building", "{:.1%}"),
    ("wall_recall", "wall recall", "{:.1%}"),
    ("false_openings", "false openings", "{}"),
    ("largest_free_component", "largest free / true free", None),
)


PER_CELL = ("cross_entropy", "accuracy", "auc")


def _better(key: str, a: float, b: float) -> bool:
    """Whether score ``a`` beats ``b`` (cross-entropy lower, accuracy and AUC higher)."""
    return a < b if key == "cross_entropy" else a > b


def _folder(world: str) -> str:
    return world.replace(":", "_")


def run(runs: Path, worlds: list[str]) -> dict[str, Any]:
    """Simulate (once) and map every world; return the scores by world, integration, sensor."""
    runs.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    for world in worlds:
        log = runs / f"{_folder(world)}.mcap"
        if not log.exists():
            simulate_to_log(world, log, SimConfig(seed=1))
        res = RESOLUTION.get(world, 0.15)
        for integration in INTEGRATIONS:
            for sensor in SENSORS:
                folder = runs / f"{_folder(world)}_{sensor}_{integration}"
                options = GridOptions(
                    poses="truth",
                    sensor=sensor,
                    resolution=res,
                    integration=integration,
                    force=True,
                )
                result = build_grid(log, folder, options)
                assert result.score is not None
                out.setdefault(world, {}).setdefault(integration, {})[sensor] = {
                    "resolution": res,
                    **result.score.as_dict(),
                }
    return out


def table(scores: dict[str, Any]) -> list[str]:
    """The scores as a Markdown table; the better of network and classic in bold."""
    head = "| world | integration | interpreter | " + " | ".join(m[1] for m in MEASURES) + " |"
    lines = [head, "|" + "---|" * (3 + len(MEASURES))]
    for world, by_integration in scores.items():
        for integration, by_sensor in by_integration.items():
            for sensor, s in by_sensor.items():
                other = by_sensor["classic" if sensor == "network" else "network"]
                cells = []
                for key, _, fmt in MEASURES:
                    if fmt is None:
                        cells.append(f"{s[key] / s['grid_free_cells']:.3f}")
                        continue
                    text = fmt.format(s[key])
                    if key in PER_CELL and _better(key, s[key], other[key]):
                        text = f"**{text}**"
                    cells.append(text)
                lines.append(f"| {world} | {integration} | {sensor} | " + " | ".join(cells) + " |")
    return lines


PANELS = (
    ("network", "paper", "network, paper's integration"),
    ("network", "walls", "network, walls"),
    ("classic", "walls", "classic, walls"),
)


def figure(runs: Path, world: str, scores: dict[str, Any], path: Path) -> None:
    """Draw ``world``'s maps (map.png of each folder) side by side, each captioned."""
    from PIL import Image, ImageDraw

    from thrunmap.render import atomic_save_image

    panels = []
    for sensor, integration, caption in PANELS:
        image = Image.open(runs / f"{_folder(world)}_{sensor}_{integration}" / "map.png")
        s = scores[world][integration][sensor]
        text = (
            f"{caption}: accuracy {s['accuracy']:.3f}, "
            f"false free beyond walls {s['false_free_beyond_fraction']:.1%}"
        )
        strip = Image.new("RGB", (image.width, 28), "white")
        ImageDraw.Draw(strip).text((8, 8), text, fill="black")
        panel = Image.new("RGB", (image.width, image.height + strip.height), "white")
        panel.paste(image.convert("RGB"), (0, 0))
        panel.paste(strip, (0, image.height))
        panels.append(panel)
    width = sum(p.width for p in panels) + 8 * (len(panels) - 1)
    sheet = Image.new("RGB", (width, max(p.height for p in panels)), "white")
    x = 0
    for panel in panels:
        sheet.paste(panel, (x, 0))
        x += panel.width + 8
    atomic_save_image(sheet, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("results/runs"))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--worlds", default=WORLDS)
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args()
    worlds = [w for w in args.worlds.split(",") if w]
    scores = run(args.runs, worlds)
    if args.figure is not None:
        figure(args.runs, worlds[0], scores, args.figure)
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / "map_scores.json"
    tmp = target.with_name(target.name + ".part")
    tmp.write_text(json.dumps(scores, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, target)
    print("\n".join(table(scores)))
    wins = {
        integration: all(
            _better(k, by[integration]["network"][k], by[integration]["classic"][k])
            for by in scores.values()
            for k in PER_CELL
        )
        for integration in INTEGRATIONS
    }
    print()
    for integration, won in wins.items():
        print(f"{integration}: the network beats the classic model on every measure and map: {won}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
