"""Goldens of outputs that are not joint trajectories: paths over named coordinates and checked figures.

The mobile robot of the klinokinesis step (slides, part 2) is the case: its path (x, y, heading of the
first trials) and its figures (success rate, median time, efficiency) are compared by ``check``.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from kinesynth.cli import main
from kinesynth.errors import KinesynthError
from kinesynth.scenario import load_scenario, run_variant
from kinesynth.scenario.figures import Figures, load_figures
from kinesynth.scenario.regression import compare_figures
from kinesynth.scenario.schema import ScenarioError
from kinesynth.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
MOBILE = ROOT / "scenarios" / "mobile_faults.yaml"

ONE_FAULT = """robot: panda
seed: 5
steps:
  - klinokinesis: {name: drive, application: mobile, fault: wheel_size, eta: 0.1, trials: 4, paths: 1, steps: 300}
"""


@pytest.fixture
def mobile_copy(tmp_path: Path) -> Path:
    path = tmp_path / "drive.yaml"
    path.write_text(ONE_FAULT, encoding="utf-8")
    assert main(["check", str(path), "--update"]) == 0
    return path


def check(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    capsys.readouterr()
    code = main(["check", str(path)])
    return code, capsys.readouterr().out


def test_the_shipped_mobile_scenario_has_path_and_figure_goldens() -> None:
    golden = ROOT / "scenarios" / "golden" / "mobile_faults"
    scenario = load_scenario(MOBILE)
    variant, model = scenario.variants[0]
    result = run_variant(scenario, variant, model)
    faults = ("wheel_size", "wheel_axis", "wheel_uncontrollable", "camera_obscured")
    assert set(result.figures) == set(faults) and set(result.golden) == set(faults)
    for name in faults:
        path = result.trajectories[name]
        assert path.joint_names == [f"trial{k}_{c}" for k in (1, 2) for c in ("x", "y", "heading")]
        stored = Trajectory.load(golden / f"{name}.csv")
        np.testing.assert_array_equal(stored.positions, path.positions)
        assert load_figures(golden / f"{name}.figures.json") == result.figures[name].values
        assert result.figures[name].values["success_rate"] >= 0.9  # the slides' claim, on 10 trials


def test_a_changed_mobile_figure_or_path_is_a_regression(
    mobile_copy: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    golden = mobile_copy.parent / "golden" / "drive"
    assert check(mobile_copy, capsys)[0] == 0

    figures = golden / "drive.figures.json"
    original = figures.read_text()
    data = json.loads(original)
    data["values"]["median_time_s"] += 0.1  # one 0.1 s step later
    figures.write_text(json.dumps(data))
    code, out = check(mobile_copy, capsys)
    assert code == 1 and "drive (figures)" in out and "median_time_s" in out and "REGRESSION" in out
    figures.write_text(original)

    path = golden / "drive.csv"
    stored = Trajectory.load(path)
    moved = stored.positions.copy()
    moved[-1, stored.joint_names.index("trial1_y")] += 1e-4
    Trajectory(stored.times, moved, stored.joint_names).save(path)
    code, out = check(mobile_copy, capsys)
    assert code == 1 and "trial1_y" in out
    stored.save(path)
    assert check(mobile_copy, capsys)[0] == 0

    mobile_copy.write_text(ONE_FAULT.replace("seed: 5", "seed: 6"), encoding="utf-8")
    code, out = check(mobile_copy, capsys)
    assert code == 1, "another seed drives other paths: the goldens must notice"


def test_figures_gone_or_new_are_regressions(mobile_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    golden = mobile_copy.parent / "golden" / "drive"
    shutil.copy(golden / "drive.figures.json", golden / "old.figures.json")
    code, out = check(mobile_copy, capsys)
    assert code == 1 and "old (figures)" in out and "no longer made" in out
    (golden / "old.figures.json").unlink()
    (golden / "drive.figures.json").unlink()
    code, out = check(mobile_copy, capsys)
    assert code == 1 and "no golden figures" in out


def test_compare_figures_within_tolerance_and_none(tmp_path: Path) -> None:
    Figures({"rate": 0.5, "time": None, "speed": 2.0}, {"rate": 0.0, "time": 1e-9, "speed": 0.1}).save(
        tmp_path / "f.figures.json"
    )

    def rows(values: dict) -> list:
        tolerances = {"rate": 0.0, "time": 1e-9, "speed": 0.1, "extra": 1.0}
        figures = Figures(values, {k: tolerances[k] for k in values})
        return compare_figures("s", "", {"f": figures}, tmp_path)

    [same] = rows({"rate": 0.5, "time": None, "speed": 2.09})
    assert not same.failed and same.joint == "speed" and same.max_deviation == pytest.approx(0.09)
    [off] = rows({"rate": 0.5, "time": None, "speed": 2.2})
    assert off.failed and "speed" in off.detail
    [exact] = rows({"rate": 0.5 + 1e-12, "time": None, "speed": 2.0})
    assert exact.failed and "rate" in exact.detail, "a zero tolerance means equal"
    [gone] = rows({"rate": 0.5, "time": 3.0, "speed": 2.0})
    assert gone.failed and "time" in gone.detail, "a value where the golden has none is a regression"
    [changed] = rows({"rate": 0.5, "time": None, "speed": 2.0, "extra": 1.0})
    assert changed.failed and "'extra' is new" in changed.detail


@pytest.mark.parametrize(
    ("values", "tolerances", "message"),
    [
        ({"a": 1.0}, {"b": 0.1}, "must name the same figures"),
        ({"a": math.nan}, {"a": 0.1}, "figure 'a' must be a finite number"),
        ({"a": 1.0}, {"a": -0.1}, "tolerance of figure 'a' must be >= 0"),
        ({"a": "1"}, {"a": 0.1}, "figure 'a' must be a finite number"),
    ],
)
def test_figures_refuse_bad_values(values: dict, tolerances: dict, message: str) -> None:
    with pytest.raises(KinesynthError, match=message):
        Figures(values, tolerances)


def test_an_unreadable_golden_figures_file_names_itself(tmp_path: Path) -> None:
    (tmp_path / "f.figures.json").write_text("{not json")
    [row] = compare_figures("s", "", {"f": Figures({"a": 1.0}, {"a": 0.0})}, tmp_path)
    assert row.failed and "f.figures.json" in row.detail


def test_paths_are_checked_against_trials_and_may_be_named_golden(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(ONE_FAULT.replace("paths: 1", "paths: 5"), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"'paths' \(5\) cannot exceed 'trials' \(4\)"):
        load_scenario(bad)
    named = tmp_path / "named.yaml"
    named.write_text(ONE_FAULT.replace("steps:\n", "golden: [drive]\nsteps:\n"), encoding="utf-8")
    load_scenario(named)  # a path is a golden product
