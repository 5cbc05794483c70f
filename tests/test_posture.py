"""Posture projection: every returned posture verifies; fixed feet, balance, backends, conflicts."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.robots.support import support_polygon
from kinesynth.solvers import linearisation as L
from kinesynth.solvers import posture as P
from kinesynth.solvers.qp import osqp_backend, solve

MARGIN = 0.01


def random_requests(robot: ks.Robot, count: int, seed: int) -> list[np.ndarray]:
    """A third near the neutral posture, a third anywhere in the limits (deep self-collision), a third
    far outside the limits."""
    rng = np.random.default_rng(seed)
    span = robot.upper - robot.lower
    requests = []
    for i in range(count):
        kind = i % 3
        if kind == 0:
            q = robot.posture("neutral") + rng.normal(0.0, 0.3, robot.nq)
        elif kind == 1:
            q = rng.uniform(robot.lower, robot.upper)
        else:
            q = rng.uniform(robot.lower - 0.5 * span, robot.upper + 0.5 * span)
        requests.append(q)
    return requests


def assert_feasible(robot: ks.Robot, result: P.PostureResult, margin: float = MARGIN) -> None:
    q = result.q
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper), "joint limits violated"
    distances = robot.collision_distances(q, base_pose=result.base_pose)  # every pair, narrow phase
    required = robot.pair_margins(margin) - L.DISTANCE_TOLERANCE
    short = np.flatnonzero(distances.distance < required)
    assert not len(short), [(distances.pair_names[k], distances.distance[k]) for k in short]


@pytest.mark.parametrize(("name", "count"), [("isac_arm", 200), ("talos", 200), ("g1", 200)])
def test_random_requests_come_back_feasible(name: str, count: int) -> None:
    robot = ks.load_robot(name)
    statuses: dict[str, int] = {}
    moved = 0
    for q in random_requests(robot, count, seed=7):
        result = ks.project_posture(robot, q, margin=MARGIN)
        assert_feasible(robot, result)
        assert result.status in ("solved", "max_iterations")
        statuses[result.status] = statuses.get(result.status, 0) + 1
        moved += result.violations != ()
    print(f"{name}: {statuses}, {moved} requests were infeasible as asked")
    assert moved > count // 3  # the set does contain infeasible requests


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
@pytest.mark.parametrize("name", ["isac_arm", "talos"])
def test_each_backend_returns_feasible_postures(name: str, backend: str) -> None:
    robot = ks.load_robot(name)
    for q in random_requests(robot, 30, seed=13):
        result = ks.project_posture(robot, q, margin=MARGIN, backend=backend)
        assert_feasible(robot, result)


def test_pair_margins_are_capped_by_reference_clearance() -> None:
    robot = ks.load_robot("g1")
    margins = robot.pair_margins(MARGIN)
    assert np.all(margins <= MARGIN)
    assert np.all(margins[robot.reference_clearance >= MARGIN] == MARGIN)
    capped = robot.reference_clearance < MARGIN
    assert capped.any() and np.allclose(margins[capped], robot.reference_clearance[capped])
    for name in robot.posture_names:  # the robot's own postures are feasible as they are
        result = ks.project_posture(robot, robot.posture(name), margin=MARGIN)
        assert result.iterations == 0 and np.array_equal(result.q, robot.posture(name))


@pytest.mark.parametrize(
    ("name", "posture"), [("isac_arm", "rest"), ("talos", "standing"), ("ur5", "neutral")]
)
def test_feasible_request_comes_back_unchanged(name: str, posture: str) -> None:
    robot = ks.load_robot(name)
    q = robot.posture(posture) + 1e-3 * np.sin(np.arange(robot.nq))
    q = np.clip(q, robot.lower, robot.upper)
    result = ks.project_posture(robot, q, margin=0.0)
    assert result.status == "solved"
    np.testing.assert_allclose(result.q, q, atol=1e-6)
    assert result.violations == ()


def foot_errors(robot: ks.Robot, start: np.ndarray, result: P.PostureResult) -> list[tuple[float, float]]:
    errors = []
    for frame in robot.feet:
        before = robot.frame_placement(start, frame)
        after = robot.frame_placement(result.q, frame, result.base_pose)
        error = pin.log6(before.actInv(after)).vector
        errors.append((float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))))
    return errors


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_fixed_feet_and_balance(name: str) -> None:
    robot = ks.load_robot(name)
    standing = robot.posture("standing")
    data = robot.update_kinematics(standing)
    polygon = support_polygon(
        robot.model, robot.collision_model, data, [robot.frame_id(f) for f in robot.feet]
    )
    rng = np.random.default_rng(3)
    for _ in range(8):
        target = np.clip(standing + rng.normal(0.0, 0.25, robot.nq), robot.lower, robot.upper)
        result = ks.project_posture(robot, target, fixed_frames="feet", balance=True, start=standing)
        assert_feasible(robot, result)
        for position, rotation in foot_errors(robot, standing, result):
            assert position <= 1e-4 and rotation <= 1e-3
        configuration = robot.to_configuration(result.q, result.base_pose)
        com = pin.centerOfMass(robot.model, robot.model.createData(), configuration)
        assert polygon.shrunk(0.01).contains(com[:2], 1e-6), com
        assert result.base_pose is not None and result.base_pose.shape == (7,)


def test_balance_moves_the_centre_of_mass_over_one_foot() -> None:
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    result = ks.project_posture(
        robot, standing, fixed_frames=["left_sole_link"], balance=True, start=standing
    )
    configuration = robot.to_configuration(result.q, result.base_pose)
    com = pin.centerOfMass(robot.model, robot.model.createData(), configuration)
    data = robot.update_kinematics(standing)
    left = support_polygon(robot.model, robot.collision_model, data, [robot.frame_id("left_sole_link")])
    assert not left.shrunk(0.01).contains(robot.center_of_mass(standing)[:2])  # it starts outside
    assert left.shrunk(0.01).contains(com[:2], 1e-6)
    assert (
        "balance:support_polygon"
        in L.evaluate(
            *L.make_request(
                robot, standing, standing, MARGIN, ["left_sole_link"], True, None, None, "osqp", 50, 0.01
            )
        ).violations
    )


def linearised_problems(robot: ks.Robot, count: int) -> list:
    problems = []
    for q in random_requests(robot, count, seed=11):
        request, start = L.make_request(robot, q, None, MARGIN, (), False, None, None, "osqp", 50, 0.01)
        problems.append(L.build_qp(request, L.evaluate(request, start)))
    return problems


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
@pytest.mark.parametrize("name", ["isac_arm", "talos"])
def test_backends_agree_with_cvxpy_on_the_linearised_qp(name: str, backend: str) -> None:
    robot = ks.load_robot(name)
    compared = 0
    for qp in linearised_problems(robot, 9):
        ours = solve(qp, backend)
        reference = solve(qp, "cvxpy")
        assert ours.status == reference.status
        if ours.status == "solved":
            np.testing.assert_allclose(ours.x, reference.x, atol=1e-5)
            compared += 1
    assert compared >= 5


def test_osqp_resumes_to_the_tight_tolerance_when_polishing_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """ADMM stops at a loose tolerance and relies on polishing; without it the solve is resumed."""
    monkeypatch.setitem(osqp_backend.OSQP_SETTINGS, "polishing", False)  # every polish "fails"
    robot = ks.load_robot("talos")
    for qp in linearised_problems(robot, 4):
        ours = solve(qp, "osqp")
        reference = solve(qp, "cvxpy")
        if ours.status == "solved":
            np.testing.assert_allclose(ours.x, reference.x, atol=1e-5)


def test_cvxpy_backend_gives_a_verified_posture() -> None:
    robot = ks.load_robot("isac_arm")
    for q in random_requests(robot, 6, seed=5):
        ours = ks.project_posture(robot, q)
        reference = ks.project_posture(robot, q, backend="cvxpy")
        assert_feasible(robot, reference)
        if ours.status == reference.status == "solved" and ours.iterations == reference.iterations == 1:
            np.testing.assert_allclose(ours.q, reference.q, atol=1e-5)


def test_workspace_is_reused_across_a_batch() -> None:
    robot = ks.load_robot("isac_arm")
    requests = np.array(random_requests(robot, 12, seed=2))
    before = {key: ws.solves for key, ws in L.workspace_cache(robot).items()}
    results = ks.project_postures(robot, requests)
    assert len(results) == 12
    workspaces = L.workspace_cache(robot).items()
    grown = sum(ws.solves - before.get(key, 0) for key, ws in workspaces)
    assert grown > len(workspaces)  # more solves than workspaces: they were reused


def test_apply_edit_starts_from_the_current_posture() -> None:
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    delta = np.zeros(robot.nq)
    delta[robot.joint_index("arm_left_4_joint")] = -0.6
    result = ks.apply_edit(robot, standing, delta, fixed_frames="feet", balance=True)
    assert_feasible(robot, result)
    assert (
        result.q[robot.joint_index("arm_left_4_joint")]
        < standing[robot.joint_index("arm_left_4_joint")] - 0.3
    )
    for position, rotation in foot_errors(robot, standing, result):
        assert position <= 1e-4 and rotation <= 1e-3


def test_fixed_hand_in_collision_reports_the_conflict() -> None:
    robot = ks.load_robot("isac_arm")
    q = robot.posture("rest")
    q[robot.joint_index("right_shoulder_roll")] = robot.upper[robot.joint_index("right_shoulder_roll")]
    q[robot.joint_index("right_elbow")] = 1.6
    q[robot.joint_index("right_shoulder_yaw")] = 1.2
    assert robot.collision_distances(q).min_distance < 0  # hand inside the torso
    with pytest.raises(ks.InfeasibleError) as raised:
        ks.project_posture(robot, q, fixed_frames=["right_hand"], start=q)
    conflicts = raised.value.conflicts
    assert "fixed_frame:right_hand" in conflicts or any(c.startswith("collision:torso|") for c in conflicts)
    assert any(c.startswith("collision:") for c in conflicts), conflicts
    assert "right_hand" in str(raised.value)


def test_unbalanceable_request_names_the_support_polygon() -> None:
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    with pytest.raises(ks.InfeasibleError) as raised:
        ks.project_posture(
            robot, standing, fixed_frames="feet", balance=True, start=standing, balance_margin=0.4
        )
    assert any(c.startswith("balance") for c in raised.value.conflicts), raised.value.conflicts


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"q_desired": np.zeros(3)}, "shape"),
        ({"q_desired": np.full(6, np.nan)}, "right_shoulder_pitch"),
        ({"margin": -0.1}, "margin"),
        ({"fixed_frames": ["no_such_frame"]}, "no_such_frame"),
        ({"balance": True}, "balance=True needs fixed_frames"),
        ({"weights": np.zeros(6)}, "weights"),
        ({"backend": "gurobi"}, "backend"),
        ({"fixed_frames": "feet"}, "no feet"),
    ],
)
def test_bad_input_is_named(kwargs: dict, match: str) -> None:
    robot = ks.load_robot("isac_arm")
    arguments = {"q_desired": robot.posture("rest"), **kwargs}
    with pytest.raises(ks.InvalidInputError, match=match):
        ks.project_posture(robot, **arguments)


def elastic_solves(robot: ks.Robot) -> int:
    return sum(ws.solves for key, ws in L.workspace_cache(robot).items() if "elastic" in key[1])


def test_restoration_steps_use_the_linearised_qp_until_it_is_infeasible() -> None:
    """From an infeasible iterate the step is the exact linearised QP's solution while that QP is
    feasible; once it is not (a balance margin no posture meets), the elastic QP takes over for the
    rest of the request and names the conflict."""
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    exact_steps, elastic_before = 0, elastic_solves(robot)
    for q in random_requests(robot, 12, seed=3)[::3]:  # near the neutral posture, mostly colliding
        request, start = L.make_request(robot, q, None, MARGIN, (), False, None, None, "daqp", 50, 0.01)
        evaluation = L.evaluate(request, start)
        step, qp = L.solve_step(request, evaluation)
        exact = solve(qp, "daqp")
        if evaluation.violations and exact.status == "solved":
            assert request.restore_exactly and elastic_solves(robot) == elastic_before
            np.testing.assert_allclose(step.x, exact.x, atol=1e-9)
            exact_steps += 1
    assert exact_steps >= 2

    request, start = L.make_request(
        robot, standing, standing, MARGIN, "feet", True, None, None, "daqp", 50, 0.4
    )
    evaluation = L.evaluate(request, start)
    assert "balance:support_polygon" in evaluation.violations
    step, qp = L.solve_step(request, evaluation)
    assert solve(qp, "daqp").status == "infeasible"
    assert not request.restore_exactly and elastic_solves(robot) > elastic_before
    assert step.status == "solved" and any(c.startswith("balance") for c in step.conflicts), step.conflicts


def test_a_qp_infeasible_only_for_the_buffer_is_solved_without_it() -> None:
    """At g1's standing posture neighbouring arm links sit at their (capped) margins, and the rows that
    ask each of them for the linearisation buffer conflict: the buffered QP is infeasible from that
    feasible posture. The QP without the buffer of the pairs that meet their margin is feasible (dq = 0
    meets every collision row), and the step is its solution, not the elastic relaxation's."""
    robot = ks.load_robot("g1")
    standing = robot.posture("standing")
    q = standing.copy()
    q[robot.joint_index("left_elbow_joint")] += 0.2
    request, start = L.make_request(robot, q, standing, MARGIN, (), False, None, None, "daqp", 50, 0.01)
    evaluation = L.evaluate(request, start)
    assert not evaluation.violations
    buffered = L.build_qp(request, evaluation)
    assert solve(buffered, "daqp").status == "infeasible"
    consistent = L.consistent_buffer(request, evaluation, buffered)
    assert consistent is not None
    collision = consistent.blocks[L.COLLISION_BLOCK]
    assert np.all(collision.lower <= 0.0)  # dq = 0 meets every row: no pair is violated here
    near = np.flatnonzero(evaluation.distances.distance < request.activation_distance)
    targets = evaluation.distances.distance[near] + collision.lower[: len(near)]
    assert np.all(targets <= request.pair_margins[near] + 1e-12)  # margin, not margin + buffer
    elastic_before = elastic_solves(robot)
    step, qp = L.solve_step(request, evaluation)
    assert qp is not buffered and elastic_solves(robot) == elastic_before
    np.testing.assert_allclose(step.x, solve(consistent, "daqp").x, atol=1e-9)
    # Seeded near edits from standing that need the SQP: none takes an elastic step, some an unbuffered one.
    rng, unbuffered, iterated = np.random.default_rng(5), 0, 0
    for _ in range(12):
        q = standing.copy()
        joints = rng.choice(robot.nq, 3, replace=False)
        q[joints] += rng.normal(0.0, 0.15, 3)
        result = P.project_posture(robot, np.clip(q, robot.lower, robot.upper), MARGIN, start=standing)
        assert_feasible(robot, result)
        assert result.work["elastic_qps"] == 0, result.work
        unbuffered += result.work["unbuffered_qps"]
        iterated += result.iterations > 0
    assert elastic_solves(robot) == elastic_before
    assert iterated and unbuffered, (iterated, unbuffered)


