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

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers import linearisation, posture
from kinesynth.solvers.qp import OSQP_SETTINGS
from kinesynth.trajectory import Trajectory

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
    )


@dataclass(frozen=True)
class Screened:
    """A sample cleared without the narrow phase: within the limits, and every pair's distance at least
    ``bounds``, carried over from the previous sample minus how far the pair can have moved since."""

    bounds: np.ndarray
    violations: tuple[str, ...] = ()


def lower_bounds(evaluation: linearisation.Evaluation | Screened) -> np.ndarray:
    return evaluation.bounds if isinstance(evaluation, Screened) else evaluation.distances.distance


def full_evaluation(problem: Problem, q: np.ndarray) -> linearisation.Evaluation:
    """The sample's true constraint values, exact up to the activation distance. (Exact distances also
    keep the sweep-bound screening of the following samples tight.)"""
    request = problem.request
    configuration = problem.robot.to_configuration(q, linearisation.base_of(request, request.target))
    return linearisation.evaluate(request, configuration)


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
    sweep = robot.pair_sweep
    required = problem.request.pair_margins - linearisation.DISTANCE_TOLERANCE
    out: list = []
    for t, q in enumerate(positions):
        if previous is not None and not moved[t]:
            out.append(previous[t])
            continue
        if robot.within_limits(q):
            bounds = np.full(len(required), -np.inf)
            if t > 0:
                bounds = lower_bounds(out[t - 1]) - np.abs(q - positions[t - 1]) @ sweep
            if previous is not None and previous_positions is not None:
                own = lower_bounds(previous[t]) - np.abs(q - previous_positions[t]) @ sweep
                bounds = np.maximum(bounds, own)
            if np.all(bounds >= required):
                out.append(Screened(bounds))
                continue
        out.append(full_evaluation(problem, q))
    return out


def detailed(problem: Problem, positions: np.ndarray, evaluations: list, samples: range) -> None:
    """Replace screened samples in ``samples`` by full evaluations (their collision rows are needed)."""
    for t in samples:
        if isinstance(evaluations[t], Screened):
            evaluations[t] = full_evaluation(problem, positions[t])


def difference_matrix(samples: int, order: int) -> sp.csc_matrix:
    """Finite differences over time (``order`` 1 or 2) of a (samples,) signal."""
    return (
        sp.diags([1.0, -1.0], [0, 1], shape=(samples - 1, samples))
        if order == 1
        else sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(samples - 2, samples))
    )


def collision_block(
    problem: Problem, evaluations: list[linearisation.Evaluation], samples: range
) -> tuple[sp.csr_matrix, np.ndarray, list]:
    """Stacked linearised collision rows of the ``samples`` (block diagonal over time)."""
    n = problem.shape[1]
    width = len(samples) * n
    columns = linearisation.variable_columns(problem.request)
    blocks, offsets, lowers, names = [], [], [], []
    for i, t in enumerate(samples):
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


def build_qp(problem: Problem, positions: np.ndarray, evaluations: list, radius: float, free: range):
    """The sparse elastic QP in [δ (F·n), s (K)] for the ``free`` samples around ``positions``.

    The samples just outside ``free`` stay fixed and enter the smoothness and velocity rows as
    constants, so that separate segments are independent problems.
    """
    T, n = problem.shape
    robot = problem.robot
    extended = range(max(free.start - 1, 0), min(free.stop + 1, T))
    E, F = len(extended), len(free)
    select = sp.kron(sp.eye(E, F, k=extended.start - free.start), sp.identity(n), format="csc")
    second = sp.kron(difference_matrix(E, 2), sp.identity(n)) if E > 2 else sp.csc_matrix((0, E * n))
    first = sp.kron(difference_matrix(E, 1), sp.identity(n), format="csc")
    offset = (
        positions[extended.start : extended.stop] - problem.reference[extended.start : extended.stop]
    ).ravel()
    closeness = sp.kron(sp.identity(F), sp.diags(problem.weights))
    smooth = problem.smoothness * (select.T @ second.T @ second)
    P_x = closeness + smooth @ select
    q_x = closeness @ (select.T @ offset) + smooth @ offset
    detailed(problem, positions, evaluations, free)
    C, c_lower, c_names = collision_block(problem, evaluations, free)
    K = C.shape[0]
    P = sp.block_diag([P_x, SLACK_PRICE[1] * sp.identity(K)], format="csc")
    q = np.concatenate([q_x, np.full(K, SLACK_PRICE[0])])
    velocity = first @ positions[extended.start : extended.stop].ravel()
    bound = problem.step_bound[extended.start : extended.stop - 1].ravel()
    A = sp.vstack(
        [
            sp.hstack([sp.identity(F * n), sp.csr_matrix((F * n, K))]),
            sp.hstack([first @ select, sp.csr_matrix((first.shape[0], K))]),
            sp.hstack([C, sp.identity(K)]),
            sp.hstack([sp.csr_matrix((K, F * n)), sp.identity(K)]),
        ],
        format="csc",
    )
    flat = positions[free.start : free.stop].ravel()
    to_lower = np.maximum(np.tile(robot.lower, F) - flat, -radius)
    to_upper = np.minimum(np.tile(robot.upper, F) - flat, radius)
    lower = np.concatenate([to_lower, -bound - velocity, c_lower, np.zeros(K)])
    upper = np.concatenate([to_upper, bound - velocity, np.full(K, np.inf), np.full(K, np.inf)])
    names = (
        [f"sample {t}: joint_limit:{j}" for t in free for j in robot.joint_names]
        + [f"sample {t}: velocity:{j}" for t in extended[:-1] for j in robot.joint_names]
        + c_names
    )
    return P, q, A, lower, upper, names


def solve(
    problem: Problem, positions: np.ndarray, evaluations: list, radius: float, flags: np.ndarray
) -> tuple[np.ndarray, tuple[str, ...]]:
    """One SQP step: the correction δ (T, n), solved segment by segment around the flagged samples,
    and the names of the rows it leaves active."""
    delta = np.zeros(problem.shape)
    active: list[str] = []
    for free in segments(flags, WINDOW):
        P, q, A, lower, upper, names = build_qp(problem, positions, evaluations, radius, free)
        solver = osqp.OSQP()
        solver.setup(P=sp.triu(P, format="csc"), q=q, A=A, l=lower, u=upper, **TRAJECTORY_SETTINGS)
        result = solver.solve(raise_error=False)
        if result.info.status_val not in (1, 2):
            raise InfeasibleError(f"the trajectory QP could not be solved: OSQP says {result.info.status}")
        delta[free.start : free.stop] = result.x[: len(free) * problem.shape[1]].reshape(len(free), -1)
        m = len(names)
        values = (A @ result.x)[:m]
        binding = (np.abs(values - lower[:m]) < 1e-6) | (np.abs(values - upper[:m]) < 1e-6)
        active += [names[i] for i in np.flatnonzero(binding & (np.abs(result.y[:m]) > 1e-9))]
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
    options = {"margin": request.margin, "weights": request.weights}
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
    problem = make_problem(robot, traj, margin, smoothness, weights, base_pose)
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
    output = Trajectory(traj.times, positions, robot.joint_names)
    original = traj.positions[:, joint_columns(robot, traj)]
    changed = int((np.abs(positions - original).max(axis=1) > STILL).sum())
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
