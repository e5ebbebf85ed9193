from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from thrunmap.io.logs import LogReader, LogWriter
from thrunmap.io.maps import read_map, read_map_server, trinary
from thrunmap.io.records import OdomRecord
from thrunmap.io.tum import write_tum
from thrunmap.trajectory import Trajectory
from thrunmap_cli.main import main


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def test_build_grid_writes_a_scored_map_server_map(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "map"
    result = run(
        "build-grid",
        small_log,
        "--poses",
        "truth",
        "--out",
        out,
        "--json",
        "--mcap",
        tmp_path / "map.mcap",
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    for name in ("map.yaml", "map.pgm", "map.npz", "map.png", "map_relief.png", "map_score.json"):
        assert (out / name).exists(), name
    score = summary["score"]
    assert 0.5 < score["accuracy"] <= 1.0 and 0.5 < score["auc"] <= 1.0
    assert 0.0 < score["free_explored_fraction"] <= 1.0
    data = read_map(out)
    spec, loaded = read_map_server(out / "map.yaml")
    assert spec == data.spec
    assert (loaded == trinary(data.probabilities, data.explored)).all()
    # score-map on the same pair gives the same figures
    again = run("score-map", out, small_log, "--json")
    assert again.exit_code == 0, again.output
    assert json.loads(again.output)["cross_entropy"] == pytest.approx(score["cross_entropy"])

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(tmp_path / "map.mcap", "rb") as f:
        (msg,) = [
            m
            for _, _, _, m in make_reader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        ]
    assert (msg.info.width, msg.info.height) == (data.spec.cols, data.spec.rows)
    assert msg.info.origin.position.x == pytest.approx(data.spec.origin_x)


def test_existing_output_needs_force(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "map"
    assert run("build-grid", small_log, "--out", out, "--no-score").exit_code == 0
    first = (out / "map.npz").read_bytes()
    result = run("build-grid", small_log, "--out", out, "--sensor", "classic")
    assert result.exit_code == 1 and "exists; pass --force" in result.output
    assert (out / "map.npz").read_bytes() == first
    result = run("build-grid", small_log, "--out", out, "--sensor", "classic", "--force")
    assert result.exit_code == 0, result.output
    assert (out / "map.npz").read_bytes() != first
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob("*.old"))


def test_poses_from_a_tum_file_and_its_coverage(tmp_path: Path, small_log: Path) -> None:
    truth = [
        r for r in LogReader(small_log).records(include=("truth",)) if isinstance(r, OdomRecord)
    ]
    full = tmp_path / "full.tum"
    write_tum(full, Trajectory.of([r.t for r in truth], [r.pose for r in truth]))
    result = run("build-grid", small_log, "--poses", full, "--out", tmp_path / "a", "--json")
    assert result.exit_code == 0, result.output
    half = tmp_path / "half.tum"
    n = len(truth) // 2
    write_tum(half, Trajectory.of([r.t for r in truth[:n]], [r.pose for r in truth[:n]]))
    result = run("build-grid", small_log, "--poses", half, "--out", tmp_path / "b")
    assert result.exit_code == 1 and "give poses for the whole log" in result.output
    assert not (tmp_path / "b").exists()


def test_init_map_continues_a_map(tmp_path: Path, small_log: Path) -> None:
    assert run("build-grid", small_log, "--poses", "truth", "--out", tmp_path / "a").exit_code == 0
    result = run(
        "build-grid",
        small_log,
        "--poses",
        "truth",
        "--out",
        tmp_path / "b",
        "--init-map",
        tmp_path / "a",
    )
    assert result.exit_code == 0, result.output
    a, b = read_map(tmp_path / "a"), read_map(tmp_path / "b")
    assert b.spec == a.spec
    assert (b.explored >= a.explored).all()
    assert abs(b.log_odds).sum() > abs(a.log_odds).sum()
    result = run(
        "build-grid",
        small_log,
        "--out",
        tmp_path / "c",
        "--init-map",
        tmp_path / "a",
        "--resolution",
        "0.1",
    )
    assert result.exit_code == 1 and "pass --resolution 0.15" in result.output


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--resolution", "0"], 2, "Invalid value for '--resolution'"),
        (["--gamma", "1.5"], 2, "Invalid value for '--gamma'"),
        (["--gamma", "0"], 2, "Invalid value for '--gamma'"),
        (["--poses", "nowhere.tum"], 2, "neither odom, truth nor an existing TUM file"),
        (["--extent", "1,2,3"], 2, "XMIN,YMIN,XMAX,YMAX"),
        (["--sensor", "laser", "--model", "m.npz"], 2, "--model applies to the sonar network"),
    ],
)
def test_bad_options(
    tmp_path: Path, small_log: Path, args: list[str], code: int, message: str
) -> None:
    result = run("build-grid", small_log, "--out", tmp_path / "m", *args)
    assert result.exit_code == code, result.output
    assert message in result.output
    assert not (tmp_path / "m").exists()