def test_the_work_counts_follow_what_the_sqp_did(monkeypatch: pytest.MonkeyPatch) -> None:
    """``PostureResult.work`` counts the evaluations, QPs, corrections and rejected steps: checked
    against counting wrappers around the functions that do them."""
    robot = ks.load_robot("talos")
    seen = {"evaluations": 0, "qps": 0}
    evaluate, solve_step = P.evaluate, P.solve_step

    def counting_evaluate(*args, **kwargs):
        seen["evaluations"] += 1
        return evaluate(*args, **kwargs)

    def counting_solve_step(*args, **kwargs):
        seen["qps"] += 1
        return solve_step(*args, **kwargs)

    monkeypatch.setattr(P, "evaluate", counting_evaluate)
    monkeypatch.setattr(P, "solve_step", counting_solve_step)
    totals = {kind: 0 for kind in L.WORK_KINDS}
    for q in random_requests(robot, 6, seed=11):
        result = P.project_posture(robot, q, MARGIN)
        for kind in L.WORK_KINDS:
            totals[kind] += result.work[kind]
    # evaluate() in posture.py, plus each SQP's start evaluation (made in linearisation.py)
    assert totals["evaluations"] >= seen["evaluations"] > 0
    # every solve_step solves the buffered QP once, unless it goes straight to the elastic one
    assert totals["qps"] + totals["elastic_qps"] >= seen["qps"] >= totals["qps"] > 0
    assert totals["correction_evaluations"] <= seen["evaluations"]
    assert totals["rejected_steps"] > 0  # colliding requests reject some steps


