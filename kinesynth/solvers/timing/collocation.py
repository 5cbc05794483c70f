"""Collocation rows between TOPP-RA's grid points, added only where the rows at the grid points leave room
for an excess (step 3 of :mod:`kinesynth.solvers.timing`).

TOPP-RA's stage i constrains the motion at s_i and s_{i+1} (interpolation discretisation). Between them
the path acceleration u is constant and x = ṡ² = x_i + 2 d u is linear in d = s − s_i, so, on a grid
interval inside one PCHIP piece (p''' = P3 constant, P1, P2 = p', p'' at s_i):

- the joint acceleration q̈(d) = p'(d) u + p''(d) x(d) = P1 u + P2 x_i + (3 P2 u + P3 x_i) d + 5/2 P3 u d²
  is a quadratic in d: it deviates from the straight line through its end values by at most
  5/2 |P3| |u| h² / 4 over a span h between constrained points;
- the squared joint velocity g(d) = p'(d)² x(d) has g'' = 2 (p''² + p' P3) x + 8 p' p'' u, so it deviates
  from the line through its end values by at most max|g''| h² / 8.

With |p''| <= max over the ends (linear), |p'| <= (|p'(0)| + |p'(Δ)| + Δ max|p''|) / 2, x <= the larger
velocity bound of the ends (x_max = min_j v_j² / p'_j², toppra's ``JointVelocityConstraint``) and |u|
bounded by every stage's own rows (|p'_j| |u| <= a_j + |p''_j| x_max at either end, and
|u| <= max x_max / (2Δ)), these are bounds on what any solution of the stage can reach between the
constrained points: :func:`excess_bounds`, relative to a_j and v_j². Where a joint's bound exceeds
``COLLOCATION_TOL`` its stage also constrains it at 1 or 3 equally spaced inner points (the fewest that
bring the bound, which falls as h², within the tolerance; 3 at most). Elsewhere the rows at the grid
points already keep it within 1 + ``COLLOCATION_TOL`` of its limits between them (a uniform slowdown of at
most 0.05 % removes that), so the stage gets no inner rows for it. Intervals holding a waypoint (where p''
jumps, and P3 with it) and intervals so short that p' varies across them by less than
``COLLOCATION_MIN`` get no inner rows (their ends only; the verification refines them where needed).

The rows are packed: row r of stage i is a_ir u + b_ir x + c_ir <= 0 (accelerations in rad/s², c = −a_j,
as toppra poses them; squared velocities divided by v_j², c = −1), stages holding fewer rows padded
with −1 <= 0, so that TOPP-RA's 2-D LPs and its setup grow with the rows that are needed,
not with joints × points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinesynth.solvers.timing.path import JointPath

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: A joint gets inner rows on a grid interval where the rows at its ends alone could let it exceed its
#: acceleration limit (or its squared velocity limit) by more than this fraction.
COLLOCATION_TOL = 1e-3
#: The numbers of equally spaced inner points a joint can get on an interval.
INNER_POINTS = (1, 3)
#: An interval across which p' varies by less than this (relative) gets no inner points.
COLLOCATION_MIN = 1e-3

_KINDS = ("acceleration", "velocity")


@dataclass(frozen=True)
class CollocationRows:
    """Packed inner rows: ``a[i, r] u + b[i, r] x + c[i, r] <= 0`` for stage i (N+1 stages; padding rows
    are −1 <= 0).

    Per row before packing: its ``stage``, ``joint``, ``kind`` (0 acceleration, 1 velocity) and
    ``fraction`` of the grid interval; each acceleration point has two rows (both signs).
    """

    a: FloatArray
    b: FloatArray
    c: FloatArray
    stage: IntArray
    joint: IntArray
    kind: IntArray
    fraction: FloatArray

    @property
    def count(self) -> int:
        """The number of (unpadded) rows."""
        return int(self.stage.size)

    def intervals(self) -> IntArray:
        """The grid intervals that hold inner rows."""
        return np.unique(self.stage)


def _holds_waypoint(grid: FloatArray, knots: FloatArray) -> NDArray[np.bool_]:
    """Per grid interval (N,), whether a waypoint lies strictly inside it."""
    inside = np.zeros(grid.size - 1, dtype=bool)
    inner = knots[1:-1]
    cell = np.searchsorted(grid, inner, side="right") - 1
    strictly = (cell >= 0) & (cell < grid.size - 1) & (inner > grid[np.clip(cell, 0, grid.size - 1)])
    inside[cell[strictly]] = True
    return inside


def excess_bounds(
    path: JointPath, grid: FloatArray, velocity: FloatArray, acceleration: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per grid interval and joint (N, n): bounds on how far the rows at the interval's ends let the joint
    exceed its acceleration limit and its squared velocity limit between them (relative; see the module
    docstring); infinite on intervals holding a waypoint (where the third derivative jumps)."""
    _, p1, p2 = path.evaluate(grid)
    _, p1_end, p2_end = path.evaluate(grid[1:], left=True)
    p1, p2, p1_end, p2_end = np.abs(p1), np.abs(p2), np.abs(p1_end), np.abs(p2_end)
    p3 = np.abs(path.third(grid[:-1]))
    delta = np.diff(grid)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        x_max = np.min(velocity**2 / p1**2, axis=1)
        x_hi = np.maximum(x_max[:-1], x_max[1:])
        u_start = np.min((acceleration + p2 * x_max[:, None]) / p1, axis=1)[:-1]
        u_end = np.min((acceleration + p2_end * x_max[1:, None]) / p1_end, axis=1)
    u = np.minimum(np.minimum(u_start, u_end), x_hi / (2.0 * delta[:, 0]))[:, None]
    x = x_hi[:, None]
    p2_max = np.maximum(p2[:-1], p2_end)
    p1_max = 0.5 * (p1[:-1] + p1_end + delta * p2_max)
    with np.errstate(invalid="ignore"):
        acc = 2.5 * p3 * u * delta**2 / (4.0 * acceleration)
        curvature = 2.0 * (p2_max**2 + p1_max * p3) * x + 8.0 * p1_max * p2_max * u
        vel = curvature * delta**2 / (8.0 * velocity**2)
    holds = _holds_waypoint(grid, path.knots)
    acc[holds], vel[holds] = np.inf, np.inf
    return np.nan_to_num(acc, nan=np.inf), np.nan_to_num(vel, nan=np.inf)


