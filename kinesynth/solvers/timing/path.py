"""The geometric path of the timing: PCHIP through the waypoints over their chord length, and the TOPP-RA grid.

Steps 1 and 2 of the method in :mod:`kinesynth.solvers.timing`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import toppra
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator

from kinesynth.errors import InvalidInputError
from kinesynth.validation import check_count

FloatArray = NDArray[np.float64]

#: Automatic grid: interpolation error bound ½·max|p''|·Δs², largest step (path units), minimum size.
GRID_ERROR = 1e-3
GRID_STEP = 0.05
GRID_MIN_POINTS = 100
GRID_MAX_POINTS = 50_000


class JointPath(toppra.interpolator.AbstractGeometricPath):
    """PCHIP through waypoints (K, n) over their cumulative joint-space chord length s in [0, L].

    A toppra geometric path: ``path(s, order)`` for order 0, 1, 2 (positions, p', p'').
    """

    def __init__(self, waypoints: ArrayLike, smooth: bool = False) -> None:
        """``smooth``: a C² cubic spline (SciPy ``CubicSpline``, not-a-knot) instead of PCHIP, for timing
        with a jerk limit: PCHIP's p'' jumps at the waypoints, so the joint acceleration would jump there
        (unbounded jerk) unless the motion stopped at each one; the spline may overshoot between them."""
        w = np.asarray(waypoints, dtype=np.float64)
        steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
        if w.ndim != 2 or w.shape[0] < 2 or not np.all(steps > 0):
            raise InvalidInputError("JointPath needs at least 2 waypoints, consecutive ones distinct")
        self.points = w
        self.knots = np.concatenate([[0.0], np.cumsum(steps)])
        self.length = float(self.knots[-1])
        self._pchip = (
            CubicSpline(self.knots, w, axis=0) if smooth else PchipInterpolator(self.knots, w, axis=0)
        )
        self._orders = (self._pchip, self._pchip.derivative(1), self._pchip.derivative(2))

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        return self._orders[order](path_positions)

    @property
    def spline(self) -> PchipInterpolator | CubicSpline:
        """The SciPy piecewise cubic (PCHIP, or the C² spline with ``smooth``); ``.c`` is (4, K-1, n)."""
        return self._pchip

    @property
    def dof(self) -> int:
        return int(self.points.shape[1])

    @property
    def waypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """(knots, points): toppra's convention for interpolating paths."""
        return self.knots, self.points

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    def evaluate(self, s: FloatArray, left: bool = False) -> tuple[FloatArray, FloatArray, FloatArray]:
        """p, p', p'' (len(s), n) in one pass (Horner on the PCHIP pieces; at a waypoint the right limits,
        or with ``left`` the left limits)."""
        c = self._pchip.c
        side = "left" if left else "right"
        i = np.clip(np.searchsorted(self.knots, s, side=side) - 1, 0, self.knots.size - 2)
        tau = (s - self.knots[i])[:, None]
        c0, c1, c2, c3 = c[0, i], c[1, i], c[2, i], c[3, i]
        p = ((c0 * tau + c1) * tau + c2) * tau + c3
        p1 = (3.0 * c0 * tau + 2.0 * c1) * tau + c2
        p2 = 6.0 * c0 * tau + 2.0 * c1
        return p, p1, p2

    def derivatives(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """p', p'' (len(s), n) (right limits at waypoints): :meth:`evaluate` without the positions."""
        c = self._pchip.c
        i = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.knots.size - 2)
        tau = (s - self.knots[i])[:, None]
        c0, c1 = c[0, i], c[1, i]
        return (3.0 * c0 * tau + 2.0 * c1) * tau + c[2, i], 6.0 * c0 * tau + 2.0 * c1

    def third(self, s: FloatArray) -> FloatArray:
        """The third derivative (len(s), n): constant on each PCHIP piece (right limits at waypoints)."""
        i = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.knots.size - 2)
        return 6.0 * self._pchip.c[0, i]

    def curvature_bound(self) -> FloatArray:
        """max_j |p''_j| on each waypoint interval (p'' of a cubic piece is linear: its ends)."""
        c = self._pchip.c  # (4, K-1, n): c0 (s-s_k)^3 + c1 (s-s_k)^2 + ...
        start = 2.0 * c[1]
        end = 6.0 * c[0] * np.diff(self.knots)[:, None] + 2.0 * c[1]
        return np.maximum(np.abs(start), np.abs(end)).max(axis=1)


