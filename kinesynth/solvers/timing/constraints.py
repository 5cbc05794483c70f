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
from kinesynth.solvers.timing.diagnosis import diagnose
from kinesynth.solvers.timing.laws import SPEED_CAP, ConstAccelLaw, DemoLaw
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


#: Where inside each grid interval TOPP-RA's stage also constrains the joint accelerations and the joint
#: velocities (fractions of Δs_i).
ACCELERATION_POINTS = (0.5,)
VELOCITY_POINTS = (0.25, 0.5, 0.75)
#: An interval across which p' varies by less than this (relative) gets no inner points.
COLLOCATION_MIN = 1e-3


def collocation_points(grid: FloatArray, fractions: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The points of every stage at ``fractions`` of its grid interval: s (N+1, P) and the offsets
    d = s − s_i (x(s) = x_i + 2 d u there); the last stage repeats its grid point."""
    delta = np.append(np.diff(grid), 0.0)
    offset = delta[:, None] * fractions[None, :]
    return grid[:, None] + offset, offset


class _PathKinematics(tc.LinearConstraint):
    """Joint accelerations q̈ = p'(s) u + p''(s) x(s) and velocities p'(s)² x(s) <= v² at the collocation
    points of each grid interval (x(s) = x_i + 2 (s − s_i) u, exact between grid points): one stage
    constrains its interval's start, inner points and end (with that interval's p'', its left limit at a
    waypoint; toppra takes one p'' per grid point, the right limit, and raw TOPP-RA exceeds the
    acceleration limits at waypoints), so the motion between grid points is within the limits up to
    the variation between collocation points. Velocities at the grid points are toppra's
    ``JointVelocityConstraint``."""

    def __init__(self, velocity: FloatArray, acceleration: FloatArray) -> None:
        super().__init__()
        self.dof = acceleration.size
        self.identical = True
        self.discretization_type = tc.DiscretizationType.Interpolation
        self._velocity = velocity
        self._acceleration = acceleration

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        grid = np.asarray(gridpoints, dtype=np.float64)
        rows, n = grid.size, self.dof
        # accelerations at the interval's start, its inner points and its end (p'' of this interval)
        s, d = collocation_points(grid, np.array([0.0, *ACCELERATION_POINTS, 1.0]))
        _, p1, p2 = path.evaluate(s[:, :-1].ravel())
        _, p1_end, p2_end = path.evaluate(s[:, -1], left=True)
        points = s.shape[1]
        p1 = np.concatenate([p1.reshape(rows, points - 1, n), p1_end[:, None]], axis=1)
        p2 = np.concatenate([p2.reshape(rows, points - 1, n), p2_end[:, None]], axis=1)
        acc_a = (p1 + 2.0 * d[:, :, None] * p2).reshape(rows, -1)
        acc_b = p2.reshape(rows, -1)
        # velocities at the inner points (at the grid points: toppra's JointVelocityConstraint)
        s, d = collocation_points(grid, np.array(VELOCITY_POINTS))
        square = (path.evaluate(s.ravel())[1] / self._velocity).reshape(rows, -1) ** 2
        vel_d = np.repeat(d, n, axis=1)
        a = np.hstack([acc_a, 2.0 * vel_d * square])
        b = np.hstack([acc_b, square])
        # Inner points only where they matter and are safe: not where a waypoint lies strictly inside the
        # interval (a long densely sampled path: p'' jumps there and a stop may lie there, which an inner
        # point would force on the whole interval, x being linear in s), and not on an interval so short
        # that p' varies across it by less than COLLOCATION_MIN (the rows would duplicate its ends and
        # spoil the 2-D LPs' conditioning; the excess between its ends is of that order squared). Such
        # intervals are constrained at their ends only and refined where that is not enough.
        variation = np.diff(grid, append=grid[-1]) * np.max(np.abs(p2[:, 0]), axis=1)
        short = variation < COLLOCATION_MIN * np.max(np.abs(p1[:, 0]), axis=1)
        inside = _holds_waypoint(grid, path.knots) | short
        a[inside, n : n * (points - 1)] = b[inside, n : n * (points - 1)] = 0.0
        a[inside, acc_a.shape[1] :] = b[inside, acc_a.shape[1] :] = 0.0
        m_acc, m_vel = acc_a.shape[1], square.shape[1]
        F = np.zeros((2 * m_acc + m_vel, m_acc + m_vel))
        F[:m_acc, :m_acc] = np.eye(m_acc)
        F[m_acc : 2 * m_acc, :m_acc] = -np.eye(m_acc)
        F[2 * m_acc :, m_acc:] = np.eye(m_vel)
        limit = np.tile(self._acceleration, points)
        g = np.concatenate([limit, limit, np.ones(m_vel)])  # velocity rows divided by v²
        return a, b, np.zeros_like(a), F, g, None, None


def _holds_waypoint(grid: FloatArray, knots: FloatArray) -> NDArray[np.bool_]:
    """Per stage (N+1,), whether a waypoint lies strictly inside its grid interval (False for the last)."""
    inside = np.zeros(grid.size, dtype=bool)
    inner = knots[1:-1]
    cell = np.searchsorted(grid, inner, side="right") - 1
    strictly = (cell >= 0) & (cell < grid.size - 1) & (inner > grid[np.clip(cell, 0, grid.size - 1)])
    inside[cell[strictly]] = True
    return inside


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


def toppra_constraints(problem: TimingProblem) -> list[Any]:
    path_joints = problem.velocity.size
    knots = problem.path.knots
    constraints: list[Any] = [
        _VelocityLimit(np.column_stack([-problem.velocity, problem.velocity])),
        _PathKinematics(problem.velocity, problem.acceleration),
    ]
    if problem.dynamics is not None and problem.effort is not None:
        constraints.append(_PathTorque(problem.dynamics, problem.effort, path_joints, knots))
    if problem.demo is not None:
        constraints.append(_PathSpeedLimit(problem.demo, path_joints))
    return constraints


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


def solve_toppra(problem: TimingProblem, grid: FloatArray) -> ConstAccelLaw:
    with single_threaded_blas():
        instance = toppra.algorithm.TOPPRA(
            toppra_constraints(problem),
            problem.path,
            gridpoints=grid,
            solver_wrapper="seidel",
            parametrizer="ParametrizeConstAccel",
        )
        _, sd, _, controllable = instance.compute_parameterization(0.0, 0.0, return_data=True)
    code = instance.problem_data.return_code
    if code != toppra.algorithm.ParameterizationReturnCode.Ok or sd is None or np.isnan(sd).any():
        raise diagnose(problem, grid, instance, controllable, code)
    return ConstAccelLaw(grid, np.asarray(sd, dtype=np.float64), problem.path.knots)
