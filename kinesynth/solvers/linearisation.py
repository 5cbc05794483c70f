"""The linearised feasibility model behind posture projection (DESIGN.md, "Feasibility by QP").

At a configuration q_k: the true constraint values (coal's distances, fixed-frame errors, the centre of
mass against the support polygon) and, in the step dq, the QP

    minimise   ½‖q_k + dq − q_des‖²_W
    subject to lower ≤ q_k + dq ≤ upper,  |dq| ≤ radius,
               d_k + n_kᵀ(J_p2 − J_p1) dq ≥ margin      for each pair closer than margin + ACTIVATION,
               Jlog6(M_f*⁻¹ M_f) J_f dq = −log(M_f*⁻¹ M_f)   for each fixed frame f,
               A_s (c_xy + J_com,xy dq) ≤ b_s − balance_margin,

with its elastic relaxation for infeasible iterates, solved through persistent QP workspaces.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot
from kinesynth.robots.support import SupportPolygon, support_polygon
from kinesynth.solvers.qp import (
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


#: Limits are imposed this far inside, so that the solver's tolerance never crosses them.
LIMIT_INSET = 1e-7


BASE_WEIGHT = 1e-4


COLLISION_SLOTS = 16


#: Price of one metre of constraint violation in the elastic (l1) QP used when the linearised QP is
#: infeasible (a trust region too small for the push asked, or constraints that conflict).
ELASTIC_PENALTY = 1e2


#: Price of ½ m² of violation on top of that, which also conditions the elastic QP for ADMM: on g1's
#: elastic QPs OSQP takes a median of about 95 iterations with 1e4, against 255 with 1e3.
ELASTIC_CURVATURE = 1e4


#: QP backends: OSQP (ADMM, persistent workspace), DAQP (dual active set), cvxpy/Clarabel (reference).
BACKENDS = ("osqp", "daqp", "cvxpy")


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
    #: Actuated joints held at their start values (True where held): their step is zero.
    held: np.ndarray | None = None
    #: Whether steps from infeasible iterates try the linearised QP before its elastic relaxation. Cleared
    #: the first time that QP is infeasible: its conflict (limits, frames, pairs that cannot all move
    #: apart) tends to last the whole restoration, and proving infeasibility costs OSQP iterations.
    restore_exactly: bool = True

    @property
    def activation_distance(self) -> float:
        """Pairs closer than this (m) are linearised, so their distances must be exact."""
        return self.margin + ACTIVATION

    @cached_property
    def columns(self) -> np.ndarray:
        """Velocity indices of the QP variables: the base's six (when free) and the actuated joints."""
        base = np.arange(6) if self.free_base else np.zeros(0, dtype=int)
        return np.concatenate([base, self.robot.v_index])

    @cached_property
    def hessian(self) -> np.ndarray:
        """W of the step QP: the joint weights, and a small weight on the base's six velocities."""
        n_base = len(self.columns) - self.robot.nq
        return np.diag(np.concatenate([np.full(n_base, BASE_WEIGHT), self.weights]))

    @cached_property
    def limit_names(self) -> list[str]:
        return [f"joint_limit:{j}" for j in self.robot.joint_names]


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
    held: np.ndarray | None = None,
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
        None if held is None or not np.any(held) else np.asarray(held, dtype=bool),
    )
    return request, start_configuration


def actuated(request: Request, configuration: np.ndarray) -> np.ndarray:
    return configuration[request.robot.q_index]


def base_of(request: Request, configuration: np.ndarray) -> np.ndarray | None:
    return configuration[:7].copy() if request.robot.has_floating_base else None


def evaluate(
    request: Request,
    configuration: np.ndarray,
    known_bounds: np.ndarray | None = None,
    reference: Evaluation | None = None,
) -> Evaluation:
    """True distances, frame errors and centre of mass at ``configuration``, and what they violate.

    Distances are exact up to the activation distance; ``known_bounds`` (proven lower bounds, one per
    pair) and the distances of a ``reference`` evaluation less each pair's motion since spare the narrow
    phase of pairs they already place beyond it.
    """
    robot = request.robot
    q, base = actuated(request, configuration), base_of(request, configuration)
    distances = robot.collision_distances(
        q, request.activation_distance, base, known_bounds, None if reference is None else reference.distances
    )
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