def without_inner_rows(path: JointPath, grid: FloatArray) -> NDArray[np.bool_]:
    """Per grid interval (N,), whether it gets no inner rows: a waypoint lies strictly inside it (a long
    densely sampled path: p'' jumps there and a stop may lie there, which an inner point would force on
    the whole interval, x being linear in s), or p' varies across it by less than COLLOCATION_MIN (the
    rows would duplicate its ends and spoil the 2-D LPs' conditioning; the excess between its ends is of
    that order squared). Such intervals are constrained at their ends only and refined where needed."""
    _, p1, p2 = path.evaluate(grid[:-1])
    variation = np.diff(grid) * np.max(np.abs(p2), axis=1)
    return _holds_waypoint(grid, path.knots) | (variation < COLLOCATION_MIN * np.max(np.abs(p1), axis=1))


def inner_points(bound: FloatArray) -> IntArray:
    """How many equally spaced inner points each bound needs: 0 within COLLOCATION_TOL, else the fewest
    of INNER_POINTS whose spacing Δ/(P+1) brings it within (the bound falls as the spacing squared),
    else the most."""
    need = bound > COLLOCATION_TOL
    points = np.where(need, INNER_POINTS[-1], 0).astype(np.intp)
    for count in reversed(INNER_POINTS[:-1]):
        points[need & (bound <= COLLOCATION_TOL * (count + 1) ** 2)] = count
    return points


def collocation_rows(
    path: JointPath, grid: FloatArray, velocity: FloatArray, acceleration: FloatArray
) -> CollocationRows:
    """The inner rows each stage needs (:func:`excess_bounds`, :func:`inner_points`), packed."""
    skip = without_inner_rows(path, grid)[:, None]
    bounds = [np.where(skip, 0.0, bound) for bound in excess_bounds(path, grid, velocity, acceleration)]
    stage_parts, joint_parts, kind_parts, fraction_parts = [], [], [], []
    for kind, bound in enumerate(bounds):
        points = inner_points(bound)
        stage, joint = np.nonzero(points)
        count = points[stage, joint]
        first = np.cumsum(count) - count
        order = np.arange(int(count.sum())) - np.repeat(first, count)  # 0 .. count-1 within each entry
        stage_parts.append(np.repeat(stage, count))
        joint_parts.append(np.repeat(joint, count))
        kind_parts.append(np.full(order.size, kind, dtype=np.intp))
        fraction_parts.append((order + 1.0) / (np.repeat(count, count) + 1.0))
    stage, joint = np.concatenate(stage_parts), np.concatenate(joint_parts)
    kind, fraction = np.concatenate(kind_parts), np.concatenate(fraction_parts)
    a, b = _coefficients(path, grid, stage, joint, kind, fraction, velocity)
    c = np.where(kind == 0, -acceleration[joint], -1.0)
    acc = kind == 0  # both signs of every acceleration row
    stage, joint = np.concatenate([stage, stage[acc]]), np.concatenate([joint, joint[acc]])
    kind, fraction = np.concatenate([kind, kind[acc]]), np.concatenate([fraction, fraction[acc]])
    a, b, c = np.concatenate([a, -a[acc]]), np.concatenate([b, -b[acc]]), np.concatenate([c, c[acc]])
    order = np.argsort(stage, kind="stable")
    stage, joint, kind, fraction = stage[order], joint[order], kind[order], fraction[order]
    starts = np.searchsorted(stage, np.arange(grid.size))
    rank = np.arange(stage.size) - starts[stage]
    width = int(rank.max()) + 1 if rank.size else 0
    packed = [np.zeros((grid.size, width)), np.zeros((grid.size, width)), np.full((grid.size, width), -1.0)]
    for target, values in zip(packed, (a, b, c), strict=True):
        target[stage, rank] = values[order]
    return CollocationRows(*packed, stage, joint, kind, fraction)


def _coefficients(
    path: JointPath,
    grid: FloatArray,
    stage: IntArray,
    joint: IntArray,
    kind: IntArray,
    fraction: FloatArray,
    velocity: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Row coefficients (a, b) at each inner point, for one joint each: accelerations (p' + 2 d p'') u + p'' x
    (one sign), squared velocities p'² (x + 2 d u) / v_j²."""
    d = fraction * (grid[stage + 1] - grid[stage])
    s = grid[stage] + d
    knots, c = path.knots, path.spline.c
    piece = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, knots.size - 2)
    tau = s - knots[piece]
    c0, c1, c2 = c[0, piece, joint], c[1, piece, joint], c[2, piece, joint]
    p1 = (3.0 * c0 * tau + 2.0 * c1) * tau + c2
    p2 = 6.0 * c0 * tau + 2.0 * c1
    square = p1**2 / velocity[joint] ** 2
    is_acc = kind == 0
    return np.where(is_acc, p1 + 2.0 * d * p2, 2.0 * d * square), np.where(is_acc, p2, square)
