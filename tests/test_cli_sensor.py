from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from thrunmap.sensing.network import default_model_path
from thrunmap_cli.main import main

TINY = [
    "--train-worlds",
    "2",
    "--validation-worlds",
    "1",
    "--scans-per-world",
    "10",
    "--cells-per-scan",
    "100",
    "--epochs",
    "2",
    "--test-worlds",
    "none",
    "--hidden",
    "8",
    "--tour-cells",
    "100",
    "--map-epochs",
    "2",
]


@pytest.mark.slow
def test_train_net_writes_model_and_report(tmp_path: Path) -> None:
    out = tmp_path / "m.npz"
    result = CliRunner().invoke(main, ["train-net", *TINY, "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert out.exists() and (tmp_path / "m.report.json").exists()
    assert "network" in (tmp_path / "m.report.txt").read_text()
    scores = data["scores"]["validation (held-out office worlds)"]
    assert set(scores) == {"network", "network, scan objective", "classic"}
    assert set(data["scores"]["validation tours (integrated maps)"]) == {
        "network",
        "network, scan objective",
    }
    assert len(data["map_history"]) == 2
    assert json.loads((tmp_path / "m.report.json").read_text())["examples"] == data["examples"]
    # Timings go to --json only: a second identical run writes the same report bytes.
    assert "seconds" in data and "seconds" not in json.loads(
        (tmp_path / "m.report.json").read_text()
    )
    again = tmp_path / "again" / "m.npz"
    again.parent.mkdir()
    result = CliRunner().invoke(main, ["train-net", *TINY, "--out", str(again), "-q"])
    assert result.exit_code == 0, result.output
    for suffix in (".report.json", ".report.txt"):
        first, second = (f.with_name("m" + suffix).read_bytes() for f in (out, again))
        assert first == second, suffix


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--hidden", "a,b"], "not a comma-separated list"),
        (["--hidden", "1,2,3,4,5"], "at most 4 hidden layers"),
        (["--hidden", "0"], "each value must be in 1..512"),
        (["--test-worlds", "office:3"], "test worlds must be among"),
        (["--epochs", "0"], "Invalid value for '--epochs'"),
        (["--learning-rate", "0"], "Invalid value for '--learning-rate'"),
        (["--objective", "maps"], "Invalid value for '--objective'"),
        (["--map-epochs", "0"], "Invalid value for '--map-epochs'"),
    ],
)
def test_train_net_bad_options_are_usage_errors(
    tmp_path: Path, args: list[str], message: str
) -> None:
    result = CliRunner().invoke(main, ["train-net", "--out", str(tmp_path / "m.npz"), *args])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "m.npz").exists()


def test_interpret_draws_fig3(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "fig3.png"
    result = CliRunner().invoke(
        main,
        ["interpret", str(small_log), "--scan", "3", "--scan", "40", "--out", str(out), "--json"],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["interpreters"] == ["network", "classic"]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    laser = CliRunner().invoke(
        main,
        [
            "interpret",
            str(small_log),
            "--sensor",
            "laser",
            "--scan",
            "5",
            "--out",
            str(tmp_path / "l.png"),
        ],
    )
    assert laser.exit_code == 0, laser.output


def test_interpret_errors(tmp_path: Path, small_log: Path) -> None:
    runner = CliRunner()
    out = str(tmp_path / "x.png")
    result = runner.invoke(main, ["interpret", str(small_log), "--scan", "99999", "--out", out])
    assert result.exit_code == 1 and "scan 99999 is out of range" in result.output
    result = runner.invoke(
        main,
        [
            "interpret",
            str(small_log),
            "--scan",
            "1",
            "--out",
            out,
            "--model",
            str(default_model_path(16)),
        ],
    )
    assert result.exit_code == 1 and "is for a 16-sonar ring" in result.output
    result = runner.invoke(
        main,
        ["interpret", str(small_log), "--scan", "1", "--out", out, "--sonar-topic", "/nothing"],
    )
    assert result.exit_code == 1 and "has no topic '/nothing'" in result.output
    result = runner.invoke(main, ["interpret", str(small_log), "--scan", "1", "--out", "x.jpg"])
    assert result.exit_code == 2
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    ("angle_min", "range_max", "message"),
    [(0.1, 6.5, "expect an even ring from 0 deg"), (0.0, 5.0, "trained for 6.5 m")],
)
def test_interpret_rejects_another_sonar_layout(
    tmp_path: Path, angle_min: float, range_max: float, message: str
) -> None:
    import math

    import numpy as np

    from thrunmap.io.logs import LogWriter
    from thrunmap.io.records import ScanRecord

    log = tmp_path / "other.mcap"
    with LogWriter(log) as w:
        w.write(
            ScanRecord(
                0.0, "sonar", np.ones(24, np.float32), angle_min, 2 * math.pi / 24, 0.3, range_max
            )
        )
    result = CliRunner().invoke(
        main, ["interpret", str(log), "--scan", "0", "--out", str(tmp_path / "x.png")]
    )
    assert result.exit_code == 1, result.output
    assert message in result.output
