"""The linearised feasibility model behind posture projection (DESIGN.md, "Feasibility by QP").

At a configuration q_k: the true constraint values (coal's distances, fixed-frame errors, the centre of
mass against the support polygon) and, in the step dq, the QP

    minimise   ½‖q_k + dq − q_des‖²_W
    subject to lower ≤ q_k + dq ≤ upper,  |dq| ≤ radius,
               d_k + n_kᵀ(J_p2 − J_p1) dq ≥ margin      for each pair closer than margin + ACTIVATION,
               Jlog6(M_f*⁻¹ M_f) J_f dq = −log(M_f*⁻¹ M_f)   for each fixed frame f,
               A_s (c_xy + J_com,xy dq) ≤ b_s − balance_margin,

stacked from the row families of :mod:`kinesynth.solvers.rows` (joint limits, collision distance, fixed
frames, balance), with its elastic relaxation for infeasible iterates, solved in the QP layer
(:mod:`kinesynth.solvers.qp`) through persistent workspaces keyed by the problem's pattern.
"""

from __future__ import annotations

import weakref
from collections import Counter, OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot
from kinesynth.robots.support import SupportPolygon, support_polygon
from kinesynth.solvers import rows
from kinesynth.solvers.qp import BACKENDS as QP_BACKENDS
from kinesynth.solvers.qp import QPProblem, QPResult, RowBlock, Status, WorkspaceCache, solve
from kinesynth.validation import (
    check_base_pose,
    check_bool,
    check_choice,
    check_count,
    check_names,
    check_nonnegative,
    check_posture,
    check_vector,
    describe,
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


#: QP backends: DAQP (dual active set, the default), OSQP (ADMM, persistent workspace), cvxpy (reference).
BACKENDS = tuple(QP_BACKENDS)

#: The most SQP iterations a request may ask for.
MAX_ITERATIONS_CAP = 100_000

#: Index of the collision distance block among the linearised QP's blocks (``row_blocks``).
COLLISION_BLOCK = 1

#: The kinds of work a request counts (``Request.work``, ``PostureResult.work``): evaluations (each with
#: its narrow phase), linearised QPs solved, those infeasible with the buffer and solved without it
#: (``consistent_buffer``), elastic QPs, rejected trust-region steps, and the evaluations spent on
#: second-order corrections.
WORK_KINDS = (
    "evaluations",
    "qps",
    "unbuffered_qps",
    "elastic_qps",
    "rejected_steps",
    "correction_evaluations",
)

#: Start states kept per robot (most recently used first out): an editor alternates between a few.
START_CACHE_SIZE = 8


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
    #: What the start posture gives (frame placements, support polygon, its evaluation), possibly shared
    #: with earlier requests from the same start (see ``start_state``).
    start: StartState | None = None
    #: Whether evaluations bound the distances of pairs from a reference evaluation (a nearby iterate,
    #: the start) to spare their narrow phase. False computes every pair near the activation distance
    #: from its bounding volumes alone; the results are the same (the reference path of the tests).
    reuse: bool = True
    #: Whether an infeasible start may be given up for a restart from the robot's reference posture
    #: (no start given, no fixed frames: ``project_posture``'s fallback), so that a restoration that has
    #: stalled ends early (``posture.STALLED``).
    restartable: bool = False
    #: What the request has cost so far, by kind (``WORK_KINDS``): deterministic counts for benchmarks.
    work: Counter[str] = field(default_factory=Counter)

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


@dataclass
class StartState:
    """What a request computes at its start posture, reused by the requests that follow from the same
    start with the same fixed frames, margins and balance (an editor's session): the fixed frames'
    target placements, the support polygon (shrunk by the balance margin) and, once computed, the
    evaluation at the start."""

    configuration: np.ndarray
    frame_targets: list[pin.SE3]
    support: SupportPolygon | None
    evaluation: Evaluation | None = None
    #: The linearised QP's row blocks at the start, by trust-region radius and held joints: they do not
    #: depend on the target (only the QP's gradient does).
    blocks: dict[tuple[float, bytes], list[RowBlock]] = field(default_factory=dict)


#: Start states per robot, keyed by start configuration, fixed frames, margin and balance margin.
_STARTS: weakref.WeakKeyDictionary[Robot, OrderedDict[tuple, StartState]] = weakref.WeakKeyDictionary()


def start_state(
    robot: Robot,
    configuration: np.ndarray,
    frame_ids: list[int],
    margin: float,
    balance_margin: float | None,
    reuse: bool = True,
) -> StartState:
    """The :class:`StartState` of ``configuration``: from the robot's cache when a request with the same
    start configuration, frame ids, margin and balance margin (None: no balance) made one, else computed
    (and, with ``reuse``, cached). Any change of these keys misses the cache, so a state is never stale."""
    key = (configuration.tobytes(), tuple(frame_ids), float(margin), balance_margin)
    cache = _STARTS.setdefault(robot, OrderedDict())
    if reuse and key in cache:
        cache.move_to_end(key)
        return cache[key]
    data = robot.update_kinematics(configuration[robot.q_index], base_of_robot(robot, configuration))
    frame_targets = [data.oMf[f].copy() for f in frame_ids]
    support = (
        None
        if balance_margin is None
        else support_polygon(robot.model, robot.collision_model, data, frame_ids).shrunk(balance_margin)
    )
    state = StartState(configuration.copy(), frame_targets, support)
    if reuse:
        cache[key] = state
        while len(cache) > START_CACHE_SIZE:
            cache.popitem(last=False)
    return state


def clear_start_states(robot: Robot) -> None:
    """Forget the cached start states of ``robot`` (they are keyed exactly, so this is never needed for
    correctness; it frees memory)."""
    _STARTS.pop(robot, None)


def start_evaluation(request: Request, configuration: np.ndarray) -> Evaluation:
    """The evaluation at ``configuration``: the start state's when it is the request's start (computed
    once per start state), else a fresh one."""
    state = request.start
    if state is None or not np.array_equal(configuration, state.configuration):
        return evaluate(request, configuration)
    if state.evaluation is None or not request.reuse:
        state.evaluation = evaluate(request, configuration)
    return state.evaluation


#: Persistent QP workspaces per robot, by problem pattern (OSQP's factorisation, DAQP's active set).
_WORKSPACES: weakref.WeakKeyDictionary[Robot, WorkspaceCache] = weakref.WeakKeyDictionary()


def workspace_cache(robot: Robot) -> WorkspaceCache:
    """The posture QP workspaces of ``robot``, shared by every request on it."""
    if robot not in _WORKSPACES:
        _WORKSPACES[robot] = WorkspaceCache()
    return _WORKSPACES[robot]


def clear_workspaces(robot: Robot) -> None:
    """Drop the posture QP workspaces of ``robot``: the next solves start cold. Warm-started solvers
    (DAQP's active set) may end a QP on another of its solutions, or call it infeasible at another step,
    depending on what was solved before; comparisons of two runs start both from here."""
    _WORKSPACES.pop(robot, None)


def resolve_frames(robot: Robot, fixed_frames: str | Sequence[str]) -> list[int]:
    """Frame ids of ``fixed_frames``: frame names, one name, or "feet" for the robot's soles."""
    if fixed_frames == "feet":
        if not robot.feet:
            raise InvalidInputError(f"robot {robot.name!r} has no feet to fix; give frame names instead")
        names = list(robot.feet)
    else:
        if fixed_frames is None or not isinstance(fixed_frames, str | Sequence):
            raise InvalidInputError(
                f'fixed_frames must be a frame name, a list of frame names or "feet", got '
                f"{type(fixed_frames).__name__} {describe(fixed_frames)}"
            )
        names = list(check_names(fixed_frames, "fixed_frames"))
    return [robot.frame_id(name) for name in names]


def check_weights(robot: Robot, weights: np.ndarray | None) -> np.ndarray:
    """Joint weights of the projection's objective: one finite positive number a joint (default 1)."""
    if weights is None:
        return np.ones(robot.nq)
    w = check_vector(weights, "weights", robot.nq, robot.joint_names)
    if np.any(w <= 0):
        j = int(np.flatnonzero(w <= 0)[0])
        raise InvalidInputError(
            f"weights[{j}] (joint {robot.joint_names[j]!r}) is {w[j]!r}; weights must be {robot.nq} finite "
            "positive numbers"
        )
    return w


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
    reuse: bool = True,
) -> tuple[Request, np.ndarray]:
    """Check every argument and return the request and the starting configuration.

    ``reuse``: take the start's frame placements, support polygon and evaluation from the robot's start
    cache when an earlier request from the same start made them (``start_state``)."""
    q_desired = check_posture(q_desired, robot.joint_names, "q_desired", robot.name)
    margin = check_nonnegative(margin, "margin", unit="m")
    backend = check_choice(backend, "backend", BACKENDS)
    max_iterations = check_count(max_iterations, "max_iterations", maximum=MAX_ITERATIONS_CAP)
    balance = check_bool(balance, "balance")
    balance_margin = check_nonnegative(balance_margin, "balance_margin", unit="m")
    w = check_weights(robot, weights)
    if base_pose is not None:
        base_pose = check_base_pose(base_pose)
    frame_ids = resolve_frames(robot, fixed_frames)
    if balance and not frame_ids:
        raise InvalidInputError("balance=True needs fixed_frames (the supporting feet)")
    free_base = bool(frame_ids) and robot.has_floating_base
    q_start = (
        np.clip(q_desired, robot.lower, robot.upper)
        if start is None
        else check_posture(start, robot.joint_names, "start", robot.name)
    )
    start_configuration = robot.to_configuration(q_start, base_pose)
    state = start_state(
        robot,
        start_configuration,
        frame_ids,
        float(margin),
        float(balance_margin) if balance else None,
        reuse,
    )
    target = robot.to_configuration(q_desired, base_pose)
    request = Request(
        robot,
        target,
        w,
        float(margin),
        robot.pair_margins(float(margin)),
        frame_ids,
        state.frame_targets,
        state.support,
        free_base,
        backend,
        int(max_iterations),
        None if held is None or not np.any(held) else np.asarray(held, dtype=bool),
        start=state,
        reuse=bool(reuse),
    )
    return request, start_configuration


