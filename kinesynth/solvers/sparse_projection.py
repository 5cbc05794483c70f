"""Sparse keyframe projection (slide "Keyframes selection"; Lee, Battle, Raina & Ng, "Efficient sparse
coding algorithms", NIPS 2007).

An initial prediction p (n,) of a posture change is replaced by its projection on the span of a few
motion primitives F = [F_1 … F_K] (n, K), with the coefficients chosen by

    minimise   ‖p − F ρ‖₂² + λ ‖ρ‖₁
    subject to lower ≤ F ρ ≤ upper        (and, in the robot-aware form, linearised collision rows).

Splitting ρ = ρ⁺ − ρ⁻ with ρ⁺, ρ⁻ ≥ 0 (so ‖ρ‖₁ = 1ᵀ(ρ⁺ + ρ⁻) at the optimum, for λ > 0) makes it the QP
in x = [ρ⁺; ρ⁻] (2K,), with D = [I, −I]:

    minimise   ½ xᵀ (2 DᵀFᵀF D + 2εI) x + (λ1 − 2DᵀFᵀp)ᵀ x    subject to  x ≥ 0,  lower ≤ F D x ≤ upper.

DᵀFᵀFD is only semidefinite (ρ⁺ and ρ⁻ grow together at no cost when λ = 0, and F has a null space when
K > n); the ε = ``REGULARISATION`` · max_k ‖F_k‖² term makes it definite for the dual active-set solver,
and the minimum it finds is within ε‖x*‖² of the true one (``SparseProjection.objective`` is the true
objective at the returned ρ). ρ = 0 is optimal when λ ≥ 2‖Fᵀp‖_∞ and 0 is feasible.

The QP goes through the shared QP layer (``kinesynth.solvers.qp``): DAQP by default, OSQP, or cvxpy. A λ
path solves a sequence of λ with one workspace cache, so each solve is warm-started from the previous
active set. ``sparse_posture_edit`` is the robot-aware form: joint limits on q + F ρ and the collision
rows linearised at q (the shared row families of ``kinesynth.solvers.rows``), then the result verified,
and where needed finished, by ``project_posture`` (exact distances, fixed frames, balance).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers import rows
from kinesynth.solvers.linearisation import ACTIVATION, LINEARISATION_BUFFER
from kinesynth.solvers.posture import PostureResult, apply_edit
from kinesynth.solvers.qp import BACKENDS, QPProblem, RowBlock, Status, WorkspaceCache, solve
from kinesynth.validation import FloatArray, check_array, check_choice, check_nonnegative, check_posture

__all__ = [
    "REGULARISATION",
    "SparsePostureEdit",
    "SparseProjection",
    "lambda_max",
    "sparse_posture_edit",
    "sparse_projection",
    "sparse_projection_path",
]

#: ε of the module docstring, relative to the largest squared column norm of F.
REGULARISATION = 1e-9
#: A coefficient is in the support when |ρ_k| exceeds this, relative to max(1, max |ρ|).
SUPPORT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SparseProjection:
    """The coefficients ρ (K,), the projected ``value`` F ρ (n,), the ``support`` (indices of the nonzero
    coefficients), the ``objective`` ‖p − Fρ‖² + λ‖ρ‖₁ at ρ, with ``lam``, the QP ``status`` and
    ``iterations``, and the ``active`` constraint rows by name."""

    coefficients: FloatArray
    value: FloatArray
    support: np.ndarray
    objective: float
    lam: float
    status: str
    iterations: int
    active: tuple[str, ...] = ()


def lambda_max(prediction: ArrayLike, primitives: ArrayLike) -> float:
    """2‖Fᵀp‖_∞: for λ at least this, ρ = 0 minimises ‖p − Fρ‖² + λ‖ρ‖₁ (without bounds)."""
    p, F = check_inputs(prediction, primitives)
    return float(2.0 * np.abs(F.T @ p).max(initial=0.0))


def check_inputs(prediction: ArrayLike, primitives: ArrayLike) -> tuple[FloatArray, FloatArray]:
    p = check_array(prediction, "prediction", shape=(None,))
    F = check_array(primitives, "primitives", shape=(len(p), None))
    return p, F


def bound(value: ArrayLike | None, n: int, name: str, default: float) -> FloatArray:
    """A bound vector (n,), ±inf allowed (no NaN); ``None`` is unbounded."""
    if value is None:
        return np.full(n, default)
    array = check_array(value, name, finite=False)
    array = np.broadcast_to(array, (n,)).copy() if array.ndim == 0 else array
    if array.shape != (n,) or np.any(np.isnan(array)):
        raise InvalidInputError(
            f"{name} must be a number or {n} numbers (±inf allowed, no NaN), got shape {array.shape}"
        )
    return array


def split_problem(
    p: FloatArray,
    F: FloatArray,
    lam: float,
    lower: FloatArray,
    upper: FloatArray,
    value_rows: Sequence[RowBlock],
) -> QPProblem:
    """The QP of the module docstring in x = [ρ⁺; ρ⁻]; ``value_rows`` are blocks over v = Fρ (n columns)."""
    k = F.shape[1]
    D = np.hstack([np.eye(k), -np.eye(k)])
    FD = F @ D
    gram = FD.T @ FD
    epsilon = REGULARISATION * max(float(np.max(np.sum(F * F, axis=0), initial=0.0)), 1.0)
    P = 2.0 * gram + 2.0 * epsilon * np.eye(2 * k)
    q = lam - 2.0 * FD.T @ p
    # x ≥ 0 written as −x ≤ 0: at the optimum most of these rows are active, and an active-set warm start
    # (DAQP's) marks a previously active row as active at its upper bound.
    sign = -np.eye(2 * k)
    blocks = [RowBlock(sign, -np.inf, 0.0, "coefficient_sign", pattern=sign != 0)]
    bounded = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
    if len(bounded):
        blocks.append(RowBlock(FD[bounded], lower[bounded], upper[bounded], [f"value[{i}]" for i in bounded]))
    for block in value_rows:
        if block.shape[0]:
            A = block.A.toarray() if block.sparse else block.A
            blocks.append(RowBlock(A @ FD, block.lower, block.upper, block.names))
    return QPProblem(P, q, blocks)


def finish(p: FloatArray, F: FloatArray, lam: float, problem: QPProblem, result: object) -> SparseProjection:
    """The projection from a QP result; raises ``InfeasibleError`` naming the conflicting rows."""
    k = F.shape[1]
    if result.status != Status.SOLVED:
        conflicts = tuple(result.conflicts)
        raise InfeasibleError(
            f"sparse projection: no coefficients satisfy the bounds on F ρ (QP {result.status}); "
            f"conflicting rows: {', '.join(conflicts) or 'not identified'}",
            conflicts,
        )
    x = np.asarray(result.x, dtype=float)
    rho = x[:k] - x[k:]
    value = F @ rho
    scale = max(1.0, float(np.abs(rho).max(initial=0.0)))
    support = np.flatnonzero(np.abs(rho) > SUPPORT_TOLERANCE * scale)
    objective = float(np.sum((p - value) ** 2) + lam * np.abs(rho).sum())
    active = tuple(name for name in result.active if not name.startswith("coefficient_sign"))
    return SparseProjection(
        rho, value, support, objective, lam, str(result.status), int(result.iterations), active
    )


def sparse_projection(
    prediction: ArrayLike,
    primitives: ArrayLike,
    lam: float,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    backend: str = "daqp",
    *,
    value_rows: Sequence[RowBlock] = (),
    cache: WorkspaceCache | None = None,
) -> SparseProjection:
    """min ‖p − Fρ‖² + λ‖ρ‖₁ s.t. lower ≤ Fρ ≤ upper (and ``value_rows``, blocks over v = Fρ).

    ``prediction`` p (n,), ``primitives`` F (n, K), ``lam`` λ ≥ 0, bounds (n,) or scalars (±inf allowed),
    ``backend`` one of the QP layer's (``"daqp"``, ``"osqp"``, ``"cvxpy"``). Raises ``InfeasibleError``
    when the bounds cannot hold.
    """
    p, F = check_inputs(prediction, primitives)
    lam = check_nonnegative(lam, "lam")
    check_choice(backend, "backend", tuple(BACKENDS))
    n = len(p)
    low, up = bound(lower, n, "lower", -np.inf), bound(upper, n, "upper", np.inf)
    crossed = np.flatnonzero(low > up)
    if len(crossed):
        i = int(crossed[0])
        raise InvalidInputError(f"lower[{i}] = {float(low[i])!r} is above upper[{i}] = {float(up[i])!r}")
    if F.shape[1] == 0:
        value = np.zeros(n)
        feasible = bool(np.all(low <= 0.0) and np.all(up >= 0.0))
        if not feasible:
            raise InfeasibleError("sparse projection: no primitives, and F ρ = 0 is outside the bounds")
        return SparseProjection(np.zeros(0), value, np.zeros(0, dtype=int), float(p @ p), lam, "solved", 0)
    problem = split_problem(p, F, lam, low, up, value_rows)
    return finish(p, F, lam, problem, solve(problem, backend, cache))


def sparse_projection_path(
    prediction: ArrayLike,
    primitives: ArrayLike,
    lams: ArrayLike,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    backend: str = "daqp",
) -> tuple[SparseProjection, ...]:
    """``sparse_projection`` for each λ of ``lams`` in the order given (from large to small is the
    usual path), every solve warm-started from the previous one's active set (one workspace cache)."""
    values = check_array(lams, "lams", shape=(None,))
    if np.any(values < 0):
        raise InvalidInputError(f"lams must be ≥ 0, got {values[values < 0][0]!r}")
    cache = WorkspaceCache()
    return tuple(
        sparse_projection(prediction, primitives, float(lam), lower, upper, backend, cache=cache)
        for lam in values
    )


