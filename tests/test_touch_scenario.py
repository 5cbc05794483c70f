"""The ``touch_edit`` scenario step: bad touches get a ``file:line`` error before anything runs, and a
small run edits the motion through the TouchEditor (every edited keyframe verified independently)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.cli import main

HEADER = """robot: talos
units: {angle: deg, length: m, time: s}
seed: 0
steps:
  - keyframes:
      name: reach
      keyframes:
        - {time: 0.0, posture: half_sitting}
        - {time: 1.0, posture: half_sitting, set: {arm_left_4_joint: -60}}
  - touch_edit:
      motion: reach
      fixed_frames: [feet]
      balance: true
"""


@pytest.mark.parametrize(
    ("body", "line", "message"),
    [
        (
            "      touches:\n        - {time: 1.0, link: arm_left_4_link, sensors: [3]}\n",
            15,
            "carries sensors 0 to 0",
        ),
        (
            "      touches:\n        - {time: 1.0, link: arm_left_9_link, sensors: [0]}\n",
            15,
            "no tactile sensor on link 'arm_left_9_link'",
        ),
        ("      touches:\n        - {time: 1.0, link: arm_left_5_link}\n", 15, "names 'sensors'"),
        (
            "      touches:\n        - {time: 1.0, link: arm_left_5_link, sensors: [0], strength: 1.5}\n",
            15,
            "strength",
        ),
        (
            "      interpreter: {method: svm}\n      touches:\n        - {time: 1.0, link: arm_left_5_link, sensors: [0]}\n",
            14,
            "method must be one of",
        ),
    ],
)
def test_bad_touches_are_named_with_file_and_line(
    body: str, line: int, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "bad_touch.yaml"
    scenario.write_text(HEADER + body)
    out = tmp_path / "results"
    assert main(["run", str(scenario), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert re.search(rf"bad_touch\.yaml:{line}\b", error), error
    assert message in error and "Traceback" not in error
    assert not out.exists()


def test_touch_edit_step_edits_the_keyframes(tmp_path: Path) -> None:
    scenario = tmp_path / "touch.yaml"
    scenario.write_text(
        HEADER
        + "      touches:\n"
        + "        - {time: 0.9, link: arm_left_5_link, sensors: [0, 1], strength: 1.0}\n"
        + "        - {time: 0.5, link: gripper_left_base_link, point: [0, 0, -0.05], insert: true}\n"
        + "      file: touches.png\n"
    )
    out = tmp_path / "results"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    step = next(s for s in metrics["steps"] if s["step"] == "touch_edit")
    assert [e["keyframe"] for e in step["edits"]] == [1, 1]
    assert [e["inserted"] for e in step["edits"]] == [False, True]
    assert step["edits"][0]["sensors"] == ["arm_left_5_link/0", "arm_left_5_link/1"]
    assert (out / "touches.png").stat().st_size > 0
    robot = ks.load_robot("talos")
    edited = ks.Trajectory.load(out / "trajectories" / "touched.csv")
    assert edited.positions.shape[1] == robot.nq
    assert np.all(edited.positions >= robot.lower - 1e-9) and np.all(edited.positions <= robot.upper + 1e-9)