def actuated(request: Request, configuration: np.ndarray) -> np.ndarray:
    return configuration[request.robot.q_index]


def base_of(request: Request, configuration: np.ndarray) -> np.ndarray | None:
    return base_of_robot(request.robot, configuration)


def base_of_robot(robot: Robot, configuration: np.ndarray) -> np.ndarray | None:
    return configuration[:7].copy() if robot.has_floating_base else None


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
    request.work["evaluations"] += 1
    q, base = actuated(request, configuration), base_of(request, configuration)
    if reference is None or not request.reuse:
        reference = None
    distances = robot.collision_distances(
        q, request.activation_distance, base, known_bounds, None if reference is None else reference.distances
    )
    data = robot.data
    errors = frame_errors(request, data)
    com_xy = pin.centerOfMass(robot.model, data, configuration)[:2].copy() if request.support else None
    robot.invalidate_kinematics()
    violations = list(limit_violations(robot, q))
    close = np.flatnonzero(distances.distance < request.pair_margins - DISTANCE_TOLERANCE)
    violations += [f"collision:{'|'.join(distances.pair_names[k])}" for k in close]
    violations += frame_violations(request, errors)
    if request.support is not None and not request.support.contains(com_xy, 1e-6):
        violations.append("balance:support_polygon")
    return Evaluation(configuration, distances, errors, com_xy, tuple(violations))


