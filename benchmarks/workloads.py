"""Workloads shared by several benchmarks, built from kinesynth's public API only, so that a benchmark
comparing this checkout with an earlier one (``qp_layer.py``) can build them against either."""

from __future__ import annotations

import kinesynth as ks

#: The arm poses at the middle of the talos sweeps that ``project_trajectory`` is timed on: grazing (the
#: forearm reaches about 8 mm into the torso) and deep (the hand about 3 cm into the torso).
PROJECTION_SWEEPS = {
    "grazing": {"arm_left_2_joint": 0.0, "arm_left_3_joint": -0.8, "arm_left_4_joint": -0.5},
    "deep": {
        "arm_left_1_joint": -0.8,
        "arm_left_2_joint": 0.3,
        "arm_left_3_joint": -0.8,
        "arm_left_4_joint": -2.0,
    },
}


def arm_sweep(robot: ks.Robot, samples: int, case: str = "grazing") -> ks.Trajectory:
    """Talos standing; the left arm swings into the torso and back in the middle third (3 s)."""
    standing = robot.posture("standing")
    middle = standing.copy()
    for joint, value in PROJECTION_SWEEPS[case].items():
        middle[robot.joint_index(joint)] = value
    motion = ks.KeyframeMotion(
        [0.0, 1.0, 1.5, 2.0, 3.0],
        [standing, standing, middle, standing, standing],
        robot.joint_names,
        "minimum_jerk",
    )
    return motion.sample((samples - 1) / 3.0)
