"""The import rules of docs/architecture.md, checked on the source."""

from __future__ import annotations

import ast
from pathlib import Path

import thrunmap

PACKAGE = Path(thrunmap.__file__).parent
# Ground truth and simulation: only the simulator, evaluation and the pipeline may use them.
SIMULATION = {
    "world",
    "raster",
    "raycast",
    "generator",
    "sonar",
    "robot",
    "route",
    "simulator",
    "training",
}
# The base layer imports nothing else of the package.
BASE = {"errors", "geometry"}
# Modules on the mapping side: they must work on logs without ground truth.
MAPPING = {
    "logs",
    "bags",
    "sensor_model",
    "metrics",
    "occupancy",
    "trajectory",
    "topology",
    "walls",
    "localization",
    "carmen",
    "relations",
    "planning",
    "hierarchy",
    "loss",
    "exploration",
}


def imports_of(module: str) -> set[str]:
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            found.add((node.module or "").split(".")[0])
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("thrunmap."):
            found.add(node.module.split(".")[1])  # type: ignore[union-attr]
    return found - {""}


def test_base_layer_imports_nothing_of_the_package() -> None:
    for module in BASE:
        assert imports_of(module) <= BASE, module


def test_mapping_side_never_imports_the_simulator() -> None:
    for module in MAPPING:
        assert not imports_of(module) & SIMULATION, module


def test_torch_only_in_training() -> None:
    for path in PACKAGE.rglob("*.py"):
        if path.stem != "training":
            assert "import torch" not in path.read_text(), path


def test_library_never_imports_the_cli() -> None:
    for path in PACKAGE.rglob("*.py"):
        assert "import cli" not in path.read_text() and "from cli" not in path.read_text(), path
