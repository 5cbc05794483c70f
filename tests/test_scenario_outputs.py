"""What a run shows: the command's trajectory table and the plots (drawn, then read back from the figure)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rich.console import Console

from kinesynth.scenario import plots
from kinesynth.scenario.batch import trajectory_table
from kinesynth.scenario.jobs import JobOutcome
from kinesynth.trajectory import Trajectory


def ratio(value: float, joint: str = "elbow") -> dict:
    return {"ratio": value, "joint": joint, "time_s": 0.5}


def rendered(table) -> str:
    console = Console(width=250, record=True, color_system=None)
    console.print(table)
    return console.export_text()


def test_the_table_marks_untimed_trajectories_and_ratios_above_one() -> None:
    summary = {
        "generated": {
            "timed": False,
            "samples": 80,
            "duration_s": 1.57,
            "worst_limit_ratio": {"velocity": ratio(2.1), "acceleration": ratio(4.2, "yaw")},
            "rms_vs_example": {"example": 2, "max_rad": 1.12e-4},
            "rms_vs_ground_truth": {"max_rad": 0.0107},
        },
        "generated_timed": {
            "timed": True,
            "samples": 129,
            "duration_s": 2.56,
            "worst_limit_ratio": {"velocity": ratio(0.84), "acceleration": ratio(0.71)},
        },
    }
    text = rendered(trajectory_table(JobOutcome("reach", "", "", 3, summary=summary), "scenario reach"))
    rows = {line.split("│")[1].strip(): line for line in text.splitlines() if line.count("│") > 5}
    assert (
        "untimed" in rows["generated"]
        and "2.10! (elbow)" in rows["generated"]
        and "4.20! (yaw)" in rows["generated"]
    )
    assert "0.000112" in rows["generated"] and "0.0107" in rows["generated"]  # RMS at the example, vs truth
    assert "yes" in rows["generated_timed"] and "!" not in rows["generated_timed"]
    assert "0.84 (elbow)" in rows["generated_timed"]
    assert "untimed: the motion's own sample times" in text and "!: above the limit" in text


def test_a_table_without_untimed_or_excess_says_nothing_about_them() -> None:
    summary = {
        "t": {"timed": True, "samples": 3, "duration_s": 1.0, "worst_limit_ratio": {"velocity": ratio(1.0)}}
    }
    text = rendered(trajectory_table(JobOutcome("s", "", "", 1, summary=summary), "s"))
    assert "untimed" not in text and "!" not in text


def motion(scale: float, names: tuple[str, ...] = ("elbow", "wrist", "still")) -> Trajectory:
    t = np.linspace(0.0, 1.0, 21)
    columns = [scale * t, 0.5 * scale * t**2, np.full_like(t, 1e-4)]
    return Trajectory(t, np.stack(columns[: len(names)], axis=1), list(names))


def test_examples_are_drawn_on_top_and_dropped_ones_grey_and_dotted() -> None:
    generated = motion(1.0)
    examples = [("example 1: a", motion(1.0), True), ("example 2: b", motion(0.5), False)]
    scale = {j: plots.joint_scale(prismatic=False) for j in ("elbow", "wrist")}
    figure = plots.joints_figure([("generated", generated)], ["elbow", "wrist"], "t", scale, examples)
    lines = {line.get_label(): line for line in figure.axes[0].get_lines()}
    assert lines["example 1: a"].get_zorder() > lines["generated"].get_zorder()
    assert lines["example 1: a"].get_linestyle() == "-"
    dropped = lines["example 2: b (dropped)"]
    assert dropped.get_linestyle() == ":" and dropped.get_color() == plots.DROPPED_COLOUR
    # every plot draws angles in degrees
    np.testing.assert_allclose(lines["generated"].get_ydata(), np.degrees(generated.positions[:, 0]))
    assert figure.axes[0].get_ylabel() == "angle (deg)"


def test_joint_limits_are_drawn_near_the_curves_and_named() -> None:
    generated = motion(1.0)
    scale = {"elbow": plots.joint_scale(prismatic=False), "wrist": plots.joint_scale(prismatic=False)}
    limits = {"elbow": (-0.2, 1.2), "wrist": (-math.pi, 30.0)}  # wrist's upper limit is far from its curve
    figure = plots.joints_figure([("generated", generated)], ["elbow", "wrist"], "t", scale, limits=limits)
    elbow, wrist = figure.axes[0], figure.axes[1]
    flat = [
        line
        for line in elbow.get_lines()
        if line.get_label().startswith("_") and len(set(line.get_ydata())) == 1
    ]
    assert sorted(line.get_ydata()[0] for line in flat) == pytest.approx(np.degrees([-0.2, 1.2]))
    wrist_flat = [line for line in wrist.get_lines() if len(set(line.get_ydata())) == 1]
    assert [line.get_ydata()[0] for line in wrist_flat] == []  # 30 rad is off the panel; named below
    texts = [t.get_text() for t in wrist.texts]
    assert any("limits -180 / 1719 deg" in t for t in texts), texts


def test_joints_left_out_are_named() -> None:
    trajectories = [motion(1.0), motion(0.5)]
    shown = plots.moving_joints(trajectories)
    assert shown == ["elbow", "wrist"]
    note = plots.left_out_note(trajectories, shown)
    assert note is not None and "1 joint(s) moving less than" in note and "(still)" in note
    assert plots.left_out_note(trajectories, ["elbow", "wrist", "still"]) is None
    figure = plots.joints_figure(
        [("m", trajectories[0])], shown, "t", {j: plots.joint_scale(False) for j in shown}, note=note
    )
    assert figure.legends[0].get_title().get_text() == note
    assert "beyond the 1 that move most" in plots.left_out_note(trajectories, ["elbow"])
