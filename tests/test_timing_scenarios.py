"""Issue 18 item 4: timing the shipped scenarios needs no uniform slow-down worth a warning (the grid from
the path's geometry, collocation between grid points and refinement where needed), and every timed
trajectory they produce is within the limits."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.scenario import load_scenario, run_variant

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
#: Scenarios with a timing step (the others time nothing).
TIMED = sorted(p for p in SCENARIOS.glob("*.yaml") if "- time:" in p.read_text(encoding="utf-8"))


def test_some_shipped_scenarios_are_timed() -> None:
    assert len(TIMED) >= 4


@pytest.mark.parametrize("path", TIMED, ids=lambda p: p.stem)
def test_shipped_scenario_timing_needs_no_slow_down_warning(path: Path) -> None:
    scenario = load_scenario(path)
    variant, model = scenario.variants[0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_variant(scenario, variant, model)
    messages = [str(w.message) for w in caught] + list(result.warnings)
    assert not [m for m in messages if "slowed down uniformly" in m or "between grid points" in m], messages
    robot = ks.load_robot(model.robot) if isinstance(model.robot, str) else None
    for name, trajectory in result.trajectories.items():
        if not name.endswith("_timed") or robot is None:
            continue
        columns = [robot.joint_index(joint) for joint in trajectory.joint_names]
        velocity = np.abs(trajectory.velocities("exact")) / robot.velocity_limit[columns]
        acceleration = np.abs(trajectory.accelerations("exact")) / robot.acceleration_limit[columns]
        assert velocity.max() <= 1.0 + 1e-3 and acceleration.max() <= 1.0 + 1e-3, name
