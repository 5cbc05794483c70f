"""The QP layer and its row families: each family against finite differences of the true quantity
(distance, frame placement, centre of mass, sample steps, smoothness) and every backend against the
cvxpy reference on the same QP."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp

import kinesynth as ks
from kinesynth.robots.support import support_polygon
from kinesynth.solvers import linearisation as L
from kinesynth.solvers import rows
from kinesynth.solvers.qp import BACKENDS, QPProblem, RowBlock, Status, WorkspaceCache, solve

FAST_BACKENDS = ("daqp", "osqp")


def integrate(robot: ks.Robot, configuration: np.ndarray, columns: np.ndarray, dq: np.ndarray) -> np.ndarray:
    velocity = np.zeros(robot.model.nv)
    velocity[columns] = dq
    return pin.integrate(robot.model, configuration, velocity)


def assert_backends_agree(problem: QPProblem, atol: float = 1e-5) -> np.ndarray:
    """Every backend solves ``problem`` to the cvxpy reference's solution; returns that solution."""
    reference = solve(problem, "cvxpy")
    assert reference.status == Status.SOLVED
    for backend in FAST_BACKENDS:
        ours = solve(problem, backend)
        assert ours.status == Status.SOLVED, backend
        np.testing.assert_allclose(ours.x, reference.x, atol=atol, err_msg=backend)
        assert abs(ours.objective - reference.objective) < 1e-6 * max(1.0, abs(reference.objective))
    return reference.x


def closest_point_problem(block: RowBlock, target: np.ndarray) -> QPProblem:
    """min ½‖x − target‖² subject to ``block``."""
    return QPProblem(np.eye(len(target)), -target, [block])


# ----------------------------------------------------------------------------------------- layer
def test_status_members_equal_their_strings() -> None:
    assert Status.SOLVED == "solved" and Status.INFEASIBLE == "infeasible" and Status.FAILED == "failed"
    assert set(BACKENDS) == {"daqp", "osqp", "cvxpy"}


def test_a_family_name_is_expanded_per_row_and_names_must_match_rows() -> None:
    block = RowBlock(np.eye(3), 0.0, 1.0, "box")
    assert block.names == ("box[0]", "box[1]", "box[2]")
    with pytest.raises(ks.InvalidInputError, match="3 names"):
        RowBlock(np.eye(3), 0.0, 1.0, ["a", "b"])


def test_workspace_key_comes_from_block_shapes_and_patterns() -> None:
    rng = np.random.default_rng(0)
    dense = RowBlock(rng.normal(size=(4, 3)), -1.0, 1.0, "a")
    other_values = RowBlock(rng.normal(size=(4, 3)), -2.0, 2.0, "b")
    assert (
        QPProblem(np.eye(3), np.zeros(3), [dense]).key()
        == QPProblem(np.eye(3), np.ones(3), [other_values]).key()
    )
    masked = RowBlock(dense.A * [1, 0, 1], -1.0, 1.0, "a", pattern=np.tile([True, False, True], (4, 1)))
    assert (
        QPProblem(np.eye(3), np.zeros(3), [masked]).key() != QPProblem(np.eye(3), np.zeros(3), [dense]).key()
    )
    one = RowBlock(sp.csr_matrix(np.eye(3)), 0.0, 1.0, "s")
    two = RowBlock(sp.csr_matrix(np.diag([1.0, 1.0, 0.0]) + np.eye(3, k=1)), 0.0, 1.0, "s")
    assert QPProblem(np.eye(3), np.zeros(3), [one]).key() != QPProblem(np.eye(3), np.zeros(3), [two]).key()
    soft = RowBlock(dense.A, -np.inf, 1.0, "a", soft=True)
    assert QPProblem(np.eye(3), np.zeros(3), [soft]).key() != QPProblem(np.eye(3), np.zeros(3), [dense]).key()
    cache = WorkspaceCache()
    for block in (dense, other_values, masked):
        solve(QPProblem(np.eye(3), np.zeros(3), [block]), "osqp", cache)
    assert len(cache) == 2  # dense and other_values share a pattern, so a workspace


