"""The fast path of feasible-start edits (issue "Interactive speed"): start states cached per start,
fixed frames, margin and balance margin; requests that are feasible returned after one evaluation;
distances bounded from a reference (and reused where the bodies have not moved relative to each
other); the enclosing-box broad phase. Each is checked against the full computation."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.robots.collision import box_gap
from kinesynth.solvers.linearisation import clear_start_states, clear_workspaces
from kinesynth.solvers.posture import project_posture
from kinesynth.solvers.qp import Status

EDITS = 8
FEET = {"fixed_frames": "feet", "balance": True}


def near_edits(robot: ks.Robot, seed: int, count: int = EDITS, sigma: float = 0.15) -> list[np.ndarray]:
    """Standing with three random joints moved by N(0, sigma), clipped to the limits."""
    rng = np.random.default_rng(seed)
    standing, out = robot.posture("standing"), []
    for _ in range(count):
        q = standing.copy()
        joints = rng.choice(robot.nq, 3, replace=False)
        q[joints] += rng.normal(0.0, sigma, 3)
        out.append(np.clip(q, robot.lower, robot.upper))
    return out


def assert_same(fast: ks.PostureResult, full: ks.PostureResult, what: str) -> None:
    assert fast.status == full.status, what
    np.testing.assert_allclose(fast.q, full.q, rtol=0, atol=1e-9, err_msg=what)
    if full.base_pose is not None:
        np.testing.assert_allclose(fast.base_pose, full.base_pose, rtol=0, atol=1e-9, err_msg=what)
    assert fast.min_distance == pytest.approx(full.min_distance, abs=1e-9), what
    assert fast.closest_pair == full.closest_pair, what
    assert fast.iterations == full.iterations, what


@pytest.mark.parametrize("name", ["talos", "g1"])
@pytest.mark.parametrize("options", [{}, FEET], ids=["free", "feet"])
def test_fast_path_returns_what_the_full_path_returns(
    robots: dict[str, ks.Robot], name: str, options: dict
) -> None:
    """Seeded near edits from standing, the session cache warm (every edit after the first reuses the
    start's state), against ``reuse=False`` (no cache, no reference bounds): the same results."""
    robot = robots[name]
    standing = robot.posture("standing")
    clear_start_states(robot)
    iterated = 0
    edits = near_edits(robot, seed=19) + near_edits(robot, seed=20, count=4, sigma=0.6)  # some collide
    for k, q in enumerate(edits):
        clear_workspaces(robot)  # both from the same solver state (DAQP's warm start depends on history)
        fast = project_posture(robot, q, start=standing, **options)
        clear_workspaces(robot)
        full = project_posture(robot, q, start=standing, reuse=False, **options)
        assert_same(fast, full, f"{name} edit {k} {options}")
        iterated += fast.iterations > 0
    assert iterated, "no edit needed the SQP: the reference bounds of its iterates went untested"


def test_a_feasible_request_comes_back_as_asked_after_one_evaluation(
    robots: dict[str, ks.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A feasible edit returns the request itself (iteration 0), and with the start's state cached it
    costs one narrow phase, over fewer pairs than the bounding volumes alone leave."""
    robot = robots["talos"]
    standing = robot.posture("standing")
    q = standing.copy()
    q[robot.joint_index("arm_left_4_joint")] += 0.1  # the left elbow: the arm stays clear of the torso
    project_posture(robot, q, start=standing)  # fills the start cache
    calls: list[int] = []
    original = pin.computeDistances

    def counting(*args):
        calls.append(sum(args[-1].activeCollisionPairs))
        return original(*args)

    monkeypatch.setattr(pin, "computeDistances", counting)
    result = project_posture(robot, q, start=standing)
    assert result.status == Status.SOLVED and result.iterations == 0
    np.testing.assert_array_equal(result.q, q)
    assert len(calls) == 1, f"{len(calls)} narrow phases for a feasible edit"
    assert result.work["evaluations"] == 1 and result.work["qps"] == 0, result.work
    robot.collision_distances(q, 0.02)  # the bounding volumes alone
    assert len(calls) == 2 and 0 < calls[0] < calls[1], f"narrow-phase pairs, edit vs alone: {calls}"
    monkeypatch.undo()
    # What the edit's evaluation computes is what the bounding volumes alone give, where it computes.
    plain = robot.collision_distances(q, 0.02)
    bounded = robot.collision_distances(q, 0.02, reference=robot.collision_distances(standing, 0.02))
    assert set(np.flatnonzero(bounded.exact)) <= set(np.flatnonzero(plain.exact))
    np.testing.assert_allclose(bounded.distance[bounded.exact], plain.distance[bounded.exact], atol=1e-12)
    assert np.all(bounded.distance[~bounded.exact] >= 0.02)


def test_rigidly_moved_pairs_keep_the_reference_distance_and_witnesses(robots: dict[str, ks.Robot]) -> None:
    """Pairs whose bodies did not move relative to each other keep the reference's exact distance and
    its witness points carried with the bodies, equal to coal's at the new placements."""
    robot = robots["g1"]
    standing = robot.posture("standing")
    reference = robot.collision_distances(standing, 0.02)
    q = standing.copy()
    q[robot.joint_index("left_elbow_joint")] += 0.2
    base = robot.base_pose.copy()
    base[:3] += [0.2, -0.1, 0.05]
    bounded = robot.collision_distances(q, 0.02, base_pose=base, reference=reference)
    full = robot.collision_distances(q, base_pose=base)
    witnessed = bounded.witnessed
    assert witnessed.sum() >= 4
    assert set(np.flatnonzero(full.distance < 0.02)) <= set(np.flatnonzero(witnessed))
    np.testing.assert_allclose(bounded.distance[bounded.exact], full.distance[bounded.exact], atol=1e-12)
    for key in ("point1", "point2", "normal"):
        np.testing.assert_allclose(
            getattr(bounded, key)[witnessed], getattr(full, key)[witnessed], atol=1e-9, err_msg=key
        )
    skipped = ~bounded.exact
    assert np.all(bounded.distance[skipped] <= full.distance[skipped] + 1e-12)


def feet_placements(robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray | None) -> list[pin.SE3]:
    return [robot.frame_placement(q, foot, base_pose) for foot in robot.feet]


def test_start_cache_follows_a_change_of_start(robots: dict[str, ks.Robot]) -> None:
    """Two starts one after the other: the feet are held where the second start has them (a cache keyed
    on anything less than the start configuration would hold them at the first start's)."""
    robot = robots["talos"]
    first = robot.posture("standing")
    second = first.copy()
    for side in ("left", "right"):  # crouch: knees bent further, hips and ankles compensating
        second[robot.joint_index(f"leg_{side}_4_joint")] += 0.2
        second[robot.joint_index(f"leg_{side}_3_joint")] -= 0.1
        second[robot.joint_index(f"leg_{side}_5_joint")] -= 0.1
    q = second.copy()
    q[robot.joint_index("arm_left_4_joint")] += 0.1
    project_posture(robot, q, start=first, **FEET)
    clear_workspaces(robot)
    result = project_posture(robot, q, start=second, **FEET)
    clear_workspaces(robot)
    fresh = project_posture(robot, q, start=second, reuse=False, **FEET)
    assert_same(result, fresh, "second start")
    held = feet_placements(robot, second, None)
    for reached, target in zip(feet_placements(robot, result.q, result.base_pose), held, strict=True):
        assert np.linalg.norm(reached.translation - target.translation) < 1e-4
    first_feet = feet_placements(robot, first, None)
    assert (
        max(np.linalg.norm(a.translation - b.translation) for a, b in zip(held, first_feet, strict=True))
        > 1e-2
    )
    # A start array changed in place between calls is a new start too.
    start = first.copy()
    project_posture(robot, q, start=start, **FEET)
    start[:] = second
    clear_workspaces(robot)
    assert_same(project_posture(robot, q, start=start, **FEET), fresh, "start changed in place")


def test_start_cache_follows_a_change_of_fixed_frames_margin_and_balance(robots: dict[str, ks.Robot]) -> None:
    """The same start with other fixed frames, another margin or balance switched: each as computed afresh."""
    robot = robots["talos"]
    standing = robot.posture("standing")
    q = standing.copy()
    q[robot.joint_index("leg_left_4_joint")] += 0.15  # moves the left foot: the projection must hold it
    q[robot.joint_index("arm_right_2_joint")] -= 0.2
    variants = [
        {"fixed_frames": "feet", "balance": True},
        {"fixed_frames": [robot.feet[0]]},
        {"fixed_frames": "feet"},
        {"fixed_frames": "feet", "balance": True, "balance_margin": 0.03},
        {"fixed_frames": "feet", "balance": True, "margin": 0.02},
    ]
    results = []
    for options in variants:
        clear_workspaces(robot)
        fast = project_posture(robot, q, start=standing, **options)
        clear_workspaces(robot)
        full = project_posture(robot, q, start=standing, reuse=False, **options)
        assert_same(fast, full, str(options))
        results.append(fast.q)
    # The variants ask different things: a cache that ignored them would have returned one answer.
    assert max(np.abs(results[0] - other).max() for other in results[1:]) > 1e-6


def test_box_gap_is_a_lower_bound_and_exact_for_facing_boxes() -> None:
    """Two boxes side by side: the bound is their distance; turned boxes: below coal's distance."""
    extents = np.array([[0.1, 0.2, 0.3], [0.05, 0.05, 0.4]])
    placements = np.stack([np.eye(4), np.eye(4)])
    placements[1, :3, 3] = [0.5, 0.0, 0.0]
    pairs = np.array([[0, 1]])
    assert box_gap(placements, pairs, extents)[0] == pytest.approx(0.5 - 0.1 - 0.05)
    rng = np.random.default_rng(3)
    boxes = [coal.Box(*(2 * e)) for e in extents]
    for _ in range(50):
        for k in range(2):
            placements[k, :3, :3] = pin.exp3(rng.normal(0.0, 2.0, 3))
            placements[k, :3, 3] = rng.uniform(-0.6, 0.6, 3)
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        transforms = [coal.Transform3s(p[:3, :3], p[:3, 3]) for p in placements]
        coal.distance(boxes[0], transforms[0], boxes[1], transforms[1], request, result)
        assert box_gap(placements, pairs, extents)[0] <= result.min_distance + 1e-9  # GJK tolerance


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
def test_a_request_gives_the_same_posture_whatever_was_solved_before(backend: str) -> None:
    """Warm starts do not leak between requests: each result equals the one from fresh workspaces.
    (Before each request's first QP started cold, one of these g1 edits ended 0.3 rad away.)"""
    robot = ks.load_robot("g1")
    standing = robot.posture("standing")
    edits = near_edits(robot, seed=3, count=12)
    options = {**FEET, "start": standing, "backend": backend}
    in_sequence = [project_posture(robot, q, **options).q for q in edits]
    for index, (q, expected) in enumerate(zip(edits, in_sequence, strict=True)):
        clear_workspaces(robot)
        alone = project_posture(robot, q, **options).q
        assert np.max(np.abs(alone - expected)) <= 1e-9, f"edit {index} depends on the requests before it"
