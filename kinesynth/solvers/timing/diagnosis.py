"""Why TOPP-RA failed: where on the path, which kind of failure, which limits bind (step 7 of
:mod:`kinesynth.solvers.timing`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InfeasibleError
from kinesynth.solvers.qp import QPProblem, RowBlock, solve
from kinesynth.solvers.timing.laws import SPEED_CAP
from kinesynth.solvers.timing.problem import TimingProblem
from kinesynth.solvers.timing.verification import where

FloatArray = NDArray[np.float64]

_Row = tuple[str, str, float, float, float, float, float]
#: The QP layer's backend for the elastic LP: cvxpy (Clarabel, interior point) gives the multipliers that
#: name the binding rows; OSQP's ADMM on a zero-Hessian LP leaves them too inexact (a run only on failure).
DIAGNOSIS_BACKEND = "cvxpy"


def _point_rows(problem: TimingProblem, s: float, left: bool) -> list[_Row]:
    """Rows lo <= α u + β x + γ <= hi at path position ``s`` (u = s̈, x = ṡ² there), labelled.

    ``left``: p'' as its left limit (the end of a grid interval, see ``_one_sided``).
    """
    at = np.array([s])
    p1 = problem.path(at, 1)[0]
    p2 = problem.path(np.maximum(at - 1e-12 * max(1.0, problem.path.length), 0.0) if left else at, 2)[0]
    rows: list[_Row] = []
    for j, name in enumerate(problem.names):
        v, a = problem.velocity[j], problem.acceleration[j]
        velocity = f"velocity limit of joint {name!r} ({v:.4g})"
        acceleration = f"acceleration limit of joint {name!r} ({a:.4g})"
        rows.append((velocity, f"velocity:{name}", 0.0, p1[j] ** 2, 0.0, -(v**2), v**2))
        rows.append((acceleration, f"acceleration:{name}", p1[j], p2[j], 0.0, -a, a))
    if problem.dynamics is not None and problem.effort is not None:
        q = problem.path(at, 0)[0]
        g = problem.dynamics.gravity(q)
        a_row = problem.dynamics(q, np.zeros_like(q), p1) - g
        b_row = problem.dynamics(q, p1, p2) - g
        for j, name in enumerate(problem.effort_names):
            limit = problem.effort[j]
            label = f"torque limit of joint {name!r} ({limit:.4g}; gravity needs {g[j]:.4g} here)"
            rows.append((label, f"torque:{name}", a_row[j], b_row[j], g[j], -limit, limit))
    if problem.demo is not None:
        x_demo = float(min(problem.demo.speed_at(at)[0], SPEED_CAP) ** 2)
        rows.append(
            ("the demonstrated speed (keep_timing)", "demonstrated_speed", 0.0, 1.0, 0.0, -x_demo, x_demo)
        )
    return rows


def _stage_rows(problem: TimingProblem, grid: FloatArray, i: int, next_set: FloatArray | None) -> list[_Row]:
    """Stage ``i`` as toppra poses it (interpolation discretisation): the rows at s_i, and those at s_{i+1}
    with x_{i+1} = x + 2Δ u; optionally x_{i+1} within the next controllable set."""
    rows = _point_rows(problem, float(grid[i]), left=False)
    if i + 1 < grid.size:
        delta = float(grid[i + 1] - grid[i])
        for label, cid, alpha, beta, gamma, lo, hi in _point_rows(problem, float(grid[i + 1]), left=True):
            rows.append((label, cid, alpha + 2.0 * delta * beta, beta, gamma, lo, hi))
        if next_set is not None:
            label = "reaching the next grid point's controllable set"
            lo, hi = float(next_set[0]), float(next_set[1])
            rows.append((label, "controllable_set", 2.0 * delta, 1.0, 0.0, lo, hi))
        rows.append(("", "", 2.0 * delta, 1.0, 0.0, 0.0, np.inf))  # x_{i+1} >= 0: physical, never relaxed
    return rows


def _binding(rows: list[_Row], x_fixed: float | None) -> tuple[float, list[tuple[str, str]]]:
    """Elastic LP: min t s.t. every row holds when relaxed by t × its scale; rows with multipliers bind.

    An LP is a QP with a zero Hessian: it is solved by the shared QP layer (:mod:`kinesynth.solvers.qp`,
    backend ``DIAGNOSIS_BACKEND``) over the variables (u, x, t), u = s̈ and x = ṡ² at the stage; its
    active rows, by constraint name, are the binding limits. Rows without a label are hard (never
    relaxed)."""
    upper: list[tuple[list[float], float, str]] = []
    lower: list[tuple[list[float], float, str]] = []
    labels: dict[str, str] = {}
    for label, cid, alpha, beta, gamma, lo, hi in rows:
        scale = max(abs(lo) if math.isfinite(lo) else 0.0, abs(hi) if math.isfinite(hi) else 0.0, 1e-12)
        slack = 1.0 if label else 0.0
        name = cid if label else "physical"
        if label:
            labels.setdefault(cid, label)
        if math.isfinite(hi):
            upper.append(([alpha / scale, beta / scale, -slack], (hi - gamma) / scale, name))
        if math.isfinite(lo):
            lower.append(([alpha / scale, beta / scale, slack], (lo - gamma) / scale, name))
    blocks = [
        RowBlock(
            np.array([r[0] for r in side]).reshape(-1, 3),
            -np.inf if side is upper else np.array([r[1] for r in side]),
            np.array([r[1] for r in side]) if side is upper else np.inf,
            [r[2] for r in side],
        )
        for side in (upper, lower)
        if side
    ]
    blocks.append(
        RowBlock(
            np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            np.array([0.0 if x_fixed is None else x_fixed, 0.0]),
            np.array([np.inf if x_fixed is None else x_fixed, np.inf]),
            ["path_speed", "relaxation"],
        )
    )
    result = solve(QPProblem(np.zeros((3, 3)), np.array([0.0, 0.0, 1.0]), blocks), backend=DIAGNOSIS_BACKEND)
    if not result.solved:
        return 0.0, []
    return float(result.x[2]), [(labels[name], name) for name in result.active if name in labels]


def _gravity_ranges(problem: TimingProblem, grid: FloatArray) -> str:
    """Where on the grid gravity alone exceeds a torque limit, as text (empty if nowhere)."""
    if problem.dynamics is None or problem.effort is None:
        return ""
    q = problem.path(grid, 0)
    g = np.array([problem.dynamics.gravity(row) for row in q])
    over = np.abs(g) > problem.effort[None, :]
    if not over.any():
        return ""
    parts = []
    for j in np.flatnonzero(over.any(axis=0)):
        idx = np.flatnonzero(over[:, j])
        parts.append(
            f"joint {problem.effort_names[j]!r} for s in [{grid[idx[0]]:.6g}, {grid[idx[-1]]:.6g}] "
            f"(up to {np.abs(g[idx, j]).max():.4g} against {problem.effort[j]:.4g})"
        )
    return (
        "; gravity alone exceeds the torque limit of "
        + ", ".join(parts)
        + " (those postures cannot be held at rest)"
    )


def diagnose(
    problem: TimingProblem, grid: FloatArray, instance: Any, controllable: Any, code: Any
) -> InfeasibleError:
    """The InfeasibleError for a failed TOPP-RA run: where, what kind of failure, which limits bind."""
    n = grid.size
    gravity = _gravity_ranges(problem, grid)
    K = None if controllable is None else np.asarray(controllable, dtype=np.float64)
    feasible = np.asarray(instance.compute_feasible_sets(), dtype=np.float64)
    empty = np.flatnonzero(np.isnan(feasible).any(axis=1) | (feasible[:, 0] > feasible[:, 1]))
    span = ""
    if empty.size:
        i = int(empty[0])
        what = "infeasible start" if i == 0 else "empty controllable set"
        span = (
            f"; no path velocity at all is admissible at {empty.size} of the {n} grid points, "
            f"for s in [{grid[empty[0]]:.6g}, {grid[empty[-1]]:.6g}]"
        )
        _, binding = _binding(_stage_rows(problem, grid, i, None), None)
    elif K is not None and np.isnan(K).any():
        i = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())
        what = "infeasible start" if i == 0 else "empty controllable set"
        _, binding = _binding(_stage_rows(problem, grid, i, K[i + 1] if i + 1 < n else None), None)
    elif K is not None and K[0, 0] > 1e-5:
        i, what = 0, "infeasible start"
        _, binding = _binding(_stage_rows(problem, grid, 0, K[1] if n > 1 else None), 0.0)
    else:
        return InfeasibleError(
            f"TOPP-RA failed numerically for robot {problem.robot.name!r} (return code {code}); "
            "try another grid_points, or fallback='scale'" + gravity,
            conflicts=("toppra",),
        )
    s = float(grid[i])
    limits = (
        ", ".join(label for label, _ in binding)
        if binding
        else "none violated alone (numerical conditioning)"
    )
    message = (
        f"no feasible timing for robot {problem.robot.name!r}: TOPP-RA reports an {what} at path position "
        f"s={s:.6g} of {problem.path.length:.6g} (grid point {i} of {n}, {where(problem, s)}){span}; "
        f"binding limits: {limits}{gravity}. Relax the limits (velocity_scale, acceleration_scale, "
        "effort_scale) or change the path (fallback='scale' would slow down uniformly instead)"
    )
    return InfeasibleError(message, conflicts=tuple(dict.fromkeys(c for _, c in binding)))