def test_the_buffer_is_kept_for_violated_pairs() -> None:
    """``consistent_buffer`` only drops the buffer of the pairs that meet their margin: a pair in
    collision is still pushed out (its row unchanged)."""
    robot = ks.load_robot("talos")
    for q in random_requests(robot, 12, seed=3)[::3]:
        request, start = L.make_request(robot, q, None, MARGIN, (), False, None, None, "daqp", 50, 0.01)
        evaluation = L.evaluate(request, start)
        if not evaluation.violations:
            continue
        problem = L.build_qp(request, evaluation)
        consistent = L.consistent_buffer(request, evaluation, problem)
        if consistent is None:
            continue
        distances = evaluation.distances
        near = np.flatnonzero(distances.distance < request.activation_distance)
        violated = distances.distance[near] < request.pair_margins[near] - L.DISTANCE_TOLERANCE
        before = problem.blocks[L.COLLISION_BLOCK].lower[: len(near)]
        after = consistent.blocks[L.COLLISION_BLOCK].lower[: len(near)]
        assert np.any(violated)
        np.testing.assert_array_equal(after[violated], before[violated])
        assert np.all(after[violated] > 0.0) and np.all(after[~violated] <= 0.0)
        return
    pytest.fail("no colliding request had a pair inside its buffer")


def test_a_stalled_restoration_restarts_early(monkeypatch: pytest.MonkeyPatch) -> None:
    """A request with no start whose restoration stalls (each accepted step keeps more than
    ``STALLED`` of the violation, ``STALL_STEPS`` times in a row) restarts from the reference posture
    then: the same posture comes back as when the restoration halves its trust region down to
    ``MIN_RESTORATION_STEP`` first, after fewer evaluations."""
    robot = ks.load_robot("g1")
    rng = np.random.default_rng(19)
    spread = 0.35 * (robot.upper - robot.lower)
    saved = 0
    for _ in range(20):
        q = robot.posture("neutral") + rng.normal(0.0, 1.0, robot.nq) * spread
        early = P.project_posture(robot, q, MARGIN)
        monkeypatch.setattr(P, "STALLED", 1.0)  # never stalled: an accepted step lowers the violation
        late = P.project_posture(robot, q, MARGIN)
        monkeypatch.undo()
        assert_feasible(robot, early)
        if early.work["evaluations"] < late.work["evaluations"] and np.array_equal(early.q, late.q):
            saved += 1
            break
    assert saved, "no stalled restoration was cut short"
