"""Time parameterisation: TOPP-RA along a no-overshoot path, verified against the robot's limits.

``time_parameterize(robot, motion)`` returns a :class:`~kinesynth.trajectory.Trajectory` sampled at
``rate_hz``; ``time_parameterize_detailed`` takes the same arguments and returns a :class:`TimingResult`
(the trajectory plus what happened: method, duration, worst limit ratios, jerk, grid size).

Method (Pham & Pham, "A new approach to time-optimal path parameterization based on reachability
analysis", IEEE T-RO 34(3), 2018, through the ``toppra`` package):

1. **Path.** The waypoints q_k (a trajectory's samples, a keyframe motion's keyframes or an array)
   are joined by p(s) = PCHIP (Fritsch-Carlson monotone cubic Hermite, SciPy ``PchipInterpolator``) per
   joint over the chord-length parameter s_k = Σ‖q_k − q_{k−1}‖ (joint-space arc length). PCHIP is C¹,
   passes through every waypoint and is monotone between consecutive waypoints in every joint, so it
   never overshoots (and stays within the position limits when the waypoints do); a cubic spline through
   the same points would ring. Its p'' jumps at the waypoints; see the grid. Repeated waypoints are merged.
2. **Grid.** By default every waypoint is a grid point and each interval is split so that
   ½·max|p''|·Δs² <= 1e-3 (toppra's own criterion) and Δs <= 0.05, with at least 100 points: the grid
   is densest where the path bends. ``grid_points=N``: exactly N points, the waypoints and the rest
   spread in proportion to length (``make_grid``).
3. **Constraints.** toppra's ``JointVelocityConstraint``; joint accelerations q̈ = p'(s) s̈ + p''(s) ṡ²
   with toppra's interpolation discretisation (each grid interval checked at both ends, with
   x_{i+1} = x_i + 2Δs_i u_i), but each end evaluated with the p'' of that interval: toppra takes one
   p'' per grid point, and at a waypoint PCHIP's p'' jumps, so the arrival there would go unchecked
   (raw TOPP-RA on such a path exceeds the acceleration limits at the waypoints). Limits are the
   robot's × ``velocity_scale`` / ``acceleration_scale``. With ``torque=True`` (fixed-base robots
   only) the torques of all actuated joints τ = A(s) s̈ + B(s) ṡ² + g(s), computed as toppra's
   ``SecondOrderConstraint`` does from Pinocchio's RNEA (joints not in the motion held at the neutral
   posture), within effort_limit × ``effort_scale``, discretised the same way. TOPP-RA (seidel
   solver) computes the controllable sets and the time-optimal rest-to-rest path velocities ṡ_i.
4. **Parametrisation.** Constant path acceleration between grid points, toppra's
   ``ParametrizeConstAccel`` (evaluated here vectorised): t_{i+1} = t_i + 2Δs_i / (ṡ_i + ṡ_{i+1}),
   s̈ = (ṡ_{i+1}² − ṡ_i²) / (2Δs_i); q̇ = p'(s) ṡ, q̈ = p''(s) ṡ² + p'(s) s̈.
5. **Verification.** Velocities, accelerations (and torques, by RNEA) are evaluated analytically at
   the output samples, at the grid points and on both sides of every waypoint crossed between grid
   points. TOPP-RA enforces the limits at the grid points only; any excess between them is removed by a uniform slowdown
   t → k·t (velocities scale by 1/k, accelerations by 1/k², torques as g + (τ − g)/k²). The duration is
   also rounded up to a whole number of output periods, so the samples are exactly uniform and the
   last one is the end at rest. The result must then be within the limits with a relative tolerance
   of 1e-3 (``VERIFY_RTOL``), otherwise ``InfeasibleError`` is raised rather than a bad trajectory.
6. **Keep timing** (``mode="keep_timing"``). The demonstrated time law s_d(t) (a monotone cubic
   Hermite through (t_k, s_k), zero slope at both ends: robots start and stop at rest) gives a speed
   profile ṡ_d(s). TOPP-RA then runs with the extra bound ṡ <= ṡ_d(s): its result is the
   fastest feasible timing that is nowhere faster than the demonstration. Where the demonstration is
   within the limits it is followed (to the grid resolution); where it is not, the motion is slowed
   there, with the braking and speeding up the acceleration limits need just before and after.
7. **Failure.** When TOPP-RA fails (an empty controllable set, or an infeasible start: the set at
   the first grid point), ``InfeasibleError`` names the path position, the grid point, the waypoints
   around it and the binding limits (the constraints with a non-zero multiplier in the smallest uniform
   relaxation of the stage that makes it feasible, an elastic LP), and where gravity alone exceeds the
   torque limits. ``fallback="scale"`` instead slows a reference timing down uniformly until it is
   within the limits (the demonstration in keep-timing mode, else a minimum-jerk time law
   s = L(10τ³ − 15τ⁴ + 6τ⁵) over the whole path) and warns; when no uniform slowdown can help (gravity)
   it raises too.
8. **Jerk.** TOPP-RA has no jerk limit. ``max_jerk`` adds a smoothing pass after timing
   (:mod:`kinesynth.solvers.jerk`: a moving average that provably bounds the jerk and keeps velocity
   and acceleration within their limits); torques are verified again and slowed down if needed.

Jerk in the report is measured by finite differences of the output samples
(:func:`kinesynth.solvers.jerk.finite_difference_jerk`).
"""

from __future__ import annotations

import math
import numbers
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import toppra
import toppra.algorithm
import toppra.constraint as tc
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator
from scipy.optimize import linprog

from kinesynth.errors import InfeasibleError, InvalidInputError, KinesynthWarning
from kinesynth.robots.model import Robot
from kinesynth.solvers.jerk import acceleration_spread, box_smooth, box_window, finite_difference_jerk
from kinesynth.trajectory import MAX_SAMPLES, Trajectory, check_rate

__all__ = [
    "FALLBACKS",
    "MODES",
    "VERIFY_RTOL",
    "JointPath",
    "LimitCheck",
    "TimingResult",
    "make_grid",
    "time_parameterize",
    "time_parameterize_detailed",
]