def grid_demand(path: JointPath) -> FloatArray:
    """Grid intervals each waypoint interval needs (fractional): ½·max|p''|·Δs² <= GRID_ERROR and
    Δs <= GRID_STEP, the larger of both; the local density of a grid chosen from the path's geometry."""
    lengths = np.diff(path.knots)
    by_error = lengths * np.sqrt(0.5 * path.curvature_bound() / GRID_ERROR)
    return np.maximum(lengths / GRID_STEP, by_error)


def make_grid(path: JointPath, grid_points: int | None = None) -> FloatArray:
    """The initial TOPP-RA grid over [0, L], chosen from the path's geometry (:func:`grid_demand`).

    ``grid_points=None``: when the path has few enough waypoints (the grid fits in GRID_MAX_POINTS),
    every waypoint is a grid point and each waypoint interval is split into ``ceil(demand)`` equal parts,
    with at least GRID_MIN_POINTS points in all. A longer, densely sampled path gets
    ``ceil(Σ demand) + 1`` points (at least GRID_MIN_POINTS, at most GRID_MAX_POINTS) equidistributed
    in the demand and moved onto the nearest waypoints: its density follows the path's bends, not its
    sample count. ``grid_points=N``: N points; the waypoints and the rest spread in proportion to
    length when N is at least the number of waypoints, else N points equidistributed in half demand,
    half length. Either way the timing refines the grid where the limits are exceeded between grid
    points (:mod:`kinesynth.solvers.timing.refinement`), so N is a starting size.
    """
    lengths = np.diff(path.knots)
    demand = grid_demand(path)
    if grid_points is None:
        pieces = np.maximum(np.ceil(demand), 1.0)
        if pieces.sum() + 1 < GRID_MIN_POINTS:
            pieces = np.ceil(pieces * (GRID_MIN_POINTS - 1) / pieces.sum())
        if pieces.sum() + 1 <= GRID_MAX_POINTS:
            return _split(path, pieces.astype(int))
        count = int(min(GRID_MAX_POINTS, max(GRID_MIN_POINTS, math.ceil(float(demand.sum())) + 1)))
        return _equidistributed(path, demand / demand.sum() + lengths / path.length, count)
    count = check_count(
        grid_points,
        "grid_points",
        minimum=3,
        maximum=GRID_MAX_POINTS,
        advice="pass grid_points=None for a grid chosen from the path's geometry",
    )
    if count < path.knots.size:
        return _equidistributed(path, demand / demand.sum() + lengths / path.length, count)
    # Largest-remainder allocation of count - 1 intervals, at least one per waypoint interval.
    share = lengths / path.length * (count - 1)
    pieces = np.maximum(np.floor(share), 1).astype(int)
    while pieces.sum() < count - 1:
        pieces[int(np.argmax(share - pieces))] += 1
    while pieces.sum() > count - 1:
        pieces[int(np.argmax(np.where(pieces > 1, pieces - share, -np.inf)))] -= 1
    return _split(path, pieces)


def _split(path: JointPath, pieces: NDArray[np.intp]) -> FloatArray:
    """Every waypoint, and waypoint interval k split into ``pieces[k]`` equal parts."""
    starts, ends = path.knots[:-1], path.knots[1:]
    parts = [a + (b - a) * np.arange(c) / c for a, b, c in zip(starts, ends, pieces, strict=True)]
    return np.concatenate([*parts, [path.length]])


def _equidistributed(path: JointPath, weights: FloatArray, count: int) -> FloatArray:
    """``count`` points with equal shares of ``weights`` (> 0, one per waypoint interval, spread evenly
    within it) between them, each moved to the nearest waypoint; ends included, duplicates merged."""
    cumulative = np.concatenate([[0.0], np.cumsum(weights)])
    targets = np.interp(np.linspace(0.0, cumulative[-1], count), cumulative, path.knots)
    knots = path.knots
    right = np.clip(np.searchsorted(knots, targets), 1, knots.size - 1)
    nearest = np.where(targets - knots[right - 1] <= knots[right] - targets, right - 1, right)
    grid = np.unique(np.concatenate([[0.0], knots[nearest], [path.length]]))
    grid[-1] = path.length
    return grid
