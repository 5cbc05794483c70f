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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot, check_robot
from kinesynth.solvers.linearisation import (
    MAX_STEP,
    WORK_KINDS,
    Evaluation,
    Request,
    actuated,
    base_of,
    evaluate,
    frame_errors,
    limit_violations,
    make_request,
    solve_step,
    start_evaluation,
    variable_columns,
    violation,
    workspace_cache,
)
from kinesynth.solvers.qp import QPResult, Status
from kinesynth.validation import check_array, check_bool, check_names, check_posture

#: The trust region is not shrunk below this (rad): the iteration ends there.
MIN_STEP = 1e-3
#: Restoration gives up when its trust region falls below this (rad): the violation has stopped
#: falling, and the caller's fallback (a start from the robot's reference posture) is cheaper than
#: halving on.
MIN_RESTORATION_STEP = 0.02
#: A restoration whose accepted steps each keep more than this fraction of the violation, ``STALL_STEPS``
#: times in a row, has stalled: when the request may restart from the reference posture
#: (``Request.restartable``) it does so then, instead of halving the trust region down to
#: ``MIN_RESTORATION_STEP`` first.
STALLED = 0.9
STALL_STEPS = 2
#: A feasible iterate whose next SQP step is smaller than this (max-norm, rad) ends the iteration:
#: it is within about this distance of the projection.
STEP_TOLERANCE = 1e-4
#: A feasible step must lower the objective by this much (½ rad²) to be accepted.
OBJECTIVE_TOLERANCE = 1e-10
#: Second-order corrections tried after a step from a feasible iterate lands just outside.
CORRECTIONS = 3
#: A feasible iterate is final when its step would gain less than this fraction of the objective.
SETTLED = 1e-2
#: A request is returned as it is only when its fixed frames are within this of the start's (m, rad).
HELD_FRAME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class PostureResult:
    """What ``project_posture`` did.

    ``status``: "solved" (a verified feasible posture closest to the request), "infeasible" (the
    request cannot be met; ``q`` is the closest verified feasible posture reached and ``conflicts``
    names the constraints that conflict) or "max_iterations" (``q`` is verified feasible but the
    iteration had not settled). ``violations`` lists what the *requested* posture violated.
    ``min_distance`` and ``closest_pair`` are exact: the smallest signed distance over every active
    collision pair at ``q`` (coal's narrow phase), and that pair.
    """

    q: np.ndarray
    status: Status
    iterations: int
    min_distance: float
    closest_pair: tuple[str, str] | None
    active_constraints: tuple[str, ...]
    violations: tuple[str, ...]
    base_pose: np.ndarray | None = None
    conflicts: tuple[str, ...] = ()
    #: What the projection cost, by kind (``kinesynth.solvers.linearisation.WORK_KINDS``): evaluations,
    #: QPs, rejected steps, ... (deterministic counts, summed over a restart from the reference posture).
    work: Mapping[str, int] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == Status.SOLVED


# ---------------------------------------------------------------------------------------- the SQP
def step(request: Request, configuration: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Integrate the QP step on the configuration manifold; clamp the solver's last 1e-8 to the limits."""
    robot = request.robot
    velocity = np.zeros(robot.model.nv)
    velocity[variable_columns(request)] = x
    if request.held is not None:  # exactly zero, whatever the solver's tolerance
        velocity[robot.v_index[request.held]] = 0.0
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
    distances = exact_closest(request, evaluation)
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
        work={kind: request.work[kind] for kind in WORK_KINDS},
    )


