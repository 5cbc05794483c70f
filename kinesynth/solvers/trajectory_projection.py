"""Trajectory projection: the closest feasible trajectory to a given one, all samples in one sparse QP.

    minimise   ½ Σ_t ‖x_t − x_t^in‖²_W + ½ λ Σ_t ‖Δ²(x − x^in)_t‖² + ρ Σ s + ½ μ ‖s‖²
    subject to lower ≤ x_t ≤ upper,
               |x_{t+1} − x_t| ≤ v_max (t_{t+1} − t_t)                (never faster than the input was),
               d_k,t + n_k,tᵀ(J_p2 − J_p1)(x_t − x_t^k) + s_k,t ≥ margin   for pairs near at sample t,

linearised at x^k and iterated (SQP) until every sample verifies against coal's true distances. The
collision rows are elastic (slacks s ≥ 0, priced far above any motion) so that every QP is feasible;
the verification, not the QP, decides. Smoothness acts on the correction x − x^in only, so a feasible
input comes back unchanged. All matrices are banded over time: the cost grows linearly with the number
of samples. The base of a floating-base robot is held at ``base_pose``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import osqp
import scipy.sparse as sp

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers import linearisation, posture
from kinesynth.solvers.qp import OSQP_SETTINGS
from kinesynth.trajectory import Trajectory
from kinesynth.validation import check_posture, check_vector

#: Price (linear, quadratic) of one metre of collision-row violation in the elastic QP.
SLACK_PRICE = (1e2, 1e4)
#: The all-samples QP is large: a looser tolerance (polishing still refines the active set); the
#: verification against true distances, not the QP's accuracy, decides feasibility.
TRAJECTORY_SETTINGS = {**OSQP_SETTINGS, "eps_abs": 1e-5, "eps_rel": 1e-5}
#: Samples within this many of a violating one are free in a step; the others stay as they are.
WINDOW = 20
#: A sample whose correction is below this (rad) keeps its previous positions exactly (and distances).
STILL = 1e-9
STATUS_SOLVED = "solved"


@dataclass(frozen=True)
class TrajectoryResult:
    """What ``project_trajectory`` did: the verified trajectory and where the constraints bind."""

    trajectory: Trajectory
    status: str
    iterations: int
    min_distance: np.ndarray
    worst_violations: tuple[str, ...]
    active_constraints: tuple[str, ...]
    changed_samples: int

    @property
    def success(self) -> bool:
        return self.status == STATUS_SOLVED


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

    @property
    def shape(self) -> tuple[int, int]:
        return self.reference.shape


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
) -> Problem:
    if traj.n_samples < 2:
        raise InvalidInputError("project_trajectory needs a trajectory of at least 2 samples")
    if not (np.isfinite(smoothness) and smoothness >= 0):
        raise InvalidInputError(f"smoothness must be a finite weight >= 0, got {smoothness}")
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
        float(smoothness),
        np.maximum(allowed, steps),
        request,
        positions,
        np.zeros(robot.nq, dtype=bool) if held is None else held,
    )


@dataclass(frozen=True)
class Screened:
    """A sample cleared without the narrow phase: within the limits, and every pair's distance at least
    ``bounds``, carried over from the previous sample minus how far the pair can have moved since."""

    bounds: np.ndarray
    violations: tuple[str, ...] = ()


def lower_bounds(evaluation: linearisation.Evaluation | Screened) -> np.ndarray:
    return evaluation.bounds if isinstance(evaluation, Screened) else evaluation.distances.distance


def full_evaluation(
    problem: Problem, q: np.ndarray, bounds: np.ndarray | None = None
) -> linearisation.Evaluation:
    """The sample's true constraint values, exact up to the activation distance; pairs that the sweep
    ``bounds`` already place beyond it skip the narrow phase."""
    request = problem.request
    configuration = problem.robot.to_configuration(q, linearisation.base_of(request, request.target))
    return linearisation.evaluate(request, configuration, bounds)


def evaluate_samples(
    problem: Problem,
    positions: np.ndarray,
    previous: list | None,
    moved: np.ndarray,
    previous_positions: np.ndarray | None = None,
) -> list:
    """Per-sample evaluations; samples that did not move reuse the previous ones.

    A sample is screened when a known set of distance bounds, less the pair sweep times the joint change,
    keeps every pair above its margin (|Δd| ≤ |Δq| · sweep): the bounds of the sample before it, or this
    sample's own before the step moved it. Otherwise it is evaluated fully.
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
    out: list = []
    for t, q in enumerate(positions):
        if not todo[t]:
            out.append(previous[t])  # type: ignore[index]
            continue
        bounds = lower_bounds(out[t - 1]) - drift[rank[t]] if t > 0 else np.full(len(required), -np.inf)
        if own is not None:
            bounds = np.maximum(bounds, lower_bounds(previous[t]) - own[rank[t]])  # type: ignore[index]
        if within[t] and np.all(bounds >= required):
            out.append(Screened(bounds))
        else:
            out.append(full_evaluation(problem, q, bounds))
    return out