# ------------------------------------------------------------------------------------ robot-aware form
@dataclass(frozen=True)
class SparsePostureEdit:
    """The sparse ``projection`` of a predicted change at posture q and the verified ``result`` of
    ``apply_edit(q, F ρ)`` (limits, exact distances, fixed frames, balance)."""

    projection: SparseProjection
    result: PostureResult


def posture_rows(robot: Robot, q: FloatArray, margin: float, base_pose: FloatArray | None) -> list[RowBlock]:
    """Joint limits on q + v and the collision rows linearised at q, over v (n,), from the shared row
    families. A joint beyond a limit may stay where it is, and a pair closer than its margin may not come
    closer, so that v = 0 is always feasible."""
    limits = rows.joint_limits(
        q,
        robot.lower,
        robot.upper,
        [f"joint_limit:{j}" for j in robot.joint_names],
        radius=np.inf,
        width=robot.nq,
    )
    activation = margin + ACTIVATION
    distances = robot.collision_distances(q, activation, base_pose)
    collision = rows.collision_distance(
        robot,
        robot.to_configuration(q, base_pose),
        distances,
        robot.pair_margins(margin),
        robot.v_index,
        activation=activation,
        radius=np.inf,
        buffer=LINEARISATION_BUFFER,
        max_push=0.0,
    )
    return [limits, collision]


