"""Trajectory projection: a path through self-collision comes out collision-free, the rest unchanged."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import kinesynth as ks
from kinesynth.solvers import trajectory_projection as trajectory
from kinesynth.solvers.linearisation import DISTANCE_TOLERANCE

MARGIN = 0.01


def sweep(robot: ks.Robot, start: str, changes: dict[str, float], samples: int = 150) -> ks.Trajectory:
    """Rest at the start, a swing through the body and back in the middle second, rest again (3 s)."""
    a = robot.posture(start)
    middle = a.copy()
    for joint, value in changes.items():
        middle[robot.joint_index(joint)] = value
    keyframes = [a, a, middle, a, a]
    motion = ks.KeyframeMotion([0.0, 1.0, 1.5, 2.0, 3.0], keyframes, robot.joint_names, "minimum_jerk")
    return motion.sample((samples - 1) / 3.0)


def exact_distances(robot: ks.Robot, traj: ks.Trajectory) -> np.ndarray:
    return np.array([robot.collision_distances(q).distance for q in traj.positions])


CASES = [
    ("isac_arm", "rest", {"right_shoulder_roll": 0.35, "right_elbow": 2.0, "right_shoulder_yaw": 1.0}),
    (
        "talos",
        "standing",
        {
            "arm_left_1_joint": -0.06,
            "arm_left_2_joint": 0.13,
            "arm_left_3_joint": -1.6,
            "arm_left_4_joint": -1.6,
        },
    ),
]


@pytest.mark.parametrize(("name", "start", "changes"), CASES)
def test_path_through_self_collision_comes_out_collision_free(name: str, start: str, changes: dict) -> None:
    robot = ks.load_robot(name)
    traj = sweep(robot, start, changes)
    before = exact_distances(robot, traj)
    required = robot.pair_margins(MARGIN) - DISTANCE_TOLERANCE
    colliding = np.flatnonzero((before < required).any(axis=1))
    assert len(colliding) > 10, "the test path must go through the body"
    result = ks.project_trajectory(robot, traj, margin=MARGIN)
    out = result.trajectory
    after = exact_distances(robot, out)
    assert np.all(after >= required), after.min()
    assert np.all(out.positions >= robot.lower) and np.all(out.positions <= robot.upper)
    steps = np.abs(np.diff(out.positions, axis=0))
    allowed = np.maximum(
        robot.velocity_limit * np.diff(out.times)[:, None], np.abs(np.diff(traj.positions, axis=0))
    )
    assert np.all(steps <= allowed * (1 + 1e-6) + 1e-12)
    # Close to the input elsewhere: samples well away from the collisions barely move.
    far = np.array([np.abs(colliding - t).min() > 25 for t in range(traj.n_samples)])
    deviation = np.abs(out.positions - traj.positions).max(axis=1)
    assert far.any() and deviation[far].max() < 1e-3, deviation[far].max()
    assert deviation[colliding].max() > 1e-2  # and it did move where it had to
    assert result.changed_samples >= len(colliding)
    assert result.min_distance.shape == (traj.n_samples,)


def test_joints_no_collision_row_involves_keep_their_input_exactly() -> None:
    """Only collision rows couple joints; a joint outside all of them (talos's head, which the left
    arm's sweep never nears) has the optimal correction zero: corrections land on the right joints."""
    name, start, changes = CASES[1]
    robot = ks.load_robot(name)
    traj = sweep(robot, start, changes)
    out = ks.project_trajectory(robot, traj, margin=MARGIN).trajectory
    head = [robot.joint_index(j) for j in ("head_1_joint", "head_2_joint")]
    np.testing.assert_array_equal(out.positions[:, head], traj.positions[:, head])
    assert np.abs(out.positions - traj.positions).max() > 1e-2  # the arm did move


def test_segment_joints_are_the_coupled_or_corrected_ones() -> None:
    robot = ks.load_robot("isac_arm")
    traj = sweep(robot, "rest", {"right_elbow": 0.5}, samples=12)
    problem = trajectory.make_problem(robot, traj, MARGIN, 10.0, None, None)
    positions = problem.reference.copy()
    n = robot.nq
    C = sp.csr_matrix(([1.0, -1.0], ([0, 0], [1 * n + 2, 3 * n + 2])), shape=(1, 12 * n))
    assert trajectory.segment_joints(problem, positions, C, range(0, 12)).tolist() == [2]
    positions[5, 4] += 1e-3  # already corrected
    assert trajectory.segment_joints(problem, positions, C, range(0, 12)).tolist() == [2, 4]
    assert trajectory.segment_joints(problem, positions, C, range(7, 12)).tolist() == [2]


def test_segment_qp_without_uncoupled_joints_gives_the_full_qps_correction() -> None:
    """Leaving out the joints no collision row involves does not change the step."""
    name, start, changes = CASES[1]
    robot = ks.load_robot(name)
    problem = trajectory.make_problem(robot, sweep(robot, start, changes), MARGIN, 10.0, None, None)
    positions = problem.reference.copy()
    evaluations = trajectory.evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    flags = trajectory.sample_flags(problem, positions, evaluations)
    reduced, _ = trajectory.solve_step(problem, positions, evaluations, 0.3, flags)
    every_joint = trajectory.segment_joints
    try:
        trajectory.segment_joints = lambda problem, *_: np.arange(problem.shape[1])
        full, _ = trajectory.solve_step(problem, positions, evaluations, 0.3, flags)
    finally:
        trajectory.segment_joints = every_joint
    qp = trajectory.build_qp(
        problem, positions, evaluations, 0.3, trajectory.segments(flags, trajectory.WINDOW)[0]
    )
    assert 0 < len(qp.joints) < robot.nq
    np.testing.assert_allclose(reduced, full, atol=1e-6)
    assert np.abs(full).max() > 1e-2


def test_feasible_trajectory_comes_back_unchanged() -> None:
    robot = ks.load_robot("isac_arm")
    traj = sweep(robot, "rest", {"right_shoulder_pitch": 1.0, "right_elbow": 0.8})
    result = ks.project_trajectory(robot, traj, margin=MARGIN)
    assert result.iterations == 0 and result.changed_samples == 0
    np.testing.assert_array_equal(result.trajectory.positions, traj.positions)


def test_limits_are_enforced_on_every_sample() -> None:
    robot = ks.load_robot("isac_arm")
    traj = sweep(robot, "rest", {"right_elbow": 3.0, "right_wrist_pitch": -2.0}, samples=60)
    assert np.any(traj.positions > robot.upper) or np.any(traj.positions < robot.lower)
    result = ks.project_trajectory(robot, traj, margin=MARGIN)
    positions = result.trajectory.positions
    assert np.all(positions <= robot.upper) and np.all(positions >= robot.lower)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda r: ks.Trajectory([0.0], [r.posture("rest")], r.joint_names), "at least 2 samples"),
        (
            lambda r: ks.Trajectory([0.0, 1.0], np.zeros((2, 2)), ["right_elbow", "right_wrist_yaw"]),
            "lacks joints",
        ),
    ],
)
def test_bad_trajectories_are_named(make, match: str) -> None:
    robot = ks.load_robot("isac_arm")
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_trajectory(robot, make(robot))


