"""TOPP-RA's constraints on the path and the solve (step 3 of :mod:`kinesynth.solvers.timing`)."""

from __future__ import annotations

import contextlib
import functools
from typing import Any

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint as tc
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

from kinesynth.errors import InvalidInputError
from kinesynth.solvers.timing.collocation import CollocationRows, collocation_rows
from kinesynth.solvers.timing.diagnosis import diagnose
from kinesynth.solvers.timing.laws import SPEED_CAP, ConstAccelLaw, DemoLaw
from kinesynth.solvers.timing.passes import controllable_sets, forward_pass
from kinesynth.solvers.timing.problem import Dynamics, TimingProblem

FloatArray = NDArray[np.float64]


class _VelocityLimit(tc.JointVelocityConstraint):
    """toppra's ``JointVelocityConstraint``, without building its description string on construction
    (``numpy`` array formatting of every limit: milliseconds for a humanoid); limits are checked here."""

    def _assert_valid_limits(self) -> None:
        if self.vlim.shape[1] != 2 or not np.all(self.vlim[:, 0] < self.vlim[:, 1]):
            raise InvalidInputError("velocity limits must be (n, 2) with lower < upper")
        self._format_string = f"    Velocity limit: {self.dof} joints\n"


class _PathSpeedLimit(tc.LinearConstraint):
    """ṡ <= ṡ_d(s): the demonstrated path speed as an upper bound (keep-timing mode)."""

    def __init__(self, demo: DemoLaw, dof: int) -> None:
        super().__init__()
        self.dof = dof
        self._demo = demo

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        speed = np.minimum(self._demo.speed_at(np.asarray(gridpoints)), SPEED_CAP)
        xbound = np.column_stack([np.zeros_like(speed), speed**2])
        return None, None, None, None, None, None, xbound


def _left_limit_rows(grid: FloatArray, knots: FloatArray) -> NDArray[np.intp]:
    """Indices of the grid points that are interior waypoints (where p'' jumps)."""
    inner = knots[1:-1]
    idx = np.searchsorted(grid, inner)
    idx = idx[idx < grid.size]
    return np.unique(idx[np.isin(grid[idx], inner)])


def _one_sided(
    a: FloatArray,
    b: FloatArray,
    b_left: FloatArray,
    c: FloatArray,
    F: FloatArray,
    g: FloatArray,
    grid: FloatArray,
) -> tuple:
    """toppra's interpolation discretisation, with each interval's far end evaluated with that interval's p''.

    Stage i constrains the motion at s_i and at s_{i+1} (with x_{i+1} = x_i + 2Δ_i u_i). PCHIP's p''
    jumps at waypoints, and toppra takes one value per grid point (the right limit, the interval after);
    the far end of interval i belongs to interval i, so it takes the left limit ``b_left``.
    """
    out = list(
        tc.linear_constraint.canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, grid, identical=True)
    )
    d = a.shape[1]
    out[0][:-1, d:] = a[1:] + 2.0 * np.diff(grid)[:, None] * b_left[1:]
    out[1][:-1, d:] = b_left[1:]
    return tuple(out)


class _PathAcceleration(tc.LinearConstraint):
    """Joint accelerations q̈ = p'(s) u + p''(s) x within the limits at both ends of each grid interval
    (toppra's interpolation discretisation, x_{i+1} = x_i + 2Δ_i u), each end with that interval's p''
    (its left limit at a waypoint: toppra takes one p'' per grid point, the right limit, and raw TOPP-RA
    exceeds the acceleration limits at waypoints)."""

    def __init__(self, acceleration: FloatArray) -> None:
        super().__init__()
        self.dof = acceleration.size
        self.identical = True
        self.discretization_type = tc.DiscretizationType.Interpolation
        self._acceleration = acceleration

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        grid = np.asarray(gridpoints, dtype=np.float64)
        _, p1, p2 = path.evaluate(grid)
        _, p1_end, p2_end = path.evaluate(np.append(grid[1:], grid[-1]), left=True)
        delta = np.append(np.diff(grid), 0.0)[:, None]
        a = np.hstack([p1, p1_end + 2.0 * delta * p2_end])
        b = np.hstack([p2, p2_end])
        m = a.shape[1]
        F = np.vstack([np.eye(m), -np.eye(m)])
        limit = np.tile(self._acceleration, 4)
        return a, b, np.zeros_like(a), F, limit, None, None


class _InnerRows(tc.LinearConstraint):
    """The packed collocation rows a u + b x + c <= 0 of :mod:`.collocation`, computed for one grid."""

    def __init__(self, rows: CollocationRows, grid: FloatArray, dof: int) -> None:
        super().__init__()
        self.dof = dof
        self.identical = True
        self._rows = rows
        self._grid = grid

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        if not np.array_equal(np.asarray(gridpoints), self._grid):
            raise InvalidInputError("the collocation rows were computed for another grid")
        rows = self._rows
        m = rows.a.shape[1]
        return rows.a, rows.b, rows.c, np.eye(m), np.zeros(m), None, None