FloatArray = NDArray[np.float64]

MODES = ("time_optimal", "keep_timing")
FALLBACKS = (None, "scale")
#: Relative tolerance of the final verification against the limits.
VERIFY_RTOL = 1e-3
#: Automatic grid: interpolation error bound ½·max|p''|·Δs², largest step (path units), minimum size.
GRID_ERROR = 1e-3
GRID_STEP = 0.05
GRID_MIN_POINTS = 100
GRID_MAX_POINTS = 50_000
#: Warn when removing TOPP-RA's between-grid-point excess needs a slowdown larger than this.
REPAIR_WARNING = 0.01
#: A demonstrated speed above this (path units / s) is no bound.
_SPEED_CAP = 1e6
_SMOOTHING_ROUNDS = 6
_REPAIR_ROUNDS = 6
_BLOCK = 1024


def _caller_stacklevel() -> int:
    """``stacklevel`` for ``warnings.warn`` that points at the first caller outside this module."""
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_globals.get("__name__") == __name__:
        frame, level = frame.f_back, level + 1
    return level


# ----------------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LimitCheck:
    """The worst sample of one kind of limit: |value| / limit, where and when (output clock)."""

    kind: str
    ratio: float
    joint: str
    time: float
    limit: float

    def __str__(self) -> str:
        return f"{self.kind} {self.ratio:.4f} of the limit ({self.limit:.4g}) at joint {self.joint!r}, t={self.time:.4g} s"


@dataclass(frozen=True)
class TimingResult:
    """What ``time_parameterize_detailed`` did.

    ``method``: ``"toppra"`` (time-optimal), ``"keep_timing"`` or ``"scale"`` (the uniform-slowdown
    fallback). ``velocity``/``acceleration``/``torque``: the worst verified ratios (``torque`` is None
    unless torque limits were on). ``jerk_before``/``jerk_after``: the largest |jerk| (finite differences
    of the output samples, any joint) before and after smoothing (``jerk_after`` is None without
    ``max_jerk``). ``stretch``: the uniform slowdown applied after the solve (removal of between-grid
    excess, torque re-verification after smoothing, rounding to whole periods). ``toppra_duration``: the
    duration TOPP-RA computed (None for the fallback). ``fallback_reason``: the error the fallback replaced.
    """

    trajectory: Trajectory
    method: str
    duration: float
    grid_size: int
    velocity: LimitCheck
    acceleration: LimitCheck
    torque: LimitCheck | None
    jerk_before: float
    jerk_after: float | None
    smoothing_window: float | None
    smoothing_deviation: float | None
    stretch: float
    toppra_duration: float | None
    fallback_reason: str | None

    @property
    def worst_ratio(self) -> float:
        """The largest verified ratio of any limit (<= 1 + VERIFY_RTOL)."""
        checks = [self.velocity, self.acceleration] + ([self.torque] if self.torque else [])
        return max(check.ratio for check in checks)


# ----------------------------------------------------------------------------------------------------
# Path
# ----------------------------------------------------------------------------------------------------
class JointPath(toppra.interpolator.AbstractGeometricPath):
    """PCHIP through waypoints (K, n) over their cumulative joint-space chord length s in [0, L].

    A toppra geometric path: ``path(s, order)`` for order 0, 1, 2 (positions, p', p'').
    """

    def __init__(self, waypoints: ArrayLike) -> None:
        w = np.asarray(waypoints, dtype=np.float64)
        steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
        if w.ndim != 2 or w.shape[0] < 2 or not np.all(steps > 0):
            raise InvalidInputError("JointPath needs at least 2 waypoints, consecutive ones distinct")
        self.points = w
        self.knots = np.concatenate([[0.0], np.cumsum(steps)])
        self.length = float(self.knots[-1])
        self._pchip = PchipInterpolator(self.knots, w, axis=0)
        self._orders = (self._pchip, self._pchip.derivative(1), self._pchip.derivative(2))

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        return self._orders[order](path_positions)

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

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """p, p', p'' (len(s), n) in one pass (Horner on the PCHIP pieces; right limits at waypoints)."""
        c = self._pchip.c
        i = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.knots.size - 2)
        tau = (s - self.knots[i])[:, None]
        c0, c1, c2, c3 = c[0, i], c[1, i], c[2, i], c[3, i]
        p = ((c0 * tau + c1) * tau + c2) * tau + c3
        p1 = (3.0 * c0 * tau + 2.0 * c1) * tau + c2
        p2 = 6.0 * c0 * tau + 2.0 * c1
        return p, p1, p2

    def curvature_bound(self) -> FloatArray:
        """max_j |p''_j| on each waypoint interval (p'' of a cubic piece is linear: its ends)."""
        c = self._pchip.c  # (4, K-1, n): c0 (s-s_k)^3 + c1 (s-s_k)^2 + ...
        start = 2.0 * c[1]
        end = 6.0 * c[0] * np.diff(self.knots)[:, None] + 2.0 * c[1]
        return np.maximum(np.abs(start), np.abs(end)).max(axis=1)


