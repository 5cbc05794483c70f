"""Scenario steps ``cpg`` and ``tune_cpg``: products, metrics and plots of small runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.cli import main
from kinesynth.synthesis.crawling import CrawlingObjective

CPG = """\
robot: ur5
units: {angle: deg, length: m, time: s}
steps:
  - cpg:
      name: wave
      structure: homologous
      limbs: 2
      mode: state
      coupling: 2.0
      joints: [shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint]
      phases: [0, 90, 180, 270]
      amplitudes: [10, 15, 10, 5]
      frequency: 0.5
      rate: 20
      settle: 6
      cycles: 3
      project: false
      plot: wave.png
      plot_joints: wave_joints.png
"""

TUNE = """\
robot: g1
seed: 3
steps:
  - tune_cpg: {name: crawl, tuner: cma, budget: 3, horizon: 0.4, settle: 0.1, project: false, plot: crawl.png}
"""


def run(tmp_path: Path, text: str) -> tuple[Path, dict]:
    path = tmp_path / "scenario.yaml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "results"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "metrics.json").read_text(encoding="utf-8"))


def test_cpg_step_makes_closed_cycles_at_the_wanted_phases(tmp_path: Path) -> None:
    out, metrics = run(tmp_path, CPG)
    (step,) = metrics["steps"]
    assert step["period_s"] == pytest.approx(2.0, rel=1e-3)  # 0.5 Hz, state coupling keeps ω
    wanted = np.radians([90, 180, 270]) - 0.0
    error = np.angle(np.exp(1j * (np.array(step["locked_phase_differences_rad"]) - wanted)))
    assert np.abs(error).max() < 0.01
    assert "projection_passes" not in step  # project: false
    traj = ks.Trajectory.load(out / "trajectories" / "wave.csv")
    assert traj.n_samples == 3 * 40 + 1  # three periods of 40 samples and the closing one
    robot = ks.load_robot("ur5")
    lift = traj.positions[:, traj.joint_names.index("shoulder_lift_joint")]
    rest = robot.posture("neutral")[robot.joint_index("shoulder_lift_joint")]
    assert np.array_equal(lift[:41], lift[40:81]) and lift[0] == lift[-1]  # periodic, closed
    # locked in "state" mode, ṙ = γ(μ − r²)r + Σⱼ wᵢⱼ r: each oscillator has two partners of weight 2
    radius = np.sqrt(1.0 + 2 * 2.0 / 10.0)
    assert np.ptp(lift) == pytest.approx(2 * np.radians(10) * radius, rel=0.01)  # 10° per unit of x
    assert np.mean(lift[:-1]) == pytest.approx(rest, abs=1e-3)
    for name in ("wave.png", "wave_joints.png"):
        assert (out / name).stat().st_size > 10_000


def test_tune_cpg_step_reports_the_tuner_and_its_best_gait(tmp_path: Path) -> None:
    out, metrics = run(tmp_path, TUNE)
    (step,) = metrics["steps"]
    assert step["tuner"] == "cma" and step["seed"] == 3 and step["evaluations"] == 3
    history = step["history_m_s"]
    assert len(history) == 3 and step["initial_speed_m_s"] == history[0]
    assert step["best_speed_m_s"] == max(history)
    # the product is the best gait's cycle, and that gait crawls at the reported speed
    objective = CrawlingObjective(ks.load_robot("g1"), horizon=0.4, settle=0.1, project=False)
    gait = objective.gait
    best = np.concatenate(
        [[step["best_frequency_hz"]], list(step["best_amplitudes_rad"].values()), step["best_phases_rad"][1:]]
    )
    assert objective(best) == pytest.approx(step["best_speed_m_s"], abs=1e-9)
    traj = ks.Trajectory.load(out / "trajectories" / "crawl.csv")
    cycle = gait.cycle(best)
    assert traj.n_samples == cycle.n_samples
    assert np.abs(traj.positions - cycle.select(traj.joint_names).positions).max() < 1e-6
    assert (out / "crawl.png").stat().st_size > 10_000