@pytest.mark.parametrize("sparse", [False, True])
@pytest.mark.parametrize("backend", list(BACKENDS))
def test_an_infeasible_problem_names_its_conflicting_rows(backend: str, sparse: bool) -> None:
    """x0 ≥ 1 and x0 + x1 ≤ 0 with x1 ≥ 0 conflict; the box on x2 does not."""
    A = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    matrix = sp.csr_matrix(A) if sparse else A
    block = RowBlock(
        matrix, [1.0, -np.inf, 0.0, -1.0], [np.inf, 0.0, np.inf, 1.0], ["low", "sum", "x1", "box"]
    )
    result = solve(QPProblem(np.eye(3), np.zeros(3), [block]), backend)
    assert result.status == Status.INFEASIBLE and np.all(np.isnan(result.x))
    assert set(result.conflicts) == {"low", "sum", "x1"}, result.conflicts


@pytest.mark.parametrize("sparse", [False, True])
def test_elastic_relaxation_stretches_only_the_soft_rows_that_must_give(sparse: bool) -> None:
    """Hard x ≤ 0 against soft x ≥ 0.5 and soft y ≥ −1: the relaxation pays for 0.5 m on the first."""
    A = np.array([[1.0, 0.0], [0.0, 1.0]])
    hard = RowBlock(sp.csr_matrix(A[:1]) if sparse else A[:1], -np.inf, 0.0, ["hard"])
    soft = RowBlock(sp.csr_matrix(A) if sparse else A, [0.5, -1.0], np.inf, ["push", "free"], soft=True)
    problem = QPProblem(np.eye(2), np.zeros(2), [hard, soft])
    assert solve(problem, "daqp").status == Status.INFEASIBLE
    relaxed = problem.elastic(10.0, 1.0)
    assert relaxed.n == 4 and relaxed.relaxed == ("push", "free")
    x = assert_backends_agree(relaxed)
    assert abs(x[0]) < 1e-6 and abs(x[2] - 0.5) < 1e-4 and abs(x[3]) < 1e-6
    assert relaxed.stretched(x) == ("push",)
    with pytest.raises(ks.InvalidInputError, match="one-sided"):
        QPProblem(np.eye(2), np.zeros(2), [RowBlock(A, 0.0, 1.0, "two", soft=True)]).elastic(1.0, 1.0)


def test_active_rows_are_named() -> None:
    block = RowBlock(np.eye(2), [-1.0, -1.0], [0.5, 0.5], ["x", "y"])
    result = solve(QPProblem(np.eye(2), -np.array([2.0, 0.0]), [block]), "daqp")
    assert result.active == ("x",)
    np.testing.assert_allclose(result.x, [0.5, 0.0], atol=1e-9)


# ---------------------------------------------------------------------------------- row families
def test_joint_limit_rows_keep_every_step_within_limits_and_trust_region() -> None:
    rng = np.random.default_rng(1)
    lower, upper = -np.ones(5), np.ones(5)
    q = rng.uniform(lower, upper)
    q[0] = upper[0]  # at a limit: it may stay there
    block = rows.joint_limits(q, lower, upper, "limit", radius=0.3, width=7, first_column=2, inset=1e-7)
    assert block.shape == (5, 7) and block.A[0, 2] == 1.0 and not block.A[:, :2].any()
    target = rng.normal(0.0, 2.0, 7)
    x = assert_backends_agree(closest_point_problem(block, target))
    moved = q + x[2:]
    assert np.all(moved >= lower - 1e-9) and np.all(moved <= upper + 1e-9)
    assert np.all(np.abs(x[2:]) <= 0.3 + 1e-9)
    np.testing.assert_allclose(x[:2], target[:2], atol=1e-6)  # columns outside the block are free
    held = rows.joint_limits(q, lower, upper, "limit", radius=0.3, width=5, held=np.arange(5) == 3)
    assert held.lower[3] == held.upper[3] == 0.0