def make_grid(path: JointPath, grid_points: int | None = None) -> FloatArray:
    """The TOPP-RA grid over [0, L]; every waypoint is a grid point when there are enough points.

    ``grid_points=None``: each waypoint interval split so that ½·max|p''|·Δs² <= GRID_ERROR and
    Δs <= GRID_STEP, with at least GRID_MIN_POINTS points in all. ``grid_points=N``: exactly N points,
    the waypoints and the rest spread over the intervals in proportion to their length (uniform in s
    if N is smaller than the number of waypoints).
    """
    lengths = np.diff(path.knots)
    if grid_points is None:
        by_error = lengths * np.sqrt(0.5 * path.curvature_bound() / GRID_ERROR)
        pieces = np.maximum.reduce([np.ceil(lengths / GRID_STEP), np.ceil(by_error), np.ones_like(lengths)])
        if pieces.sum() + 1 < GRID_MIN_POINTS:
            pieces = np.ceil(pieces * (GRID_MIN_POINTS - 1) / pieces.sum())
        pieces = pieces.astype(int)
        if pieces.sum() + 1 > GRID_MAX_POINTS:
            raise InvalidInputError(
                f"the path would need {int(pieces.sum() + 1)} grid points, more than {GRID_MAX_POINTS}; "
                "pass grid_points= to choose fewer"
            )
    else:
        if (
            isinstance(grid_points, bool)
            or not isinstance(grid_points, numbers.Integral)
            or not (3 <= int(grid_points) <= GRID_MAX_POINTS)
        ):
            raise InvalidInputError(
                f"grid_points must be None (automatic) or an integer in [3, {GRID_MAX_POINTS}], got {grid_points!r}"
            )
        count = int(grid_points)
        if count < path.knots.size:
            grid = np.linspace(0.0, path.length, count)
            grid[-1] = path.length
            return grid
        # Largest-remainder allocation of count - 1 intervals, at least one per waypoint interval.
        share = lengths / path.length * (count - 1)
        pieces = np.maximum(np.floor(share), 1).astype(int)
        while pieces.sum() < count - 1:
            pieces[int(np.argmax(share - pieces))] += 1
        while pieces.sum() > count - 1:
            pieces[int(np.argmax(np.where(pieces > 1, pieces - share, -np.inf)))] -= 1
    starts, ends = path.knots[:-1], path.knots[1:]
    parts = [a + (b - a) * np.arange(c) / c for a, b, c in zip(starts, ends, pieces, strict=True)]
    return np.concatenate([*parts, [path.length]])


