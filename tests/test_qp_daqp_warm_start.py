"""The DAQP backend's warm start: rows active at their lower bound restart at their lower bound."""

from __future__ import annotations

import numpy as np

from kinesynth.solvers.qp import QPProblem, RowBlock, Status, WorkspaceCache, solve


def lower_bound_problem(q: np.ndarray) -> QPProblem:
    """min ½xᵀPx + qᵀx s.t. x ≥ 0 and Σx ≤ 10: with q mostly positive, most x_i sit at their lower bound."""
    n = len(q)
    M = np.random.default_rng(0).normal(size=(n, n)) / np.sqrt(n)
    P = M.T @ M + np.eye(n)
    blocks = [RowBlock(np.eye(n), 0.0, np.inf, "x"), RowBlock(np.ones((1, n)), -np.inf, 10.0, "sum")]
    return QPProblem(P, q, blocks)


def test_daqp_warm_start_at_lower_bounds_is_faster_and_gives_the_same_solution() -> None:
    rng = np.random.default_rng(1)
    q = rng.uniform(0.2, 1.0, 40)
    q[:5] = -1.0  # five free coordinates, 35 rows at their lower bound
    first, second = lower_bound_problem(q), lower_bound_problem(q + rng.normal(0, 0.01, 40))
    cache = WorkspaceCache()
    assert solve(first, "daqp", cache).status == Status.SOLVED
    warm = solve(second, "daqp", cache)
    cold = solve(second, "daqp")
    assert warm.status == cold.status == Status.SOLVED
    assert sum(name.startswith("x[") for name in cold.active) >= 30  # lower bounds active at the optimum
    assert np.all(cold.y[:40][[name.startswith("x[") for name in second.names[:40]]] <= 0.0)
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-10)
    assert warm.objective == cold.objective or abs(warm.objective - cold.objective) < 1e-12
    assert warm.iterations < cold.iterations // 4, (warm.iterations, cold.iterations)
