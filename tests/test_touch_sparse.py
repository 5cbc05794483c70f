"""Sparse keyframe projection: agreement with a cvxpy formulation, the λ = 0 and large-λ limits, the
bounds, the warm-started λ path, the robot-aware form and the motion primitives."""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest

import kinesynth as ks
from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.solvers.qp import RowBlock
from kinesynth.solvers.sparse_projection import (
    lambda_max,
    sparse_posture_edit,
    sparse_projection,
    sparse_projection_path,
)
from kinesynth.synthesis.touch.primitives import motion_primitives


def problem(n: int, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    F = rng.normal(size=(n, k))
    return rng.normal(size=n), F / np.linalg.norm(F, axis=0)


def cvxpy_objective(p: np.ndarray, F: np.ndarray, lam: float, lower=None, upper=None) -> float:
    """The problem as written on the slide, in cvxpy (Clarabel, tight tolerances): an independent reference."""
    rho = cp.Variable(F.shape[1])
    constraints = []
    if lower is not None:
        constraints.append(F @ rho >= lower)
    if upper is not None:
        constraints.append(F @ rho <= upper)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(p - F @ rho) + lam * cp.norm1(rho)), constraints)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return float(prob.value)


@pytest.mark.parametrize("backend", ["daqp", "osqp", "cvxpy"])
@pytest.mark.parametrize(("n", "k", "lam"), [(32, 8, 0.2), (32, 40, 0.5), (12, 30, 0.05)])
def test_agrees_with_cvxpy_to_1e6(backend: str, n: int, k: int, lam: float) -> None:
    p, F = problem(n, k, seed=n + k)
    lower, upper = np.full(n, -0.4), np.full(n, 0.6)
    result = sparse_projection(p, F, lam, lower, upper, backend=backend)
    reference = cvxpy_objective(p, F, lam, lower, upper)
    assert result.objective == pytest.approx(reference, abs=1e-6)
    assert np.all(result.value >= lower - 1e-7) and np.all(result.value <= upper + 1e-7)
    np.testing.assert_allclose(result.value, F @ result.coefficients, atol=1e-12)
    recomputed = np.sum((p - F @ result.coefficients) ** 2) + lam * np.abs(result.coefficients).sum()
    assert result.objective == pytest.approx(recomputed, rel=1e-12)
    assert set(result.support) == set(
        np.flatnonzero(np.abs(result.coefficients) > 1e-9 * max(1, np.abs(result.coefficients).max()))
    )
    assert 0 < len(result.support) <= k


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
@pytest.mark.parametrize(("n", "k", "lam"), [(12, 60, 0.1), (32, 200, 0.3)])
def test_many_primitives_agree_with_cvxpy_under_binding_value_rows(
    backend: str, n: int, k: int, lam: float
) -> None:
    """K > 2n goes through the working set of primitives, whose optimality test uses the multipliers of
    the value rows: bounds and an extra block G v ≤ h, made binding, against the cvxpy formulation."""
    p, F = problem(n, k, seed=k)
    G = np.random.default_rng(k + 1).normal(size=(3, n))
    free = sparse_projection(p, F, lam, -0.4, 0.5, backend=backend)
    h = G @ free.value - 0.1  # every extra row cuts off the solution without it
    extra = RowBlock(G, -np.inf, h, "extra")
    result = sparse_projection(p, F, lam, -0.4, 0.5, backend=backend, value_rows=[extra])
    assert any(name.startswith("extra") for name in result.active)
    rho = cp.Variable(k)
    value = F @ rho
    prob = cp.Problem(
        cp.Minimize(cp.sum_squares(p - value) + lam * cp.norm1(rho)),
        [value >= -0.4, value <= 0.5, G @ value <= h],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert result.objective == pytest.approx(float(prob.value), abs=1e-6)
    assert free.objective == pytest.approx(
        cvxpy_objective(p, F, lam, np.full(n, -0.4), np.full(n, 0.5)), abs=1e-6
    )
    assert np.all(G @ result.value <= h + 1e-7) and np.all(np.abs(result.value - 0.05) <= 0.45 + 1e-7)
    assert 0 < len(result.support) < k


def test_lambda_zero_is_the_least_squares_projection() -> None:
    p, F = problem(32, 10, seed=1)
    result = sparse_projection(p, F, 0.0)
    least_squares, *_ = np.linalg.lstsq(F, p, rcond=None)
    np.testing.assert_allclose(result.coefficients, least_squares, atol=1e-6)
    assert result.objective == pytest.approx(float(np.sum((p - F @ least_squares) ** 2)), abs=1e-8)


def test_large_lambda_gives_zero_coefficients() -> None:
    p, F = problem(32, 20, seed=2)
    top = lambda_max(p, F)
    assert top == pytest.approx(2 * np.abs(F.T @ p).max())
    zero = sparse_projection(p, F, 1.01 * top)
    assert not len(zero.support) and np.abs(zero.coefficients).max() < 1e-9
    assert zero.objective == pytest.approx(float(p @ p), rel=1e-9)
    assert len(sparse_projection(p, F, 0.9 * top).support) >= 1


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
def test_lambda_path_matches_cold_solves(backend: str) -> None:
    p, F = problem(32, 30, seed=3)
    lams = lambda_max(p, F) * np.geomspace(1.0, 1e-3, 12)
    path = sparse_projection_path(p, F, lams, -0.5, 0.5, backend=backend)
    cold = [sparse_projection(p, F, lam, -0.5, 0.5, backend=backend) for lam in lams]
    for warm, fresh in zip(path, cold, strict=True):
        assert warm.objective == pytest.approx(fresh.objective, abs=1e-7)
    assert len(path[0].support) == 0 and len(path[-1].support) >= len(path[len(path) // 2].support) > 0


def test_lambda_path_is_warm_started() -> None:
    """DAQP starts each λ from the previous λ's active set, in the one workspace of the path."""
    p, F = problem(32, 30, seed=3)
    lams = lambda_max(p, F) * np.geomspace(1.0, 1e-3, 12)
    path = sparse_projection_path(p, F, lams, -0.5, 0.5, backend="daqp")
    cold = [sparse_projection(p, F, lam, -0.5, 0.5, backend="daqp") for lam in lams]
    assert sum(r.iterations for r in path[1:]) < sum(r.iterations for r in cold[1:])


def test_infeasible_bounds_name_their_rows() -> None:
    p, F = problem(4, 2, seed=4)
    # Two primitives cannot put all four values above 1.
    with pytest.raises(InfeasibleError) as caught:
        sparse_projection(p, F, 0.1, lower=np.ones(4), upper=np.full(4, 2.0))
    assert any(name.startswith("value[") for name in caught.value.conflicts)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lam": -1.0}, "lam must be"),
        ({"lam": 0.1, "lower": np.ones(3)}, "lower must be a number or 5 numbers"),
        ({"lam": 0.1, "lower": 1.0, "upper": 0.0}, r"lower\[0\] = 1.0 is above upper\[0\] = 0.0"),
        ({"lam": 0.1, "backend": "gurobi"}, "backend must be one of"),
    ],
)
def test_bad_input_is_named(kwargs: dict, match: str) -> None:
    p, F = problem(5, 3, seed=5)
    with pytest.raises(InvalidInputError, match=match):
        sparse_projection(p, F, **kwargs)
    with pytest.raises(InvalidInputError, match=r"primitives must have shape \(5, any\)"):
        sparse_projection(p, F[:4], 0.1)


def test_robot_aware_form_respects_limits_and_is_verified() -> None:
    robot = ks.load_robot("talos")
    q = robot.posture("standing")
    rng = np.random.default_rng(6)
    keyframes = np.array([q, q + rng.normal(0, 0.2, robot.nq), q + rng.normal(0, 0.2, robot.nq)])
    keyframes = np.clip(keyframes, robot.lower, robot.upper)
    primitives = motion_primitives(keyframes, 0, rng.normal(0, 0.3, (5, robot.nq)))
    prediction = 3.0 * primitives.matrix[:, 0] + rng.normal(0, 0.05, robot.nq)  # far past the limits
    edit = sparse_posture_edit(
        robot, q, prediction, primitives.matrix, 0.1, fixed_frames="feet", balance=True
    )
    value = edit.projection.value
    assert np.all(q + value >= robot.lower - 1e-7) and np.all(q + value <= robot.upper + 1e-7)
    assert edit.result.status in ("solved", "max_iterations")
    assert robot.within_limits(edit.result.q)
    assert any(name.startswith("joint_limit") for name in edit.projection.active)


def test_motion_primitives_are_unit_keyframe_differences_and_responses() -> None:
    keyframes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    responses = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]])
    primitives = motion_primitives(keyframes, 1, responses)
    np.testing.assert_allclose(np.linalg.norm(primitives.matrix, axis=0), 1.0)
    # Towards keyframe 0 (−x), towards keyframe 2 (+y), 1 − 0 repeats −x (dropped), 2 − 1 repeats +y
    # (dropped), response 0 (+z); response 1 repeats it with the other sign, response 2 is zero.
    assert primitives.labels == ("keyframe 0 - keyframe 1", "keyframe 2 - keyframe 1", "response 0")
    np.testing.assert_allclose(primitives.matrix, [[-1, 0, 0], [0, 1, 0], [0, 0, 1]], atol=1e-15)
    only = motion_primitives(keyframes, 0, responses, from_keyframes=False)
    assert only.labels == ("response 0",)