# ----------------------------------------------------------------------------------------------------
# Time laws s(t) on [0, duration] and the joint motion q(t) = p(s(t))
# ----------------------------------------------------------------------------------------------------
class _ConstAccelLaw:
    """TOPP-RA's path velocities ṡ_i at grid points s_i, constant path acceleration in between."""

    def __init__(self, grid: FloatArray, sd: FloatArray, knots: FloatArray) -> None:
        self.grid = grid
        self.sd = sd
        ds = np.diff(grid)
        speed_sum = sd[:-1] + sd[1:]
        if np.any(speed_sum <= 0.0):
            i = int(np.flatnonzero(speed_sum <= 0.0)[0])
            raise InfeasibleError(
                f"TOPP-RA's path velocity is zero over the grid interval s in [{grid[i]:.6g}, {grid[i + 1]:.6g}]: "
                "the motion would never get past it",
                conflicts=("path_velocity",),
            )
        self.node_times = np.concatenate([[0.0], np.cumsum(2.0 * ds / speed_sum)])
        self.u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        self.duration = float(self.node_times[-1])
        self.length = float(grid[-1])
        self.jumps = self.crossing_times(knots[1:-1])  # p'' jumps there (waypoints inside an interval)
        self.breakpoints = np.unique(np.concatenate([self.node_times, self.jumps]))

    def _segments(self, t: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        i = np.clip(np.searchsorted(self.node_times, t, side="right") - 1, 0, self.u.size - 1)
        return i, t - self.node_times[i]

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        i, tau = self._segments(t)
        s = self.grid[i] + self.sd[i] * tau + 0.5 * self.u[i] * tau**2
        sd = self.sd[i] + self.u[i] * tau
        return np.clip(s, 0.0, self.length), np.maximum(sd, 0.0), self.u[i]

    def crossing_times(self, s: FloatArray) -> FloatArray:
        """Times at which the motion passes path positions ``s`` (within (0, L))."""
        if s.size == 0:
            return s
        i = np.clip(np.searchsorted(self.grid, s, side="right") - 1, 0, self.u.size - 1)
        d = s - self.grid[i]
        v, u = self.sd[i], self.u[i]
        root = np.sqrt(np.maximum(v**2 + 2.0 * u * d, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(v + root > 0.0, 2.0 * d / (v + root), 0.0)
        return self.node_times[i] + tau


class _BlendLaw:
    """Minimum-jerk time law s = L·(10τ³ − 15τ⁴ + 6τ⁵), τ = t / duration: the fallback's reference."""

    def __init__(self, length: float, knots: FloatArray, duration: float = 1.0) -> None:
        self.length = length
        self.duration = duration
        self.breakpoints = self.jumps = self._crossings(knots[1:-1] / length) * duration

    @staticmethod
    def _crossings(fractions: FloatArray) -> FloatArray:
        lo, hi = np.zeros_like(fractions), np.ones_like(fractions)
        for _ in range(60):  # bisection on the monotone blend
            mid = 0.5 * (lo + hi)
            below = mid**3 * (10.0 + mid * (-15.0 + 6.0 * mid)) < fractions
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return 0.5 * (lo + hi)

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        tau = np.clip(t / self.duration, 0.0, 1.0)
        s = self.length * tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        sd = self.length / self.duration * 30.0 * tau**2 * (1.0 - tau) ** 2
        sdd = self.length / self.duration**2 * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        return s, sd, sdd


class _DemoLaw:
    """The demonstrated time law: a monotone cubic Hermite through (t_k, s_k).

    Slopes: the three-point (second-order) derivative estimate, a positive combination of the
    neighbouring secants, limited to 3× the smaller one (Fritsch & Carlson 1980: the Hermite cubic is
    then monotone), and zero at both ends (robots start and stop at rest). PCHIP's harmonic-mean slopes
    would be monotone too but biased low where the speed changes, slowing the whole demonstration.
    """

    def __init__(self, times: FloatArray, knots: FloatArray) -> None:
        secants = np.diff(knots) / np.diff(times)
        h = np.diff(times)
        slopes = np.zeros_like(knots)
        inner = (h[1:] * secants[:-1] + h[:-1] * secants[1:]) / (h[:-1] + h[1:])
        slopes[1:-1] = np.minimum(inner, 3.0 * np.minimum(secants[:-1], secants[1:]))
        self._spline = CubicHermiteSpline(times, knots, slopes)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self._inverse = PchipInterpolator(knots, times)
        self.length = float(knots[-1])
        self.duration = float(times[-1])
        self.breakpoints = self.jumps = np.asarray(times, dtype=np.float64)

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.clip(t, 0.0, self.duration)
        return np.clip(self._spline(t), 0.0, self.length), np.maximum(self._d1(t), 0.0), self._d2(t)

    def speed_at(self, s: FloatArray) -> FloatArray:
        """The demonstrated path speed ṡ_d at path positions ``s``."""
        return np.maximum(self._d1(np.clip(self._inverse(s), 0.0, self.duration)), 0.0)


class _Stretched:
    """``law`` slowed down uniformly: s_k(t) = s(t / k)."""

    def __init__(self, law: Any, factor: float) -> None:
        self.base = law.base if isinstance(law, _Stretched) else law
        self.factor = factor * (law.factor if isinstance(law, _Stretched) else 1.0)
        self.duration = self.base.duration * self.factor
        self.breakpoints = self.base.breakpoints * self.factor
        self.jumps = self.base.jumps * self.factor

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, sd, sdd = self.base.evaluate(np.asarray(t) / self.factor)
        return s, sd / self.factor, sdd / self.factor**2


class _Motion:
    """q(t) = p(s(t)) for a path and a time law (implements ``jerk.TimedMotion``)."""

    def __init__(self, path: JointPath, law: Any) -> None:
        self.path = path
        self.law = law

    @property
    def duration(self) -> float:
        return float(self.law.duration)

    @property
    def breakpoints(self) -> FloatArray:
        return self.law.breakpoints

    def joints(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        q, qd, qdd, _ = self.evaluate(t)
        return q, qd, qdd

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """q, q̇, q̈ (len(t), n) and s (len(t),) at times ``t``."""
        s, sd, sdd = self.law.evaluate(np.asarray(t, dtype=np.float64))
        n = self.path.dof
        q, qd, qdd = np.empty((s.size, n)), np.empty((s.size, n)), np.empty((s.size, n))
        for a in range(0, s.size, _BLOCK):  # blocks keep the temporaries small (cache, no page faults)
            b = min(a + _BLOCK, s.size)
            p, p1, p2 = self.path.evaluate(s[a:b])
            v, u = sd[a:b, None], sdd[a:b, None]
            q[a:b] = p
            qd[a:b] = p1 * v
            qdd[a:b] = p2 * (v * v) + p1 * u
        return q, qd, qdd, s


# ----------------------------------------------------------------------------------------------------
# Limits and dynamics
# ----------------------------------------------------------------------------------------------------
class _Dynamics:
    """RNEA torques of every actuated joint, the motion's joints set and the others held."""

    def __init__(self, robot: Robot, columns: NDArray[np.intp], held: FloatArray) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        self.configuration = robot.to_configuration(held)
        self.q_index = robot.q_index[columns]
        self.v_index = robot.v_index[columns]
        self.out_index = robot.v_index
        self.velocity = np.zeros(robot.model.nv)
        self.acceleration = np.zeros(robot.model.nv)

    def __call__(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        self.configuration[self.q_index] = q
        self.velocity[self.v_index] = qd
        self.acceleration[self.v_index] = qdd
        tau = pin.rnea(self.model, self.data, self.configuration, self.velocity, self.acceleration)
        return np.array(tau[self.out_index])

    def gravity(self, q: FloatArray) -> FloatArray:
        self.configuration[self.q_index] = q
        return np.array(
            pin.computeGeneralizedGravity(self.model, self.data, self.configuration)[self.out_index]
        )

    def split(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Gravity g (S, m) and the rest d = τ − g (S, m) at samples (S, n); d scales as 1/k² in time."""
        g = np.array([self.gravity(row) for row in q])
        tau = np.array([self(a, b, c) for a, b, c in zip(q, qd, qdd, strict=True)])
        return g, tau - g


@dataclass
class _Problem:
    robot: Robot
    names: list[str]
    source_index: NDArray[np.intp]  # input waypoint index of each path knot
    path: JointPath
    velocity: FloatArray
    acceleration: FloatArray
    dynamics: _Dynamics | None
    effort: FloatArray | None
    effort_names: list[str]
    effort_scale: float
    period: float
    demo: _DemoLaw | None


@dataclass
class _Measured:
    times: FloatArray
    s: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    gravity: FloatArray | None
    dynamic: FloatArray | None


def _measure(
    problem: _Problem, times: FloatArray, q: FloatArray, qd: FloatArray, qdd: FloatArray, s: FloatArray
) -> _Measured:
    g = d = None
    if problem.dynamics is not None:
        g, d = problem.dynamics.split(q, qd, qdd)
    return _Measured(times, s, q, qd, qdd, g, d)


def _check_times(law: Any, period: float) -> FloatArray:
    """Where the limits are verified: the output sample times, every breakpoint of the time law (the
    TOPP-RA grid points, where the path acceleration switches) and both sides of every time where p''
    or s̈ jumps inside an interval (waypoints between grid points; the demonstration's samples)."""
    duration = float(law.duration)
    samples = np.arange(math.floor(duration / period + 1e-9) + 1) * period
    eps = 1e-9 * max(1.0, duration)
    points = np.concatenate([samples, [duration], law.breakpoints, law.jumps - eps])
    return np.unique(np.clip(points, 0.0, duration))


def _measure_law(problem: _Problem, law: Any) -> _Measured:
    times = _check_times(law, problem.period)
    q, qd, qdd, s = _Motion(problem.path, law).evaluate(times)
    return _measure(problem, times, q, qd, qdd, s)


def _kinematic_stretch(problem: _Problem, m: _Measured) -> float:
    rv = float(np.max(np.abs(m.qd) / problem.velocity))
    ra = float(np.max(np.abs(m.qdd) / problem.acceleration))
    return max(rv, math.sqrt(ra))


def _torque_stretch(problem: _Problem, m: _Measured, k_min: float) -> float:
    """Smallest k >= k_min with |g + d / k²| <= limit at every measured sample.

    With y = 1/k², each sample and joint allows y in an interval (the torque is affine in y); the
    largest y of the intersection is the smallest slowdown. Where the motion needs its own dynamics to
    stay within a limit gravity alone exceeds, slowing down makes it worse: if no y fits, raise.
    """
    if m.gravity is None or m.dynamic is None or problem.effort is None:
        return k_min
    g, d = m.gravity, m.dynamic
    y_best = 1.0 / k_min**2
    for relax in (1.0, 1.0 + VERIFY_RTOL):
        limit = problem.effort[None, :] * relax
        with np.errstate(divide="ignore", invalid="ignore"):
            lower = np.where(d > 0, (-limit - g) / d, np.where(d < 0, (limit - g) / d, -np.inf))
            upper = np.where(d > 0, (limit - g) / d, np.where(d < 0, (-limit - g) / d, np.inf))
        upper = np.where((d == 0) & (np.abs(g) > limit), -np.inf, upper)
        y = min(y_best, float(np.min(upper)))
        if y > 0.0 and y >= float(np.max(lower)) - 1e-12 * abs(y):
            return 1.0 / math.sqrt(y)
    worst = np.argmax(lower) if float(np.max(lower)) > y else np.argmin(upper)
    i, j = (int(v) for v in np.unravel_index(int(worst), upper.shape))
    name = problem.effort_names[j]
    raise InfeasibleError(
        f"no uniform slowdown keeps the torque of joint {name!r} within its limit {problem.effort[j]:.4g} "
        f"(effort_limit × effort_scale {problem.effort_scale:g}) at path position s={m.s[i]:.6g} "
        f"({_where(problem, float(m.s[i]))}): gravity alone needs {g[i, j]:.4g} there",
        conflicts=(f"torque:{name}",),
    )


def _where(problem: _Problem, s: float) -> str:
    knots = problem.path.knots
    k = int(np.clip(np.searchsorted(knots, s, side="right") - 1, 0, knots.size - 2))
    a, b = (int(problem.source_index[k]), int(problem.source_index[k + 1]))
    fraction = 100.0 * s / problem.path.length
    if abs(s - knots[k]) <= 1e-9 * max(1.0, problem.path.length):
        return f"{fraction:.0f}% along the path, at waypoint {a}"
    return f"{fraction:.0f}% along the path, between waypoints {a} and {b}"


def _check(
    kind: str, values: FloatArray, limit: FloatArray, times: FloatArray, names: Sequence[str], offset: float
) -> LimitCheck:
    ratio = np.abs(values) / limit[None, :]
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
    return LimitCheck(kind, float(ratio[i, j]), names[j], float(times[i] + offset), float(limit[j]))


def _verify(
    problem: _Problem, m: _Measured, offset: float
) -> tuple[LimitCheck, LimitCheck, LimitCheck | None]:
    velocity = _check("velocity", m.qd, problem.velocity, m.times, problem.names, offset)
    acceleration = _check("acceleration", m.qdd, problem.acceleration, m.times, problem.names, offset)
    torque = None
    if m.gravity is not None and m.dynamic is not None and problem.effort is not None:
        torque = _check(
            "torque", m.gravity + m.dynamic, problem.effort, m.times, problem.effort_names, offset
        )
    failed = [c for c in (velocity, acceleration, torque) if c is not None and c.ratio > 1.0 + VERIFY_RTOL]
    if failed:
        raise InfeasibleError(
            "the timed trajectory fails verification against the limits (relative tolerance "
            f"{VERIFY_RTOL:g}): " + "; ".join(map(str, failed)),
            conflicts=tuple(f"{c.kind}:{c.joint}" for c in failed),
        )
    return velocity, acceleration, torque


# ----------------------------------------------------------------------------------------------------
# TOPP-RA and its failure analysis
# ----------------------------------------------------------------------------------------------------
class _VelocityLimit(tc.JointVelocityConstraint):
    """toppra's ``JointVelocityConstraint``, without building its description string on construction
    (``numpy`` array formatting of every limit: milliseconds for a humanoid); limits are checked here."""

    def _assert_valid_limits(self) -> None:
        if self.vlim.shape[1] != 2 or not np.all(self.vlim[:, 0] < self.vlim[:, 1]):
            raise InvalidInputError("velocity limits must be (n, 2) with lower < upper")
        self._format_string = f"    Velocity limit: {self.dof} joints\n"


class _PathSpeedLimit(tc.LinearConstraint):
    """ṡ <= ṡ_d(s): the demonstrated path speed as an upper bound (keep-timing mode)."""

    def __init__(self, demo: _DemoLaw, dof: int) -> None:
        super().__init__()
        self.dof = dof
        self._demo = demo

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        speed = np.minimum(self._demo.speed_at(np.asarray(gridpoints)), _SPEED_CAP)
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
    """Joint acceleration limits, q̈ = p'(s) u + p''(s) x, both sides of every waypoint on the grid."""

    def __init__(self, acceleration: FloatArray, knots: FloatArray) -> None:
        super().__init__()
        self.dof = acceleration.size
        self.identical = True
        self.discretization_type = tc.DiscretizationType.Interpolation
        self._limit = acceleration
        self._knots = knots

    def compute_constraint_params(
        self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
    ) -> tuple:
        grid = np.asarray(gridpoints, dtype=np.float64)
        a, b = path(grid, 1), path(grid, 2)
        b_left = b.copy()
        idx = _left_limit_rows(grid, self._knots)
        if idx.size:
            b_left[idx] = path(grid[idx] - 1e-12 * max(1.0, grid[-1]), 2)
        n = self.dof
        F = np.vstack([np.eye(n), -np.eye(n)])
        g = np.concatenate([self._limit, self._limit])
        return _one_sided(a, b, b_left, np.zeros_like(a), F, g, grid)


class _PathTorque(tc.LinearConstraint):
    """Torque limits of all actuated joints: τ = A(s) u + B(s) x + g(s) by RNEA, as toppra's
    ``SecondOrderConstraint`` computes them, both sides of every waypoint on the grid."""

    def __init__(self, dynamics: _Dynamics, effort: FloatArray, dof: int, knots: FloatArray) -> None:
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


def _constraints(problem: _Problem) -> list[Any]:
    path_joints = problem.velocity.size
    knots = problem.path.knots
    constraints: list[Any] = [
        _VelocityLimit(np.column_stack([-problem.velocity, problem.velocity])),
        _PathAcceleration(problem.acceleration, knots),
    ]
    if problem.dynamics is not None and problem.effort is not None:
        constraints.append(_PathTorque(problem.dynamics, problem.effort, path_joints, knots))
    if problem.demo is not None:
        constraints.append(_PathSpeedLimit(problem.demo, path_joints))
    return constraints


def _solve_toppra(problem: _Problem, grid: FloatArray) -> _ConstAccelLaw:
    instance = toppra.algorithm.TOPPRA(
        _constraints(problem),
        problem.path,
        gridpoints=grid,
        solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )
    _, sd, _, controllable = instance.compute_parameterization(0.0, 0.0, return_data=True)
    code = instance.problem_data.return_code
    if code != toppra.algorithm.ParameterizationReturnCode.Ok or sd is None or np.isnan(sd).any():
        raise _diagnose(problem, grid, instance, controllable, code)
    return _ConstAccelLaw(grid, np.asarray(sd, dtype=np.float64), problem.path.knots)


_Row = tuple[str, str, float, float, float, float, float]


def _point_rows(problem: _Problem, s: float, left: bool) -> list[_Row]:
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
        x_demo = float(min(problem.demo.speed_at(at)[0], _SPEED_CAP) ** 2)
        rows.append(
            ("the demonstrated speed (keep_timing)", "demonstrated_speed", 0.0, 1.0, 0.0, -x_demo, x_demo)
        )
    return rows


def _stage_rows(problem: _Problem, grid: FloatArray, i: int, next_set: FloatArray | None) -> list[_Row]:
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

    Rows without a label are hard (never relaxed)."""
    a_ub, b_ub, owner = [], [], []
    for k, (label, _, alpha, beta, gamma, lo, hi) in enumerate(rows):
        scale = max(abs(lo) if math.isfinite(lo) else 0.0, abs(hi) if math.isfinite(hi) else 0.0, 1e-12)
        slack = -1.0 if label else 0.0
        if math.isfinite(hi):
            a_ub.append([alpha / scale, beta / scale, slack])
            b_ub.append((hi - gamma) / scale)
            owner.append(k)
        if math.isfinite(lo):
            a_ub.append([-alpha / scale, -beta / scale, slack])
            b_ub.append((gamma - lo) / scale)
            owner.append(k)
    x_bounds = (x_fixed, x_fixed) if x_fixed is not None else (0.0, None)
    res = linprog(
        np.array([0.0, 0.0, 1.0]),
        A_ub=np.array(a_ub),
        b_ub=np.array(b_ub),
        bounds=[(None, None), x_bounds, (0.0, None)],
        method="highs",
    )
    if res.status != 0 or res.fun is None:
        return 0.0, []
    marginals = np.asarray(res.ineqlin.marginals)
    active = sorted({owner[k] for k in np.flatnonzero(marginals < -1e-9) if rows[owner[k]][0]})
    seen: dict[str, str] = {}
    for k in active:
        seen.setdefault(rows[k][1], rows[k][0])
    return float(res.fun), [(label, cid) for cid, label in seen.items()]


def _gravity_ranges(problem: _Problem, grid: FloatArray) -> str:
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


def _diagnose(
    problem: _Problem, grid: FloatArray, instance: Any, controllable: Any, code: Any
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
        f"s={s:.6g} of {problem.path.length:.6g} (grid point {i} of {n}, {_where(problem, s)}){span}; "
        f"binding limits: {limits}{gravity}. Relax the limits (velocity_scale, acceleration_scale, "
        "effort_scale) or change the path (fallback='scale' would slow down uniformly instead)"
    )
    return InfeasibleError(message, conflicts=tuple(dict.fromkeys(c for _, c in binding)))


# ----------------------------------------------------------------------------------------------------
# Inputs
# ----------------------------------------------------------------------------------------------------
def _scale(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (0.0 < float(value) <= 1.0):
        raise InvalidInputError(
            f"{name} must be a number in (0, 1] (a fraction of the robot's limits), got {value!r}; "
            "to exceed the model's limits, load the robot with other limits"
        )
    return float(value)


def _inputs(robot: Robot, motion: object) -> tuple[list[str], FloatArray, FloatArray | None, float]:
    """Joint names, waypoints (K, n), their times (or None) and the start time of the output."""
    if isinstance(motion, Trajectory):
        return motion.joint_names, np.array(motion.positions), np.array(motion.times), motion.start_time
    if hasattr(motion, "postures") and hasattr(motion, "times") and hasattr(motion, "joint_names"):
        times = np.array(motion.times, dtype=np.float64)  # a KeyframeMotion: its keyframes
        return list(motion.joint_names), np.array(motion.postures, dtype=np.float64), times, float(times[0])
    try:
        waypoints = np.asarray(motion, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(
            "motion must be a Trajectory, a KeyframeMotion or an array of waypoints (K, n) over the robot's "
            f"joints, got {type(motion).__name__}"
        ) from None
    if waypoints.ndim != 2 or waypoints.shape[1] != robot.nq:
        raise InvalidInputError(
            f"waypoints must have shape (K, {robot.nq}) for robot {robot.name!r} (one column per actuated "
            f"joint, in robot.joint_names order), got shape {waypoints.shape}"
        )
    bad = np.argwhere(~np.isfinite(waypoints))
    if bad.size:
        k, j = (int(v) for v in bad[0])
        raise InvalidInputError(f"waypoint {k} has a non-finite value at joint {robot.joint_names[j]!r}")
    return robot.joint_names, waypoints, None, 0.0


def _limit_array(
    robot: Robot, values: np.ndarray, columns: NDArray[np.intp], what: str, scale: float
) -> FloatArray:
    out = np.asarray(values, dtype=np.float64)[columns] * scale
    bad = np.flatnonzero(~(np.isfinite(out) & (out > 0)))
    if bad.size:
        j = int(columns[bad[0]])
        raise InvalidInputError(
            f"robot {robot.name!r} joint {robot.joint_names[j]!r} has {what} {values[j]!r}; "
            "timing needs finite limits > 0"
        )
    return out


def _jerk_limits(max_jerk: object, n: int) -> FloatArray | None:
    if max_jerk is None:
        return None
    try:
        values = np.broadcast_to(np.asarray(max_jerk, dtype=np.float64), (n,)).copy()
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"max_jerk must be a number or one number per joint ({n}), got {max_jerk!r}"
        ) from None
    if isinstance(max_jerk, bool) or not np.all(np.isfinite(values) & (values > 0)):
        raise InvalidInputError(f"max_jerk must be finite and > 0 (rad/s³), got {max_jerk!r}")
    return values


def _build_problem(
    robot: Robot,
    motion: object,
    velocity_scale: float,
    acceleration_scale: float,
    torque: bool,
    effort_scale: float,
    rate_hz: float,
    mode: str,
) -> tuple[_Problem, float]:
    if not isinstance(robot, Robot):
        raise InvalidInputError(
            f"robot must be a kinesynth Robot (ks.load_robot), got {type(robot).__name__}"
        )
    names, waypoints, times, start = _inputs(robot, motion)
    unknown = [name for name in names if name not in robot.joint_names]
    if unknown:
        raise InvalidInputError(
            f"joint(s) {unknown} are not actuated joints of robot {robot.name!r}; its joints are "
            f"{', '.join(robot.joint_names)}"
        )
    columns = np.array([robot.joint_names.index(name) for name in names], dtype=np.intp)
    velocity = _limit_array(
        robot, robot.velocity_limit, columns, "velocity limit", _scale(velocity_scale, "velocity_scale")
    )
    acceleration = _limit_array(
        robot,
        robot.acceleration_limit,
        columns,
        "acceleration limit",
        _scale(acceleration_scale, "acceleration_scale"),
    )
    period = 1.0 / check_rate(rate_hz)
    if mode not in MODES:
        raise InvalidInputError(f"mode must be one of {', '.join(map(repr, MODES))}; got {mode!r}")
    if not isinstance(torque, bool):
        raise InvalidInputError(f"torque must be True or False, got {torque!r}")
    dynamics = effort = None
    effort_scale = _scale(effort_scale, "effort_scale")
    if torque:
        if robot.has_floating_base:
            raise InvalidInputError(
                f"torque=True needs a fixed-base robot; {robot.name!r} has a floating base, whose joint torques "
                "depend on contact forces that time_parameterize does not model"
            )
        all_joints = np.arange(robot.nq, dtype=np.intp)
        effort = _limit_array(robot, robot.effort_limit, all_joints, "effort limit", effort_scale)
        dynamics = _Dynamics(robot, columns, robot.posture("neutral"))
    outside = np.argwhere(
        (waypoints < robot.lower[columns] - 1e-9) | (waypoints > robot.upper[columns] + 1e-9)
    )
    if outside.size:
        k, j = (int(v) for v in outside[0])
        warnings.warn(
            f"waypoint {k} is outside the position limits of joint {names[j]!r} ({float(waypoints[k, j])!r} not in "
            f"[{float(robot.lower[columns[j]])!r}, {float(robot.upper[columns[j]])!r}]); time_parameterize keeps positions "
            "as given (use project_trajectory first)",
            KinesynthWarning,
            stacklevel=_caller_stacklevel(),
        )
    scale = max(1.0, float(np.max(np.abs(waypoints))))
    keep = np.concatenate([[True], np.linalg.norm(np.diff(waypoints, axis=0), axis=1) > 1e-12 * scale])
    source = np.flatnonzero(keep)
    if source.size < 2:
        raise InvalidInputError(
            f"the motion has no extent: all {waypoints.shape[0]} waypoints are the same posture; "
            "time_parameterize needs at least two distinct waypoints"
        )
    path = JointPath(waypoints[keep])
    demo = None
    if mode == "keep_timing":
        if times is None:
            raise InvalidInputError(
                "mode='keep_timing' needs a demonstrated timing: pass a Trajectory or a KeyframeMotion, not an "
                "array of waypoints"
            )
        demo = _DemoLaw(times[keep] - times[0], path.knots)
    problem = _Problem(
        robot,
        list(names),
        source,
        path,
        velocity,
        acceleration,
        dynamics,
        effort,
        list(robot.joint_names),
        effort_scale,
        period,
        demo,
    )
    return problem, start


# ----------------------------------------------------------------------------------------------------
# The public functions
# ----------------------------------------------------------------------------------------------------
def _round_to_period(law: Any, factor: float, period: float) -> Any:
    """``law`` stretched by at least ``factor`` so that its duration is a whole number of periods."""
    steps = max(1, math.ceil(law.duration * factor / period - 1e-9))
    if steps > MAX_SAMPLES:
        raise InvalidInputError(
            f"the timed motion lasts {law.duration * factor:.6g} s: more than {MAX_SAMPLES} samples at the "
            "requested rate; use a lower rate_hz"
        )
    return _Stretched(law, steps * period / law.duration)


def time_parameterize_detailed(
    robot: Robot,
    motion: object,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    torque: bool = False,
    effort_scale: float = 1.0,
    rate_hz: float = 100.0,
    mode: str = "time_optimal",
    fallback: str | None = None,
    grid_points: int | None = None,
    max_jerk: float | ArrayLike | None = None,
) -> TimingResult:
    """Time ``motion`` along its path within the robot's limits; see the module docstring for the method.

    ``motion``: a Trajectory (its samples are the waypoints; its joints may be a subset of the robot's,
    in any order), a KeyframeMotion (its keyframes are the waypoints; its interpolation kind is not used:
    sample it first to follow its interpolated path) or an array (K, robot.nq). The output has the
    input's joints, starts at the input's start time (0 for an array), at rest, and is sampled every
    1 / ``rate_hz`` s up to its end, also at rest. ``torque``: also limit joint torques (RNEA,
    fixed-base robots only). ``mode``: ``"time_optimal"`` or ``"keep_timing"``. ``fallback``: None (raise
    ``InfeasibleError`` when TOPP-RA fails) or ``"scale"``. ``grid_points``: TOPP-RA grid size (None:
    automatic). ``max_jerk``: bound (rad/s³; scalar or per joint) for the smoothing pass (None: no pass).
    """
    problem, start = _build_problem(
        robot, motion, velocity_scale, acceleration_scale, torque, effort_scale, rate_hz, mode
    )
    jerk_limit = _jerk_limits(max_jerk, len(problem.names))
    if fallback not in FALLBACKS:
        raise InvalidInputError(f"fallback must be None or 'scale', got {fallback!r}")
    grid = make_grid(problem.path, grid_points)  # type: ignore[arg-type]
    period = problem.period

    reason = None
    toppra_duration: float | None = None
    try:
        law: Any = _solve_toppra(problem, grid)
        method = "keep_timing" if problem.demo is not None else "toppra"
        toppra_duration = law.duration
        minimum = 1.0
    except InfeasibleError as err:
        if fallback is None:
            raise
        reason = str(err)
        warnings.warn(
            f"TOPP-RA failed, slowing down uniformly instead (fallback='scale'): {err}",
            KinesynthWarning,
            stacklevel=_caller_stacklevel(),
        )
        method = "scale"
        law = problem.demo if problem.demo is not None else _BlendLaw(problem.path.length, problem.path.knots)
        minimum = 1.0 if problem.demo is not None else 0.0

    # Remove any excess between grid points by a uniform slowdown, rounded to whole periods; the output
    # samples move with it, so measure again until nothing exceeds (one or two rounds in practice).
    needed = 1.0
    measured = _measure_law(problem, law)
    for round_index in range(_REPAIR_ROUNDS):
        try:
            k = _torque_stretch(problem, measured, _kinematic_stretch(problem, measured))
        except InfeasibleError as err:
            if reason is None:
                raise
            raise InfeasibleError(
                f"{reason}; and fallback='scale' cannot help: {err}", err.conflicts
            ) from err
        if round_index == 0:
            k = max(k, minimum)
        elif k <= 1.0 + 1e-9:
            break
        needed *= max(k, 1.0)
        law = _round_to_period(law, k, period)
        measured = _measure_law(problem, law)
    if method != "scale" and needed > 1.0 + REPAIR_WARNING:
        warnings.warn(
            f"TOPP-RA's timing exceeds the limits between grid points; slowed down uniformly by {needed:.4g} "
            "(more grid_points would avoid this)",
            KinesynthWarning,
            stacklevel=_caller_stacklevel(),
        )
    velocity, acceleration, torque_check = _verify(problem, measured, start)
    steps = round(law.duration / period)
    sample_times = np.arange(steps + 1) * period
    # The output samples are among the check points: take their positions from there.
    at = np.minimum(np.searchsorted(measured.times, sample_times), measured.times.size - 1)
    positions = measured.q[at]
    positions[0], positions[-1] = problem.path.points[0], problem.path.points[-1]
    jerk_before = float(np.max(np.abs(finite_difference_jerk(period, positions))))

    jerk_after = window = deviation = None
    if jerk_limit is not None:
        m = measured
        for round_index in range(_SMOOTHING_ROUNDS):
            if round_index:
                m = _measure_law(problem, law)
            periods = box_window(acceleration_spread(m.qdd), jerk_limit, period)
            smooth = box_smooth(_Motion(problem.path, law), period, periods)
            steps = smooth.positions.shape[0] - 1
            sample_times = np.arange(steps + 1) * period
            centre, _, _ = law.evaluate(np.clip(sample_times - 0.5 * smooth.window, 0.0, law.duration))
            sm = _measure(
                problem, sample_times, smooth.positions, smooth.velocities, smooth.accelerations, centre
            )
            # velocity and acceleration cannot grow by averaging; torques can
            k = _torque_stretch(problem, sm, 1.0)
            if k <= 1.0 + 1e-9:
                break
            law = _round_to_period(law, k, period)
        else:
            raise InfeasibleError(
                f"the jerk smoothing pass could not keep the torques within limits in {_SMOOTHING_ROUNDS} rounds",
                conflicts=("torque",),
            )
        velocity, acceleration, torque_check = _verify(problem, sm, start)
        positions = smooth.positions
        window, deviation = smooth.window, smooth.deviation
        jerk_after = float(np.max(np.abs(finite_difference_jerk(period, positions))))

    trajectory = Trajectory(start + sample_times, positions, problem.names)
    stretch = law.factor if isinstance(law, _Stretched) else 1.0
    return TimingResult(
        trajectory=trajectory,
        method=method,
        duration=trajectory.duration,
        grid_size=int(grid.size),
        velocity=velocity,
        acceleration=acceleration,
        torque=torque_check,
        jerk_before=jerk_before,
        jerk_after=jerk_after,
        smoothing_window=window,
        smoothing_deviation=deviation,
        stretch=float(stretch),
        toppra_duration=toppra_duration,
        fallback_reason=reason,
    )


def time_parameterize(
    robot: Robot,
    motion: object,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    torque: bool = False,
    effort_scale: float = 1.0,
    rate_hz: float = 100.0,
    mode: str = "time_optimal",
    fallback: str | None = None,
    grid_points: int | None = None,
    max_jerk: float | ArrayLike | None = None,
) -> Trajectory:
    """The timed trajectory of :func:`time_parameterize_detailed` (same arguments)."""
    return time_parameterize_detailed(
        robot,
        motion,
        velocity_scale=velocity_scale,
        acceleration_scale=acceleration_scale,
        torque=torque,
        effort_scale=effort_scale,
        rate_hz=rate_hz,
        mode=mode,
        fallback=fallback,
        grid_points=grid_points,
        max_jerk=max_jerk,
    ).trajectory