def sqp(request: Request, start: np.ndarray) -> PostureResult:
    """Iterate linearised QPs from ``start`` inside a trust region (SQP).

    A step is accepted when it lowers the constraint violation or, from a feasible iterate, keeps it
    feasible and lowers the objective; otherwise the trust region halves. The iteration ends at a
    feasible iterate whose step vanishes or whose trust region has collapsed. Its first QP starts cold,
    so that the result does not depend on the requests solved before (warm starts only within a request).
    """
    workspace_cache(request.robot).forget_warm_starts()
    evaluation = start_evaluation(request, start)
    requested = requested_violations(request, start, evaluation)
    if np.array_equal(start, request.target):
        if not evaluation.violations:
            return result_from(request, evaluation, Status.SOLVED, 0, (), requested)
    else:
        reached = admissible_target(request, start, evaluation)
        if reached is not None:
            return result_from(request, reached, Status.SOLVED, 0, (), requested)
    radius, active = MAX_STEP, ()
    solution = QPResult(np.zeros(0), Status.SOLVED, 0, 0.0, (), (), np.zeros(0))
    rejected_last, stalled = False, 0
    for iteration in range(1, request.max_iterations + 1):
        solution, _ = solve_step(request, evaluation, radius)
        if solution.status != Status.SOLVED:
            return infeasible(request, evaluation, solution, iteration, requested)
        feasible = not evaluation.violations
        length = np.abs(solution.x).max(initial=0.0)
        if feasible and (length < STEP_TOLERANCE or settled(request, evaluation, solution)):
            return result_from(request, evaluation, Status.SOLVED, iteration, solution.active, requested)
        candidate = evaluate(
            request, step(request, evaluation.configuration, solution.x), reference=evaluation
        )
        if feasible and candidate.violations:
            candidate = corrected(request, candidate, radius)
        if accept(request, evaluation, candidate):
            if not feasible and candidate.violations and request.restartable:
                stall = violation(request, candidate) > STALLED * violation(request, evaluation)
                stalled = stalled + 1 if stall else 0
                if stalled >= STALL_STEPS:
                    return infeasible(request, candidate, solution, iteration, requested)
            evaluation, active = candidate, solution.active
            if length >= 0.99 * radius and not rejected_last:  # binding twice in a row: grow
                radius = min(2 * radius, MAX_STEP)
            rejected_last = False
            continue
        request.work["rejected_steps"] += 1
        if feasible and rejected_last:  # twice no better from a feasible iterate: it is as good as it gets
            return result_from(request, evaluation, Status.SOLVED, iteration, active, requested)
        radius, rejected_last = 0.5 * radius, True
        if feasible and radius < MIN_STEP:
            return result_from(request, evaluation, Status.SOLVED, iteration, active, requested)
        if not feasible and radius < MIN_RESTORATION_STEP:
            return infeasible(request, evaluation, solution, iteration, requested)
    if not evaluation.violations:
        return result_from(
            request, evaluation, Status.MAX_ITERATIONS, request.max_iterations, active, requested
        )
    return infeasible(request, evaluation, solution, request.max_iterations, requested)


def admissible_target(request: Request, start: np.ndarray, evaluation: Evaluation) -> Evaluation | None:
    """The evaluation of the request itself (held joints at their start values) when it is feasible and
    leaves the fixed frames where the start has them (within ``HELD_FRAME_TOLERANCE``): the projection's
    optimum (objective zero on every free joint); None otherwise. A request that moves a fixed frame,
    even within the verification tolerance, goes through the SQP, which puts the frame back (so that
    a session of edits, each from the last, does not drift by a tolerance per edit).

    Its distances are bounded from the start's (``evaluation``) less each pair's motion since, so that
    pairs an edit did not bring near skip the narrow phase; every pair within the activation distance
    is still computed exactly, and so is the reported closest pair (``result_from``).
    """
    target = request.target
    if request.held is not None:
        target = target.copy()
        columns = request.robot.q_index[request.held]
        target[columns] = start[columns]
    q, robot = actuated(request, target), request.robot
    if np.any(q < robot.lower) or np.any(q > robot.upper):
        return None
    if request.frame_ids:  # a moved fixed frame is found by kinematics alone, before any distance
        data = robot.update_kinematics(q, base_of(request, target))
        errors = frame_errors(request, data)
        if max((float(np.abs(error).max()) for error in errors), default=0.0) > HELD_FRAME_TOLERANCE:
            return None
    reached = evaluate(request, target, reference=evaluation)
    return None if reached.violations else reached


def corrected(request: Request, candidate: Evaluation, radius: float) -> Evaluation:
    """Second-order corrections: up to ``CORRECTIONS`` restoration steps from a candidate that the
    curvature of the constraints (a fixed frame's rotation, a distance) pushed just outside the feasible
    set, each kept only while it lowers the violation."""
    for _ in range(CORRECTIONS):
        solution, _ = solve_step(request, candidate, radius)
        if solution.status != Status.SOLVED:
            return candidate
        request.work["correction_evaluations"] += 1
        next_candidate = evaluate(
            request, step(request, candidate.configuration, solution.x), reference=candidate
        )
        if violation(request, next_candidate) >= violation(request, candidate) and next_candidate.violations:
            return candidate
        candidate = next_candidate
        if not candidate.violations:
            break
    return candidate


