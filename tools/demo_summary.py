"""One line of a `make demo` stage's result, from the JSON its thrunmap command printed.

    python tools/demo_summary.py STAGE RESULT.json

STAGE is one of simulate, info, interpret, localize, topology, plan, loss. Exits 1 with a
one-line message when the result is missing or not JSON (the command failed; its own error
is above).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _simulate(d: dict[str, Any]) -> str:
    return (
        f"{d['log']}: {d['world']}, seed {d['seed']}, {d['duration']:.0f} s, "
        f"{d['distance']:.1f} m driven, {d['scans']} sonar scans; "
        f"dead reckoning {d['final_error']:.2f} m off at the end"
    )


def _info(d: dict[str, Any]) -> str:
    sonar = d["sonar"]
    dr = d["dead_reckoning"]
    return (
        f"{d['path']}: {sum(t['count'] for t in d['topics'].values()):,} messages on "
        f"{len(d['topics'])} topics; sonar {sonar['correct']:.0%} within "
        f"{sonar['tolerance'] * 100:.0f} cm, {sonar['long']:.0%} too long; "
        f"dead reckoning off by up to {dr['max_position']:.2f} m"
    )


def _interpret(d: dict[str, Any]) -> str:
    scans = ", ".join(str(s) for s in d["scans"])
    return f"{d['png']}: scans {scans}, {' beside '.join(d['interpreters'])}"


def _localize(d: dict[str, Any]) -> str:
    loc, dr = d["localized"], d["dead_reckoning"]
    text = (
        f"{d['out']}: {d['scans']} scans, position error RMSE {loc['ate_rmse']:.2f} m "
        f"(dead reckoning {dr['ate_rmse']:.2f} m)"
    )
    if d.get("map_score") and d.get("dead_reckoning_map_score"):
        text += (
            f"; map AUC {d['map_score']['auc']:.3f} "
            f"(dead reckoning's {d['dead_reckoning_map_score']['auc']:.3f})"
        )
    return text


def _topology(d: dict[str, Any]) -> str:
    u = d["unpruned"]
    text = (
        f"{d['topology']}: {u['regions']} regions, {u['critical_lines']} critical lines, "
        f"{u['cycles']} cycles"
    )
    if d.get("pruned"):
        text += f"; pruned {d['pruned']['regions']} regions"
    return text


def _plan(d: dict[str, Any]) -> str:
    regions = " -> ".join(str(r) for r in d["regions"])
    return (
        f"regions {regions}: hierarchical {d['hierarchical_length']:.2f} m, grid-optimal "
        f"{d['optimal_length']:.2f} m, loss {d['loss_percent']:.1f} %"
    )


def _loss(d: dict[str, Any]) -> str:
    return (
        f"{d['experiments']:,} start/goal pairs (spacing {d['spacing']:g} cells): loss "
        f"{d['loss_total_percent']:.2f} % (topological {d['loss_topological_percent']:.2f} %, "
        f"triplet {d['loss_triplet_percent']:.2f} %), {d['loss_free_fraction']:.0%} loss-free, "
        f"{d['not_reached']} not reaching the goal"
    )


STAGES: dict[str, Callable[[dict[str, Any]], str]] = {
    "simulate": _simulate,
    "info": _info,
    "interpret": _interpret,
    "localize": _localize,
    "topology": _topology,
    "plan": _plan,
    "loss": _loss,
}


def main() -> int:
    if len(sys.argv) != 3 or sys.argv[1] not in STAGES:
        print(f"usage: demo_summary.py {{{','.join(STAGES)}}} RESULT.json", file=sys.stderr)
        return 2
    stage, path = sys.argv[1], Path(sys.argv[2])
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        print(f"demo: {stage} gave no result ({path})", file=sys.stderr)
        return 1
    print(f"{stage + ':':11s}{STAGES[stage](result)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
