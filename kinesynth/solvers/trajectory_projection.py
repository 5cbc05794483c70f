"""Trajectory projection: the closest feasible trajectory to a given one, all samples in one sparse QP.

    minimise   ½ Σ_t ‖x_t − x_t^in‖²_W + ½ λ Σ_t ‖Δ²(x − x^in)_t‖² + ρ Σ s + ½ μ ‖s‖²
    subject to lower ≤ x_t ≤ upper,
               |x_{t+1} − x_t| ≤ max(v_max (t_{t+1} − t_t), |x_{t+1}^in − x_t^in|)   (step bounds),
               d_k,t + n_k,tᵀ(J_p2 − J_p1)(x_t − x_t^k) + s_k,t ≥ margin   for pairs near at sample t,

linearised at x^k and iterated (SQP) until every sample verifies against coal's true distances. The
problem is stacked from the row families of :mod:`kinesynth.solvers.rows` and solved in the QP layer,
segment by segment, through workspaces cached by pattern. The collision rows are elastic (slacks s ≥ 0, priced far above any motion) so that every QP is feasible;
the verification, not the QP, decides. Smoothness acts on the correction x − x^in only, so a feasible
input comes back unchanged. All matrices are banded over time: the cost grows linearly with the number
of samples. The base of a floating-base robot is held at ``base_pose``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot, check_robot
from kinesynth.solvers import linearisation, posture, rows
from kinesynth.solvers.qp import BACKENDS, QPProblem, RowBlock, Status, WorkspaceCache, solve
from kinesynth.trajectory import Trajectory
from kinesynth.validation import (
    check_choice,
    check_count,
    check_nonnegative,
    check_posture,
    check_vector,
    describe,
)

#: Samples within this many of a violating one are free in a step; the others stay as they are.
WINDOW = 20
#: A sample whose correction is below this (rad) keeps its previous positions exactly (and distances).
STILL = 1e-9
#: The step bounds hold to this relative tolerance (the QP solver's): a returned step is at most
#: (1 + STEP_BOUND_RTOL) × max(v_max Δt, the input's own step) + 1e-12 rad.
STEP_BOUND_RTOL = 1e-6
#: Segment QP workspaces per robot, by problem pattern (a segment's pattern recurs over SQP iterations).
_WORKSPACES: weakref.WeakKeyDictionary[Robot, WorkspaceCache] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class TrajectoryResult:
    """What ``project_trajectory`` did: the verified trajectory and where the constraints bind.

    ``min_distance`` (T,): per sample, a proven lower bound on the smallest distance between the active
    collision pairs (m); exact for the samples whose closest pair is within the margin plus the
    activation distance, a bound (sweep or bounding spheres) elsewhere. ``velocity_exceedance``: per
    joint whose output moves faster than its velocity limit somewhere (possible only where the input
    itself did: see :func:`project_trajectory`), the largest ratio of speed to limit.
    """

    trajectory: Trajectory
    status: Status
    iterations: int
    min_distance: np.ndarray
    worst_violations: tuple[str, ...]
    active_constraints: tuple[str, ...]
    changed_samples: int
    velocity_exceedance: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == Status.SOLVED


@dataclass
class Problem:
    """The fixed part of the projection: input, weights, bounds and the per-sample request."""

    robot: Robot
    times: np.ndarray
    reference: np.ndarray
    weights: np.ndarray
    smoothness: float
    step_bound: np.ndarray
    request: linearisation.Request
    #: The input positions over the robot's joints, before clipping to the limits.
    original: np.ndarray
    #: Joints that keep their input positions (True where held); the QP moves only the others.
    held: np.ndarray
    #: The QP backend of the segment QPs.
    backend: str = "osqp"

    @property
    def shape(self) -> tuple[int, int]:
        return self.reference.shape

    @cached_property
    def configuration_template(self) -> np.ndarray:
        """The full configuration of every sample but for its joints: the base at the request's pose
        (checked once here, not at each sample)."""
        request = self.request
        return self.robot.to_configuration(self.reference[0], linearisation.base_of(request, request.target))


def joint_columns(robot: Robot, traj: Trajectory) -> np.ndarray:
    """Positions of the trajectory's joints in the robot's postures (all joints are required)."""
    missing = sorted(set(robot.joint_names) - set(traj.joint_names))
    if missing:
        raise InvalidInputError(
            f"trajectory lacks joints {missing[:5]} of robot {robot.name!r}; it must name all {robot.nq} joints"
        )
    unknown = sorted(set(traj.joint_names) - set(robot.joint_names))
    if unknown:
        raise InvalidInputError(
            f"trajectory names joints {unknown[:5]} that robot {robot.name!r} does not have"
        )
    return np.array([traj.joint_names.index(name) for name in robot.joint_names])


def make_problem(
    robot: Robot,
    traj: Trajectory,
    margin: float,
    smoothness: float,
    weights: np.ndarray | None,
    base_pose: np.ndarray | None,
    held: np.ndarray | None = None,
    backend: str = "osqp",
) -> Problem:
    """Check every argument and return the fixed part of the projection."""
    if not isinstance(traj, Trajectory):
        raise InvalidInputError(
            f"traj must be a kinesynth Trajectory, got {type(traj).__name__} {describe(traj)}"
        )
    if traj.n_samples < 2:
        raise InvalidInputError("project_trajectory needs a trajectory of at least 2 samples")
    smoothness = check_nonnegative(smoothness, "smoothness")
    backend = check_choice(backend, "backend", tuple(BACKENDS))
    positions = traj.positions[:, joint_columns(robot, traj)]
    clipped = np.clip(positions, robot.lower, robot.upper)
    steps = np.abs(np.diff(clipped, axis=0))
    allowed = robot.velocity_limit * np.diff(traj.times)[:, None]
    request, _ = linearisation.make_request(
        robot, clipped[0], None, margin, (), False, weights, base_pose, "osqp", 1, 0.0
    )
    return Problem(
        robot,
        traj.times.copy(),
        clipped,
        request.weights,
        smoothness,
        np.maximum(allowed, steps),
        request,
        positions,
        np.zeros(robot.nq, dtype=bool) if held is None else held,
        backend,
    )


#: Per sample, evaluations at trial positions of rejected steps (their collision rows join the next QPs).
Cuts = dict[int, list[linearisation.Evaluation]]
#: The SQP stops when ``STALL_ITERATIONS`` iterations have not cut the total violation below
#: ``STALL_FACTOR`` of what it was.
STALL_ITERATIONS = 4
STALL_FACTOR = 0.5
#: The most cuts kept per sample (the latest).
MAX_CUTS = 4


@dataclass(frozen=True)
class Screened:
    """A sample cleared without the narrow phase: within the limits, and every pair's distance at least
    ``bounds``, carried over from the previous sample minus how far the pair can have moved since."""

    bounds: np.ndarray
    violations: tuple[str, ...] = ()


def lower_bounds(evaluation: linearisation.Evaluation | Screened) -> np.ndarray:
    return evaluation.bounds if isinstance(evaluation, Screened) else evaluation.distances.distance


def full_evaluation(
    problem: Problem,
    q: np.ndarray,
    bounds: np.ndarray | None = None,
    reference: linearisation.Evaluation | Screened | None = None,
) -> linearisation.Evaluation:
    """The sample's true constraint values, exact up to the activation distance; pairs that the sweep
    ``bounds``, or a ``reference`` evaluation less each pair's motion since, already place beyond it
    skip the narrow phase."""
    configuration = problem.configuration_template.copy()
    configuration[problem.robot.q_index] = q
    known = reference if isinstance(reference, linearisation.Evaluation) else None
    return linearisation.evaluate(problem.request, configuration, bounds, known)


def evaluate_samples(
    problem: Problem,
    positions: np.ndarray,
    previous: list | None,
    moved: np.ndarray,
    previous_positions: np.ndarray | None = None,
) -> list:
    """Per-sample evaluations; samples that did not move reuse the previous ones.

    A sample at the same positions as the one before shares its evaluation. A sample is screened when a
    known set of distance bounds, less the pair sweep times the joint change, keeps every pair above its
    margin (|Δd| ≤ |Δq| · sweep): the bounds of the sample before it, or this sample's own before the
    step moved it. Otherwise it is evaluated fully, the narrow phase spared for the pairs that those
    bounds, or its own evaluation before the step less each pair's motion since, place beyond the
    activation distance.
    """
    robot = problem.robot
    required = problem.request.pair_margins - linearisation.DISTANCE_TOLERANCE
    todo = np.ones(len(positions), dtype=bool) if previous is None else np.asarray(moved, dtype=bool)
    drift = sweep_drift(robot, positions, todo)
    own = None
    if previous is not None and previous_positions is not None:
        own = np.abs(positions - previous_positions)[todo] @ robot.pair_sweep
    rank = np.cumsum(todo) - 1  # row of each sample in drift and own
    within = np.all((positions >= robot.lower) & (positions <= robot.upper), axis=1)
    repeated = np.concatenate([[False], np.all(positions[1:] == positions[:-1], axis=1)])
    out: list = []
    for t, q in enumerate(positions):
        if not todo[t]:
            out.append(previous[t])  # type: ignore[index]
            continue
        if repeated[t]:
            out.append(out[t - 1])  # the same positions: the same distances, limits and violations
            continue
        bounds = lower_bounds(out[t - 1]) - drift[rank[t]] if t > 0 else np.full(len(required), -np.inf)
        if own is not None:
            bounds = np.maximum(bounds, lower_bounds(previous[t]) - own[rank[t]])  # type: ignore[index]
        if within[t] and np.all(bounds >= required):
            out.append(Screened(bounds))
        else:
            out.append(full_evaluation(problem, q, bounds, None if previous is None else previous[t]))
    return out


def sweep_drift(robot: Robot, positions: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """For the selected samples t, |q_t − q_(t−1)| · pair_sweep: how far each pair's distance can have
    changed since the sample before (zero for the first sample)."""
    steps = np.abs(np.diff(positions, axis=0, prepend=positions[:1]))[rows]
    drift = np.zeros((len(steps), robot.pair_sweep.shape[1]))
    moving = np.flatnonzero(steps.any(axis=1))  # samples at rest (often most of them) drift by zero
    drift[moving] = steps[moving] @ robot.pair_sweep
    return drift


def detailed(problem: Problem, positions: np.ndarray, evaluations: list, samples: range) -> None:
    """Replace screened samples in ``samples`` by full evaluations (their collision rows are needed)."""
    reach = problem.request.activation_distance
    for t in samples:
        evaluation = evaluations[t]
        if isinstance(evaluation, Screened) and evaluation.bounds.min(initial=np.inf) < reach:
            evaluations[t] = full_evaluation(problem, positions[t], evaluation.bounds)


def collision_block(
    problem: Problem, positions: np.ndarray, evaluations: list, samples: range, cuts: Cuts | None = None
) -> RowBlock:
    """Stacked linearised collision rows of the ``samples`` (block diagonal over time, soft): each
    sample's rows at its current positions, and those of its ``cuts`` (rows linearised at rejected trial
    positions q_c, shifted to the current q: d_c + g_c·(q + δ − q_c) ≥ margin)."""
    n = problem.shape[1]
    width = len(samples) * n
    columns = linearisation.variable_columns(problem.request)
    blocks, offsets, lowers, names = [], [], [], []
    for i, t in enumerate(samples):
        # ``detailed`` ran first: a sample still screened has every pair beyond the activation distance.
        here = [] if isinstance(evaluations[t], Screened) else [evaluations[t]]
        for evaluation in here + list(() if cuts is None else cuts.get(t, ())):
            block = linearisation.collision_rows(problem.request, evaluation, columns, linearisation.MAX_STEP)
            if not block.shape[0]:
                continue
            shift = positions[t] - linearisation.actuated(problem.request, evaluation.configuration)
            blocks.append(block.A)
            offsets.append(i * n)
            lowers.append(block.lower - block.A @ shift)
            names += [f"sample {t}: {name}" for name in block.names]
    if not blocks:
        return RowBlock(sp.csr_matrix((0, width)), np.zeros(0), np.zeros(0), (), soft=True)
    # One sparse matrix from all the dense per-sample blocks, each placed at its sample's columns.
    row_index = np.concatenate([np.repeat(np.arange(len(b)), n) for b in blocks])
    row_index += np.repeat(np.cumsum([0] + [len(b) for b in blocks[:-1]]), [b.size for b in blocks])
    col_index = np.concatenate(
        [np.tile(np.arange(n), len(b)) + o for b, o in zip(blocks, offsets, strict=True)]
    )
    values = np.concatenate([b.ravel() for b in blocks])
    nonzero = values != 0.0  # joints outside both bodies' chains
    matrix = sp.csr_matrix(
        (values[nonzero], (row_index[nonzero], col_index[nonzero])), shape=(len(names), width)
    )
    return RowBlock(matrix, np.concatenate(lowers), np.inf, names, soft=True)


def segments(flags: np.ndarray, window: int) -> list[range]:
    """Contiguous runs of samples within ``window`` samples of a flagged one."""
    near = np.convolve(flags.astype(float), np.ones(2 * window + 1))[window : window + len(flags)] > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
    return [range(start, stop) for start, stop in zip(edges[::2], edges[1::2], strict=True)]


@dataclass(frozen=True)
class SegmentQP:
    """The QP of one segment in δ (F·n), over the segment's ``joints`` only: closeness and smoothness
    cost, joint limits, step bounds and (soft) collision rows, to be solved in its elastic form."""

    problem: QPProblem
    joints: np.ndarray


def segment_joints(problem: Problem, positions: np.ndarray, C: sp.csr_matrix, extended: range) -> np.ndarray:
    """The joints a segment's QP must move: those in a collision row, or already corrected.

    The objective, limits and velocity rows are separate per joint; only collision rows couple joints.
    A joint outside every collision row and with no correction yet sits at its optimum, zero
    correction (its input steps are within the velocity bounds, which are never tighter than them),
    so it is left out of the QP. Held joints never enter it.
    """
    used = np.zeros(problem.shape[1], dtype=bool)
    used[np.unique(C.indices % problem.shape[1])] = True
    window = slice(extended.start, extended.stop)
    used |= np.any(positions[window] != problem.reference[window], axis=0)
    return np.flatnonzero(used & ~problem.held)


def build_qp(
    problem: Problem,
    positions: np.ndarray,
    evaluations: list,
    radius: float,
    free: range,
    cuts: Cuts | None = None,
) -> SegmentQP:
    """The sparse QP for the ``free`` samples around ``positions``, stacked from the row families.

    The samples just outside ``free`` stay fixed and enter the smoothness and velocity rows as
    constants, so that separate segments are independent problems.
    """
    T, n_all = problem.shape
    robot = problem.robot
    extended = range(max(free.start - 1, 0), min(free.stop + 1, T))
    E, F = len(extended), len(free)
    detailed(problem, positions, evaluations, free)
    collisions = collision_block(problem, positions, evaluations, free, cuts)
    joints = segment_joints(problem, positions, collisions.A, extended)
    n = len(joints)
    C = collisions.A[:, (np.arange(F)[:, None] * n_all + joints).ravel()]
    window = positions[extended.start : extended.stop][:, joints]
    select = rows.sample_selection(E, F, extended.start - free.start, n)
    offset = (window - problem.reference[extended.start : extended.stop][:, joints]).ravel()
    closeness = sp.kron(sp.identity(F), sp.diags(problem.weights[joints]))
    smooth_P, smooth_q = rows.smoothness_cost(offset, select, E, n, problem.smoothness)
    joint_names = [robot.joint_names[j] for j in joints]
    flat = positions[free.start : free.stop][:, joints].ravel()
    limits = rows.joint_limits(
        flat,
        np.tile(robot.lower[joints], F),
        np.tile(robot.upper[joints], F),
        [f"sample {t}: joint_limit:{j}" for t in free for j in joint_names],
        radius=radius,
        width=F * n,
        sparse=True,
    )
    velocity = rows.step_bounds(
        window,
        problem.step_bound[extended.start : extended.stop - 1][:, joints],
        select,
        [f"sample {t}: velocity:{j}" for t in extended[:-1] for j in joint_names],
    )
    collision_rows = RowBlock(C, collisions.lower, collisions.upper, collisions.names, soft=True)
    qp = QPProblem(
        closeness + smooth_P, closeness @ (select.T @ offset) + smooth_q, [limits, velocity, collision_rows]
    )
    return SegmentQP(qp, joints)


def segment_cache(robot: Robot) -> WorkspaceCache:
    """The segment QP workspaces of ``robot`` (reused when a segment's pattern recurs)."""
    if robot not in _WORKSPACES:
        _WORKSPACES[robot] = WorkspaceCache()
    return _WORKSPACES[robot]


def solve_step(
    problem: Problem,
    positions: np.ndarray,
    evaluations: list,
    radius: float,
    flags: np.ndarray,
    cuts: Cuts | None = None,
) -> tuple[np.ndarray, tuple[str, ...]]:
    """One SQP step: the correction δ (T, n), solved segment by segment around the flagged samples
    (each in its elastic form, collision rows relaxed), and the names of the rows it leaves active."""
    delta = np.zeros(problem.shape)
    active: list[str] = []
    cache = segment_cache(problem.robot)
    for free in segments(flags, WINDOW):
        segment = build_qp(problem, positions, evaluations, radius, free, cuts)
        if not len(segment.joints):
            continue
        relaxed = segment.problem.elastic(linearisation.ELASTIC_PENALTY, linearisation.ELASTIC_CURVATURE)
        result = solve(relaxed, problem.backend, cache)
        if result.status == Status.FAILED and problem.backend == "osqp":
            result = solve(relaxed, "cvxpy")  # ADMM ran out of iterations; the interior point never stalls
        if result.status != Status.SOLVED:
            raise InfeasibleError(
                f"the trajectory QP of samples {free.start}-{free.stop - 1} could not be solved "
                f"({problem.backend}: {result.status}); conflicting rows: {', '.join(result.conflicts[:6]) or 'unknown'}",
                result.conflicts,
            )
        correction = result.x[: len(free) * len(segment.joints)].reshape(len(free), -1)
        delta[free.start : free.stop, segment.joints] = correction
        active += [name for name in result.active if not name.startswith("slack:")]
    return delta, tuple(active)


def sample_flags(problem: Problem, positions: np.ndarray, evaluations: list) -> np.ndarray:
    """Samples that violate something (limits, distances, or a velocity bound to a neighbour)."""
    flags = np.array([bool(e.violations) for e in evaluations])
    over = np.abs(np.diff(positions, axis=0)) > problem.step_bound * (1 + STEP_BOUND_RTOL) + 1e-12
    fast = over.any(axis=1)
    flags[:-1] |= fast
    flags[1:] |= fast
    return flags


def verify(problem: Problem, positions: np.ndarray, evaluations: list) -> list[str]:
    """Every violated limit, velocity bound and distance, by sample."""
    robot = problem.robot
    found = [f"sample {t}: {v}" for t, e in enumerate(evaluations) for v in e.violations]
    over = np.argwhere(
        np.abs(np.diff(positions, axis=0)) > problem.step_bound * (1 + STEP_BOUND_RTOL) + 1e-12
    )
    found += [f"sample {t}: velocity:{robot.joint_names[j]}" for t, j in over]
    return found


def total_violation(problem: Problem, evaluations: list) -> float:
    return sum(
        linearisation.violation(problem.request, e) for e in evaluations if not isinstance(e, Screened)
    )


def sqp(problem: Problem, max_iterations: int) -> tuple[np.ndarray, list, list[str], tuple[str, ...], int]:
    """Trust-region SQP over all samples from the (clipped) input; accepts steps that lower the violation.

    A rejected step leaves cuts for the samples it left in violation: the collision rows at its trial
    positions join the following QPs of the sample until a step is accepted, so that a pair the step
    brought into contact, or a distance that grew less than its linearisation promised (faces sliding on
    faces, a kink where the closest features change), constrains the next, shorter step too. A distance
    between convex bodies is concave across such kinks, where each linearisation over-estimates it: the
    bundle of them is the closer model.
    """
    robot = problem.robot
    positions = problem.reference.copy()
    evaluations = evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    violations = verify(problem, positions, evaluations)
    active: tuple[str, ...] = ()
    cuts: Cuts = {}
    iteration, radius = 0, linearisation.MAX_STEP
    progress = [total_violation(problem, evaluations)]  # the violation after each iteration
    while violations and iteration < max_iterations and radius >= posture.MIN_STEP and not stalled(progress):
        iteration += 1
        flags = sample_flags(problem, positions, evaluations)
        delta, step_active = solve_step(problem, positions, evaluations, radius, flags, cuts)
        moved = np.abs(delta).max(axis=1) > STILL
        candidate = np.where(moved[:, None], np.clip(positions + delta, robot.lower, robot.upper), positions)
        candidate_evaluations = evaluate_samples(problem, candidate, evaluations, moved, positions)
        candidate_violations = verify(problem, candidate, candidate_evaluations)
        candidate_total = total_violation(problem, candidate_evaluations)
        if not candidate_violations or candidate_total < progress[-1]:  # progress[-1]: the current total
            positions, evaluations, violations = candidate, candidate_evaluations, candidate_violations
            active = step_active
            radius = min(2 * radius, linearisation.MAX_STEP)
            cuts = {}
            progress.append(candidate_total)
        else:  # the linearisation was too optimistic: a smaller trust region, and the trial's rows
            radius *= 0.5
            add_cuts(problem, cuts, candidate_evaluations, moved)
            progress.append(progress[-1])
    return positions, evaluations, violations, active, iteration


def stalled(progress: list[float]) -> bool:
    """Whether the last ``STALL_ITERATIONS`` iterations together cut the violation by less than
    ``STALL_FACTOR`` (the SQP is then crawling, and the fallback decides sooner)."""
    if len(progress) <= STALL_ITERATIONS:
        return False
    return progress[-1] > STALL_FACTOR * progress[-1 - STALL_ITERATIONS]


def violates(problem: Problem, evaluation: linearisation.Evaluation | Screened) -> bool:
    """Whether a sample's evaluation has a pair closer than its margin (beyond the tolerance)."""
    if isinstance(evaluation, Screened):
        return False
    required = problem.request.pair_margins - linearisation.DISTANCE_TOLERANCE
    return bool(np.any(evaluation.distances.distance < required))


def add_cuts(problem: Problem, cuts: Cuts, evaluations: list, moved: np.ndarray) -> None:
    """Keep the evaluations of the moved samples that violate a distance there (the latest ``MAX_CUTS``)."""
    for t in np.flatnonzero(moved):
        if violates(problem, evaluations[t]):
            cuts[int(t)] = [*cuts.get(int(t), []), evaluations[t]][-MAX_CUTS:]


def sample_by_sample(problem: Problem) -> tuple[np.ndarray, list, list[str]]:
    """Fallback: project each sample starting from the previous projected one (a continuation, so the
    path stays continuous and never tunnels through the body)."""
    robot, request = problem.robot, problem.request
    options = {
        "margin": request.margin,
        "weights": request.weights,
        "held_joints": [robot.joint_names[j] for j in np.flatnonzero(problem.held)],
    }
    base = linearisation.base_of(request, request.target)
    if base is not None:
        options["base_pose"] = base
    previous = posture.project_posture(robot, problem.reference[0], **options).q
    positions = [previous]
    for q in problem.reference[1:]:
        previous = posture.project_posture(robot, q, start=previous, **options).q
        positions.append(previous)
    positions = np.array(positions)
    evaluations = evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    return positions, evaluations, verify(problem, positions, evaluations)


def project_trajectory(
    robot: Robot,
    traj: Trajectory,
    margin: float = 0.01,
    *,
    smoothness: float = 10.0,
    weights: np.ndarray | None = None,
    base_pose: np.ndarray | None = None,
    max_iterations: int = 30,
    backend: str = "osqp",
) -> TrajectoryResult:
    """Closest trajectory to ``traj`` (same times) within limits, step bounds and collision margins.

    One sparse QP over all samples (``backend``: "osqp" by default, "daqp" or "cvxpy"), iterated; when
    that stalls (deep penetrations, faces sliding on faces), each sample is projected in turn from the
    previous one. What is enforced and verified on every returned sample: the joint limits, coal's
    distances (every active pair at least ``margin``, capped at the pair's clearance in the robot's
    named postures), and between consecutive samples a step bound per joint of
    max(v_max Δt, the input's own step after clipping to the limits): the output is never faster than
    the velocity limit *or* than the input, whichever is larger, to a relative ``STEP_BOUND_RTOL``
    (1e-6, the QP's tolerance). Where the input itself exceeds a
    velocity limit, the output may too; ``velocity_exceedance`` then names those joints and their
    largest speed-to-limit ratio (time the output with ``time_parameterize`` to meet the limits).
    Accelerations are not bounded. ``InfeasibleError`` (naming the samples and constraints still
    violated) when neither the QP nor the fallback reaches all of that.
    """
    robot = check_robot(robot)
    max_iterations = check_count(max_iterations, "max_iterations", maximum=linearisation.MAX_ITERATIONS_CAP)
    problem = make_problem(robot, traj, margin, smoothness, weights, base_pose, backend=backend)
    return solve_problem(problem, max_iterations)


def project_motion(
    robot: Robot,
    motion: Trajectory,
    *,
    hold: np.ndarray | str | None = None,
    margin: float = 0.01,
    smoothness: float = 10.0,
    weights: np.ndarray | None = None,
    base_pose: np.ndarray | None = None,
    max_iterations: int = 30,
    backend: str = "osqp",
) -> TrajectoryResult:
    """Project ``motion``, which may name only some of the robot's joints, with every other joint held.

    The joints ``motion`` does not name stay at their value in ``hold`` (a posture over all of the
    robot's joints, or the name of one of its postures; default ``"neutral"``) for the whole motion:
    they are constants of the projection, not variables, so the returned motion is feasible with them
    exactly there. ``weights`` (optional) has one entry per joint of ``motion``. Otherwise as
    :func:`project_trajectory`; the result's trajectory names ``motion``'s joints in its order.
    """
    robot = check_robot(robot)
    if not isinstance(motion, Trajectory):
        raise InvalidInputError(f"motion must be a kinesynth Trajectory, got {type(motion).__name__}")
    for name in motion.joint_names:
        robot.joint_index(name)  # raises naming an unknown joint
    held_posture = held_values(robot, hold)
    columns = np.array([robot.joint_index(name) for name in motion.joint_names], dtype=int)
    positions = np.tile(held_posture, (motion.n_samples, 1))
    positions[:, columns] = motion.positions
    held = np.ones(robot.nq, dtype=bool)
    held[columns] = False
    full_weights = None
    if weights is not None:
        full_weights = np.ones(robot.nq)
        full_weights[columns] = check_vector(weights, "weights", len(columns), motion.joint_names)
    full = Trajectory(motion.times, positions, robot.joint_names)
    max_iterations = check_count(max_iterations, "max_iterations", maximum=linearisation.MAX_ITERATIONS_CAP)
    problem = make_problem(robot, full, margin, smoothness, full_weights, base_pose, held, backend)
    result = solve_problem(problem, max_iterations)
    return replace(result, trajectory=result.trajectory.select(motion.joint_names))


def held_values(robot: Robot, hold: np.ndarray | str | None) -> np.ndarray:
    """The posture ``project_motion`` holds the unnamed joints at: within the limits, finite."""
    posture_value = (
        robot.posture("neutral" if hold is None else hold) if isinstance(hold, str | None) else hold
    )
    values = check_posture(posture_value, robot.joint_names, "hold", robot.name)
    outside = np.flatnonzero((values < robot.lower) | (values > robot.upper))
    if len(outside):
        j = outside[0]
        raise InvalidInputError(
            f"hold puts joint {robot.joint_names[j]!r} at {values[j]!r}, outside its limits "
            f"[{robot.lower[j]!r}, {robot.upper[j]!r}]; a held joint must be within its limits"
        )
    return values


def solve_problem(problem: Problem, max_iterations: int) -> TrajectoryResult:
    """The SQP over all samples, the sample-by-sample fallback, and the verified result."""
    robot = problem.robot
    positions, evaluations, violations, active, iteration = sqp(problem, max_iterations)
    if violations:
        positions, evaluations, violations = sample_by_sample(problem)
        active = ()
    if violations:
        raise InfeasibleError(
            f"robot {robot.name!r}: trajectory still infeasible after {iteration} iterations: "
            f"{', '.join(violations[:6])}{' ...' if len(violations) > 6 else ''}",
            tuple(violations),
        )
    output = Trajectory(problem.times, positions, robot.joint_names)
    changed = int((np.abs(positions - problem.original).max(axis=1) > STILL).sum())
    return TrajectoryResult(
        trajectory=output,
        status=Status.SOLVED,
        iterations=iteration,
        min_distance=np.array(
            [
                lower_bounds(e).min(initial=np.inf) if isinstance(e, Screened) else e.distances.min_distance
                for e in evaluations
            ]
        ),
        worst_violations=(),
        active_constraints=active,
        changed_samples=changed,
        velocity_exceedance=velocity_exceedance(robot, problem.times, positions),
    )


def velocity_exceedance(robot: Robot, times: np.ndarray, positions: np.ndarray) -> dict[str, float]:
    """Per joint that steps faster than its velocity limit somewhere, the largest speed-to-limit ratio."""
    speed = np.abs(np.diff(positions, axis=0)) / np.diff(times)[:, None]
    limit = np.asarray(robot.velocity_limit, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(limit > 0, speed / limit, np.where(speed > 0, np.inf, 0.0)).max(axis=0, initial=0.0)
    return {robot.joint_names[j]: float(ratio[j]) for j in np.flatnonzero(ratio > 1.0 + 1e-9)}
