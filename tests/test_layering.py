"""The import rules of docs/architecture.md, checked on the source.

Every module of ``thrunmap`` belongs to one layer: its subpackage (``sim``, ``io``, ...) or
``base`` for the top-level modules (``errors``, ``geometry``). A layer imports only the layers
below it in ``ORDER`` and itself, with the exceptions listed in ``EXTRA``; imports inside
functions count too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import thrunmap

PACKAGE = Path(thrunmap.__file__).parent

# Lowest first. ``sim`` stands beside the mapping side: it may use the log records and the base
# layer, and nothing of the mapping side ever imports it.
ORDER = [
    "base",
    "io",
    "sim",
    "sensing",
    "mapping",
    "planning",
    "topology",
    "exploration",
    "evaluation",
    "render",
    "pipeline",
]
# The mapping side: it must work on logs from real robots, without ground truth.
MAPPING_SIDE = {"io", "sensing", "mapping", "planning", "topology", "exploration"}
# Modules allowed beyond their layer's rule, and why.
EXTRA: dict[str, set[str]] = {
    # The network is trained on scans simulated in generated worlds and scored with the metrics.
    "thrunmap.sensing.training": {"sim", "evaluation"},
    # So is its integrated-map objective, on simulated tours.
    "thrunmap.sensing.map_objective": {"sim", "evaluation"},
}
# The modules that train the network, the only ones that may import torch.
TRAINING = {"training", "map_objective"}


def layer_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ORDER else "base"


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported_modules(path: Path) -> set[str]:
    """Absolute names of the thrunmap modules ``path`` imports, anywhere in the file."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            if target == "thrunmap":  # from thrunmap import __version__, submodules
                found.update(
                    f"thrunmap.{a.name}" if a.name != "__version__" else "thrunmap"
                    for a in node.names
                )
            elif target.startswith("thrunmap."):
                found.add(target)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("thrunmap."))
    return found


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def test_every_module_is_in_a_known_layer() -> None:
    base = {m for m in MODULES if layer_of(m) == "base"}
    assert base == {
        "thrunmap",
        "thrunmap.errors",
        "thrunmap.geometry",
        "thrunmap.jit",
        "thrunmap.threads",
        "thrunmap.trajectory",
    }, base


def test_layers_import_only_lower_layers() -> None:
    broken = []
    for module, path in MODULES.items():
        own = layer_of(module)
        allowed = set(ORDER[: ORDER.index(own) + 1])
        if own in MAPPING_SIDE:
            allowed -= {"sim"}
        allowed |= EXTRA.get(module, set())
        for target in imported_modules(path):
            if target == "thrunmap":
                continue  # the version string
            if layer_of(target) not in allowed:
                broken.append(f"{module} imports {target}")
    assert not broken, broken


def test_mapping_side_never_imports_the_simulator() -> None:
    for module, path in MODULES.items():
        if layer_of(module) in MAPPING_SIDE and module not in EXTRA:
            sim = [t for t in imported_modules(path) if layer_of(t) == "sim"]
            assert not sim, (module, sim)


def test_render_never_imports_the_simulator() -> None:
    for module, path in MODULES.items():
        if layer_of(module) == "render":
            sim = [t for t in imported_modules(path) if layer_of(t) == "sim"]
            assert not sim, (module, sim)


def test_the_checker_sees_relative_and_function_level_imports(tmp_path: Path) -> None:
    # A guard for the guard: a function-level relative import of the simulator is found.
    probe = PACKAGE / "mapping" / "_layering_probe.py"
    probe.write_text("def f():\n    from ..sim.world import World\n    return World\n")
    try:
        assert imported_modules(probe) == {"thrunmap.sim.world"}
    finally:
        probe.unlink()


def test_torch_only_in_training() -> None:
    for path in PACKAGE.rglob("*.py"):
        if path.stem not in TRAINING:
            assert "import torch" not in path.read_text(), path


def test_library_never_imports_the_cli() -> None:
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        for name in ("cli", "thrunmap_cli"):
            assert f"import {name}" not in text and f"from {name}" not in text, path


def test_every_subpackage_is_installed() -> None:
    """pyproject.toml lists the packages by hand (cli/ installs as thrunmap_cli): a subpackage
    left off the list would be missing from a regular install, which the editable one of the
    tests does not show."""
    import pytest

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    config = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {
        ".".join(init.parent.relative_to(PACKAGE.parent).parts)
        for init in PACKAGE.rglob("__init__.py")
    }
    assert set(config["packages"]) == found | {"thrunmap_cli"}
    assert config["package-dir"] == {"thrunmap_cli": "cli"}