def near_posture(robot: ks.Robot) -> tuple[L.Request, L.Evaluation]:
    """isac_arm with the forearm near the torso: several pairs within the activation distance."""
    q = robot.posture("rest")
    q[robot.joint_index("right_shoulder_roll")] = 0.2
    q[robot.joint_index("right_elbow")] = 1.9
    q[robot.joint_index("right_shoulder_yaw")] = 0.9
    request, start = L.make_request(robot, q, None, 0.05, (), False, None, None, "daqp", 50, 0.01)
    return request, L.evaluate(request, start)


def test_collision_rows_are_the_derivative_of_the_true_distance() -> None:
    robot = ks.load_robot("isac_arm")
    request, evaluation = near_posture(robot)
    columns = request.columns
    block = L.collision_rows(request, evaluation, columns, L.MAX_STEP)
    near = np.flatnonzero(evaluation.distances.distance < request.activation_distance)
    assert len(near) >= 2 and block.soft
    rng = np.random.default_rng(2)
    epsilon = 1e-6
    for _ in range(5):
        direction = rng.normal(size=len(columns))
        moved = integrate(robot, evaluation.configuration, columns, epsilon * direction)
        after = robot.collision_distances(moved[robot.q_index]).distance[near]
        before = evaluation.distances.distance[near]
        np.testing.assert_allclose((after - before) / epsilon, block.A[: len(near)] @ direction, atol=1e-3)
    # the bounds ask each pair for margin + buffer − d (capped by the push and the trust region)
    wanted = request.pair_margins[near] + L.LINEARISATION_BUFFER - evaluation.distances.distance[near]
    assert np.all(block.lower[: len(near)] <= wanted + 1e-12)
    padded = L.collision_rows(request, evaluation, columns, L.MAX_STEP, slots=16)
    assert padded.shape[0] == 16 and np.all(np.isinf(padded.lower[len(near) :]))
    target = np.zeros(len(columns))
    assert_backends_agree(closest_point_problem(block, target))


def test_fixed_frame_rows_are_the_derivative_of_the_frame_placement_error() -> None:
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    frames = [robot.frame_id(name) for name in robot.feet]
    targets = [robot.frame_placement(standing, name).copy() for name in robot.feet]
    rng = np.random.default_rng(3)
    q = standing + rng.normal(0.0, 0.05, robot.nq)
    configuration = robot.to_configuration(q)
    columns = np.arange(robot.model.nv)  # base and joints

    def errors(config: np.ndarray) -> np.ndarray:
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, config)
        return np.concatenate(
            [pin.log6(t.actInv(data.oMf[f])).vector for f, t in zip(frames, targets, strict=True)]
        )

    pin.framesForwardKinematics(robot.model, robot.data, configuration)
    robot.invalidate_kinematics()
    now = errors(configuration)
    block = rows.fixed_frames(robot, configuration, frames, targets, np.split(now, len(frames)), columns)
    assert block.shape == (12, robot.model.nv) and not block.soft
    np.testing.assert_allclose(block.lower, -now) and np.testing.assert_allclose(block.upper, -now)
    epsilon = 1e-6
    for _ in range(3):
        direction = rng.normal(size=len(columns))
        change = (errors(integrate(robot, configuration, columns, epsilon * direction)) - now) / epsilon
        np.testing.assert_allclose(change, block.A @ direction, atol=1e-4)
    x = assert_backends_agree(closest_point_problem(block, np.zeros(len(columns))), atol=1e-4)
    assert np.linalg.norm(errors(integrate(robot, configuration, columns, x))) < 0.1 * np.linalg.norm(now)