def frame_errors(request: Request, data: pin.Data) -> list[np.ndarray]:
    """log(M_f*⁻¹ M_f) (6,) of each fixed frame for the placements in ``data`` (kinematics done)."""
    return [
        pin.log6(target.actInv(data.oMf[f])).vector
        for f, target in zip(request.frame_ids, request.frame_targets, strict=True)
    ]


def frame_violations(request: Request, errors: list[np.ndarray]) -> list[str]:
    """The fixed frames whose ``errors`` exceed the position or rotation tolerance."""
    return [
        f"fixed_frame:{request.robot.model.frames[f].name}"
        for f, error in zip(request.frame_ids, errors, strict=True)
        if np.linalg.norm(error[:3]) > FRAME_POSITION_TOLERANCE
        or np.linalg.norm(error[3:]) > FRAME_ROTATION_TOLERANCE
    ]


def limit_violations(robot: Robot, q: np.ndarray) -> list[str]:
    below = [f"joint_limit:{robot.joint_names[i]}:lower" for i in np.flatnonzero(q < robot.lower)]
    return below + [f"joint_limit:{robot.joint_names[i]}:upper" for i in np.flatnonzero(q > robot.upper)]


def variable_columns(request: Request) -> np.ndarray:
    """Velocity indices of the QP variables: the base's six (when free) and the actuated joints."""
    return request.columns


