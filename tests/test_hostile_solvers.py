"""Hostile but fair input to the solvers (issue 12 items 1, 2, 3, 7, 10), and silence: no solver call
prints anything."""

from __future__ import annotations

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.solvers.trajectory_projection import project_motion

TWO_LINKS = """<?xml version="1.0"?>
<robot name="two_links">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="arm"><collision><origin xyz="0 0 0.3"/><geometry><box size="0.05 0.05 0.5"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def isac() -> ks.Robot:
    return ks.load_robot("isac_arm")


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


# ---------------------------------------------------------------------- 1: base poses and quaternions
@pytest.mark.parametrize(
    ("base_pose", "match"),
    [
        (np.full(7, np.nan), r"base_pose\[0\] is nan"),
        ([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 5.0], "unit quaternion"),
        ([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], "unit quaternion"),
        ([0.0, 0.0, 1.0], r"base_pose must have shape \(7,\)"),
    ],
)
def test_bad_base_poses_are_refused_by_every_posture_entry_point(
    talos: ks.Robot, base_pose, match: str
) -> None:
    standing = talos.posture("standing")
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_posture(talos, standing, base_pose=base_pose)
    with pytest.raises(ks.InvalidInputError, match=match):  # was a raw "No points given" from Qhull
        ks.apply_edit(
            talos, standing, np.zeros(talos.nq), fixed_frames="feet", balance=True, base_pose=base_pose
        )
    traj = ks.Trajectory([0.0, 1.0], [standing, standing], talos.joint_names)
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_trajectory(talos, traj, base_pose=base_pose)


def test_a_nearly_unit_quaternion_is_accepted_and_used_normalised(talos: ks.Robot) -> None:
    pose = talos.base_pose.copy()
    pose[3:] *= 1 + 1e-8
    result = ks.project_posture(talos, talos.posture("standing"), base_pose=pose)
    assert result.success
    assert abs(np.linalg.norm(result.base_pose[3:]) - 1.0) < 1e-12


# ------------------------------------------------------------------- 2: the closest pair is the true one
def test_reported_min_distance_and_closest_pair_are_exact(isac: ks.Robot) -> None:
    q = isac.posture("rest")
    q[0], q[3] = 1.2, 0.6
    result = ks.project_posture(isac, q * 2.5)  # the request
    truth = isac.collision_distances(result.q)  # every pair through the narrow phase
    k = int(np.argmin(truth.distance))
    assert result.min_distance == pytest.approx(truth.distance[k], abs=1e-9)
    assert result.closest_pair == truth.pair_names[k]
    rng = np.random.default_rng(12)
    for _ in range(10):
        res = ks.project_posture(isac, rng.uniform(isac.lower - 0.5, isac.upper + 0.5))
        exact = isac.collision_distances(res.q).distance
        assert res.min_distance == pytest.approx(exact.min(), abs=1e-9)
        assert res.closest_pair == isac.collision_pairs[int(np.argmin(exact))]


# ---------------------------------------------------------------------- 3: velocity limits, reported
def test_velocity_exceedance_is_reported_by_joint(isac: ks.Robot) -> None:
    rest = isac.posture("rest")
    q = rest.copy()
    q[0], q[3] = 1.2, 0.6
    traj = ks.Trajectory([0.0, 0.01, 0.02], [rest, q, rest], isac.joint_names)  # the motion
    result = ks.project_trajectory(isac, traj)
    out = result.trajectory
    speed = np.abs(np.diff(out.positions, axis=0)) / np.diff(out.times)[:, None]
    ratio = (speed / isac.velocity_limit).max(axis=0)
    over = {isac.joint_names[j]: ratio[j] for j in np.flatnonzero(ratio > 1.0)}
    assert set(result.velocity_exceedance) == set(over) and over
    for joint, value in over.items():
        assert result.velocity_exceedance[joint] == pytest.approx(value, rel=1e-12)
    # never faster than the limit or the clipped input, whichever is larger (what is enforced)
    clipped = np.clip(traj.positions, isac.lower, isac.upper)
    allowed = np.maximum(isac.velocity_limit * 0.01, np.abs(np.diff(clipped, axis=0)))
    assert np.all(np.abs(np.diff(out.positions, axis=0)) <= allowed * (1 + 1e-6) + 1e-12)
    slow = ks.Trajectory([0.0, 5.0, 10.0], [rest, q, rest], isac.joint_names)
    assert ks.project_trajectory(isac, slow).velocity_exceedance == {}


# -------------------------------------------------------------------- 7: a robot without collision pairs
def test_a_robot_with_no_collision_pairs_is_projected(tmp_path) -> None:
    path = tmp_path / "two_links.urdf"
    path.write_text(TWO_LINKS)
    robot = ks.load_robot(str(path))
    assert robot.collision_pairs == ()
    traj = ks.Trajectory([0.0, 1.0, 2.0], [[0.0], [0.5], [2.0]], robot.joint_names)
    result = ks.project_trajectory(robot, traj)
    assert result.success and np.all(np.isinf(result.min_distance))
    np.testing.assert_allclose(result.trajectory.positions.ravel(), [0.0, 0.5, 1.0], atol=1e-9)
    posture = ks.project_posture(robot, np.array([3.0]))
    assert posture.q[0] == pytest.approx(1.0) and posture.closest_pair is None


# ---------------------------------------------------------------------- 10: arguments never checked
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"margin": None}, "margin must be a finite number"),
        ({"margin": "0.1"}, "margin must be a finite number"),
        ({"max_iterations": np.nan}, "max_iterations must be an integer"),
        ({"max_iterations": 0}, "max_iterations must be an integer ≥ 1"),
        ({"fixed_frames": None}, "fixed_frames must be a frame name"),
        ({"fixed_frames": [1, 2]}, r"fixed_frames\[0\] must be a non-empty string"),
        ({"q_desired": ["a"] * 6}, "q_desired must contain real numbers"),
        ({"q_desired": [[0.0], [0.0, 1.0]]}, "q_desired cannot be read as a numeric array"),
        ({"start": "rest"}, "start must be an array of real numbers"),
        ({"balance": "yes"}, "balance must be True or False"),
        ({"backend": None}, "backend must be one of"),
        ({"weights": [1.0] * 5}, r"weights must have shape \(6,\)"),
    ],
)
def test_bad_posture_arguments_name_the_argument(isac: ks.Robot, kwargs: dict, match: str) -> None:
    arguments = {"q_desired": isac.posture("rest"), **kwargs}
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_posture(isac, **arguments)


@pytest.mark.parametrize("value", [np.nan, -0.01, np.inf, None])
def test_balance_margin_must_be_a_finite_distance_at_least_zero(talos: ks.Robot, value) -> None:
    standing = talos.posture("standing")
    with pytest.raises(ks.InvalidInputError, match=r"balance_margin must be a finite number ≥ 0\.0"):
        ks.apply_edit(
            talos, standing, np.zeros(talos.nq), fixed_frames="feet", balance=True, balance_margin=value
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"margin": None}, "margin must be a finite number"),
        ({"smoothness": None}, "smoothness must be a finite number"),
        ({"smoothness": np.nan}, "smoothness must be a finite number"),
        ({"max_iterations": np.nan}, "max_iterations must be an integer"),
        ({"backend": "gurobi"}, "backend must be one of"),
        ({"weights": np.zeros(6)}, r"weights\[0\]"),
    ],
)
def test_bad_trajectory_arguments_name_the_argument(isac: ks.Robot, kwargs: dict, match: str) -> None:
    rest = isac.posture("rest")
    traj = ks.Trajectory([0.0, 1.0], [rest, rest], isac.joint_names)
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_trajectory(isac, traj, **kwargs)
    with pytest.raises(ks.InvalidInputError, match=match):
        project_motion(isac, traj, **kwargs)


def test_bad_edit_and_batch_arguments_name_the_argument(isac: ks.Robot) -> None:
    rest = isac.posture("rest")
    with pytest.raises(ks.InvalidInputError, match="delta must contain real numbers"):
        ks.apply_edit(isac, rest, ["x"] * 6)
    with pytest.raises(ks.InvalidInputError, match="q cannot be read"):
        ks.apply_edit(isac, [[1.0], [1.0, 2.0]], np.zeros(6))
    with pytest.raises(ks.InvalidInputError, match=r"postures must have shape \(any, 6\)"):
        ks.project_postures(isac, np.zeros((2, 5)))
    with pytest.raises(ks.InvalidInputError, match="traj must be a kinesynth Trajectory"):
        ks.project_trajectory(isac, rest)


# -------------------------------------------------------------------------------------- silence
@pytest.mark.filterwarnings("ignore::kinesynth.errors.KinesynthWarning")
def test_posture_trajectory_and_timing_calls_print_nothing(
    capfd: pytest.CaptureFixture[str], isac: ks.Robot, talos: ks.Robot
) -> None:
    capfd.readouterr()
    rest = isac.posture("rest")
    for backend in ("daqp", "osqp", "cvxpy"):  # OSQP said "Polishing not needed ..." here
        ks.project_posture(isac, rest, start=np.ones(6), backend=backend)
    standing = talos.posture("standing")
    delta = np.zeros(talos.nq)
    delta[talos.joint_index("arm_left_4_joint")] = -0.6
    for backend in ("daqp", "osqp"):
        ks.apply_edit(talos, standing, delta, fixed_frames="feet", balance=True, backend=backend)
    bent = rest.copy()
    bent[isac.joint_index("right_shoulder_roll")] = 0.35
    bent[isac.joint_index("right_elbow")] = 2.0
    bent[isac.joint_index("right_shoulder_yaw")] = 1.0
    motion = ks.KeyframeMotion([0.0, 1.0, 2.0], [rest, bent, rest], isac.joint_names, "minimum_jerk").sample(
        30
    )
    for backend in ("osqp", "daqp"):
        ks.project_trajectory(isac, motion, backend=backend)
    project_motion(isac, motion.select(isac.joint_names[:4]), hold="rest")
    ks.time_parameterize(isac, motion)
    ks.time_parameterize(isac, motion, torque=True)
    ks.time_parameterize(isac, motion, max_jerk=50.0)
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == "", (captured.out[:300], captured.err[:300])