class _PathTorque(tc.LinearConstraint):
    """Torque limits of all actuated joints: τ = A(s) u + B(s) x + g(s) by RNEA, as toppra's
    ``SecondOrderConstraint`` computes them, both sides of every waypoint on the grid."""

    def __init__(self, dynamics: Dynamics, effort: FloatArray, dof: int, knots: FloatArray) -> None:
        super().__init__()
        self.dof = dof
        self.identical = True
        self.discretization_type = tc.DiscretizationType.Interpolation
        self._dynamics = dynamics
        self._limit = effort
        self._knots = knots

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        grid = np.asarray(gridpoints, dtype=np.float64)
        dyn = self._dynamics
        q, p1, p2 = path(grid, 0), path(grid, 1), path(grid, 2)
        zero = np.zeros(q.shape[1])
        c = np.array([dyn.gravity(row) for row in q])
        a = np.array([dyn(qi, zero, p1i) for qi, p1i in zip(q, p1, strict=True)]) - c
        b = np.array([dyn(qi, p1i, p2i) for qi, p1i, p2i in zip(q, p1, p2, strict=True)]) - c
        b_left = b.copy()
        idx = _left_limit_rows(grid, self._knots)
        if idx.size:
            p2_left = path(grid[idx] - 1e-12 * max(1.0, grid[-1]), 2)
            b_left[idx] = np.array([dyn(q[i], p1[i], p2_left[k]) for k, i in enumerate(idx)]) - c[idx]
        m = self._limit.size
        F = np.vstack([np.eye(m), -np.eye(m)])
        g = np.concatenate([self._limit, self._limit])
        return _one_sided(a, b, b_left, c, F, g, grid)


def toppra_constraints(
    problem: TimingProblem, grid: FloatArray, inner: bool = True
) -> tuple[list[Any], CollocationRows]:
    """TOPP-RA's constraints on ``grid``, and the collocation rows (among them unless ``inner`` is False:
    then the rows at the grid points only)."""
    path_joints = problem.velocity.size
    knots = problem.path.knots
    rows = collocation_rows(problem.path, grid, problem.velocity, problem.acceleration)
    constraints: list[Any] = [
        _VelocityLimit(np.column_stack([-problem.velocity, problem.velocity])),
        _PathAcceleration(problem.acceleration),
    ]
    if inner and rows.count:
        constraints.append(_InnerRows(rows, grid, path_joints))
    if problem.dynamics is not None and problem.effort is not None:
        constraints.append(_PathTorque(problem.dynamics, problem.effort, path_joints, knots))
    if problem.demo is not None:
        constraints.append(_PathSpeedLimit(problem.demo, path_joints))
    return constraints, rows


@functools.cache
def _blas_controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded_blas() -> contextlib.AbstractContextManager[Any]:
    """BLAS limited to one thread (threadpoolctl) while TOPP-RA runs.

    toppra's seidel wrapper multiplies every constraint's coefficients by its F in one matrix product
    ((N+1) × m by m × k) and then solves small 2-D LPs; a product of that size is threaded by OpenBLAS, and
    waking its threads costs tens of milliseconds on a busy machine (the product itself takes 0.1 ms).
    """
    return _blas_controller().limit(limits=1, user_api="blas")


def _instance(constraints: list[Any], problem: TimingProblem, grid: FloatArray) -> Any:
    return toppra.algorithm.TOPPRA(
        constraints,
        problem.path,
        gridpoints=grid,
        solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )


def solve_toppra(problem: TimingProblem, grid: FloatArray) -> tuple[ConstAccelLaw, CollocationRows]:
    """TOPP-RA (seidel) on ``grid``: the time law, and the collocation rows it used.

    The passes are :mod:`.passes` (toppra's, step for step); where they fail, toppra's own
    ``compute_parameterization`` runs on a fresh instance for the diagnosis.
    """
    constraints, rows = toppra_constraints(problem, grid)
    with single_threaded_blas():
        wrapper = _instance(constraints, problem, grid).solver_wrapper
        sets = controllable_sets(wrapper, grid.size - 1)
        sd = None if sets is None else forward_pass(wrapper, sets)
        if sd is None or np.isnan(sd).any():
            instance = _instance(constraints, problem, grid)
            _, sd, _, controllable = instance.compute_parameterization(0.0, 0.0, return_data=True)
            code = instance.problem_data.return_code
            if code != toppra.algorithm.ParameterizationReturnCode.Ok or sd is None or np.isnan(sd).any():
                raise diagnose(problem, grid, instance, controllable, code)
    return ConstAccelLaw(grid, np.asarray(sd, dtype=np.float64), problem.path.knots), rows