def collision_rows(
    request: Request, evaluation: Evaluation, columns: np.ndarray, radius: float, slots: int = 0
) -> RowBlock:
    """The collision distance rows (:func:`kinesynth.solvers.rows.collision_distance`) of the pairs
    within the request's activation distance at ``evaluation``: each asks for margin +
    ``LINEARISATION_BUFFER``, and a pair short of it gains at most ``MAX_PUSH`` in one step."""
    return rows.collision_distance(
        request.robot,
        evaluation.configuration,
        evaluation.distances,
        request.pair_margins,
        columns,
        activation=request.activation_distance,
        radius=radius,
        buffer=LINEARISATION_BUFFER,
        max_push=MAX_PUSH,
        slots=slots,
    )


def consistent_buffer(request: Request, evaluation: Evaluation, problem: QPProblem) -> QPProblem | None:
    """The linearised QP without the buffer of the pairs that meet their margin: each such pair is asked
    for its margin (d + ∇d·dq ≥ margin, or not to come closer while it is within ``DISTANCE_TOLERANCE``
    below it) instead of margin + ``LINEARISATION_BUFFER``; the pairs that violate their margin are still
    pushed out. The step dq = 0 then meets every collision row but those of violated pairs, so a QP that
    was infeasible only because neighbouring links at their (capped) margins each ask the same joints
    for their buffer, in opposite directions, becomes feasible. Each row's target stays a property of
    its pair (not of the distance the pair happens to have), so the SQP's fixed point does not depend on
    its path. None when no row changes (the same QP)."""
    distances = evaluation.distances
    near = np.flatnonzero(distances.distance < request.activation_distance)
    margins, distance = request.pair_margins[near], distances.distance[near]
    met = distance >= margins - DISTANCE_TOLERANCE
    blocks = list(problem.blocks)
    block = blocks[COLLISION_BLOCK]
    lower = block.lower.copy()
    rows_lower = lower[: len(near)]
    rows_lower[met] = np.minimum(rows_lower[met], np.minimum(margins[met] - distance[met], 0.0))
    if np.array_equal(lower, block.lower):
        return None
    blocks[COLLISION_BLOCK] = RowBlock(
        block.A, lower, block.upper, block.names, soft=block.soft, pattern=block.pattern
    )
    return QPProblem(problem.P, problem.q, blocks)


def build_qp(request: Request, evaluation: Evaluation, radius: float = MAX_STEP) -> QPProblem:
    """The linearised QP at ``evaluation`` in the step dv (over ``variable_columns``): joint limits,
    collision distances (padded to a power of two of at least ``COLLISION_SLOTS`` rows), fixed frames
    and balance, stacked. At the start of a request from a cached start state the blocks are the
    state's, built once (only the gradient depends on the target)."""
    robot, columns = request.robot, request.columns
    n, n_base = len(columns), len(columns) - robot.nq
    q = actuated(request, evaluation.configuration)
    # Restoration (an infeasible iterate): the smallest step that satisfies the linearised rows, so that
    # the linearisation stays accurate; optimisation (a feasible iterate): the step towards the target.
    gradient = np.zeros(n)
    if not evaluation.violations:
        gradient[n_base:] = request.weights * (q - actuated(request, request.target))
    state = request.start
    if request.reuse and state is not None and evaluation is state.evaluation:
        key = (float(radius), b"" if request.held is None else request.held.tobytes())
        if key not in state.blocks:
            state.blocks[key] = row_blocks(request, evaluation, radius)
        return QPProblem(request.hessian, gradient, state.blocks[key])
    return QPProblem(request.hessian, gradient, row_blocks(request, evaluation, radius))


