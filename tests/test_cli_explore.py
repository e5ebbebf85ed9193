"""``thrunmap explore`` and ``thrunmap navigate``: the same bytes as the deprecated
``simulate --explore`` / ``--goal``, a deprecation note on the old form, usage errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from tests.conftest import DOOR, ROOMS
from thrunmap_cli.main import main


def _invoke(args: list[str]) -> Result:
    return CliRunner().invoke(main, args)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _same_run(tmp_path: Path, world_text: str, new: list[str], old: list[str]) -> None:
    """Run ``new`` and ``old`` (deprecated) with the same options; compare every output."""
    world = tmp_path / "world.yaml"
    world.write_text(world_text)
    common = ["--world", str(world), "--seed", "3", "--duration", "4", "--json"]
    outputs = {}
    for name, args in (("new", new), ("old", old)):
        d = tmp_path / name
        d.mkdir()
        files = [
            "--out",
            str(d / "run.mcap"),
            "--map-out",
            str(d / "map"),
            "--png",
            str(d / "f.png"),
        ]
        result = _invoke([*args, *common, *files])
        assert result.exit_code == 0, result.output
        report = json.loads(result.stdout)
        assert report.pop("log") == str(d / "run.mcap")
        outputs[name] = (result, report, d)
    (new_result, new_report, a), (old_result, old_report, b) = outputs["new"], outputs["old"]
    assert (a / "run.mcap").read_bytes() == (b / "run.mcap").read_bytes()
    assert (a / "f.png").read_bytes() == (b / "f.png").read_bytes()
    assert _files(a / "map") == _files(b / "map")
    assert new_report == old_report
    # The old form says it is deprecated and names the new command; the new one says nothing.
    notes = [line for line in old_result.stderr.splitlines() if "deprecated" in line]
    assert len(notes) == 1 and f"thrunmap {new[0]}" in notes[0], old_result.stderr
    assert "deprecated" not in new_result.stderr


def test_explore_writes_the_bytes_of_simulate_explore(tmp_path: Path) -> None:
    _same_run(tmp_path, ROOMS, ["explore"], ["simulate", "--explore"])


def test_navigate_writes_the_bytes_of_simulate_goal(tmp_path: Path) -> None:
    args = ["--goal", "8,1.5", "--doors", "closed"]
    _same_run(tmp_path, DOOR, ["navigate", *args], ["simulate", *args])


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["explore", "--goal", "8,4"], "No such option"),
        (["explore", "--no-sonar", "--laser", "180"], "No such option"),
        (["explore", "--explore"], "No such option"),
        (["navigate"], "Missing option '--goal'"),
        (["navigate", "--goal", "nowhere"], "X,Y"),
        (["explore", "--png", "x.jpg"], "must end in .png"),
        (["navigate", "--goal", "8,4", "--png", "x.jpg"], "must end in .png"),
        (["explore", "--gamma", "0"], "--gamma"),
    ],
)
def test_explore_and_navigate_usage_errors(tmp_path: Path, args: list[str], text: str) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    result = _invoke([*args, "--world", str(world), "--out", str(tmp_path / "x.mcap")])
    assert result.exit_code == 2, result.output
    assert text in result.output
    assert not (tmp_path / "x.mcap").exists()


def test_explore_out_must_be_mcap(tmp_path: Path) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    result = _invoke(["explore", "--world", str(world), "--out", str(tmp_path / "x.txt")])
    assert result.exit_code == 2, result.output
    assert "must end in .mcap" in result.output


def test_navigate_to_a_bad_goal_is_a_one_line_error(tmp_path: Path) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    result = _invoke(
        ["navigate", "--world", str(world), "--goal", "5,1", "--out", str(tmp_path / "x.mcap")]
    )
    assert result.exit_code == 1, result.output
    assert "in an obstacle" in result.output and "Traceback" not in result.output


def test_explore_with_a_model_file(tmp_path: Path) -> None:
    """--model: the shipped file gives the run without it; another network another run; a
    damaged file is a one-line error before anything is written."""
    from thrunmap.io.maps import read_map
    from thrunmap.sensing.network import SonarNetwork, default_model_path

    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    other = SonarNetwork.load(default_model_path(24))
    other.biases[-1] = other.biases[-1] - 1.0  # says "occupied" less often
    other.save(tmp_path / "other.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a model")
    common = ["explore", "--world", str(world), "--seed", "2", "--duration", "6", "--json"]
    runs: dict[str, tuple[bytes, dict[str, object], dict[str, object]]] = {}
    for name, model in (("none", None), ("shipped", default_model_path(24)), ("other", None)):
        out, folder = tmp_path / f"{name}.mcap", tmp_path / f"{name}_map"
        args = [*common, "--out", str(out), "--map-out", str(folder)]
        if name != "none":
            args += ["--model", str(model if name == "shipped" else tmp_path / "other.npz")]
        result = _invoke(args)
        assert result.exit_code == 0, result.output
        meta = read_map(folder).metadata
        runs[name] = (out.read_bytes(), json.loads(result.stdout)["exploration"], meta)
    shipped = str(default_model_path(24))
    assert runs["shipped"][0] == runs["none"][0]
    assert "model" not in runs["none"][1] and runs["shipped"][1]["model"] == shipped
    assert "model" not in runs["none"][2] and runs["shipped"][2]["model"] == shipped
    assert runs["other"][0] != runs["none"][0]
    bad = ["--out", str(tmp_path / "x.mcap"), "--model", str(tmp_path / "bad.npz")]
    result = _invoke([*common, *bad])
    assert result.exit_code == 1, result.output
    assert "bad.npz" in result.output and "Traceback" not in result.output
    assert not any(p.name.startswith("x.mcap") for p in tmp_path.iterdir())