def test_balance_rows_are_the_derivative_of_the_centre_of_mass_against_the_polygon() -> None:
    robot = ks.load_robot("talos")
    standing = robot.posture("standing")
    data = robot.update_kinematics(standing)
    frames = [robot.frame_id(name) for name in robot.feet]
    polygon = support_polygon(robot.model, robot.collision_model, data, frames).shrunk(0.01)
    configuration = robot.to_configuration(standing)
    columns = np.arange(robot.model.nv)

    def com_xy(config: np.ndarray) -> np.ndarray:
        return pin.centerOfMass(robot.model, robot.model.createData(), config)[:2]

    block = rows.balance(robot, configuration, polygon, com_xy(configuration), columns)
    assert block.soft and block.shape == (len(polygon.offsets), robot.model.nv)
    np.testing.assert_allclose(block.upper, polygon.slack(com_xy(configuration)))
    rng = np.random.default_rng(4)
    epsilon = 1e-6
    for _ in range(3):
        direction = rng.normal(size=len(columns))
        moved = com_xy(integrate(robot, configuration, columns, epsilon * direction))
        change = polygon.normals @ (moved - com_xy(configuration)) / epsilon
        np.testing.assert_allclose(change, block.A @ direction, atol=1e-5)
    push = np.zeros(len(columns))
    push[0] = 1.0  # the base 1 m forwards: outside the polygon unless the QP holds it back
    x = assert_backends_agree(closest_point_problem(block, push))
    assert np.all(block.A @ x <= block.upper + 1e-6)


def test_step_bound_rows_are_the_steps_between_samples() -> None:
    rng = np.random.default_rng(5)
    E, F, n = 6, 4, 3  # samples 1..4 free, 0 and 5 fixed
    window = np.cumsum(rng.normal(0.0, 0.3, (E, n)), axis=0)  # steps of about 0.3: many over the bound
    bound = np.full((E - 1, n), 0.2)
    selection = rows.sample_selection(E, F, -1, n)
    block = rows.step_bounds(window, bound, selection, "step")
    delta = rng.normal(0.0, 0.1, F * n)
    moved = window.copy()
    moved[1:5] += delta.reshape(F, n)
    steps = np.abs(np.diff(moved, axis=0)).ravel()
    # lower = −b − v and upper = b − v with v the window's own differences: |A δ + v| ≤ b is |Δ| ≤ b
    centre = 0.5 * (block.lower + block.upper)
    np.testing.assert_allclose(np.abs(block.A @ delta - centre), steps, atol=1e-12)
    np.testing.assert_allclose(0.5 * (block.upper - block.lower), bound.ravel())
    problem = QPProblem(sp.identity(F * n, format="csc"), np.zeros(F * n), [block])
    x = assert_backends_agree(problem)
    result = window.copy()
    result[1:5] += x.reshape(F, n)
    assert np.all(np.abs(np.diff(result, axis=0)) <= 0.2 + 1e-5)
    assert np.any(np.abs(np.diff(window, axis=0)) > 0.2)  # the bound did bind


def test_smoothness_cost_is_half_the_weighted_squared_second_differences() -> None:
    rng = np.random.default_rng(6)
    E, F, n, weight = 7, 5, 2, 3.0
    offset = rng.normal(size=E * n)
    selection = rows.sample_selection(E, F, -1, n)
    P, q = rows.smoothness_cost(offset, selection, E, n, weight)

    def true_cost(delta: np.ndarray) -> float:
        correction = (offset + selection @ delta).reshape(E, n)
        return 0.5 * weight * float(np.sum(np.diff(correction, n=2, axis=0) ** 2))

    base = true_cost(np.zeros(F * n))
    for _ in range(3):
        delta = rng.normal(size=F * n)
        np.testing.assert_allclose(0.5 * delta @ (P @ delta) + q @ delta, true_cost(delta) - base, rtol=1e-10)
    limits = RowBlock(sp.identity(F * n, format="csr"), -0.5, 0.5, "box")
    problem = QPProblem(P + 1e-3 * sp.identity(F * n), q, [limits])
    assert_backends_agree(problem, atol=1e-4)
