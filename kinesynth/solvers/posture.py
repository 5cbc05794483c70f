"""Posture projection: the closest feasible posture to a desired one (DESIGN.md, "Feasibility by QP").

    minimise   ½‖q − q_des‖²_W
    subject to lower ≤ q ≤ upper,
               d_k + n_kᵀ(J_p2 − J_p1)(q − q_k) ≥ margin   for each pair closer than the activation distance,
               log(M_f*⁻¹ M_f(q)) = 0                      for each fixed frame f (placement M_f* of the start),
               A_s c_xy(q) ≤ b_s − balance_margin           centre of mass over the support polygon,

linearised at q_k and iterated (SQP) until coal's true distances hold. With fixed frames on a floating
base robot the base is a variable; otherwise it stays at ``base_pose``. Every returned posture is
verified against the true limits, distances, frame placements and balance before it is returned.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot
from kinesynth.robots.support import SupportPolygon, support_polygon
from kinesynth.solvers.qp import (
    INFEASIBLE,
    QP,
    SOLVED,
    DAQPWorkspace,
    OSQPWorkspace,
    QPSolution,
    elastic,
    elastic_pattern,
    solve_cvxpy,
)

#: Pairs closer than ``margin + ACTIVATION`` get a linearised row (m).
ACTIVATION = 0.01
#: Linearised rows ask for this much more than the margin, room for the curvature of the distance (m).
LINEARISATION_BUFFER = 5e-4
#: Accepted shortfall of a true distance below the margin after the SQP (m).
DISTANCE_TOLERANCE = 1e-4
#: Fixed frames must stay within these (m, rad).
FRAME_POSITION_TOLERANCE = 1e-4
FRAME_ROTATION_TOLERANCE = 1e-3
#: Largest joint step of one SQP iteration (rad or m): the linearisation's trust region.
MAX_STEP = 0.3
#: Largest distance increase one SQP iteration asks of a pair (m), so that a deep penetration is
#: resolved over a few trust-region steps instead of making the linearised QP infeasible.
MAX_PUSH = 0.03
MIN_STEP = 1e-3
#: A feasible iterate whose next SQP step is smaller than this (max-norm, rad) ends the iteration:
#: it is within about this distance of the projection.
STEP_TOLERANCE = 1e-4
#: A feasible step must lower the objective by this much (½ rad²) to be accepted.
OBJECTIVE_TOLERANCE = 1e-10
#: A feasible iterate is final when its step would gain less than this fraction of the objective.
SETTLED = 1e-2
#: Limits are imposed this far inside, so that the solver's tolerance never crosses them.
LIMIT_INSET = 1e-7
BASE_WEIGHT = 1e-4
COLLISION_SLOTS = 16
#: Price of one metre of constraint violation in the elastic (l1) QP used when the linearised QP is
#: infeasible (a trust region too small for the push asked, or constraints that conflict).
ELASTIC_PENALTY = 1e2
ELASTIC_CURVATURE = 1e3

#: QP backends: OSQP (ADMM, persistent workspace), DAQP (dual active set), cvxpy/Clarabel (reference).
BACKENDS = ("osqp", "daqp", "cvxpy")
STATUS_SOLVED = "solved"
STATUS_INFEASIBLE = "infeasible"
STATUS_MAX_ITERATIONS = "max_iterations"


@dataclass(frozen=True)
class PostureResult:
    """What ``project_posture`` did.

    ``status``: "solved" (a verified feasible posture closest to the request), "infeasible" (the
    request cannot be met; ``q`` is the closest verified feasible posture reached and ``conflicts``
    names the constraints that conflict) or "max_iterations" (``q`` is verified feasible but the
    iteration had not settled). ``violations`` lists what the *requested* posture violated.
    """

    q: np.ndarray
    status: str
    iterations: int
    min_distance: float
    closest_pair: tuple[str, str] | None
    active_constraints: tuple[str, ...]
    violations: tuple[str, ...]
    base_pose: np.ndarray | None = None
    conflicts: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        return self.status == STATUS_SOLVED


@dataclass
class Request:
    """A checked projection request, in full Pinocchio configuration terms."""

    robot: Robot
    target: np.ndarray
    weights: np.ndarray
    margin: float
    pair_margins: np.ndarray
    frame_ids: list[int]
    frame_targets: list[pin.SE3]
    support: SupportPolygon | None
    free_base: bool
    backend: str
    max_iterations: int


@dataclass
class Evaluation:
    """Constraint values at one configuration."""

    configuration: np.ndarray
    distances: CollisionDistances
    frame_errors: list[np.ndarray]
    com_xy: np.ndarray | None
    violations: tuple[str, ...]


#: Persistent QP workspaces per robot and problem shape (OSQP's factorisation, DAQP's active set).
_WORKSPACES: weakref.WeakKeyDictionary[Robot, dict[tuple, OSQPWorkspace | DAQPWorkspace]] = (
    weakref.WeakKeyDictionary()
)


# ------------------------------------------------------------------------------------------ inputs
def resolve_frames(robot: Robot, fixed_frames: str | Sequence[str]) -> list[int]:
    """Frame ids of ``fixed_frames``: frame names, one name, or "feet" for the robot's soles."""
    if fixed_frames == "feet":
        if not robot.feet:
            raise InvalidInputError(f"robot {robot.name!r} has no feet to fix; give frame names instead")
        names = list(robot.feet)
    else:
        names = [fixed_frames] if isinstance(fixed_frames, str) else list(fixed_frames)
    return [robot.frame_id(name) for name in names]