def sweep_drift(robot: Robot, positions: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """For the selected samples t, |q_t − q_(t−1)| · pair_sweep: how far each pair's distance can have
    changed since the sample before (zero for the first sample)."""
    steps = np.abs(np.diff(positions, axis=0, prepend=positions[:1]))
    return steps[rows] @ robot.pair_sweep


def detailed(problem: Problem, positions: np.ndarray, evaluations: list, samples: range) -> None:
    """Replace screened samples in ``samples`` by full evaluations (their collision rows are needed)."""
    reach = problem.request.activation_distance
    for t in samples:
        evaluation = evaluations[t]
        if isinstance(evaluation, Screened) and evaluation.bounds.min() < reach:
            evaluations[t] = full_evaluation(problem, positions[t], evaluation.bounds)


def difference_matrix(samples: int, order: int) -> sp.csc_matrix:
    """Finite differences over time (``order`` 1 or 2) of a (samples,) signal."""
    return (
        sp.diags([1.0, -1.0], [0, 1], shape=(samples - 1, samples))
        if order == 1
        else sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(samples - 2, samples))
    )


def collision_block(
    problem: Problem, evaluations: list, samples: range
) -> tuple[sp.csr_matrix, np.ndarray, list]:
    """Stacked linearised collision rows of the ``samples`` (block diagonal over time)."""
    n = problem.shape[1]
    width = len(samples) * n
    columns = linearisation.variable_columns(problem.request)
    blocks, offsets, lowers, names = [], [], [], []
    for i, t in enumerate(samples):
        # ``detailed`` ran first: a sample still screened has every pair beyond the activation distance.
        if isinstance(evaluations[t], Screened):
            continue
        rows, lower, row_names = linearisation.collision_rows(
            problem.request, evaluations[t], columns, linearisation.MAX_STEP
        )
        if len(rows):
            blocks.append(rows)
            offsets.append(i * n)
            lowers.append(lower)
            names += [f"sample {t}: {name}" for name in row_names]
    if not blocks:
        return sp.csr_matrix((0, width)), np.zeros(0), []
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
    return matrix, np.concatenate(lowers), names


def segments(flags: np.ndarray, window: int) -> list[range]:
    """Contiguous runs of samples within ``window`` samples of a flagged one."""
    near = np.convolve(flags.astype(float), np.ones(2 * window + 1))[window : window + len(flags)] > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
    return [range(start, stop) for start, stop in zip(edges[::2], edges[1::2], strict=True)]


@dataclass(frozen=True)
class SegmentQP:
    """The sparse elastic QP of one segment in [δ (F·n), s (K)], over the segment's ``joints`` only."""

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    lower: np.ndarray
    upper: np.ndarray
    names: list[str]
    joints: np.ndarray


def segment_joints(problem: Problem, positions: np.ndarray, C: sp.csr_matrix, extended: range) -> np.ndarray:
    """The joints a segment's QP must move: those in a collision row, or already corrected.

    The objective, limits and velocity rows are separate per joint; only collision rows couple joints.
    A joint outside every collision row and with no correction yet sits at its optimum, zero
    correction (its input steps are within the velocity bounds, which are never tighter than them),
    so it is left out of the QP.
    """
    used = np.zeros(problem.shape[1], dtype=bool)
    used[np.unique(C.indices % problem.shape[1])] = True
    window = slice(extended.start, extended.stop)
    used |= np.any(positions[window] != problem.reference[window], axis=0)
    return np.flatnonzero(used & ~problem.held)