def test_negative_smoothness_is_rejected() -> None:
    robot = ks.load_robot("isac_arm")
    traj = sweep(robot, "rest", {"right_elbow": 1.0}, samples=10)
    with pytest.raises(ks.InvalidInputError, match="smoothness"):
        ks.project_trajectory(robot, traj, smoothness=-1.0)


def test_sweep_bound_screening_finds_exactly_the_violating_samples() -> None:
    from kinesynth.solvers import trajectory_projection as projection

    robot = ks.load_robot("talos")
    traj = sweep(robot, *CASES[1][1:], samples=120)
    problem = projection.make_problem(robot, traj, MARGIN, 10.0, None, None)
    positions = problem.reference
    screened = projection.evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    full = [projection.full_evaluation(problem, q) for q in positions]
    assert sum(isinstance(e, projection.Screened) for e in screened) > 20  # the bound does skip work
    assert [bool(e.violations) for e in screened] == [bool(e.violations) for e in full]
    for e, q in zip(screened[::7], positions[::7], strict=True):  # bounds never exceed the true distance
        assert np.all(projection.lower_bounds(e) <= robot.collision_distances(q).distance + 1e-9)


def test_pair_sweep_bounds_the_change_of_every_distance() -> None:
    robot = ks.load_robot("isac_arm")
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = rng.uniform(robot.lower, robot.upper)
        moved = np.clip(q + rng.normal(0.0, 0.05, robot.nq), robot.lower, robot.upper)
        change = np.abs(robot.collision_distances(moved).distance - robot.collision_distances(q).distance)
        assert np.all(change <= np.abs(moved - q) @ robot.pair_sweep + 1e-9)


