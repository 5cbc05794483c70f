"""Tests for kinesynth.solvers.timing (TOPP-RA time parameterisation) and kinesynth.solvers.jerk.

Limits are checked independently of the implementation, on the output samples only: velocities as
forward differences (the mean velocity over each period), accelerations as second differences (a
weighted mean of the acceleration over two periods), jerk as ``np.gradient`` of
``Trajectory.accelerations("finite_differences")``, torques by Pinocchio's RNEA on central differences. Each is an
average of the continuous quantity, so it is within a limit whenever the continuous motion is.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
import toppra
import toppra.algorithm
import toppra.constraint as tc

import kinesynth as ks
from kinesynth.errors import InfeasibleError, InvalidInputError, KinesynthWarning
from kinesynth.solvers import timing
from kinesynth.solvers.jerk import finite_difference_jerk
from kinesynth.solvers.timing import JointPath, TimingResult, make_grid, time_parameterize_detailed
from kinesynth.solvers.timing import collocation as timing_collocation
from kinesynth.solvers.timing import constraints as timing_constraints
from kinesynth.solvers.timing import passes as timing_passes
from kinesynth.solvers.timing import problem as timing_problem
from kinesynth.solvers.timing import refinement as timing_refinement
from kinesynth.solvers.timing import verification as timing_verification
from kinesynth.solvers.timing.laws import ConstAccelLaw, Motion

RTOL = timing.VERIFY_RTOL
RATE = 100.0


# --- helpers -----------------------------------------------------------------------------------------
def random_waypoints(robot: ks.Robot, seed: int, count: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(robot.lower, -2.5), np.minimum(robot.upper, 2.5)
    return rng.uniform(lower, upper, size=(count, robot.nq))


def columns(robot: ks.Robot, traj: ks.Trajectory) -> np.ndarray:
    return np.array([robot.joint_index(name) for name in traj.joint_names])


def fd_ratios(
    robot: ks.Robot, traj: ks.Trajectory, velocity_scale: float = 1.0, acceleration_scale: float = 1.0
) -> tuple[float, float]:
    """Worst |v| / v_max and |a| / a_max by finite differences of the uniform output samples."""
    h = np.diff(traj.times)
    np.testing.assert_allclose(h, 1.0 / RATE, rtol=1e-9)
    cols = columns(robot, traj)
    p = traj.positions
    v = np.diff(p, axis=0) / h[:, None]
    a = np.diff(p, 2, axis=0) / h[0] ** 2
    rv = np.max(np.abs(v) / (robot.velocity_limit[cols] * velocity_scale))
    ra = np.max(np.abs(a) / (robot.acceleration_limit[cols] * acceleration_scale))
    return float(rv), float(ra)


def fd_torque_ratio(robot: ks.Robot, traj: ks.Trajectory, effort_scale: float) -> float:
    """Worst |RNEA torque| / (effort limit × scale) on central differences of the output."""
    p, h = traj.positions, traj.times[1] - traj.times[0]
    v = (p[2:] - p[:-2]) / (2 * h)
    a = (p[2:] - 2 * p[1:-1] + p[:-2]) / h**2
    data = robot.model.createData()
    tau = np.array(
        [
            pin.rnea(robot.model, data, robot.to_configuration(q), qd, qdd)
            for q, qd, qdd in zip(p[1:-1], v, a, strict=True)
        ]
    )
    return float(np.max(np.abs(tau[:, robot.v_index]) / (robot.effort_limit * effort_scale)))


def gravity_ratio(robot: ks.Robot, positions: np.ndarray) -> float:
    data = robot.model.createData()
    g = np.array(
        [pin.computeGeneralizedGravity(robot.model, data, robot.to_configuration(q)) for q in positions]
    )
    return float(np.max(np.abs(g[:, robot.v_index]) / robot.effort_limit))


def time_of_passage(traj: ks.Trajectory, postures: np.ndarray) -> np.ndarray:
    """For each posture, the output time of the nearest output sample (and check it is near)."""
    d = np.linalg.norm(traj.positions[None, :, :] - postures[:, None, :], axis=2)
    nearest = np.argmin(d, axis=1)
    assert np.max(d[np.arange(len(postures)), nearest]) < 0.05
    return traj.times[nearest]


@pytest.fixture(scope="module")
def isac() -> ks.Robot:
    return ks.load_robot("isac_arm")


@pytest.fixture(scope="module")
def ur5() -> ks.Robot:
    return ks.load_robot("ur5")


# --- the path ----------------------------------------------------------------------------------------
def test_path_passes_through_waypoints_without_overshoot(isac: ks.Robot) -> None:
    w = random_waypoints(isac, 3, 7)
    path = JointPath(w)
    np.testing.assert_allclose(path(path.knots), w, atol=1e-12)
    for k in range(len(w) - 1):
        s = np.linspace(path.knots[k], path.knots[k + 1], 200)
        q = path(s)
        lo, hi = np.minimum(w[k], w[k + 1]), np.maximum(w[k], w[k + 1])
        assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    p, p1, p2 = path.evaluate(np.linspace(0, path.length, 101))
    s = np.linspace(0, path.length, 101)
    np.testing.assert_allclose(p, path(s), atol=1e-12)
    np.testing.assert_allclose(p1, path(s, 1), atol=1e-9)
    np.testing.assert_allclose(p2, path(s, 2), atol=1e-7)


def test_grids_include_every_waypoint(isac: ks.Robot) -> None:
    path = JointPath(random_waypoints(isac, 4, 6))
    auto = make_grid(path)
    assert auto.size >= timing.GRID_MIN_POINTS and np.all(np.isin(path.knots, auto))
    assert np.all(np.diff(auto) > 0) and auto[0] == 0.0 and auto[-1] == path.length
    for n in (10, 100, 517):
        grid = make_grid(path, n)
        assert grid.size == n and np.all(np.isin(path.knots, grid)) and np.all(np.diff(grid) > 0)
    assert make_grid(path, 4).size == 4  # fewer points than waypoints: uniform in s


# --- limits on three robots --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["isac_arm", "ur5", "talos"])
@pytest.mark.parametrize("seed", [0, 1])
def test_random_paths_within_velocity_and_acceleration_limits(name: str, seed: int) -> None:
    robot = ks.load_robot(name)
    w = random_waypoints(robot, seed)
    result = time_parameterize_detailed(robot, w)
    traj = result.trajectory
    assert isinstance(result, TimingResult) and result.method == "toppra"
    assert traj.joint_names == robot.joint_names
    np.testing.assert_allclose(traj.times, np.arange(traj.n_samples) / RATE, atol=1e-9)
    np.testing.assert_array_equal(traj.positions[0], w[0])
    np.testing.assert_array_equal(traj.positions[-1], w[-1])
    time_of_passage(traj, w)  # passes (near) every waypoint
    rv, ra = fd_ratios(robot, traj)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL
    # time-optimal: some limit is active, and the report saw at least what the samples show
    assert max(rv, ra) > 0.97
    assert result.velocity.ratio >= rv - RTOL and result.acceleration.ratio >= ra - RTOL
    assert result.worst_ratio <= 1 + RTOL and result.duration == traj.duration
    # TOPP-RA itself kept the limits between grid points: only rounding to whole periods was added
    assert result.stretch < 1 + 1.0 / (RATE * result.toppra_duration) + 5e-3
    # starts and ends at rest
    assert (
        np.max(np.abs(traj.positions[1] - traj.positions[0]))
        < 0.5 * robot.acceleration_limit.max() * 0.01**2 + 1e-12
    )


def test_scales_reduce_the_limits(isac: ks.Robot) -> None:
    w = random_waypoints(isac, 5)
    full = ks.time_parameterize(isac, w)
    slow = ks.time_parameterize(isac, w, velocity_scale=0.5, acceleration_scale=0.25)
    rv, ra = fd_ratios(isac, slow, 0.5, 0.25)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL and max(rv, ra) > 0.97
    assert slow.duration > 1.5 * full.duration


def test_close_to_raw_toppra_on_the_same_path_and_grid(ur5: ks.Robot) -> None:
    w = random_waypoints(ur5, 2)
    path = JointPath(w)
    grid = make_grid(path)
    vlim = np.column_stack([-ur5.velocity_limit, ur5.velocity_limit])
    alim = np.column_stack([-ur5.acceleration_limit, ur5.acceleration_limit])
    raw = toppra.algorithm.TOPPRA(
        [tc.JointVelocityConstraint(vlim), tc.JointAccelerationConstraint(alim)],
        path,
        gridpoints=grid,
        solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    ).compute_trajectory(0, 0)
    result = time_parameterize_detailed(ur5, w)
    # toppra alone sees p'' on one side of each waypoint only: it is a little faster, and over the limits
    assert raw.duration <= result.toppra_duration <= 1.05 * raw.duration
    assert result.duration <= result.toppra_duration * 1.01 + 1.0 / RATE
    t = np.linspace(0, raw.duration, 5001)
    raw_ratio = np.max(np.abs(raw(t, 2)) / ur5.acceleration_limit)
    assert raw_ratio > 1.01 > fd_ratios(ur5, result.trajectory)[1]


def test_const_accel_law_matches_toppra_parametrizer(isac: ks.Robot) -> None:
    w = random_waypoints(isac, 6)
    path = JointPath(w)
    grid = make_grid(path, 200)
    rng = np.random.default_rng(0)
    sd = np.concatenate([[0.0], rng.uniform(0.2, 1.0, grid.size - 2), [0.0]])
    law = ConstAccelLaw(grid, sd, path.knots)
    ref = toppra.parametrizer.ParametrizeConstAccel(path, grid, sd)
    assert law.duration == pytest.approx(ref.duration, rel=1e-12)
    t = np.linspace(0, law.duration, 997)
    q, qd, qdd, _ = Motion(path, law).evaluate(t)
    np.testing.assert_allclose(q, ref(t), atol=1e-9)
    np.testing.assert_allclose(qd, ref(t, 1), atol=1e-8)
    np.testing.assert_allclose(qdd[1:-1], ref(t[1:-1], 2), atol=1e-6)


def test_inputs_keyframes_and_joint_subsets(isac: ks.Robot) -> None:
    talos = ks.load_robot("talos")
    names = ["arm_left_4_joint", "arm_left_1_joint", "head_1_joint"]
    cols = [talos.joint_index(n) for n in names]
    rng = np.random.default_rng(7)
    postures = rng.uniform(talos.lower[cols], talos.upper[cols], size=(4, 3))
    motion = ks.KeyframeMotion([1.0, 2.0, 3.0, 4.5], postures, names, interpolation="minimum_jerk")
    out = ks.time_parameterize(talos, motion)
    assert out.joint_names == names and out.start_time == 1.0
    rv, ra = fd_ratios(talos, out)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL and max(rv, ra) > 0.97
    time_of_passage(out, postures)
    as_traj = ks.time_parameterize(talos, ks.Trajectory([0, 1, 2, 3], postures, names))
    np.testing.assert_allclose(as_traj.positions, out.positions)
    # repeated waypoints are merged
    doubled = np.repeat(random_waypoints(isac, 8), 2, axis=0)
    assert ks.time_parameterize(isac, doubled).allclose(ks.time_parameterize(isac, doubled[::2]))


# --- torque ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, seed", [("isac_arm", 2), ("ur5", 2)])
def test_torque_limits_hold_under_inverse_dynamics(name: str, seed: int) -> None:
    robot = ks.load_robot(name)
    w = random_waypoints(robot, seed)
    kinematic = ks.time_parameterize(robot, w)
    # an effort scale between what gravity needs and what the kinematics-only timing needs
    needed, holding = fd_torque_ratio(robot, kinematic, 1.0), gravity_ratio(robot, kinematic.positions)
    scale = float(np.sqrt(needed * holding))
    assert fd_torque_ratio(robot, kinematic, scale) > 1.02  # without the torque limit it would exceed
    result = time_parameterize_detailed(robot, w, torque=True, effort_scale=scale)
    assert fd_torque_ratio(robot, result.trajectory, scale) <= 1 + 2 * RTOL
    assert result.torque is not None and 0.97 < result.torque.ratio <= 1 + RTOL
    assert result.duration > kinematic.duration
    assert result.stretch < 1.01  # the torque limits were TOPP-RA's constraints, not an afterthought
    rv, ra = fd_ratios(robot, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL


def test_torque_needs_a_fixed_base() -> None:
    talos = ks.load_robot("talos")
    with pytest.raises(InvalidInputError, match="fixed-base"):
        ks.time_parameterize(talos, random_waypoints(talos, 0, 3), torque=True)


# --- failures ----------------------------------------------------------------------------------------
def horizontal(ur5: ks.Robot) -> float:
    """An effort scale under which gravity on shoulder_lift exceeds its limit with the arm horizontal."""
    g = pin.computeGeneralizedGravity(ur5.model, ur5.model.createData(), np.zeros(ur5.model.nq))
    return 0.9 * abs(g[1]) / ur5.effort_limit[1]


def test_infeasible_start_names_position_and_limits(ur5: ks.Robot) -> None:
    w = np.array([[0.0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]])  # horizontal arm, only the wrist turns
    with pytest.raises(InfeasibleError) as info:
        ks.time_parameterize(ur5, w, torque=True, effort_scale=horizontal(ur5))
    message = str(info.value)
    assert "infeasible start" in message and "s=0 " in message and "waypoint 0" in message
    assert "torque:shoulder_lift_joint" in info.value.conflicts
    assert "gravity alone exceeds the torque limit of joint 'shoulder_lift_joint'" in message


def test_empty_controllable_set_names_position_and_limits(ur5: ks.Robot) -> None:
    w = np.array([[0.0, -np.pi / 2, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]])
    with pytest.raises(InfeasibleError) as info:
        ks.time_parameterize(ur5, w, torque=True, effort_scale=horizontal(ur5))
    message = str(info.value)
    assert "empty controllable set at path position s=" in message
    assert "between waypoints 0 and 1" in message
    assert "torque:shoulder_lift_joint" in info.value.conflicts
    # slowing down cannot hold the arm against gravity either
    with pytest.warns(KinesynthWarning, match="TOPP-RA failed"), pytest.raises(InfeasibleError) as info:
        ks.time_parameterize(ur5, w, torque=True, effort_scale=horizontal(ur5), fallback="scale")
    assert "fallback='scale' cannot help" in str(info.value)


def failing_toppra(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make TOPP-RA report a numerical failure of its forward pass (ours, and toppra's for the diagnosis)."""

    def fail(self, sd_start, sd_end, return_data=False):
        self._problem_data.return_code = toppra.algorithm.ParameterizationReturnCode.ErrForwardPassFail
        return (None, None, None, None) if return_data else (None, None, None)

    monkeypatch.setattr(timing_constraints, "forward_pass", lambda wrapper, sets: None)
    monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_parameterization", fail)