def settled(request: Request, evaluation: Evaluation, solution: QPResult) -> bool:
    """True when the step would lower the objective by less than a relative ``SETTLED`` of it."""
    current = objective(request, evaluation.configuration)
    q = actuated(request, evaluation.configuration) + solution.x[len(solution.x) - request.robot.nq :]
    gap = q - actuated(request, request.target)
    predicted = current - float(0.5 * np.sum(request.weights * gap * gap))
    return predicted < SETTLED * current + 1e-12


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
    request: Request, evaluation: Evaluation, solution: QPResult, iteration: int, requested: tuple[str, ...]
) -> PostureResult:
    """The SQP cannot go on: return the feasible iterate with status "infeasible", or raise."""
    conflicts = solution.conflicts or evaluation.violations or ("linearised QP could not be solved",)
    if evaluation.violations:
        raise InfeasibleError(
            f"robot {request.robot.name!r}: no feasible posture can be reached from the start "
            f"(still violated: {', '.join(evaluation.violations)}); conflicting constraints: {', '.join(conflicts)}",
            conflicts,
        )
    return result_from(request, evaluation, Status.INFEASIBLE, iteration, (), requested, conflicts)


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
    backend: str = "daqp",
    max_iterations: int = 50,
    balance_margin: float = 0.01,
    held_joints: Sequence[str] = (),
    reuse: bool = True,
) -> PostureResult:
    """Closest feasible posture to ``q_desired`` (limits, collisions ≥ ``margin`` m, fixed frames, balance).

    ``fixed_frames``: frame names held at their placement in the ``start`` posture (``"feet"`` for the
    robot's soles); ``start`` defaults to ``q_desired`` clipped to the limits. ``balance`` keeps the centre
    of mass over the fixed frames' support polygon shrunk by ``balance_margin``. Raises ``InfeasibleError``
    (naming the conflicting constraints) when no feasible posture can be reached from the start.
    ``held_joints``: joint names that keep their ``start`` value (the other joints are projected).
    ``reuse``: reuse what an earlier call from the same start computed (the fixed frames' placements,
    the support polygon, the start's distances) and bound the distances of later iterates from earlier
    ones to spare the narrow phase of pairs that cannot have come near; False recomputes everything
    (the same posture comes back, within 1e-9). A request that is itself feasible is returned as is.
    """
    robot = check_robot(robot)
    held = held_mask(robot, held_joints)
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
        held,
        check_bool(reuse, "reuse"),
    )
    request.restartable = start is None and not request.frame_ids
    try:
        return sqp(request, start_configuration)
    except InfeasibleError:
        if start is not None or request.frame_ids:
            raise
    # The clipped request is in a collision the local SQP cannot undo: approach the request from the
    # robot's own reference posture instead, which is feasible for the capped pair margins (held joints
    # keep their values).
    fallback = robot.posture(robot.clearest_posture)
    fallback[held] = actuated(request, start_configuration)[held]
    return sqp(request, robot.to_configuration(fallback, base_pose))


def exact_closest(request: Request, evaluation: Evaluation) -> CollisionDistances:
    """Distances at the evaluation whose closest pair is exact: the evaluation's own when its smallest
    distance is an exact one, otherwise with the narrow phase run for every pair whose lower bound is
    below the smallest exact distance (so that no pair can be closer than the one reported)."""
    distances = evaluation.distances
    exact = distances.distance[distances.exact]
    best_exact = float(exact.min()) if len(exact) else np.inf
    if not len(distances) or best_exact <= distances.distance[~distances.exact].min(initial=np.inf):
        return distances
    limit = best_exact + 1e-9 if len(exact) else None
    robot = request.robot
    return robot.collision_distances(
        actuated(request, evaluation.configuration),
        limit,
        base_of(request, evaluation.configuration),
        known_bounds=distances.distance,
    )


def held_mask(robot: Robot, held_joints: Sequence[str]) -> np.ndarray:
    """True at the actuated joints named in ``held_joints``."""
    names = check_names(held_joints, "held_joints", valid=robot.joint_names)
    mask = np.zeros(robot.nq, dtype=bool)
    mask[[robot.joint_index(name) for name in names]] = True
    return mask


def apply_edit(robot: Robot, q: np.ndarray, delta: np.ndarray, **options: object) -> PostureResult:
    """Project the edited posture ``q + delta``, starting (and holding fixed frames) at ``q``."""
    robot = check_robot(robot)
    q = check_posture(q, robot.joint_names, "q", robot.name)
    delta = check_posture(delta, robot.joint_names, "delta", robot.name)
    if "start" in options:
        raise InvalidInputError("apply_edit starts at q; start= is not one of its options")
    return project_posture(robot, q + delta, start=q, **options)


def project_postures(robot: Robot, postures: np.ndarray, **options: object) -> list[PostureResult]:
    """Project each row of ``postures`` (P, n); the QP workspaces are shared across the batch."""
    robot = check_robot(robot)
    postures = check_array(postures, "postures", shape=(None, robot.nq), labels=robot.joint_names)
    return [project_posture(robot, q, **options) for q in postures]