def row_blocks(request: Request, evaluation: Evaluation, radius: float) -> list[RowBlock]:
    """The row blocks of the linearised QP at ``evaluation`` (see ``build_qp``)."""
    robot, columns = request.robot, request.columns
    n, n_base = len(columns), len(columns) - robot.nq
    q = actuated(request, evaluation.configuration)
    near = int(np.count_nonzero(evaluation.distances.distance < request.activation_distance))
    slots = max(COLLISION_SLOTS, 1 << int(np.ceil(np.log2(max(near, 1)))))
    blocks = [
        rows.joint_limits(
            q,
            robot.lower,
            robot.upper,
            request.limit_names,
            radius=radius,
            width=n,
            first_column=n_base,
            inset=LIMIT_INSET,
            held=request.held,
        ),
        collision_rows(request, evaluation, columns, radius, slots),
    ]
    if request.frame_ids:
        blocks.append(
            rows.fixed_frames(
                robot,
                evaluation.configuration,
                request.frame_ids,
                request.frame_targets,
                evaluation.frame_errors,
                columns,
            )
        )
    if request.support is not None:
        blocks.append(
            rows.balance(robot, evaluation.configuration, request.support, evaluation.com_xy, columns)
        )
    return blocks


def solve_step(
    request: Request, evaluation: Evaluation, radius: float = MAX_STEP
) -> tuple[QPResult, QPProblem]:
    """One SQP step: the linearised QP; when that is infeasible, the same QP without the buffer of the
    pairs that meet their margin (``consistent_buffer``); when that is infeasible too, the l1 elastic
    relaxation of the first.

    From an infeasible iterate the linearised QP has the restoration objective (``build_qp``) and is
    usually feasible near the feasible set (until it first is not: ``Request.restore_exactly``); the
    elastic QP reduces the violation as far as the hard rows allow, and the step's ``conflicts`` name
    the relaxed rows it could not satisfy and the hard rows (joint limits, fixed frames) that hold it back.
    """
    problem = build_qp(request, evaluation, radius)
    cache = workspace_cache(request.robot)
    conflicts: tuple[str, ...] = ()
    if request.restore_exactly or not evaluation.violations:
        request.work["qps"] += 1
        solution = solve(problem, request.backend, cache, certify=False)
        if solution.status == Status.SOLVED:
            return solution, problem
        consistent = consistent_buffer(request, evaluation, problem)
        if consistent is not None:
            request.work["unbuffered_qps"] += 1
            solution = solve(consistent, request.backend, cache, certify=False)
            if solution.status == Status.SOLVED:
                return solution, consistent
        conflicts = solution.conflicts
        request.restore_exactly = request.restore_exactly and not evaluation.violations
    relaxed_problem = problem.elastic(ELASTIC_PENALTY, ELASTIC_CURVATURE)
    request.work["elastic_qps"] += 1
    relaxed = solve(relaxed_problem, request.backend, cache, certify=False)
    if relaxed.status != Status.SOLVED and request.backend == "osqp":
        relaxed = solve(relaxed_problem, "cvxpy")  # the interior-point reference is slower but never stalls
    if relaxed.status != Status.SOLVED:  # the hard rows alone conflict: name them from OSQP's certificate
        conflicts = conflicts or solve(problem, "osqp", cache).conflicts
        relaxed.conflicts = conflicts
        return relaxed, problem
    n, m = problem.n, problem.m
    x, y = relaxed.x[:n], relaxed.y[:m]
    step = QPResult(x, Status.SOLVED, relaxed.iterations, problem.objective(x), None, (), y, problem)
    stretched = relaxed_problem.stretched(relaxed.x)
    if stretched:
        holding = [name for name in step.active if not name.startswith(("collision", "balance"))]
        step.conflicts = tuple(dict.fromkeys(stretched + tuple(holding)))
    return step, problem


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