def build_qp(
    problem: Problem, positions: np.ndarray, evaluations: list, radius: float, free: range
) -> SegmentQP:
    """The sparse elastic QP for the ``free`` samples around ``positions``.

    The samples just outside ``free`` stay fixed and enter the smoothness and velocity rows as
    constants, so that separate segments are independent problems.
    """
    T, n_all = problem.shape
    robot = problem.robot
    extended = range(max(free.start - 1, 0), min(free.stop + 1, T))
    E, F = len(extended), len(free)
    detailed(problem, positions, evaluations, free)
    C_all, c_lower, c_names = collision_block(problem, evaluations, free)
    joints = segment_joints(problem, positions, C_all, extended)
    n = len(joints)
    C = C_all[:, (np.arange(F)[:, None] * n_all + joints).ravel()]
    window = positions[extended.start : extended.stop][:, joints]
    select = sp.kron(sp.eye(E, F, k=extended.start - free.start), sp.identity(n), format="csc")
    second = sp.kron(difference_matrix(E, 2), sp.identity(n)) if E > 2 else sp.csc_matrix((0, E * n))
    first = sp.kron(difference_matrix(E, 1), sp.identity(n), format="csc")
    offset = (window - problem.reference[extended.start : extended.stop][:, joints]).ravel()
    closeness = sp.kron(sp.identity(F), sp.diags(problem.weights[joints]))
    smooth = problem.smoothness * (select.T @ second.T @ second)
    P_x = closeness + smooth @ select
    q_x = closeness @ (select.T @ offset) + smooth @ offset
    K = C.shape[0]
    P = sp.block_diag([P_x, SLACK_PRICE[1] * sp.identity(K)], format="csc")
    q = np.concatenate([q_x, np.full(K, SLACK_PRICE[0])])
    velocity = first @ window.ravel()
    bound = problem.step_bound[extended.start : extended.stop - 1][:, joints].ravel()
    A = sp.vstack(
        [
            sp.hstack([sp.identity(F * n), sp.csr_matrix((F * n, K))]),
            sp.hstack([first @ select, sp.csr_matrix((first.shape[0], K))]),
            sp.hstack([C, sp.identity(K)]),
            sp.hstack([sp.csr_matrix((K, F * n)), sp.identity(K)]),
        ],
        format="csc",
    )
    flat = positions[free.start : free.stop][:, joints].ravel()
    to_lower = np.maximum(np.tile(robot.lower[joints], F) - flat, -radius)
    to_upper = np.minimum(np.tile(robot.upper[joints], F) - flat, radius)
    lower = np.concatenate([to_lower, -bound - velocity, c_lower, np.zeros(K)])
    upper = np.concatenate([to_upper, bound - velocity, np.full(K, np.inf), np.full(K, np.inf)])
    joint_names = [robot.joint_names[j] for j in joints]
    names = (
        [f"sample {t}: joint_limit:{j}" for t in free for j in joint_names]
        + [f"sample {t}: velocity:{j}" for t in extended[:-1] for j in joint_names]
        + c_names
    )
    return SegmentQP(P, q, A, lower, upper, names, joints)


def solve(
    problem: Problem, positions: np.ndarray, evaluations: list, radius: float, flags: np.ndarray
) -> tuple[np.ndarray, tuple[str, ...]]:
    """One SQP step: the correction δ (T, n), solved segment by segment around the flagged samples,
    and the names of the rows it leaves active."""
    delta = np.zeros(problem.shape)
    active: list[str] = []
    for free in segments(flags, WINDOW):
        qp = build_qp(problem, positions, evaluations, radius, free)
        if not len(qp.joints):
            continue
        solver = osqp.OSQP()
        solver.setup(
            P=sp.triu(qp.P, format="csc"), q=qp.q, A=qp.A, l=qp.lower, u=qp.upper, **TRAJECTORY_SETTINGS
        )
        result = solver.solve(raise_error=False)
        if result.info.status_val not in (1, 2):
            raise InfeasibleError(f"the trajectory QP could not be solved: OSQP says {result.info.status}")
        correction = result.x[: len(free) * len(qp.joints)].reshape(len(free), -1)
        delta[free.start : free.stop, qp.joints] = correction
        m = len(qp.names)
        values = (qp.A @ result.x)[:m]
        binding = (np.abs(values - qp.lower[:m]) < 1e-6) | (np.abs(values - qp.upper[:m]) < 1e-6)
        active += [qp.names[i] for i in np.flatnonzero(binding & (np.abs(result.y[:m]) > 1e-9))]
    return delta, tuple(active)