def sparse_posture_edit(
    robot: Robot,
    q: ArrayLike,
    prediction: ArrayLike,
    primitives: ArrayLike,
    lam: float,
    *,
    margin: float = 0.01,
    fixed_frames: str | Sequence[str] = (),
    balance: bool = False,
    base_pose: ArrayLike | None = None,
    backend: str = "osqp",
    sparse_backend: str = "daqp",
) -> SparsePostureEdit:
    """The sparse projection of the change ``prediction`` (n,) at posture ``q`` on ``primitives`` (n, K),
    with joint limits on q + Fρ and the collision rows linearised at q; then ``apply_edit(q, Fρ)`` with
    ``margin``, ``fixed_frames``, ``balance``, ``base_pose`` and ``backend`` verifies it and, where the
    linearisation or the fixed frames ask for it, finishes it."""
    q = check_posture(q, robot.joint_names, "q", robot.name)
    prediction = check_posture(prediction, robot.joint_names, "prediction", robot.name)
    margin = check_nonnegative(margin, "margin", unit="m")
    value_rows = posture_rows(robot, q, margin, base_pose)
    projection = sparse_projection(prediction, primitives, lam, backend=sparse_backend, value_rows=value_rows)
    result = apply_edit(
        robot,
        q,
        projection.value,
        margin=margin,
        fixed_frames=fixed_frames,
        balance=balance,
        base_pose=base_pose,
        backend=backend,
    )
    return SparsePostureEdit(projection, result)