def test_segments_cover_the_samples_near_violations() -> None:
    from kinesynth.solvers.trajectory_projection import segments

    flags = np.zeros(31, dtype=bool)
    flags[[3, 20]] = True
    assert segments(flags, 20) == [range(0, 31)]  # a window longer than the trajectory
    assert segments(flags, 2) == [range(1, 6), range(18, 23)]
    assert segments(np.zeros(5, dtype=bool), 3) == []


def test_short_trajectory_into_the_torso() -> None:
    robot = ks.load_robot("isac_arm")
    rest = robot.posture("rest")
    bent = rest.copy()
    bent[robot.joint_index("right_shoulder_roll")] = np.radians(20)
    bent[robot.joint_index("right_elbow")] = np.radians(100)
    traj = ks.KeyframeMotion([0.0, 1.5], [rest, bent], robot.joint_names, "minimum_jerk").sample(20.0)
    result = ks.project_trajectory(robot, traj, margin=0.02)
    required = robot.pair_margins(0.02) - DISTANCE_TOLERANCE
    assert np.all(exact_distances(robot, result.trajectory) >= required)


def test_project_motion_holds_the_joints_the_motion_does_not_name() -> None:
    """A motion of talos's left arm only: the torso (which project_trajectory would move) stays at the
    held posture exactly, and the arm alone clears the body at the held posture."""
    name, start, changes = CASES[1]
    robot = ks.load_robot(name)
    traj = sweep(robot, start, changes, samples=60)
    arm = [j for j in robot.joint_names if j.startswith("arm_left")]
    held = robot.posture(start)
    result = trajectory.project_motion(robot, traj.select(arm), hold=start, margin=MARGIN)
    assert isinstance(result, trajectory.TrajectoryResult) and result.success
    assert result.trajectory.joint_names == arm
    full = np.tile(held, (result.trajectory.n_samples, 1))
    full[:, [robot.joint_index(j) for j in arm]] = result.trajectory.positions
    after = np.array([robot.collision_distances(q).distance for q in full])
    assert np.all(after >= robot.pair_margins(MARGIN) - DISTANCE_TOLERANCE), after.min()
    assert np.abs(result.trajectory.positions - traj.select(arm).positions).max() > 1e-2
    free = ks.project_trajectory(robot, traj, margin=MARGIN).trajectory
    torso = [robot.joint_index(j) for j in ("torso_1_joint", "torso_2_joint")]
    assert np.abs(free.positions[:, torso] - held[torso]).max() > 1e-4  # unheld, the torso would move


def test_project_motion_checks_its_hold_posture() -> None:
    robot = ks.load_robot("isac_arm")
    motion = ks.Trajectory([0.0, 1.0], [robot.posture("rest")[:2]] * 2, robot.joint_names[:2])
    with pytest.raises(ks.InvalidInputError, match="hold"):
        trajectory.project_motion(robot, motion, hold=np.full(robot.nq, np.nan))
    outside = robot.upper + 1.0
    with pytest.raises(ks.InvalidInputError, match="outside its limits"):
        trajectory.project_motion(robot, motion, hold=outside)
    with pytest.raises(ks.InvalidInputError, match="no posture"):
        trajectory.project_motion(robot, motion, hold="no_such_posture")


def test_a_cut_is_the_trial_positions_row_shifted_to_the_current_positions() -> None:
    """A cut's row at δ = q_c − q (the step to the trial positions) is the trial's own row at δ = 0."""
    robot = ks.load_robot("talos")
    traj = sweep(robot, *CASES[1][1:], samples=30)
    problem = trajectory.make_problem(robot, traj, MARGIN, 10.0, None, None)
    positions = problem.reference.copy()
    evaluations = [trajectory.full_evaluation(problem, q) for q in positions]
    t = int(np.argmax([len(e.violations) for e in evaluations]))
    assert evaluations[t].violations
    trial = positions.copy()
    trial[t] += np.where(robot.pair_sweep.any(axis=1), 0.02, 0.0)  # a nearby trial point
    cut = trajectory.full_evaluation(problem, trial[t])
    samples = range(t, t + 1)
    plain = trajectory.collision_block(problem, positions, evaluations, samples)
    with_cut = trajectory.collision_block(problem, positions, evaluations, samples, {t: [cut]})
    own = trajectory.collision_block(problem, trial, [*evaluations[:t], cut, *evaluations[t + 1 :]], samples)
    k = plain.shape[0]
    assert with_cut.shape[0] == k + own.shape[0] > k
    np.testing.assert_allclose(with_cut.A[:k].toarray(), plain.A.toarray())
    np.testing.assert_allclose(with_cut.lower[:k], plain.lower)
    step = trial[t] - positions[t]
    np.testing.assert_allclose(
        with_cut.A[k:] @ step - with_cut.lower[k:], own.A @ np.zeros(robot.nq) - own.lower, atol=1e-12
    )