def test_truth_poses_need_truth(tmp_path: Path, small_log: Path) -> None:
    log = tmp_path / "no_truth.mcap"
    with LogWriter(log) as w:
        for rec in LogReader(small_log).records(include=("sonar", "odom")):
            w.write(rec)
    result = run("build-grid", log, "--poses", "truth", "--out", tmp_path / "m")
    assert result.exit_code == 1 and "has no ground truth" in result.output
    result = run("build-grid", log, "--out", tmp_path / "m", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["score"] is None
    result = run("score-map", tmp_path / "m", log)
    assert result.exit_code == 1 and "carries no world" in result.output


def test_the_walls_integration_claims_no_free_space_through_known_walls(tmp_path: Path) -> None:
    # The map1 sample log (two minutes of sonar, true poses): the paper's integration lets the
    # specular readings paint free space beyond the walls; the default stops it there.
    log = Path(__file__).resolve().parents[1] / "sample_logs" / "map1_sonar.mcap"
    scores = {}
    for integration in ("walls", "paper"):
        out = tmp_path / integration
        result = run(
            "build-grid",
            log,
            *("--poses", "truth", "--integration", integration, "--out", out, "--json"),
        )
        assert result.exit_code == 0, result.output
        scores[integration] = json.loads(result.output)["score"]
        assert read_map(out).metadata["integration"] == integration
    walls, paper = scores["walls"], scores["paper"]
    assert walls["false_free_beyond_fraction"] < 0.5 * paper["false_free_beyond_fraction"]
    assert walls["accuracy"] > paper["accuracy"]
    # Little true free space is lost, and the largest free piece holds most of it (doorways
    # stay open; the paper's largest piece is swollen by the free space beyond the walls).
    assert walls["free_explored_fraction"] > 0.85 * paper["free_explored_fraction"]
    seen_free = walls["free_explored_fraction"] * walls["truth_free_cells"]
    assert walls["largest_free_component"] > 0.8 * seen_free


def test_score_map_aligns_on_the_folders_trajectory(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "map"
    assert run("build-grid", small_log, "--poses", "truth", "--out", out).exit_code == 0
    result = run("score-map", out, small_log, "--align")
    assert result.exit_code == 1
    assert "trajectory.tum' is missing" in result.output and "--align" in result.output
    # With the true poses as the map's trajectory, the fit is the identity: the same score.
    truth = LogReader(small_log).read(truth=True).truth
    assert truth is not None
    write_tum(out / "trajectory.tum", truth)
    anchored = json.loads(run("score-map", out, small_log, "--json").output)
    result = run("score-map", out, small_log, "--align", "--json")
    assert result.exit_code == 0, result.output
    aligned = json.loads(result.output)
    assert (anchored["frame"], aligned["frame"]) == ("anchor", "aligned")
    assert aligned["map_to_world"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert aligned["cross_entropy"] == pytest.approx(anchored["cross_entropy"], rel=1e-6)
    # A trajectory from another time is refused, in one line.
    shifted = Trajectory.of([t + 1e4 for t in truth.times], truth.poses)
    write_tum(out / "trajectory.tum", shifted)
    result = run("score-map", out, small_log, "--align")
    assert result.exit_code == 1 and "was the map made from this log?" in result.output


def test_score_map_draws_where_the_map_is_wrong(tmp_path: Path, small_log: Path) -> None:
    from PIL import Image

    out = tmp_path / "map"
    assert run("build-grid", small_log, "--poses", "truth", "--out", out).exit_code == 0
    png = tmp_path / "errors.png"
    result = run("score-map", out, small_log, "--png", png)
    assert result.exit_code == 0, result.output
    first = png.read_bytes()
    with Image.open(png) as image:
        assert image.mode == "RGB"
    # An existing picture is refused before any work, and kept; --force replaces it with
    # the same bytes.
    result = run("score-map", out, small_log, "--png", png)
    assert result.exit_code == 1 and "pass --force" in result.output
    assert png.read_bytes() == first
    assert run("score-map", out, small_log, "--png", png, "--force").exit_code == 0
    assert png.read_bytes() == first
    assert not list(tmp_path.glob("*.part"))


def test_score_map_refuses_a_log_of_another_world(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "map"
    assert run("build-grid", small_log, "--out", out).exit_code == 0
    assert read_map(out).metadata["world"] == "two_rooms"
    other = Path(__file__).resolve().parents[1] / "sample_logs" / "map1_sonar.mcap"
    result = run("score-map", out, other)
    assert result.exit_code == 1
    assert "made in another world than the log's ('map1'" in result.output
    assert run("score-map", out, small_log).exit_code == 0
    # Nor is a map of another world continued.
    result = run("build-grid", other, "--out", tmp_path / "b", "--init-map", out)
    assert result.exit_code == 1
    assert "was made in world 'two_rooms'" in result.output and "'map1'" in result.output
    assert not (tmp_path / "b").exists()
    result = run(
        "explore",
        "--world",
        "map1",
        "--init-map",
        out,
        "--duration",
        "5",
        "--out",
        tmp_path / "e.mcap",
    )
    assert result.exit_code == 1
    assert "was made in world 'two_rooms', not 'map1'" in result.output
    assert not (tmp_path / "e.mcap").exists()


def test_a_log_whose_truth_starts_late_gives_maps_without_scores(
    tmp_path: Path, small_log: Path
) -> None:
    # The truth begins 5 s after the first scan: the maps cannot be placed in the world, so
    # build-grid and localize write them unscored, and score-map says why.
    log = tmp_path / "late.mcap"
    reader = LogReader(small_log)
    with LogWriter(log, world_text=reader.world_text()) as w:
        for rec in reader.records():
            if not (isinstance(rec, OdomRecord) and rec.source == "truth" and rec.t < 5.0):
                w.write(rec)
    result = run("build-grid", log, "--out", tmp_path / "m", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["score"] is None
    result = run("localize", log, "--out", tmp_path / "loc", "--json", "--quiet")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["map_score"] is None and report["dead_reckoning_map_score"] is None
    # Its own trajectory still places it, by the true poses it meets.
    assert report["aligned_map_score"]["accuracy"] > 0.5
    result = run("score-map", tmp_path / "m", log)
    assert result.exit_code == 1
    assert "lies outside the ground truth (t = 5.000" in result.output