def variable_columns(request: Request) -> np.ndarray:
    """Velocity indices of the QP variables: the base's six (when free) and the actuated joints."""
    return request.columns


def collision_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows nᵀ(J_p2 − J_p1) and bounds margin − d for the pairs within the activation distance.

    With the world-frame joint Jacobians [v_O; ω] (velocity of the point at the world origin), a point
    p of a body moves at v_O + ω × p, so nᵀJ_p = nᵀJ_v + (p × n)ᵀJ_ω over the joints that carry the body.
    """
    robot, distances = request.robot, evaluation.distances
    near = np.flatnonzero(distances.distance < request.activation_distance)
    if not len(near):
        return np.zeros((0, len(columns))), np.zeros(0), []
    pin.computeJointJacobians(robot.model, robot.data, evaluation.configuration)
    robot._fk_key = None
    jacobian = robot.data.J[:, columns]
    kinematics = chain_kinematics(robot)
    joints = kinematics.geometry_joint[distances.pairs[near]]
    support = kinematics.support[:, columns]
    point1, point2, normal = distances.witnesses(near)
    linear = normal @ jacobian[:3]
    rows = (linear + cross(point2, normal) @ jacobian[3:]) * support[joints[:, 1]]
    rows -= (linear + cross(point1, normal) @ jacobian[3:]) * support[joints[:, 0]]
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


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of two (K, 3) arrays."""
    return np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )


@dataclass(frozen=True)
class ChainKinematics:
    """Per robot: the joint each collision geometry hangs on, and which velocity columns move each joint."""

    geometry_joint: np.ndarray
    support: np.ndarray  # (njoints, nv), 1.0 where the velocity column is a joint on the path to the root


_CHAINS: weakref.WeakKeyDictionary[Robot, ChainKinematics] = weakref.WeakKeyDictionary()


def chain_kinematics(robot: Robot) -> ChainKinematics:
    if robot not in _CHAINS:
        model = robot.model
        support = np.zeros((model.njoints, model.nv))
        for joint in range(1, model.njoints):
            for ancestor in model.supports[joint]:
                if ancestor > 0:
                    start = model.joints[ancestor].idx_v
                    support[joint, start : start + model.joints[ancestor].nv] = 1.0
        geometry_joint = np.array([g.parentJoint for g in robot.collision_model.geometryObjects], dtype=int)
        _CHAINS[robot] = ChainKinematics(geometry_joint, support)
    return _CHAINS[robot]


