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

With many more primitives than values (K > ``WORKING_SET_RATIO`` · n), the split QP's 2K coefficients are
mostly zero at the optimum (a solution has at most about n nonzero coefficients) and its 2K × 2K Hessian
has rank n, which makes a dual active-set solver slow. The QP is then solved on a working set of 2n
primitives, swapping in the primitives whose optimality condition |F_kᵀw| ≤ λ fails (``solve_working_set``):
the answer is the full problem's, to the QP's tolerance, and each restricted QP is small.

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
from kinesynth.solvers.qp import BACKENDS, QPProblem, QPResult, RowBlock, Status, WorkspaceCache, solve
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
#: With more than this many primitives per value, the QP is solved on a working set of primitives.
WORKING_SET_RATIO = 2
#: A primitive outside the working set violates its optimality condition |F_kᵀw| ≤ λ by more than this,
#: relative to max(1, λ), before it joins the set.
KKT_TOLERANCE = 1e-9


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


def value_blocks(lower: FloatArray, upper: FloatArray, value_rows: Sequence[RowBlock]) -> list[RowBlock]:
    """The rows over the value v = Fρ (n columns, dense): the finite bounds on v, then ``value_rows``."""
    n = len(lower)
    blocks = []
    bounded = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
    if len(bounded):
        blocks.append(
            RowBlock(np.eye(n)[bounded], lower[bounded], upper[bounded], [f"value[{i}]" for i in bounded])
        )
    for block in value_rows:
        if block.shape[0]:
            A = block.A.toarray() if block.sparse else block.A
            blocks.append(RowBlock(A, block.lower, block.upper, block.names))
    return blocks


def split_problem(p: FloatArray, F: FloatArray, lam: float, blocks: Sequence[RowBlock]) -> QPProblem:
    """The QP of the module docstring in x = [ρ⁺; ρ⁻]; ``blocks`` are rows over v = Fρ (``value_blocks``)."""
    k = F.shape[1]
    FD = np.hstack([F, -F])
    gram = FD.T @ FD
    epsilon = REGULARISATION * max(float(np.max(np.sum(F * F, axis=0), initial=0.0)), 1.0)
    P = 2.0 * gram + 2.0 * epsilon * np.eye(2 * k)
    q = lam - 2.0 * FD.T @ p
    # x ≥ 0 written as −x ≤ 0: at the optimum most of these rows are active.
    sign = -np.eye(2 * k)
    rows = [RowBlock(sign, -np.inf, 0.0, "coefficient_sign", pattern=sign != 0)]
    rows += [RowBlock(block.A @ FD, block.lower, block.upper, block.names) for block in blocks]
    return QPProblem(P, q, rows)


def projection(
    p: FloatArray, F: FloatArray, lam: float, rho: FloatArray, result: QPResult, iterations: int
) -> SparseProjection:
    """The ``SparseProjection`` of coefficients ρ (K,) found by the QP ``result``."""
    value = F @ rho
    scale = max(1.0, float(np.abs(rho).max(initial=0.0)))
    support = np.flatnonzero(np.abs(rho) > SUPPORT_TOLERANCE * scale)
    objective = float(np.sum((p - value) ** 2) + lam * np.abs(rho).sum())
    active = tuple(name for name in result.active if not name.startswith("coefficient_sign"))
    return SparseProjection(rho, value, support, objective, lam, str(result.status), iterations, active)


def infeasible(result: QPResult) -> InfeasibleError:
    conflicts = tuple(result.conflicts)
    return InfeasibleError(
        f"sparse projection: no coefficients satisfy the bounds on F ρ (QP {result.status}); "
        f"conflicting rows: {', '.join(conflicts) or 'not identified'}",
        conflicts,
    )


def solve_all(
    p: FloatArray,
    F: FloatArray,
    lam: float,
    blocks: Sequence[RowBlock],
    backend: str,
    cache: WorkspaceCache | None,
) -> SparseProjection:
    """The split QP over every primitive; raises ``InfeasibleError`` naming the conflicting rows."""
    k = F.shape[1]
    result = solve(split_problem(p, F, lam, blocks), backend, cache)
    if result.status != Status.SOLVED:
        raise infeasible(result)
    return projection(p, F, lam, result.x[:k] - result.x[k:], result, result.iterations)


def solve_working_set(
    p: FloatArray,
    F: FloatArray,
    lam: float,
    blocks: Sequence[RowBlock],
    backend: str,
    cache: WorkspaceCache | None,
) -> SparseProjection | None:
    """The split QP on a working set W of 2n primitives (``None`` when it does not settle: a restricted QP
    is infeasible, or no slot is free, or it takes more than ``max_rounds``; the full QP then answers).

    W starts with the 2n primitives most correlated with p (|F_kᵀp|). After solving on W, with y_v the
    multipliers of the value rows C v ∈ [l, u], the gradient of the smooth part at the solution is
    Fᵀw with w = 2(Fρ − p) + Cᵀy_v, and ρ_k = 0 is optimal for a primitive k outside W exactly when
    |F_kᵀw| ≤ λ (the KKT condition of the split QP's coefficients x_k⁺ = x_k⁻ = 0). The worst violators
    take the slots of W whose coefficient is zero, and the QP is solved again; when no primitive violates
    its condition the restricted solution is the full problem's. W keeps its size, so that every round is
    warm-started from the previous round's active set (the shape of the QP does not change).
    """
    n, k = F.shape
    size = min(k, WORKING_SET_RATIO * n)
    C = np.vstack([block.A for block in blocks]) if blocks else np.zeros((0, n))
    slots = np.argsort(-np.abs(F.T @ p), kind="stable")[:size]
    cache = WorkspaceCache() if cache is None else cache
    iterations = 0
    for _ in range(max_rounds(k, n)):
        result = solve(split_problem(p, F[:, slots], lam, blocks), backend, cache)
        iterations += result.iterations
        if result.status != Status.SOLVED:
            return None
        coefficients = result.x[:size] - result.x[size:]
        rho = np.zeros(k)
        rho[slots] = coefficients
        w = 2.0 * (F @ rho - p) + C.T @ result.y[2 * size :]
        violation = np.abs(F.T @ w) - lam - KKT_TOLERANCE * max(1.0, lam)
        violation[slots] = -np.inf
        entering = np.argsort(-violation, kind="stable")[:size]
        entering = entering[violation[entering] > 0.0]
        if not len(entering):
            return projection(p, F, lam, rho, result, iterations)
        scale = max(1.0, float(np.abs(coefficients).max(initial=0.0)))
        free = np.flatnonzero(np.abs(coefficients) <= SUPPORT_TOLERANCE * scale)
        if not len(free):
            return None
        entering = entering[: len(free)]
        slots[free[: len(entering)]] = entering
    return None


def max_rounds(k: int, n: int) -> int:
    """Rounds of the working set before the full QP takes over (each brings at least one violator in)."""
    return 10 + 4 * k // max(n, 1)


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
    blocks = value_blocks(low, up, value_rows)
    if F.shape[1] > WORKING_SET_RATIO * n:
        found = solve_working_set(p, F, lam, blocks, backend, cache)
        if found is not None:
            return found
    return solve_all(p, F, lam, blocks, backend, cache)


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
