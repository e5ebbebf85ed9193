"""Hostile input, one class at a time, fed to every command that takes it.

Each class is one parametrised test over the commands (test ids name the class, the command
and the case), so a regression names the class it belongs to:

- ``test_nonfinite_numbers``: NaN and infinities in every numeric option of every command
  (found by walking the click tree, so a new option is covered the day it is added).
- ``test_existing_outputs``: every output of every command, already there, without --force.
- ``test_failed_run_leaves_nothing``: a run that fails after it started writing.
- ``test_signals_leave_nothing``: SIGTERM and SIGINT in the middle of a write.
- ``test_absurd_sizes``: grids too large to allocate, experiments with nothing to measure.
- ``test_damaged_files``: damaged maps, models, topologies, trajectories and logs, fed to
  every command that reads them.

Every case must end in a one-line ``Error: ...`` (exit 1) or a usage error (exit 2), with no
traceback, nothing left under the output names and existing files unchanged.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

import click
import numpy as np
import pytest
from click.testing import CliRunner, Result

from tests.conftest import DATA
from thrunmap_cli.main import main

WORLD = str(DATA / "two_rooms.yaml")
A, B = "1.5,1.5", "8.5,6.5"  # free points of the two-room world, one in each room


@dataclass(frozen=True)
class Inputs:
    """Small valid inputs of every kind, made once."""

    log: Path
    laser_log: Path
    map: Path
    topology: Path
    tum: Path
    relations: Path
    carmen: Path
    model: Path


@pytest.fixture(scope="session")
def inputs(tmp_path_factory: pytest.TempPathFactory, small_log: Path) -> Inputs:
    root = tmp_path_factory.mktemp("hostile")
    runner = CliRunner()

    def run(*args: str) -> None:
        result = runner.invoke(main, list(args))
        assert result.exit_code == 0, result.output

    run("worlds", WORLD, "--export-map", str(root / "map"), "--resolution", "0.2")
    run("extract-topology", str(root / "map"), "--out", str(root / "topo"))
    tum = root / "traj.tum"
    tum.write_text("".join(f"{t:.1f} {0.1 * t:.3f} 1.5 0 0 0 0 1\n" for t in range(20)))
    relations = root / "rel.txt"
    relations.write_text("1.0 5.0 0.4 0 0 0 0 0\n2.0 9.0 0.7 0 0 0 0 0\n")
    carmen = root / "log.clf"
    beams = " ".join(["2.0"] * 180)
    carmen.write_text(
        "".join(
            f"FLASER 180 {beams} {0.1 * i:.2f} 0 0 {0.1 * i:.2f} 0 0 {i:.1f} host {i:.1f}\n"
            for i in range(10)
        )
    )
    from thrunmap.sensing.network import default_model_path

    return Inputs(
        log=small_log,
        laser_log=small_log,
        map=root / "map",
        topology=root / "topo",
        tum=tum,
        relations=relations,
        carmen=carmen,
        model=default_model_path(24),
    )


def valid_args(command: str, i: Inputs, out: Path) -> list[str]:
    """A quick, valid invocation of ``command`` writing under ``out``."""
    o = str(out)
    table: dict[str, list[str]] = {
        "simulate": ["simulate", "-w", WORLD, "--duration", "2", "-o", f"{o}/run.mcap"],
        "explore": ["explore", "-w", WORLD, "--duration", "2", "-o", f"{o}/run.mcap"],
        "navigate": ["navigate", "-w", WORLD, "--goal", B, "--duration", "2", "-o", f"{o}/r.mcap"],
        "info": ["info", str(i.log), "--no-sonar-stats"],
        "worlds": ["worlds", WORLD, "--stats"],
        "train-net": ["train-net", "-o", f"{o}/model.npz"],
        "interpret": ["interpret", str(i.log), "--scan", "3", "-o", f"{o}/scan.png"],
        "build-grid": ["build-grid", str(i.log), "--poses", "truth", "-o", f"{o}/map"],
        "score-map": ["score-map", str(i.map), str(i.log)],
        "localize": ["localize", str(i.log), "-o", f"{o}/loc"],
        "score-relations": ["score-relations", str(i.tum), str(i.relations)],
        "extract-topology": ["extract-topology", str(i.map), "-o", f"{o}/topo"],
        "plan": ["plan", str(i.topology), "--from", A, "--to", B],
        "evaluate-loss": ["evaluate-loss", str(i.topology), "-o", f"{o}/loss"],
        "import carmen": ["import", "carmen", str(i.carmen), "-o", f"{o}/c.mcap"],
    }
    return table[command]


def _commands() -> Iterator[tuple[str, click.Command]]:
    for name, command in main.commands.items():
        if isinstance(command, click.Group):
            for sub, leaf in command.commands.items():
                yield f"{name} {sub}", leaf
        else:
            yield name, command


# Options that take numbers inside a string: a bad number there must fail the same way.
TEXT_NUMBERS = {
    "--extent": ("nan,0,5,5", "0,0,inf,5"),
    "--goal": ("nan,1", "1,inf"),
    "--from": ("nan,1", "1,-inf"),
    "--to": ("inf,1", "1,nan"),
}


def _nonfinite_cases() -> Iterator[tuple[str, str, str]]:
    for name, command in _commands():
        for param in command.params:
            if not isinstance(param, click.Option):
                continue
            option = max(param.opts, key=len)
            if isinstance(param.type, click.types.FloatParamType):
                values: tuple[str, ...] = ("nan", "inf", "-inf")
            elif option in TEXT_NUMBERS:
                values = TEXT_NUMBERS[option]
            else:
                continue
            for value in values:
                yield name, option, value


@contextmanager
def time_limit(seconds: int) -> Iterator[None]:
    """Fail a case that does not end (a run that never stops is a failure, not a hang)."""

    def expire(signum: int, frame: FrameType | None) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def invoke(args: list[str], seconds: int = 60) -> Result:
    with time_limit(seconds):
        return CliRunner().invoke(main, args)


def assert_clean_failure(result: Result, code: int, *needles: str) -> None:
    """Exit ``code``, no traceback, and an error line that holds each of ``needles``."""
    out = result.output
    assert not isinstance(result.exception, TimeoutError), f"endless run: {out[-300:]}"
    assert result.exit_code == code, f"exit {result.exit_code}: {out[-500:]}"
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"traceback: {result.exception!r}"
    )
    assert "Traceback" not in out
    errors = [line for line in out.splitlines() if line.startswith("Error")]
    assert errors, out
    for needle in needles:
        assert needle in out, f"{needle!r} not in {out!r}"


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")} if folder.exists() else set()


# -- non-finite numbers --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("command", "option", "value"),
    list(_nonfinite_cases()),
    ids=[f"{c}{o}={v}" for c, o, v in _nonfinite_cases()],
)
def test_nonfinite_numbers(
    inputs: Inputs, tmp_path: Path, command: str, option: str, value: str
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    result = invoke([*valid_args(command, inputs, out), option, value], seconds=30)
    assert_clean_failure(result, 2, option)
    assert files_under(out) == set(), "a refused run wrote files"


def test_every_numeric_option_is_covered() -> None:
    """The walk finds float options in every command that has them (guards the walk itself)."""
    found = {c for c, _, _ in _nonfinite_cases()}
    assert {"simulate", "build-grid", "localize", "evaluate-loss", "worlds"} <= found
    assert {"score-relations", "extract-topology", "import carmen", "plan"} <= found


# -- existing outputs ----------------------------------------------------------------------------

# (command, the output's option or None for --out, file or folder, extra arguments)
OUTPUTS: list[tuple[str, str, str, list[str]]] = [
    ("simulate", "-o", "file", []),
    ("explore", "-o", "file", []),
    ("explore", "--map-out", "folder", []),
    ("explore", "--png", "file", []),
    ("navigate", "-o", "file", []),
    ("info", "--png", "file", []),
    ("worlds", "--png", "file", []),
    ("worlds", "--export-map", "folder", []),
    ("train-net", "-o", "file", []),
    ("interpret", "-o", "file", []),
    ("build-grid", "-o", "folder", []),
    ("build-grid", "--mcap", "file", []),
    ("localize", "-o", "folder", []),
    ("extract-topology", "-o", "folder", []),
    ("plan", "--png", "file", []),
    ("evaluate-loss", "-o", "folder", []),
    ("import carmen", "-o", "file", []),
    ("import carmen", "--tum", "file", ["--truth-from-scans"]),
]


def _with_output(args: list[str], option: str, target: Path) -> list[str]:
    """``args`` with ``option`` pointing at ``target`` (replaced if there, added otherwise)."""
    args = list(args)
    if option in args:
        args[args.index(option) + 1] = str(target)
    else:
        args += [option, str(target)]
    return args


@pytest.mark.parametrize(
    ("command", "option", "kind", "extra"),
    OUTPUTS,
    ids=[f"{c}{o}" for c, o, _, _ in OUTPUTS],
)
def test_existing_outputs(
    inputs: Inputs, tmp_path: Path, command: str, option: str, kind: str, extra: list[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    suffix = {"--png": ".png", "--tum": ".tum", "--mcap": ".mcap"}.get(option, "")
    if kind == "file" and option == "-o":
        suffix = {"train-net": ".npz", "interpret": ".png"}.get(command, ".mcap")
    target = out / f"existing{suffix}"
    if kind == "folder":
        target.mkdir()
        (target / "keep.txt").write_text("mine")
    else:
        target.write_bytes(b"mine")
    before = {p: p.read_bytes() for p in files_under(out) if p.is_file()}
    args = _with_output(valid_args(command, inputs, out), option, target) + extra
    result = invoke(args)
    assert_clean_failure(result, 1, "exists", "--force")
    after = {p: p.read_bytes() for p in files_under(out) if p.is_file()}
    assert after == before, "a refused run changed or added files"


# -- a failure after writing began ---------------------------------------------------------------


def _blocked(out: Path) -> Path:
    """A path whose parent is a regular file: writing there fails late, at open time."""
    blocker = out / "blocker"
    blocker.write_text("a file, not a folder")
    return blocker / "x"


FAILURES: list[tuple[str, Callable[[Inputs, Path], list[str]]]] = [
    (
        "build-grid --mcap under a file",
        lambda i, o: [*valid_args("build-grid", i, o), "--mcap", f"{_blocked(o)}.mcap"],
    ),
    (
        "import carmen --tum under a file",
        lambda i, o: [
            *valid_args("import carmen", i, o),
            "--truth-from-scans",
            "--tum",
            f"{_blocked(o)}.tum",
        ],
    ),
    (
        "explore --png under a file",
        lambda i, o: [*valid_args("explore", i, o), "--png", f"{_blocked(o)}.png"],
    ),
    (
        "explore --map-out under a file",
        lambda i, o: [*valid_args("explore", i, o), "--map-out", str(_blocked(o))],
    ),
    (
        "simulate --png under a file",
        lambda i, o: [*valid_args("simulate", i, o), "--explore", "--png", f"{_blocked(o)}.png"],
    ),
    (
        "info --png under a file",
        lambda i, o: [*valid_args("info", i, o), "--png", f"{_blocked(o)}.png"],
    ),
    (
        "plan --png under a file",
        lambda i, o: [*valid_args("plan", i, o), "--png", f"{_blocked(o)}.png"],
    ),
]


@pytest.mark.parametrize(("case", "make"), FAILURES, ids=[c for c, _ in FAILURES])
def test_failed_run_leaves_nothing(
    inputs: Inputs, tmp_path: Path, case: str, make: Callable[[Inputs, Path], list[str]]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    args = make(inputs, out)
    result = invoke(args)
    assert_clean_failure(result, 1)
    left = {p.relative_to(out).as_posix() for p in files_under(out)}
    assert left == {"blocker"}, f"left behind: {sorted(left)}"


# -- signals -------------------------------------------------------------------------------------

SIGNALLED = [
    ("simulate", "run.mcap", ["simulate", "-w", "map1", "--duration", "3000", "-o", "run.mcap"]),
    ("localize", "loc", ["localize", "LOG", "-o", "loc", "--no-score"]),
]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
@pytest.mark.parametrize(("command", "output", "args"), SIGNALLED, ids=[c for c, _, _ in SIGNALLED])
def test_signals_leave_nothing(
    inputs: Inputs, tmp_path: Path, command: str, output: str, args: list[str], signum: int
) -> None:
    args = [str(inputs.log) if a == "LOG" else a for a in args]
    # SIGINT as in a terminal, even where the suite itself runs in the background (a shell
    # starts background commands with SIGINT ignored, and Python keeps it ignored then).
    code = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from thrunmap_cli.main import main; sys.exit(main())"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )

    def writing() -> bool:
        return any(p.name.startswith(f"{output}.part") for p in tmp_path.iterdir())

    deadline = time.monotonic() + 60
    while not writing() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert writing(), "the run never started writing"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert b"Traceback" not in err, err.decode()[-800:]
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "a signalled run left files"


# -- absurd sizes --------------------------------------------------------------------------------

ABSURD: list[tuple[str, Callable[[Inputs, Path], list[str]], int, str]] = [
    (
        "build-grid --extent of 2000 km",
        lambda i, o: [*valid_args("build-grid", i, o), "--extent", "-1e6,-1e6,1e6,1e6"],
        1,
        "cells",
    ),
    (
        "extract-topology of an image at 1e-9 m",
        lambda i, o: [
            "extract-topology",
            str(i.map / "map.pgm"),
            "--resolution",
            "1e-9",
            "-o",
            f"{o}/topo",
        ],
        2,
        "--resolution",
    ),
    (
        "evaluate-loss with no pairs",
        lambda i, o: [*valid_args("evaluate-loss", i, o), "--spacing", "1000"],
        1,
        "pairs",
    ),
]


@pytest.mark.parametrize(
    ("case", "make", "code", "needle"), ABSURD, ids=[c for c, _, _, _ in ABSURD]
)
def test_absurd_sizes(
    inputs: Inputs,
    tmp_path: Path,
    case: str,
    make: Callable[[Inputs, Path], list[str]],
    code: int,
    needle: str,
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(make(inputs, out), seconds=60)
    assert_clean_failure(result, code, needle)
    assert files_under(out) == set()


# -- damaged files -------------------------------------------------------------------------------


def _copy_tree(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _npz_with(path: Path, change: Callable[[dict[str, np.ndarray]], None]) -> None:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    with path.open("wb") as f:
        np.savez(f, **arrays)


def _nan_first_float(arrays: dict[str, np.ndarray]) -> None:
    for key, value in arrays.items():
        if value.dtype.kind == "f" and value.size:
            value = value.copy()
            value.flat[0] = np.nan
            arrays[key] = value
            return
    raise AssertionError("no float array")


def _yaml_set(path: Path, key: str, value: str) -> None:
    lines = path.read_text().splitlines()
    lines = [f"{key}: {value}" if line.startswith(f"{key}:") else line for line in lines]
    path.write_text("\n".join(lines) + "\n")


MapDamage = Callable[[Path], str]  # damages a copied map folder, returns the damaged file's name


def _map_truncated(folder: Path) -> str:
    _truncate(folder / "map.npz")
    return "map.npz"


def _map_nan(folder: Path) -> str:
    _npz_with(folder / "map.npz", _nan_first_float)
    return "map.npz"


def _map_empty_zip(folder: Path) -> str:
    with zipfile.ZipFile(folder / "map.npz", "w"):
        pass
    return "map.npz"


def _yaml(key: str, value: str) -> MapDamage:
    def damage(folder: Path) -> str:
        _yaml_set(folder / "map.yaml", key, value)
        return "map.yaml"

    return damage


MAP_DAMAGE: dict[str, MapDamage] = {
    "npz truncated": _map_truncated,
    "npz NaN": _map_nan,
    "npz empty": _map_empty_zip,
    "yaml resolution 0": _yaml("resolution", "0"),
    "yaml resolution nan": _yaml("resolution", ".nan"),
    "yaml resolution negative": _yaml("resolution", "-0.2"),
    "yaml origin nan": _yaml("origin", "[.nan, 0.0, 0.0]"),
}

MAP_READERS: dict[str, Callable[[Inputs, Path, Path], list[str]]] = {
    "score-map": lambda i, m, o: ["score-map", str(m), str(i.log)],
    "build-grid --init-map": lambda i, m, o: [
        *valid_args("build-grid", i, o),
        "--init-map",
        str(m),
        "--resolution",
        "0.2",
    ],
    "extract-topology": lambda i, m, o: ["extract-topology", str(m), "-o", f"{o}/topo"],
    "explore --init-map": lambda i, m, o: [
        *valid_args("explore", i, o),
        "--init-map",
        str(m),
        "--resolution",
        "0.2",
    ],
}


@pytest.mark.parametrize("damage", list(MAP_DAMAGE), ids=list(MAP_DAMAGE))
@pytest.mark.parametrize("reader", list(MAP_READERS), ids=list(MAP_READERS))
def test_damaged_maps(inputs: Inputs, tmp_path: Path, reader: str, damage: str) -> None:
    folder = _copy_tree(inputs.map, tmp_path / "map")
    name = MAP_DAMAGE[damage](folder)
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(MAP_READERS[reader](inputs, folder, out))
    assert_clean_failure(result, 1, name)
    assert files_under(out) == set()


def _model_empty(path: Path) -> None:
    with zipfile.ZipFile(path, "w"):
        pass


MODEL_DAMAGE: dict[str, Callable[[Path], None]] = {
    "empty": _model_empty,
    "truncated": _truncate,
    "NaN weights": lambda p: _npz_with(p, _nan_first_float),
}

MODEL_READERS: dict[str, Callable[[Inputs, Path, Path], list[str]]] = {
    "build-grid": lambda i, m, o: [*valid_args("build-grid", i, o), "--model", str(m)],
    "localize": lambda i, m, o: [*valid_args("localize", i, o), "--model", str(m)],
    "interpret": lambda i, m, o: [*valid_args("interpret", i, o), "--model", str(m)],
}


@pytest.mark.parametrize("damage", list(MODEL_DAMAGE), ids=list(MODEL_DAMAGE))
@pytest.mark.parametrize("reader", list(MODEL_READERS), ids=list(MODEL_READERS))
def test_damaged_models(inputs: Inputs, tmp_path: Path, reader: str, damage: str) -> None:
    model = tmp_path / "model.npz"
    model.write_bytes(inputs.model.read_bytes())
    MODEL_DAMAGE[damage](model)
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(MODEL_READERS[reader](inputs, model, out))
    assert_clean_failure(result, 1, "model.npz")
    assert files_under(out) == set()


def _topology_files(folder: Path) -> dict[str, Callable[[], None]]:
    def regions_nan() -> None:
        labels = np.load(folder / "regions.npy").astype(float)
        labels.flat[0] = np.nan
        np.save(folder / "regions.npy", labels)

    def regions_shape() -> None:
        labels = np.load(folder / "regions.npy")
        np.save(folder / "regions.npy", labels[:-3, :-2])

    def regions_ids() -> None:
        labels = np.load(folder / "regions.npy")
        labels = labels.copy()
        labels[labels >= 0] = labels.max() + 50
        np.save(folder / "regions.npy", labels)

    def json_garbage() -> None:
        (folder / "topology.json").write_text('{"format": ')

    def json_missing() -> None:
        data = json.loads((folder / "topology.json").read_text())
        data.pop(next(iter(k for k in data if k != "format")))
        (folder / "topology.json").write_text(json.dumps(data))

    cases = {
        "regions.npy NaN": regions_nan,
        "regions.npy wrong shape": regions_shape,
        "regions.npy unknown ids": regions_ids,
        "regions.npy truncated": lambda: _truncate(folder / "regions.npy"),
        "topology.json truncated": json_garbage,
        "topology.json missing key": json_missing,
    }
    for name in sorted(p.name for p in folder.glob("*.npz")):
        cases[f"{name} truncated"] = lambda name=name: _truncate(folder / name)  # type: ignore[misc]
    return cases


TOPOLOGY_DAMAGE = [
    "regions.npy NaN",
    "regions.npy wrong shape",
    "regions.npy unknown ids",
    "regions.npy truncated",
    "topology.json truncated",
    "topology.json missing key",
    "plans.npz truncated",
]

TOPOLOGY_READERS: dict[str, Callable[[Inputs, Path, Path], list[str]]] = {
    "plan": lambda i, t, o: ["plan", str(t), "--from", A, "--to", B],
    "plan --pruned": lambda i, t, o: ["plan", str(t), "--from", A, "--to", B, "--pruned"],
    "plan --metric": lambda i, t, o: ["plan", str(t), "--from", A, "--to", B, "--metric"],
    "evaluate-loss": lambda i, t, o: ["evaluate-loss", str(t), "-o", f"{o}/loss"],
}


@pytest.mark.parametrize("damage", TOPOLOGY_DAMAGE, ids=TOPOLOGY_DAMAGE)
@pytest.mark.parametrize("reader", list(TOPOLOGY_READERS), ids=list(TOPOLOGY_READERS))
def test_damaged_topologies(inputs: Inputs, tmp_path: Path, reader: str, damage: str) -> None:
    folder = _copy_tree(inputs.topology, tmp_path / "topo")
    cases = _topology_files(folder)
    if damage not in cases:
        pytest.fail(f"the topology folder has no file for {damage!r}: {sorted(cases)}")
    cases[damage]()
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(TOPOLOGY_READERS[reader](inputs, folder, out))
    assert_clean_failure(result, 1, damage.split()[0])
    assert files_under(out) == set()


TEXT_DAMAGE: dict[str, tuple[str, str]] = {
    # name: (which file, the bad line)
    "tum NaN": ("tum", "25.0 nan 1.5 0 0 0 0 1\n"),
    "tum inf": ("tum", "25.0 1.0 inf 0 0 0 0 1\n"),
    "tum columns": ("tum", "25.0 1.0\n"),
    "tum backwards": ("tum", "0.5 1.0 1.5 0 0 0 0 1\n"),
    "relations NaN": ("relations", "3.0 4.0 nan 0 0 0 0 0\n"),
    "relations columns": ("relations", "3.0 4.0\n"),
}


@pytest.mark.parametrize("damage", list(TEXT_DAMAGE), ids=list(TEXT_DAMAGE))
def test_damaged_trajectories(inputs: Inputs, tmp_path: Path, damage: str) -> None:
    which, line = TEXT_DAMAGE[damage]
    tum = tmp_path / "traj.tum"
    relations = tmp_path / "rel.txt"
    tum.write_text(inputs.tum.read_text() + (line if which == "tum" else ""))
    relations.write_text(inputs.relations.read_text() + (line if which == "relations" else ""))
    result = invoke(["score-relations", str(tum), str(relations)])
    assert_clean_failure(result, 1, tum.name if which == "tum" else relations.name)


LOG_READERS = ["info", "interpret", "build-grid", "score-map", "localize"]


@pytest.mark.parametrize("reader", LOG_READERS)
def test_damaged_logs(inputs: Inputs, tmp_path: Path, reader: str) -> None:
    log = tmp_path / "bad.mcap"
    log.write_bytes(inputs.log.read_bytes()[:6000])
    out = tmp_path / "out"
    out.mkdir()
    args = valid_args(reader, inputs, out)
    args = [str(log) if a == str(inputs.log) else a for a in args]
    result = invoke(args)
    assert_clean_failure(result, 1, "bad.mcap")
    assert files_under(out) == set()


CARMEN_DAMAGE = {
    # A malformed line inside a good log is skipped and counted; a file with nothing usable fails.
    "only malformed lines": "FLASER 180 1 2 3\nODOM 1 2\n",
    "binary": "\x00\x9f\x12MCAP\x00" * 40,
    "non-finite poses": "".join(
        f"FLASER 3 1 2 3 nan 0 0 0 0 0 {i:.1f} host {i:.1f}\n" for i in range(5)
    ),
}


@pytest.mark.parametrize("damage", list(CARMEN_DAMAGE), ids=list(CARMEN_DAMAGE))
def test_damaged_carmen(inputs: Inputs, tmp_path: Path, damage: str) -> None:
    bad = tmp_path / "bad.clf"
    bad.write_text(CARMEN_DAMAGE[damage])
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(["import", "carmen", str(bad), "-o", f"{out}/c.mcap"])
    assert_clean_failure(result, 1, "bad.clf")
    assert files_under(out) == set()


WORLD_DAMAGE: dict[str, tuple[str, str]] = {
    # name: (text replaced in the two-room world, replacement)
    "NaN thickness": ("thickness: 0.15", "thickness: .nan"),
    "infinite wall point": ("[10, 0]", "[.inf, 0]"),
    "start inside a wall": ("x: 1.5, y: 1.5", "x: 5.0, y: 1.0"),
    "negative radius": ("radius: 0.25", "radius: -1"),
    "NaN person speed": ("speed: 0.6", "speed: .nan"),
    "NaN door time": ("{t: 20, open: false}", "{t: .nan, open: false}"),
    "no walls": ("walls:", "walls: []\nold_walls:"),
    "not YAML": ("format:", "\x00format:"),
}

WORLD_READERS: dict[str, Callable[[Path, Path], list[str]]] = {
    "simulate": lambda w, o: ["simulate", "-w", str(w), "--duration", "2", "-o", f"{o}/r.mcap"],
    "explore": lambda w, o: ["explore", "-w", str(w), "--duration", "2", "-o", f"{o}/r.mcap"],
    "navigate": lambda w, o: [
        *["navigate", "-w", str(w), "--goal", B, "--duration", "2", "-o", f"{o}/r.mcap"]
    ],
    "worlds": lambda w, o: ["worlds", str(w), "--stats", "--png", f"{o}/w.png"],
}


@pytest.mark.parametrize("damage", list(WORLD_DAMAGE), ids=list(WORLD_DAMAGE))
@pytest.mark.parametrize("reader", list(WORLD_READERS), ids=list(WORLD_READERS))
def test_damaged_worlds(tmp_path: Path, reader: str, damage: str) -> None:
    old, new = WORLD_DAMAGE[damage]
    text = Path(WORLD).read_text()
    assert old in text
    world = tmp_path / "bad_world.yaml"
    world.write_text(text.replace(old, new, 1))
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(WORLD_READERS[reader](world, out))
    assert_clean_failure(result, 1, "bad_world.yaml")
    assert files_under(out) == set()


def test_an_unreachable_scheduler_is_a_clean_failure(
    inputs: Inputs, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """evaluate-loss --scheduler ADDRESS where no Dask scheduler listens: one line, exit 1,
    nothing written."""
    pytest.importorskip("distributed")
    import thrunmap.planning.distributed as dist

    monkeypatch.setattr(dist, "CONNECT_TIMEOUT", "1s")
    out = tmp_path / "out"
    out.mkdir()
    args = [*valid_args("evaluate-loss", inputs, out), "--scheduler", "tcp://127.0.0.1:9"]
    result = invoke(args)
    assert_clean_failure(result, 1, "Cannot reach the Dask scheduler", "--scheduler local")
    assert files_under(out) == set()


BAG_DAMAGE = {
    "metadata not YAML": "rosbag2_bagfile_information: {garbage",
    "metadata without the bag key": "something_else: 1\n",
    "storage file missing": (
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        "  relative_file_paths: [nothere.mcap]\n"
    ),
}


@pytest.mark.parametrize("damage", list(BAG_DAMAGE), ids=list(BAG_DAMAGE))
@pytest.mark.parametrize("reader", ["info", "build-grid", "localize"])
def test_damaged_bags(inputs: Inputs, tmp_path: Path, reader: str, damage: str) -> None:
    """A rosbag2 folder whose metadata.yaml is damaged or names no file: one line, exit 1."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(BAG_DAMAGE[damage])
    out = tmp_path / "out"
    out.mkdir()
    args = [str(bag) if a == str(inputs.log) else a for a in valid_args(reader, inputs, out)]
    result = invoke(args)
    assert_clean_failure(result, 1, "bag")
    errors = [line for line in result.output.splitlines() if line.strip()]
    assert len(errors) == 1, result.output
    assert files_under(out) == set()