def test_fallback_scale_slows_down_uniformly(isac: ks.Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    w = random_waypoints(isac, 9)
    optimal = ks.time_parameterize(isac, w)
    failing_toppra(monkeypatch)
    with pytest.raises(InfeasibleError, match="numerically"):
        ks.time_parameterize(isac, w)
    with pytest.warns(KinesynthWarning, match="slowing down uniformly"):
        result = time_parameterize_detailed(isac, w, fallback="scale")
    assert result.method == "scale" and "numerically" in result.fallback_reason
    rv, ra = fd_ratios(isac, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL and max(rv, ra) > 0.97
    assert result.duration > optimal.duration
    np.testing.assert_array_equal(result.trajectory.positions[[0, -1]], w[[0, -1]])


def test_verification_refuses_a_trajectory_over_the_limits(
    isac: ks.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Without grid refinement and the uniform slowdown that remove TOPP-RA's excess between grid points,
    # a coarse grid gives a trajectory over the limits: verification must refuse it.
    monkeypatch.setattr(timing_refinement, "REFINE_ROUNDS", 0)
    monkeypatch.setattr(timing_verification.Checked, "kinematic_stretch", lambda checked: 1.0)
    with pytest.raises(InfeasibleError, match="fails verification"):
        ks.time_parameterize(isac, random_waypoints(isac, 0, 8), grid_points=12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"velocity_scale": 0.0}, "velocity_scale"),
        ({"acceleration_scale": 1.5}, "acceleration_scale"),
        ({"effort_scale": True}, "effort_scale"),
        ({"rate_hz": 0}, "rate_hz"),
        ({"mode": "fast"}, "mode"),
        ({"fallback": "slow"}, "fallback"),
        ({"grid_points": 2}, "grid_points"),
        ({"max_jerk": -1.0}, "max_jerk"),
        ({"max_jerk": [1.0, 2.0]}, "max_jerk"),
        ({"torque": "yes"}, "torque"),
        ({"mode": "keep_timing"}, "demonstrated timing"),
    ],
)
def test_invalid_arguments(isac: ks.Robot, kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        ks.time_parameterize(isac, random_waypoints(isac, 0, 3), **kwargs)


def test_invalid_motions(isac: ks.Robot) -> None:
    with pytest.raises(InvalidInputError, match="shape"):
        ks.time_parameterize(isac, np.zeros((3, 4)))
    with pytest.raises(InvalidInputError, match="no extent"):
        ks.time_parameterize(isac, np.zeros((3, 6)) + 0.1)
    with pytest.raises(InvalidInputError, match="not actuated joints"):
        ks.time_parameterize(isac, ks.Trajectory([0, 1], [[0.0], [1.0]], ["elbow"]))
    with pytest.raises(InvalidInputError, match="Robot"):
        ks.time_parameterize("isac_arm", np.zeros((3, 6)))  # type: ignore[arg-type]
    with pytest.warns(KinesynthWarning, match="outside the position limits"):
        ks.time_parameterize(isac, np.array([[0.0] * 6, [3.5, 0, 0, 0, 0, 0]]))


# --- keep timing -------------------------------------------------------------------------------------
def demonstration(robot: ks.Robot, times: list[float]) -> ks.Trajectory:
    keyframes = np.array(
        [
            [0, 0, 0, 0.5, 0, 0],
            [0.5, -0.3, 0.3, 1.0, 0.2, 0.1],
            [1.0, -0.5, 0.5, 1.5, 0.3, 0.2],
            [1.5, -0.1, 0.1, 1.0, 0.1, 0.1],
            [1.0, -0.1, 0.1, 1.0, 0.1, 0.1],
        ]
    )
    return ks.KeyframeMotion(times, keyframes, robot.joint_names, interpolation="cubic").sample(RATE)


def test_keep_timing_follows_a_feasible_demonstration(isac: ks.Robot) -> None:
    demo = demonstration(isac, [0.0, 2.0, 4.0, 5.5, 7.0])
    assert max(fd_ratios(isac, demo)) < 1.0
    result = time_parameterize_detailed(isac, demo, mode="keep_timing")
    assert result.method == "keep_timing"
    assert abs(result.duration - demo.duration) <= 1.0 / RATE + 1e-9
    passage = time_of_passage(result.trajectory, demo.positions[::10])
    np.testing.assert_allclose(passage, demo.times[::10], atol=1.5 / RATE)
    rv, ra = fd_ratios(isac, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL


def test_keep_timing_slows_only_the_parts_over_the_limits(isac: ks.Robot) -> None:
    demo = demonstration(isac, [0.0, 2.0, 4.0, 4.3, 6.0])
    assert fd_ratios(isac, demo)[0] > 1.1  # the 4.0 -> 4.3 s segment is too fast
    result = time_parameterize_detailed(isac, demo, mode="keep_timing")
    out = result.trajectory
    rv, ra = fd_ratios(isac, out)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL
    passage = time_of_passage(out, demo.positions)
    early = demo.times < 2.5
    np.testing.assert_allclose(passage[early], demo.times[early], atol=1.5 / RATE)
    assert result.duration > demo.duration + 0.02
    # later parts keep their demonstrated pace: same time between the last samples
    late = demo.times > 5.0
    np.testing.assert_allclose(np.diff(passage[late]), np.diff(demo.times[late]), atol=1.5 / RATE)
    # and it is much closer to the demonstration than the time-optimal timing
    optimal = ks.time_parameterize(isac, demo)
    assert optimal.duration < 0.7 * result.duration


def test_keep_timing_fallback_scales_the_demonstration(
    isac: ks.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    demo = demonstration(isac, [0.0, 2.0, 4.0, 4.3, 6.0])
    failing_toppra(monkeypatch)
    with pytest.warns(KinesynthWarning):
        result = time_parameterize_detailed(isac, demo, mode="keep_timing", fallback="scale")
    assert result.method == "scale" and result.stretch > 1.05
    passage = time_of_passage(result.trajectory, demo.positions[::20])
    np.testing.assert_allclose(passage, demo.times[::20] * result.stretch, atol=2.0 / RATE)
    rv, ra = fd_ratios(isac, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL and max(rv, ra) > 0.97


# --- jerk --------------------------------------------------------------------------------------------
def fd_jerk(traj: ks.Trajectory) -> np.ndarray:
    return np.gradient(traj.accelerations("finite_differences"), traj.times, axis=0)


@pytest.mark.parametrize("max_jerk", [40.0, [100.0, 100.0, 50.0, 50.0, 200.0, 200.0]])
def test_jerk_smoothing_bounds_the_jerk_and_keeps_the_limits(isac: ks.Robot, max_jerk: object) -> None:
    w = random_waypoints(isac, 1)
    result = time_parameterize_detailed(isac, w, max_jerk=max_jerk)
    out = result.trajectory
    limit = np.broadcast_to(np.asarray(max_jerk, dtype=float), (isac.nq,))
    jerk = np.abs(fd_jerk(out))
    assert np.all(jerk <= limit * (1 + RTOL))
    assert result.jerk_before > 2 * limit.max() and result.jerk_after == pytest.approx(jerk.max(), rel=1e-6)
    rv, ra = fd_ratios(isac, out)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL
    np.testing.assert_allclose(out.positions[[0, -1]], w[[0, -1]], atol=1e-12)
    assert 0 < result.smoothing_deviation < 0.2 and result.smoothing_window is not None
    plain = ks.time_parameterize(isac, w)
    assert out.duration == pytest.approx(plain.duration + result.smoothing_window, abs=1.5 / RATE)


def test_jerk_smoothing_with_torque_limits(ur5: ks.Robot) -> None:
    w = random_waypoints(ur5, 2)
    kinematic = ks.time_parameterize(ur5, w)
    scale = float(np.sqrt(fd_torque_ratio(ur5, kinematic, 1.0) * gravity_ratio(ur5, kinematic.positions)))
    result = time_parameterize_detailed(ur5, w, torque=True, effort_scale=scale, max_jerk=60.0)
    assert fd_torque_ratio(ur5, result.trajectory, scale) <= 1 + 2 * RTOL
    assert np.all(np.abs(fd_jerk(result.trajectory)) <= 60.0 * (1 + RTOL))


def test_finite_difference_jerk_of_a_cubic() -> None:
    t = np.arange(50) * 0.01
    q = (2.0 * t**3)[:, None]
    np.testing.assert_allclose(finite_difference_jerk(0.01, q)[3:-3], 12.0, rtol=1e-9)
    np.testing.assert_allclose(finite_difference_jerk(t, q), finite_difference_jerk(0.01, q))


def test_a_coarse_grid_is_refined_instead_of_slowed_down(isac: ks.Robot) -> None:
    # 12 grid points for 8 waypoints: TOPP-RA alone exceeds the limits between grid points; refinement
    # enforces them there, so the uniform slowdown is at most REFINE_RTOL (beyond rounding to whole
    # periods) and there is no warning.
    waypoints = random_waypoints(isac, 0, 8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = time_parameterize_detailed(isac, waypoints, grid_points=12)
    assert result.grid_size > 12 and result.refinement_rounds >= 1
    bound = result.toppra_duration * (1.0 + timing_refinement.REFINE_RTOL) + 1.0 / 100.0 + 1e-9
    assert result.duration <= bound
    rv, ra = fd_ratios(isac, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL


def test_warns_with_working_advice_when_refinement_is_cut_short(
    isac: ks.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(timing_refinement, "REFINE_ROUNDS", 2)
    waypoints = random_waypoints(isac, 0, 8)
    with pytest.warns(KinesynthWarning, match=r"slowed down uniformly.*pass grid_points=(\d+)") as caught:
        out = ks.time_parameterize(isac, waypoints, grid_points=12)
    rv, ra = fd_ratios(isac, out)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL
    advised = int(re.search(r"pass grid_points=(\d+)", str(caught[0].message)).group(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # following the advice removes the warning
        ks.time_parameterize(isac, waypoints, grid_points=advised)


def dense_there_and_back(robot: ks.Robot, samples: int) -> ks.Trajectory:
    """issue 12's reproducer: rest to neutral and back over 10 s, densely sampled (a reversal mid-way)."""
    tt = np.linspace(0, 10, samples)
    s = (0.5 - 0.5 * np.cos(tt / 10 * 2 * np.pi))[:, None]
    positions = (1 - s) * robot.posture("rest") + s * robot.posture("neutral")
    return ks.Trajectory(tt, positions, robot.joint_names)


def test_a_long_densely_sampled_path_is_timed_correctly(isac: ks.Robot) -> None:
    # issue 12 item 4: grid_points below the waypoint count gave 4,502 s instead of 1.21 s, and a path of
    # more waypoints than the grid cap was refused with advice that made it worse
    dense = dense_there_and_back(isac, 10001)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reference = time_parameterize_detailed(isac, dense)
        coarse = time_parameterize_detailed(isac, dense, grid_points=200)
        longer = time_parameterize_detailed(isac, dense_there_and_back(isac, 60001))
    assert coarse.grid_size < 400 and longer.grid_size < 1000  # chosen from geometry, not sample count
    for result in (coarse, longer):
        assert result.duration == pytest.approx(reference.duration, rel=0.02)
        rv, ra = fd_ratios(isac, result.trajectory)
        assert rv <= 1 + RTOL and ra <= 1 + RTOL
    # the reversal is a stop: the motion comes to rest half-way
    middle = np.argmin(np.abs(coarse.path_positions - coarse.path_positions.max()))
    assert np.max(np.abs(coarse.trajectory.velocities("exact")[middle])) < 0.05


@pytest.mark.parametrize("kwargs", [{"velocity_scale": 1e-9}, {"rate_hz": 1e7}])
def test_sample_caps_are_checked_before_allocating(isac: ks.Robot, kwargs: dict) -> None:
    # issue 12 item 5: velocity_scale=1e-9 raised MemoryError (1.12 TiB); rate_hz=1e7 spent 20 s
    with pytest.raises(InvalidInputError, match=r"samples allowed.*rate_hz of at most"):
        ks.time_parameterize(isac, random_waypoints(isac, 3), **kwargs)


def test_jerk_limited_timing_stays_on_the_path_within_all_three_limits(isac: ks.Robot) -> None:
    # issue 18 item 2. Tolerances: positions within 1e-6 of the path at the reported path parameters;
    # finite differences of the samples (averages of the continuous derivatives) within the limits
    # up to VERIFY_RTOL; the first and last three samples are left out of the jerk (np.gradient is
    # one-sided there).
    w = random_waypoints(isac, 1, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = time_parameterize_detailed(isac, w, mode="jerk_limited")
    out = result.trajectory
    assert result.method == "jerk_limited" and result.jerk is not None
    np.testing.assert_allclose(
        JointPath(w, smooth=True)(result.path_positions), out.positions, rtol=0, atol=1e-6
    )
    assert np.all(np.diff(result.path_positions) >= -1e-12)  # forward along the path
    rv, ra = fd_ratios(isac, out)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL
    jerk = np.abs(fd_jerk(out))[3:-3] / isac.jerk_limit
    assert jerk.max() <= 1 + RTOL
    for array in (out.velocities("exact"), out.accelerations("exact")):
        assert np.all(array[[0, -1]] == 0.0)
    # the acceleration is continuous: no jump at the start as TOPP-RA's has
    assert np.max(np.abs(out.accelerations("exact")[1])) < 0.2 * np.max(isac.acceleration_limit)
    assert out.duration >= result.toppra_duration - 1e-9  # TOPP-RA is the jerk-free optimum


def test_a_failed_jerk_limited_solve_names_the_binding_joint_and_place(
    isac: ks.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    from kinesynth.solvers.timing import jerk_limited

    options = dict(jerk_limited.IPOPT_OPTIONS, **{"ipopt.max_iter": 2})
    monkeypatch.setattr(jerk_limited, "IPOPT_OPTIONS", options)
    with pytest.raises(InfeasibleError, match=r"limit of joint '.+' at path position s=.*% along the path"):
        ks.time_parameterize(isac, random_waypoints(isac, 1, 5), mode="jerk_limited", max_jerk=5.0)


def test_every_robot_has_a_jerk_limit() -> None:
    for name in ks.list_robots():
        robot = ks.load_robot(name)
        assert robot.jerk_limit.shape == (robot.nq,) and np.all(robot.jerk_limit > 0)
    panda = ks.load_robot("panda")
    arm = [panda.joint_index(f"panda_joint{i}") for i in range(1, 8)]
    np.testing.assert_array_equal(panda.jerk_limit[arm], 7500.0)


# --- collocation rows only where needed; TOPP-RA's passes ----------------------------------------------
def plain_rows_solution(robot: ks.Robot, waypoints: np.ndarray, grid_points: int) -> tuple:
    """TOPP-RA with the rows at the grid points only (no inner collocation rows), checked between them."""
    problem, _ = timing_problem.build_problem(robot, waypoints, 1.0, 1.0, False, 1.0, RATE, "time_optimal")
    grid = make_grid(problem.path, grid_points)
    _, rows = timing_constraints.toppra_constraints(problem, grid)
    plain, _ = timing_constraints.toppra_constraints(problem, grid, inner=False)
    assert rows.count > 0
    instance = toppra.algorithm.TOPPRA(plain, problem.path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    return problem, grid, rows, ConstAccelLaw(grid, sd, problem.path.knots)


def between_grid_points(problem, grid: np.ndarray, law: ConstAccelLaw) -> tuple[np.ndarray, np.ndarray]:
    """Per grid interval and joint, the largest |q̈_j| / a_j and (q̇_j / v_j)² at 64 points inside it."""
    t = law.node_times[:-1, None] + np.linspace(0.0, 1.0, 66)[1:-1] * np.diff(law.node_times)[:, None]
    _, qd, qdd, _ = Motion(problem.path, law).evaluate(t.ravel())
    shape = (grid.size - 1, 64, -1)
    acceleration = (np.abs(qdd) / problem.acceleration).reshape(shape).max(axis=1)
    velocity = ((qd / problem.velocity) ** 2).reshape(shape).max(axis=1)
    return acceleration, velocity


@pytest.mark.parametrize("name, seed", [("isac_arm", 0), ("ur5", 3), ("talos", 1)])
def test_inner_rows_go_only_where_the_grid_rows_could_leave_an_excess(name: str, seed: int) -> None:
    robot = ks.load_robot(name)
    waypoints = random_waypoints(robot, seed, 6)
    problem, grid, rows, law = plain_rows_solution(robot, waypoints, None)
    acceleration, velocity = between_grid_points(problem, grid, law)
    bound_acc, bound_vel = timing_collocation.excess_bounds(
        problem.path, grid, problem.velocity, problem.acceleration
    )
    # the a priori bounds hold on the plain solution (whose rows keep the grid points within the limits)
    assert np.all(acceleration <= 1.0 + bound_acc + 1e-9) and np.all(velocity <= 1.0 + bound_vel + 1e-9)
    # the plain rows do let joints exceed their limits between grid points; each such (interval, joint)
    # gets inner rows of that kind, and a minority of them get any: fewer than a third of the rows of
    # collocation everywhere (2 acceleration rows at the midpoint and 3 velocity rows per joint and interval)
    has_rows = np.zeros((2, grid.size - 1, problem.velocity.size), dtype=bool)
    has_rows[rows.kind, rows.stage, rows.joint] = True
    tol = timing_collocation.COLLOCATION_TOL
    over_acc, over_vel = acceleration > 1.0 + tol, velocity > 1.0 + tol
    assert over_acc.any() or over_vel.any()
    assert np.all(has_rows[0][over_acc]) and np.all(has_rows[1][over_vel])
    assert has_rows.any(axis=0).mean() < 0.4 and rows.count < 5 * has_rows[0].size / 3
    # with them, TOPP-RA's own timing is within the limits between grid points but for what the
    # verification refines or removes by a slowdown of at most REFINE_RTOL
    result = time_parameterize_detailed(robot, waypoints)
    assert result.inner_rows == rows.count or result.refinement_rounds > 0
    rv, ra = fd_ratios(robot, result.trajectory)
    assert rv <= 1 + RTOL and ra <= 1 + RTOL and result.worst_ratio <= 1 + RTOL
    assert result.stretch < 1 + 1.0 / (RATE * result.toppra_duration) + timing_refinement.REFINE_RTOL


def test_a_coarse_grid_gets_inner_rows_and_the_bounds_hold_there() -> None:
    robot = ks.load_robot("panda")
    problem, grid, rows, law = plain_rows_solution(robot, random_waypoints(robot, 2, 6), 30)
    acceleration, velocity = between_grid_points(problem, grid, law)
    bound_acc, bound_vel = timing_collocation.excess_bounds(
        problem.path, grid, problem.velocity, problem.acceleration
    )
    assert acceleration.max() > 1.01  # the plain rows are far from enough on 30 points
    assert np.all(acceleration <= 1.0 + bound_acc + 1e-9) and np.all(velocity <= 1.0 + bound_vel + 1e-9)
    assert set(rows.fraction[rows.kind == 0].round(6)) <= {0.25, 0.5, 0.75}


def test_inner_points_fall_with_the_bound() -> None:
    tol = timing_collocation.COLLOCATION_TOL
    bounds = np.array([0.0, 0.5 * tol, 2.0 * tol, 4.0 * tol, 5.0 * tol, 16.0 * tol, 1e9 * tol, np.inf])
    np.testing.assert_array_equal(timing_collocation.inner_points(bounds), [0, 0, 1, 1, 3, 3, 3, 3])


@pytest.mark.parametrize("name, grid_points", [("isac_arm", 12), ("ur5", None), ("talos", 100)])
def test_toppra_passes_are_toppras_to_the_last_bit(name: str, grid_points: int | None) -> None:
    robot = ks.load_robot(name)
    problem, _ = timing_problem.build_problem(
        robot, random_waypoints(robot, 4), 1.0, 1.0, False, 1.0, RATE, "time_optimal"
    )
    grid = make_grid(problem.path, grid_points)
    constraints, _ = timing_constraints.toppra_constraints(problem, grid)

    def instance() -> toppra.algorithm.TOPPRA:
        return toppra.algorithm.TOPPRA(constraints, problem.path, gridpoints=grid, solver_wrapper="seidel")

    _, sd, _, sets = instance().compute_parameterization(0.0, 0.0, return_data=True)
    wrapper = instance().solver_wrapper
    ours = timing_passes.controllable_sets(wrapper, grid.size - 1)
    np.testing.assert_array_equal(ours, sets)
    np.testing.assert_array_equal(timing_passes.forward_pass(wrapper, ours), sd)