def test_the_sqp_stalls_when_four_iterations_do_not_halve_the_violation() -> None:
    assert trajectory.STALL_ITERATIONS == 4 and trajectory.STALL_FACTOR == 0.5
    assert not trajectory.stalled([1.0, 0.9, 0.8, 0.7])  # too few iterations to say
    assert trajectory.stalled([1.0, 0.9, 0.8, 0.7, 0.51])
    assert not trajectory.stalled([1.0, 0.9, 0.8, 0.7, 0.49])
    assert not trajectory.stalled([5.0, 1.0, 0.9, 0.8, 0.6, 0.4])  # halved over the last four


def test_repeated_samples_share_one_evaluation_equal_to_a_fresh_one() -> None:
    name, start, changes = CASES[1]
    robot = ks.load_robot(name)
    traj = sweep(robot, start, changes, samples=60)
    problem = trajectory.make_problem(robot, traj, MARGIN, 10.0, None, None)
    positions = problem.reference
    repeated = np.flatnonzero(np.all(positions[1:] == positions[:-1], axis=1)) + 1
    assert len(repeated) > 20  # the rests at both ends
    evaluations = trajectory.evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    assert all(evaluations[t] is evaluations[t - 1] for t in repeated)
    middle = len(positions) // 2
    held = np.repeat(positions[middle : middle + 1], 8, axis=0)  # in collision, held for 8 samples
    shared = trajectory.evaluate_samples(problem, held, None, np.ones(8, dtype=bool))
    fresh = trajectory.full_evaluation(problem, held[0])
    assert fresh.violations and all(e is shared[0] for e in shared)
    assert shared[0].violations == fresh.violations
    np.testing.assert_array_equal(shared[0].distances.distance, fresh.distances.distance)


def test_sweep_drift_of_samples_at_rest_is_zero_and_the_rest_unchanged() -> None:
    robot = ks.load_robot("isac_arm")
    rng = np.random.default_rng(7)
    positions = rng.uniform(robot.lower, robot.upper, size=(12, robot.nq))
    positions[4] = positions[3]
    rows = np.ones(12, dtype=bool)
    rows[8] = False
    drift = trajectory.sweep_drift(robot, positions, rows)
    steps = np.abs(np.diff(positions, axis=0, prepend=positions[:1]))[rows]
    np.testing.assert_allclose(drift, steps @ robot.pair_sweep)
    assert not drift[[0, 4]].any() and drift[1:4].all(axis=1).any()


def test_stalled_projection_raises_naming_the_violations() -> None:
    """A request that cannot be met (a posture in the body held for the whole motion, one joint free)
    stops its SQP on the stall, long before its iteration budget, and ends in InfeasibleError naming
    the pairs in collision."""
    robot = ks.load_robot("isac_arm")
    inside = robot.posture("rest")
    for joint, value in CASES[0][2].items():
        inside[robot.joint_index(joint)] = value
    held = np.ones(robot.nq, dtype=bool)
    held[robot.joint_index("right_shoulder_yaw")] = False  # not enough to leave the body
    motion = ks.Trajectory(np.linspace(0.0, 1.0, 10), np.tile(inside, (10, 1)), robot.joint_names)
    problem = trajectory.make_problem(robot, motion, MARGIN, 10.0, None, None, held)
    _, _, violations, _, iterations = trajectory.sqp(problem, 100)
    assert violations and iterations < 20
    with pytest.raises(ks.InfeasibleError, match="collision:torso") as raised:
        ks.project_motion(robot, motion.select(["right_shoulder_yaw"]), hold=inside, margin=MARGIN)
    assert any(name.startswith("collision:") for name in raised.value.conflicts)