def sample_flags(problem: Problem, positions: np.ndarray, evaluations: list) -> np.ndarray:
    """Samples that violate something (limits, distances, or a velocity bound to a neighbour)."""
    flags = np.array([bool(e.violations) for e in evaluations])
    over = np.abs(np.diff(positions, axis=0)) > problem.step_bound * (1 + 1e-6) + 1e-12
    fast = over.any(axis=1)
    flags[:-1] |= fast
    flags[1:] |= fast
    return flags


def verify(problem: Problem, positions: np.ndarray, evaluations: list) -> list[str]:
    """Every violated limit, velocity bound and distance, by sample."""
    robot = problem.robot
    found = [f"sample {t}: {v}" for t, e in enumerate(evaluations) for v in e.violations]
    over = np.argwhere(np.abs(np.diff(positions, axis=0)) > problem.step_bound * (1 + 1e-6) + 1e-12)
    found += [f"sample {t}: velocity:{robot.joint_names[j]}" for t, j in over]
    return found


def total_violation(problem: Problem, evaluations: list) -> float:
    return sum(
        linearisation.violation(problem.request, e) for e in evaluations if not isinstance(e, Screened)
    )


def sqp(problem: Problem, max_iterations: int) -> tuple[np.ndarray, list, list[str], tuple[str, ...], int]:
    """Trust-region SQP over all samples from the (clipped) input; accepts steps that lower the violation."""
    robot = problem.robot
    positions = problem.reference.copy()
    evaluations = evaluate_samples(problem, positions, None, np.ones(len(positions), dtype=bool))
    violations = verify(problem, positions, evaluations)
    active: tuple[str, ...] = ()
    iteration, radius = 0, linearisation.MAX_STEP
    while violations and iteration < max_iterations and radius >= posture.MIN_STEP:
        iteration += 1
        delta, step_active = solve(
            problem, positions, evaluations, radius, sample_flags(problem, positions, evaluations)
        )
        moved = np.abs(delta).max(axis=1) > STILL
        candidate = np.where(moved[:, None], np.clip(positions + delta, robot.lower, robot.upper), positions)
        candidate_evaluations = evaluate_samples(problem, candidate, evaluations, moved, positions)
        candidate_violations = verify(problem, candidate, candidate_evaluations)
        better = total_violation(problem, candidate_evaluations) < total_violation(problem, evaluations)
        if not candidate_violations or better:
            positions, evaluations, violations = candidate, candidate_evaluations, candidate_violations
            active = step_active
            radius = min(2 * radius, linearisation.MAX_STEP)
        else:  # the linearisation was too optimistic: a smaller trust region
            radius *= 0.5
    return positions, evaluations, violations, active, iteration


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
) -> TrajectoryResult:
    """Closest trajectory to ``traj`` (same times) within limits, velocity bounds and collision margins.

    One sparse QP over all samples, iterated; when that stalls (deep penetrations, faces sliding on
    faces), each sample is projected in turn from the previous one. Every returned sample is verified
    against the true limits, the velocity bounds and coal's distances; ``InfeasibleError`` (naming the
    samples and constraints still violated) when neither reaches that.
    """
    return solve_problem(make_problem(robot, traj, margin, smoothness, weights, base_pose), max_iterations)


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
) -> TrajectoryResult:
    """Project ``motion``, which may name only some of the robot's joints, with every other joint held.

    The joints ``motion`` does not name stay at their value in ``hold`` (a posture over all of the
    robot's joints, or the name of one of its postures; default ``"neutral"``) for the whole motion:
    they are constants of the projection, not variables, so the returned motion is feasible with them
    exactly there. ``weights`` (optional) has one entry per joint of ``motion``. Otherwise as
    :func:`project_trajectory`; the result's trajectory names ``motion``'s joints in its order.
    """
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
    problem = make_problem(robot, full, margin, smoothness, full_weights, base_pose, held)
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
        status=STATUS_SOLVED,
        iterations=iteration,
        min_distance=np.array(
            [
                lower_bounds(e).min() if isinstance(e, Screened) else e.distances.min_distance
                for e in evaluations
            ]
        ),
        worst_violations=(),
        active_constraints=active,
        changed_samples=changed,
    )