def make_request(
    robot: Robot,
    q_desired: np.ndarray,
    start: np.ndarray | None,
    margin: float,
    fixed_frames: str | Sequence[str],
    balance: bool,
    weights: np.ndarray | None,
    base_pose: np.ndarray | None,
    backend: str,
    max_iterations: int,
    balance_margin: float,
) -> tuple[Request, np.ndarray]:
    """Check every argument and return the request and the starting configuration."""
    q_desired = robot.check_posture(q_desired, "q_desired")
    if not (np.isfinite(margin) and margin >= 0):
        raise InvalidInputError(f"margin must be a finite distance >= 0 m, got {margin}")
    if backend not in BACKENDS:
        raise InvalidInputError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    w = np.ones(robot.nq) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (robot.nq,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InvalidInputError(f"weights must be {robot.nq} finite positive numbers, got {w!r}")
    frame_ids = resolve_frames(robot, fixed_frames)
    if balance and not frame_ids:
        raise InvalidInputError("balance=True needs fixed_frames (the supporting feet)")
    free_base = bool(frame_ids) and robot.has_floating_base
    q_start = (
        np.clip(q_desired, robot.lower, robot.upper) if start is None else robot.check_posture(start, "start")
    )
    start_configuration = robot.to_configuration(q_start, base_pose)
    data = robot.update_kinematics(q_start, base_pose)
    frame_targets = [data.oMf[f].copy() for f in frame_ids]
    support = (
        support_polygon(robot.model, robot.collision_model, data, frame_ids).shrunk(balance_margin)
        if (balance)
        else None
    )
    target = robot.to_configuration(q_desired, base_pose)
    request = Request(
        robot,
        target,
        w,
        float(margin),
        robot.pair_margins(float(margin)),
        frame_ids,
        frame_targets,
        support,
        free_base,
        backend,
        int(max_iterations),
    )
    return request, start_configuration


# -------------------------------------------------------------------------------------- evaluation
def actuated(request: Request, configuration: np.ndarray) -> np.ndarray:
    return configuration[request.robot.q_index]


def base_of(request: Request, configuration: np.ndarray) -> np.ndarray | None:
    return configuration[:7].copy() if request.robot.has_floating_base else None


def evaluate(request: Request, configuration: np.ndarray) -> Evaluation:
    """True distances, frame errors and centre of mass at ``configuration``, and what they violate."""
    robot = request.robot
    q, base = actuated(request, configuration), base_of(request, configuration)
    distances = robot.collision_distances(q, max_distance=request.margin + ACTIVATION, base_pose=base)
    data = robot.data
    errors = [
        pin.log6(target.actInv(data.oMf[f])).vector
        for f, target in zip(request.frame_ids, request.frame_targets, strict=True)
    ]
    com_xy = pin.centerOfMass(robot.model, data, configuration)[:2].copy() if request.support else None
    robot._fk_key = None
    violations = list(limit_violations(robot, q))
    close = np.flatnonzero(distances.distance < request.pair_margins - DISTANCE_TOLERANCE)
    violations += [f"collision:{'|'.join(distances.pair_names[k])}" for k in close]
    for f, error in zip(request.frame_ids, errors, strict=True):
        if (
            np.linalg.norm(error[:3]) > FRAME_POSITION_TOLERANCE
            or np.linalg.norm(error[3:]) > FRAME_ROTATION_TOLERANCE
        ):
            violations.append(f"fixed_frame:{robot.model.frames[f].name}")
    if request.support is not None and not request.support.contains(com_xy, 1e-6):
        violations.append("balance:support_polygon")
    return Evaluation(configuration, distances, errors, com_xy, tuple(violations))


def limit_violations(robot: Robot, q: np.ndarray) -> list[str]:
    below = [f"joint_limit:{robot.joint_names[i]}:lower" for i in np.flatnonzero(q < robot.lower)]
    return below + [f"joint_limit:{robot.joint_names[i]}:upper" for i in np.flatnonzero(q > robot.upper)]


# ---------------------------------------------------------------------------------------- the QP
def variable_columns(request: Request) -> np.ndarray:
    """Velocity indices of the QP variables: the base's six (when free) and the actuated joints."""
    robot = request.robot
    base = np.arange(6) if request.free_base else np.zeros(0, dtype=int)
    return np.concatenate([base, robot.v_index])


def collision_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows nᵀ(J_p2 − J_p1) and bounds margin − d for the pairs within the activation distance."""
    robot, distances = request.robot, evaluation.distances
    near = np.flatnonzero(distances.distance < request.margin + ACTIVATION)
    if not len(near):
        return np.zeros((0, len(columns))), np.zeros(0), []
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, evaluation.configuration)
    robot._fk_key = None
    geometry = robot.collision_model.geometryObjects
    joints = np.array(
        [[geometry[int(a)].parentJoint, geometry[int(b)].parentJoint] for a, b in distances.pairs[near]]
    )
    cache = {
        int(j): (
            pin.getJointJacobian(model, data, int(j), pin.LOCAL_WORLD_ALIGNED)[:, columns],
            data.oMi[int(j)].translation.copy(),
        )
        for j in np.unique(joints)
    }
    point1, point2, normal = distances.witnesses(near)
    rows = np.zeros((len(near), len(columns)))
    for side, points, sign in ((1, point2, 1.0), (0, point1, -1.0)):
        jac = np.array([cache[int(j)][0] for j in joints[:, side]])
        origin = np.array([cache[int(j)][1] for j in joints[:, side]])
        lever = np.cross(points - origin, normal)
        rows += sign * (
            np.einsum("ki,kij->kj", normal, jac[:, :3]) + np.einsum("ki,kij->kj", lever, jac[:, 3:])
        )
    names = [f"collision:{'|'.join(distances.pair_names[k])}" for k in near]
    reach = np.abs(rows).sum(axis=1) * radius
    return (
        rows,
        np.minimum(
            request.pair_margins[near] + LINEARISATION_BUFFER - distances.distance[near],
            np.minimum(MAX_PUSH, reach),
        ),
        names,
    )


def frame_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows Jlog6 · J_f and targets −log(M_f*⁻¹ M_f) of the fixed frames (6 each)."""
    robot = request.robot
    rows, targets, names = [], [], []
    for f, target, error in zip(
        request.frame_ids, request.frame_targets, evaluation.frame_errors, strict=True
    ):
        jacobian = pin.computeFrameJacobian(robot.model, robot.data, evaluation.configuration, f, pin.LOCAL)
        rows.append(pin.Jlog6(target.actInv(robot.data.oMf[f])) @ jacobian[:, columns])
        targets.append(-error)
        names += [f"fixed_frame:{robot.model.frames[f].name}"] * 6
    robot._fk_key = None
    if not rows:
        return np.zeros((0, len(columns))), np.zeros(0), []
    return np.vstack(rows), np.concatenate(targets), names


def balance_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows A_s J_com,xy and bounds b_s − A_s c_xy of the support polygon's edges."""
    support = request.support
    if support is None:
        return np.zeros((0, len(columns))), np.zeros(0), []
    robot = request.robot
    jacobian = pin.jacobianCenterOfMass(robot.model, robot.data, evaluation.configuration)[:2, columns]
    robot._fk_key = None
    names = [f"balance:edge{i}" for i in range(len(support.offsets))]
    return support.normals @ jacobian, support.slack(evaluation.com_xy), names


def build_qp(request: Request, evaluation: Evaluation, radius: float = MAX_STEP) -> tuple[QP, tuple]:
    """The linearised QP at ``evaluation`` in the step dv (over ``variable_columns``), and its shape key."""
    robot = request.robot
    columns = variable_columns(request)
    n_base = len(columns) - robot.nq
    q = actuated(request, evaluation.configuration)
    weights = np.concatenate([np.full(n_base, BASE_WEIGHT), request.weights])
    # Restoration (an infeasible iterate): the smallest step that satisfies the linearised rows, so that
    # the linearisation stays accurate; optimisation (a feasible iterate): the step towards the target.
    pull = 0.0 if evaluation.violations else 1.0
    gradient = np.concatenate(
        [np.zeros(n_base), pull * request.weights * (q - actuated(request, request.target))]
    )
    limit_rows = np.zeros((robot.nq, len(columns)))
    limit_rows[:, n_base:] = np.eye(robot.nq)
    # A joint already at a limit may stay there (the inset only keeps the solver off the limit).
    lower = np.maximum(np.minimum(robot.lower + LIMIT_INSET - q, np.maximum(robot.lower - q, 0.0)), -radius)
    upper = np.minimum(np.maximum(robot.upper - LIMIT_INSET - q, np.minimum(robot.upper - q, 0.0)), radius)
    upper = np.maximum(upper, lower)
    c_rows, c_lower, c_names = collision_rows(request, evaluation, columns, radius)
    slots = max(COLLISION_SLOTS, 1 << int(np.ceil(np.log2(max(len(c_rows), 1)))))
    c_pad = np.zeros((slots - len(c_rows), len(columns)))
    f_rows, f_target, f_names = frame_rows(request, evaluation, columns)
    b_rows, b_upper, b_names = balance_rows(request, evaluation, columns)
    A = np.vstack([limit_rows, c_rows, c_pad, f_rows, b_rows])
    names = (
        [f"joint_limit:{j}" for j in robot.joint_names]
        + c_names
        + ["unused"] * len(c_pad)
        + f_names
        + b_names
    )
    lows = np.concatenate(
        [lower, c_lower, np.full(len(c_pad), -np.inf), f_target, np.full(len(b_rows), -np.inf)]
    )
    ups = np.concatenate([upper, np.full(len(c_rows) + len(c_pad), np.inf), f_target, b_upper])
    key = (len(columns), slots, len(f_rows), len(b_rows))
    return QP(np.diag(weights), gradient, A, lows, ups, names), key


def base_pattern(request: Request, key: tuple, shape: tuple[int, int]) -> np.ndarray:
    """Possible nonzeros of the step QP's A: identity limit rows, collision rows over the joints."""
    n_limit = request.robot.nq
    n_base = key[0] - n_limit
    pattern = np.ones(shape, dtype=bool)
    pattern[:n_limit] = False
    pattern[np.arange(n_limit), n_base + np.arange(n_limit)] = True
    pattern[n_limit : n_limit + key[1], :n_base] = False
    return pattern


def soft_rows(request: Request, key: tuple, n_rows: int) -> np.ndarray:
    """Rows relaxed by the elastic QP: collision and balance rows (limits and fixed frames stay hard)."""
    soft = np.zeros(n_rows, dtype=bool)
    start = request.robot.nq
    soft[start : start + key[1]] = True
    soft[n_rows - key[3] :] = True
    return soft


def workspace(request: Request, key: tuple, shape: tuple[int, int]) -> OSQPWorkspace:
    """The persistent OSQP workspace of this robot and problem shape (exact or elastic)."""
    per_robot = _WORKSPACES.setdefault(request.robot, {})
    if key not in per_robot:
        pattern = base_pattern(request, key, (shape[0] - (shape[1] - key[0]), key[0]))
        P_pattern = np.eye(key[0], dtype=bool)
        if key[-1] == "elastic":
            P_pattern, pattern = elastic_pattern(pattern, soft_rows(request, key, pattern.shape[0]))
        per_robot[key] = OSQPWorkspace(P_pattern, pattern)
    return per_robot[key]


def run_qp(request: Request, qp: QP, key: tuple) -> QPSolution:
    if request.backend == "cvxpy":
        return solve_cvxpy(qp)
    if request.backend == "daqp":
        per_robot = _WORKSPACES.setdefault(request.robot, {})
        solver = per_robot.setdefault((*key, "daqp"), DAQPWorkspace(qp.shape))
        solution = solver.solve(qp)
        if solution.status == INFEASIBLE and key[-1] == "exact":  # name the conflict with OSQP's certificate
            return workspace(request, key, qp.shape).solve(qp)
        return solution
    return workspace(request, key, qp.shape).solve(qp)


def solve_step(request: Request, evaluation: Evaluation, radius: float = MAX_STEP) -> tuple[QPSolution, QP]:
    """One SQP step: the linearised QP from a feasible iterate, its l1 elastic relaxation otherwise.

    From an infeasible iterate (or when the exact QP fails) the elastic QP reduces the violation as far
    as the hard rows allow; the step's ``conflicts`` then name the relaxed rows it could not satisfy and
    the hard rows (joint limits, fixed frames) that hold it back.
    """
    qp, key = build_qp(request, evaluation, radius)
    if not evaluation.violations:
        solution = run_qp(request, qp, (*key, "exact"))
        if solution.status == SOLVED:
            return solution, qp
    soft = soft_rows(request, key, qp.shape[0])
    relaxed_qp = elastic(qp, soft, ELASTIC_PENALTY, ELASTIC_CURVATURE)
    relaxed = run_qp(request, relaxed_qp, (*key, "elastic"))
    if relaxed.status != SOLVED and request.backend == "osqp":
        relaxed = solve_cvxpy(relaxed_qp)  # the interior-point reference is slower but never stalls
    if relaxed.status != SOLVED:  # the hard rows alone conflict: name them from the exact QP's certificate
        exact = run_qp(request, qp, (*key, "exact"))
        return QPSolution(relaxed.x, relaxed.y, relaxed.status, relaxed.iterations, exact.conflicts), qp
    n = qp.shape[1]
    step_solution = QPSolution(relaxed.x[:n], relaxed.y[: qp.shape[0]], SOLVED, relaxed.iterations)
    stretched = [
        qp.row_names[row]
        for row, value in zip(np.flatnonzero(soft), relaxed.x[n:], strict=True)
        if value > 1e-6
    ]
    holding = [
        name for name in active_rows(qp, step_solution) if not name.startswith(("collision", "balance"))
    ]
    step_solution.conflicts = tuple(dict.fromkeys(stretched + holding)) if stretched else ()
    return step_solution, qp


def active_rows(qp: QP, solution: QPSolution) -> tuple[str, ...]:
    """Names of the rows at a bound with a nonzero multiplier (joint limits, pairs, frames, edges)."""
    values = qp.A @ solution.x
    at_bound = (np.abs(values - qp.lower) < 1e-6) | (np.abs(values - qp.upper) < 1e-6)
    active = at_bound & (np.abs(solution.y) > 1e-9)
    return tuple(
        dict.fromkeys(qp.row_names[i] for i in np.flatnonzero(active) if qp.row_names[i] != "unused")
    )


# ---------------------------------------------------------------------------------------- the SQP
def step(request: Request, configuration: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Integrate the QP step on the configuration manifold; clamp the solver's last 1e-8 to the limits."""
    robot = request.robot
    velocity = np.zeros(robot.model.nv)
    velocity[variable_columns(request)] = x
    new = pin.integrate(robot.model, configuration, velocity)
    new[robot.q_index] = np.clip(new[robot.q_index], robot.lower, robot.upper)
    return new


def objective(request: Request, configuration: np.ndarray) -> float:
    gap = actuated(request, configuration) - actuated(request, request.target)
    return float(0.5 * np.sum(request.weights * gap * gap))


def result_from(
    request: Request,
    evaluation: Evaluation,
    status: str,
    iterations: int,
    active: tuple[str, ...],
    requested: tuple[str, ...],
    conflicts: tuple[str, ...] = (),
) -> PostureResult:
    distances = evaluation.distances
    return PostureResult(
        q=actuated(request, evaluation.configuration).copy(),
        status=status,
        iterations=iterations,
        min_distance=distances.min_distance,
        closest_pair=distances.closest_pair,
        active_constraints=active,
        violations=requested,
        base_pose=base_of(request, evaluation.configuration),
        conflicts=conflicts,
    )


def sqp(request: Request, start: np.ndarray) -> PostureResult:
    """Iterate linearised QPs from ``start`` inside a trust region (SQP).

    A step is accepted when it lowers the constraint violation or, from a feasible iterate, keeps it
    feasible and lowers the objective; otherwise the trust region halves. The iteration ends at a
    feasible iterate whose step vanishes or whose trust region has collapsed.
    """
    evaluation = evaluate(request, start)
    requested = requested_violations(request, start, evaluation)
    if not evaluation.violations and np.array_equal(start, request.target):
        return result_from(request, evaluation, STATUS_SOLVED, 0, (), requested)
    radius, active = MAX_STEP, ()
    solution = QPSolution(np.zeros(0), np.zeros(0), SOLVED, 0)
    rejected_last = False
    for iteration in range(1, request.max_iterations + 1):
        solution, qp = solve_step(request, evaluation, radius)
        if solution.status != SOLVED:
            return infeasible(request, evaluation, solution, iteration, requested)
        feasible = not evaluation.violations
        length = np.abs(solution.x).max(initial=0.0)
        if feasible and (length < STEP_TOLERANCE or settled(request, evaluation, solution)):
            return result_from(
                request, evaluation, STATUS_SOLVED, iteration, active_rows(qp, solution), requested
            )
        candidate = evaluate(request, step(request, evaluation.configuration, solution.x))
        if feasible and candidate.violations:
            candidate = corrected(request, candidate, radius)
        if accept(request, evaluation, candidate):
            evaluation, active = candidate, active_rows(qp, solution)
            if length >= 0.99 * radius and not rejected_last:  # binding twice in a row: grow
                radius = min(2 * radius, MAX_STEP)
            rejected_last = False
            continue
        if feasible and rejected_last:  # twice no better from a feasible iterate: it is as good as it gets
            return result_from(request, evaluation, STATUS_SOLVED, iteration, active, requested)
        radius, rejected_last = 0.5 * radius, True
        if radius < MIN_STEP:
            if feasible:
                return result_from(request, evaluation, STATUS_SOLVED, iteration, active, requested)
            return infeasible(request, evaluation, solution, iteration, requested)
    if not evaluation.violations:
        return result_from(
            request, evaluation, STATUS_MAX_ITERATIONS, request.max_iterations, active, requested
        )
    return infeasible(request, evaluation, solution, request.max_iterations, requested)


def corrected(request: Request, candidate: Evaluation, radius: float) -> Evaluation:
    """Second-order correction: one restoration step from a candidate that the curvature of the
    constraints (a fixed frame's rotation, a distance) pushed just outside the feasible set."""
    solution, _ = solve_step(request, candidate, radius)
    if solution.status != SOLVED:
        return candidate
    return evaluate(request, step(request, candidate.configuration, solution.x))


def settled(request: Request, evaluation: Evaluation, solution: QPSolution) -> bool:
    """True when the step would lower the objective by less than a relative ``SETTLED`` of it."""
    current = objective(request, evaluation.configuration)
    q = actuated(request, evaluation.configuration) + solution.x[len(solution.x) - request.robot.nq :]
    gap = q - actuated(request, request.target)
    predicted = current - float(0.5 * np.sum(request.weights * gap * gap))
    return predicted < SETTLED * current + 1e-12


def violation(request: Request, evaluation: Evaluation) -> float:
    """Total constraint violation (m and rad) beyond the verification tolerances."""
    distances = evaluation.distances
    total = float(np.maximum(request.pair_margins - DISTANCE_TOLERANCE - distances.distance, 0.0).sum())
    for error in evaluation.frame_errors:
        total += max(np.linalg.norm(error[:3]) - FRAME_POSITION_TOLERANCE, 0.0)
        total += max(np.linalg.norm(error[3:]) - FRAME_ROTATION_TOLERANCE, 0.0)
    if request.support is not None:
        total += float(np.maximum(-request.support.slack(evaluation.com_xy), 0.0).sum())
    return total


def accept(request: Request, current: Evaluation, candidate: Evaluation) -> bool:
    """Trust-region acceptance: less violation, or feasible with a lower objective."""
    if current.violations:
        return bool(
            not candidate.violations or violation(request, candidate) < violation(request, current) - 1e-12
        )
    return (
        not candidate.violations
        and objective(request, candidate.configuration)
        < objective(request, current.configuration) - OBJECTIVE_TOLERANCE
    )


def requested_violations(request: Request, start: np.ndarray, evaluation: Evaluation) -> tuple[str, ...]:
    """What the requested posture violates: its limits, and the start's other violations when the
    start is the request clipped to the limits."""
    target = actuated(request, request.target)
    found = tuple(limit_violations(request.robot, target))
    clipped = np.clip(target, request.robot.lower, request.robot.upper)
    if np.array_equal(actuated(request, start), clipped):
        found += tuple(v for v in evaluation.violations if not v.startswith("joint_limit"))
    return found


def infeasible(
    request: Request, evaluation: Evaluation, solution: QPSolution, iteration: int, requested: tuple[str, ...]
) -> PostureResult:
    """The SQP cannot go on: return the feasible iterate with status "infeasible", or raise."""
    conflicts = solution.conflicts or evaluation.violations or ("linearised QP could not be solved",)
    if evaluation.violations:
        raise InfeasibleError(
            f"robot {request.robot.name!r}: no feasible posture can be reached from the start "
            f"(still violated: {', '.join(evaluation.violations)}); conflicting constraints: {', '.join(conflicts)}",
            conflicts,
        )
    return result_from(request, evaluation, STATUS_INFEASIBLE, iteration, (), requested, conflicts)


# ------------------------------------------------------------------------------------- public API
def project_posture(
    robot: Robot,
    q_desired: np.ndarray,
    margin: float = 0.01,
    fixed_frames: str | Sequence[str] = (),
    balance: bool = False,
    *,
    start: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    base_pose: np.ndarray | None = None,
    backend: str = "osqp",
    max_iterations: int = 50,
    balance_margin: float = 0.01,
) -> PostureResult:
    """Closest feasible posture to ``q_desired`` (limits, collisions ≥ ``margin`` m, fixed frames, balance).

    ``fixed_frames``: frame names held at their placement in the ``start`` posture (``"feet"`` for the
    robot's soles); ``start`` defaults to ``q_desired`` clipped to the limits. ``balance`` keeps the centre
    of mass over the fixed frames' support polygon shrunk by ``balance_margin``. Raises ``InfeasibleError``
    (naming the conflicting constraints) when no feasible posture can be reached from the start.
    """
    request, start_configuration = make_request(
        robot,
        q_desired,
        start,
        margin,
        fixed_frames,
        balance,
        weights,
        base_pose,
        backend,
        max_iterations,
        balance_margin,
    )
    try:
        return sqp(request, start_configuration)
    except InfeasibleError:
        if start is not None or request.frame_ids:
            raise
    # The clipped request is in a collision the local SQP cannot undo: approach the request from the
    # robot's own reference posture instead, which is feasible for the capped pair margins.
    return sqp(request, robot.to_configuration(robot.posture(reference_posture(robot)), base_pose))


def reference_posture(robot: Robot) -> str:
    """The named posture with the largest minimum clearance: the fallback start of the SQP."""
    names = robot.posture_names
    return max(names, key=lambda name: robot.collision_distances(robot.posture(name)).min_distance)


def apply_edit(robot: Robot, q: np.ndarray, delta: np.ndarray, **options: object) -> PostureResult:
    """Project the edited posture ``q + delta``, starting (and holding fixed frames) at ``q``."""
    q = robot.check_posture(q, "q")
    delta = robot.check_posture(delta, "delta")
    return project_posture(robot, q + delta, start=q, **options)


def project_postures(robot: Robot, postures: np.ndarray, **options: object) -> list[PostureResult]:
    """Project each row of ``postures`` (P, n); the QP workspaces are shared across the batch."""
    postures = np.asarray(postures, dtype=float)
    if postures.ndim != 2 or postures.shape[1] != robot.nq:
        raise InvalidInputError(f"postures must have shape (P, {robot.nq}), got {postures.shape}")
    return [project_posture(robot, q, **options) for q in postures]
