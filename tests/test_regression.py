"""The whole pipeline on the committed sample logs against committed figures (CI regression).
`make regen-golden` refreshes tests/golden/regression.json when a change is meant to move them."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("regression", ROOT / "tools" / "regression.py")
assert spec is not None and spec.loader is not None
regression = importlib.util.module_from_spec(spec)
spec.loader.exec_module(regression)


def test_sample_logs_pipeline_matches_the_golden_figures(tmp_path: Path) -> None:
    want = json.loads((ROOT / "tests" / "golden" / "regression.json").read_text())
    got = regression.run(tmp_path)
    problems = regression.compare(got, want)
    assert not problems, "figures moved (run `make regen-golden` if meant):\n" + "\n".join(problems)


def test_compare_names_the_figure_that_moved() -> None:
    want = {"map1_sonar.ate_rmse": 0.30, "map1_sonar.regions": 10}
    assert regression.compare(dict(want), want) == []
    moved = regression.compare({"map1_sonar.ate_rmse": 0.50, "map1_sonar.regions": 10}, want)
    assert moved == ["map1_sonar.ate_rmse moved from 0.3 to 0.5 (+0.2; tolerance 0.05)"]
    gone = regression.compare({"map1_sonar.ate_rmse": 0.30}, want)
    assert gone == ["map1_sonar.regions: only in the golden file"]