def frame_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows Jlog6 · J_f and targets −log(M_f*⁻¹ M_f) of the fixed frames (6 each)."""
    robot = request.robot
    if not request.frame_ids:
        return np.zeros((0, len(columns))), np.zeros(0), []
    pin.computeJointJacobians(robot.model, robot.data, evaluation.configuration)
    rows, targets, names = [], [], []
    for f, target, error in zip(
        request.frame_ids, request.frame_targets, evaluation.frame_errors, strict=True
    ):
        jacobian = pin.getFrameJacobian(robot.model, robot.data, f, pin.LOCAL)
        rows.append(pin.Jlog6(target.actInv(robot.data.oMf[f])) @ jacobian[:, columns])
        targets.append(-error)
        names += [f"fixed_frame:{robot.model.frames[f].name}"] * 6
    robot._fk_key = None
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
    robot, columns = request.robot, request.columns
    n, n_base = len(columns), len(columns) - robot.nq
    q = actuated(request, evaluation.configuration)
    # Restoration (an infeasible iterate): the smallest step that satisfies the linearised rows, so that
    # the linearisation stays accurate; optimisation (a feasible iterate): the step towards the target.
    gradient = np.zeros(n)
    if not evaluation.violations:
        gradient[n_base:] = request.weights * (q - actuated(request, request.target))
    c_rows, c_lower, c_names = collision_rows(request, evaluation, columns, radius)
    f_rows, f_target, f_names = frame_rows(request, evaluation, columns)
    b_rows, b_upper, b_names = balance_rows(request, evaluation, columns)
    slots = max(COLLISION_SLOTS, 1 << int(np.ceil(np.log2(max(len(c_rows), 1)))))
    # Row blocks: limits (nq), collision slots, fixed frames, support polygon edges.
    starts = np.cumsum([0, robot.nq, slots, len(f_rows), len(b_rows)])
    A = np.zeros((starts[-1], n))
    lows, ups = np.full(starts[-1], -np.inf), np.full(starts[-1], np.inf)
    A[: robot.nq, n_base:] = np.eye(robot.nq)
    # A joint already at a limit may stay there (the inset only keeps the solver off the limit).
    low = np.maximum(np.minimum(robot.lower + LIMIT_INSET - q, np.maximum(robot.lower - q, 0.0)), -radius)
    up = np.minimum(np.maximum(robot.upper - LIMIT_INSET - q, np.minimum(robot.upper - q, 0.0)), radius)
    if request.held is not None:  # held joints do not move
        low[request.held], up[request.held] = 0.0, 0.0
    lows[: robot.nq], ups[: robot.nq] = low, np.maximum(up, low)
    A[starts[1] : starts[1] + len(c_rows)], lows[starts[1] : starts[1] + len(c_rows)] = c_rows, c_lower
    A[starts[2] : starts[3]], lows[starts[2] : starts[3]], ups[starts[2] : starts[3]] = (
        f_rows,
        f_target,
        f_target,
    )
    A[starts[3] :], ups[starts[3] :] = b_rows, b_upper
    names = request.limit_names + c_names + ["unused"] * (slots - len(c_rows)) + f_names + b_names
    key = (n, slots, len(f_rows), len(b_rows))
    return QP(request.hessian, gradient, A, lows, ups, names), key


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
        return solver.solve(qp)
    return workspace(request, key, qp.shape).solve(qp)


def solve_step(request: Request, evaluation: Evaluation, radius: float = MAX_STEP) -> tuple[QPSolution, QP]:
    """One SQP step: the linearised QP, or its l1 elastic relaxation when that is infeasible.

    From an infeasible iterate the linearised QP has the restoration objective (``build_qp``) and is
    usually feasible near the feasible set (until it first is not: ``Request.restore_exactly``); the
    elastic QP reduces the violation as far as the hard rows allow, and the step's ``conflicts`` name the relaxed rows it could not satisfy
    and the hard rows (joint limits, fixed frames) that hold it back.
    """
    qp, key = build_qp(request, evaluation, radius)
    conflicts: tuple[str, ...] = ()
    if request.restore_exactly or not evaluation.violations:
        solution = run_qp(request, qp, (*key, "exact"))
        if solution.status == SOLVED:
            return solution, qp
        conflicts = solution.conflicts
        request.restore_exactly = request.restore_exactly and not evaluation.violations
    soft = soft_rows(request, key, qp.shape[0])
    relaxed_qp = elastic(qp, soft, ELASTIC_PENALTY, ELASTIC_CURVATURE)
    relaxed = run_qp(request, relaxed_qp, (*key, "elastic"))
    if relaxed.status != SOLVED and request.backend == "osqp":
        relaxed = solve_cvxpy(relaxed_qp)  # the interior-point reference is slower but never stalls
    if relaxed.status != SOLVED:  # the hard rows alone conflict: name them from OSQP's certificate
        conflicts = conflicts or workspace(request, (*key, "exact"), qp.shape).solve(qp).conflicts
        return QPSolution(relaxed.x, relaxed.y, relaxed.status, relaxed.iterations, conflicts), qp
    n = qp.shape[1]
    step_solution = QPSolution(relaxed.x[:n], relaxed.y[: qp.shape[0]], SOLVED, relaxed.iterations)
    soft_index = np.flatnonzero(soft)
    stretched = [qp.row_names[row] for row in soft_index[relaxed.x[n:] > 1e-6]]
    if stretched:
        holding = [
            name for name in active_rows(qp, step_solution) if not name.startswith(("collision", "balance"))
        ]
        step_solution.conflicts = tuple(dict.fromkeys(stretched + holding))
    return step_solution, qp


def active_rows(qp: QP, solution: QPSolution) -> tuple[str, ...]:
    """Names of the rows at a bound with a nonzero multiplier (joint limits, pairs, frames, edges)."""
    values = qp.A @ solution.x
    at_bound = (np.abs(values - qp.lower) < 1e-6) | (np.abs(values - qp.upper) < 1e-6)
    active = at_bound & (np.abs(solution.y) > 1e-9)
    return tuple(
        dict.fromkeys(qp.row_names[i] for i in np.flatnonzero(active) if qp.row_names[i] != "unused")
    )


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
