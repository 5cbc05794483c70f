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
2. **Grid.** By default every waypoint is a grid point, with a second one just before it (so the path
   acceleration limits see both sides of the p'' jump), and each interval is split so that
   ½·max|p''|·Δs² <= 1e-3 (toppra's own criterion) and Δs <= 0.05, with at least 100 points: the grid
   is densest where the path bends. ``grid_points=N`` gives N points uniform in s instead.
3. **Constraints.** ``JointVelocityConstraint`` and ``JointAccelerationConstraint`` (interpolation
   discretisation) from the robot's limits × ``velocity_scale`` / ``acceleration_scale``; with
   ``torque=True`` (fixed-base robots only) a ``SecondOrderConstraint`` on the torques of all actuated
   joints from Pinocchio's RNEA (joints not in the motion are held at the neutral posture), limits
   effort_limit × ``effort_scale``. TOPP-RA (seidel solver) computes the controllable sets and the
   time-optimal rest-to-rest path velocities ṡ_i at the grid points.
4. **Parametrisation.** Constant path acceleration between grid points, toppra's
   ``ParametrizeConstAccel`` (evaluated here vectorised): t_{i+1} = t_i + 2Δs_i / (ṡ_i + ṡ_{i+1}),
   s̈ = (ṡ_{i+1}² − ṡ_i²) / (2Δs_i); q̇ = p'(s) ṡ, q̈ = p''(s) ṡ² + p'(s) s̈.
5. **Verification.** Velocities, accelerations (and torques, by RNEA) are evaluated analytically at
   the output samples and on both sides of every grid point and waypoint crossing. TOPP-RA enforces the
   limits at the grid points only; any excess between them is removed by a uniform slowdown
   t → k·t (velocities scale by 1/k, accelerations by 1/k², torques as g + (τ − g)/k²). The duration is
   also rounded up to a whole number of output periods, so the samples are exactly uniform and the
   last one is the end at rest. The result must then be within the limits with a relative tolerance
   of 1e-3 (``VERIFY_RTOL``), otherwise ``InfeasibleError`` is raised rather than a bad trajectory.
6. **Keep timing** (``mode="keep_timing"``). The demonstrated time law s_d(t) (a monotone cubic
   Hermite through (t_k, s_k), PCHIP slopes, zero at both ends: robots start and stop at rest) gives a
   speed profile ṡ_d(s). TOPP-RA then runs with the extra bound ṡ <= ṡ_d(s): its result is the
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
#: The grid point before each waypoint sits this fraction of the neighbouring step before it.
KNOT_OFFSET = 1e-3
#: Warn when removing TOPP-RA's between-grid-point excess needs a slowdown larger than this.
REPAIR_WARNING = 0.01
#: A demonstrated speed above this (path units / s) is no bound.
_SPEED_CAP = 1e6
_SMOOTHING_ROUNDS = 6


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

    def curvature_bound(self) -> FloatArray:
        """max_j |p''_j| on each waypoint interval (p'' of a cubic piece is linear: its ends)."""
        c = self._pchip.c  # (4, K-1, n): c0 (s-s_k)^3 + c1 (s-s_k)^2 + ...
        start = 2.0 * c[1]
        end = 6.0 * c[0] * np.diff(self.knots)[:, None] + 2.0 * c[1]
        return np.maximum(np.abs(start), np.abs(end)).max(axis=1)


def automatic_grid(path: JointPath) -> FloatArray:
    """Grid over [0, L]: waypoints, a point just before each, intervals split by curvature and step."""
    lengths = np.diff(path.knots)
    curvature = path.curvature_bound()
    by_error = lengths * np.sqrt(0.5 * curvature / GRID_ERROR)
    pieces = np.maximum.reduce([np.ceil(lengths / GRID_STEP), np.ceil(by_error), np.ones_like(lengths)])
    total = pieces.sum() + len(lengths)
    if total < GRID_MIN_POINTS:
        pieces = np.ceil(pieces * GRID_MIN_POINTS / total)
    pieces = pieces.astype(int)
    if pieces.sum() + len(lengths) > GRID_MAX_POINTS:
        raise InvalidInputError(
            f"the path would need {int(pieces.sum() + len(lengths))} grid points, more than {GRID_MAX_POINTS}; "
            "pass grid_points= to choose fewer"
        )
    parts = []
    for k, count in enumerate(pieces):
        a, b = path.knots[k], path.knots[k + 1]
        inner = a + (b - a) * np.arange(count) / count
        parts.append(inner)
        parts.append([b - KNOT_OFFSET * (b - a) / count])
    parts.append([path.length])
    grid = np.concatenate(parts)
    grid[-1] = path.length
    return grid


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
        self.breakpoints = np.unique(np.concatenate([self.node_times, self.crossing_times(knots[1:-1])]))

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
        self.breakpoints = self._crossings(knots[1:-1] / length) * duration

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
    """The demonstrated time law: a monotone cubic Hermite through (t_k, s_k), PCHIP slopes, zero at
    both ends (zeroing an end slope keeps the Fritsch-Carlson monotonicity conditions)."""

    def __init__(self, times: FloatArray, knots: FloatArray) -> None:
        slopes = PchipInterpolator(times, knots).derivative()(times)
        slopes[0] = slopes[-1] = 0.0
        self._spline = CubicHermiteSpline(times, knots, slopes)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self._inverse = PchipInterpolator(knots, times)
        self.length = float(knots[-1])
        self.duration = float(times[-1])
        self.breakpoints = np.asarray(times, dtype=np.float64)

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
        s, sd, sdd = self.law.evaluate(np.asarray(t, dtype=np.float64))
        p1 = self.path(s, 1)
        q = self.path(s, 0)
        qd = p1 * sd[:, None]
        qdd = self.path(s, 2) * (sd**2)[:, None] + p1 * sdd[:, None]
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
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self.configuration)[self.out_index])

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


def _measure(problem: _Problem, times: FloatArray, q: FloatArray, qd: FloatArray, qdd: FloatArray,
             s: FloatArray) -> _Measured:
    g = d = None
    if problem.dynamics is not None:
        g, d = problem.dynamics.split(q, qd, qdd)
    return _Measured(times, s, q, qd, qdd, g, d)


def _check_times(law: Any, period: float) -> FloatArray:
    """Output sample times, and both sides of every breakpoint, within [0, duration]."""
    duration = float(law.duration)
    samples = np.arange(math.floor(duration / period + 1e-9) + 1) * period
    eps = 1e-9 * max(1.0, duration)
    points = np.concatenate([samples, [duration], law.breakpoints, law.breakpoints - eps])
    return np.unique(np.clip(points, 0.0, duration))


def _measure_law(problem: _Problem, law: Any) -> _Measured:
    times = _check_times(law, problem.period)
    q, qd, qdd, s = _Motion(problem.path, law).evaluate(times)
    return _measure(problem, times, q, qd, qdd, s)


def _kinematic_stretch(problem: _Problem, m: _Measured) -> float:
    rv = float(np.max(np.abs(m.qd) / problem.velocity))
    ra = float(np.max(np.abs(m.qdd) / problem.acceleration))
    return max(rv, math.sqrt(ra))


def _torque_stretch(problem: _Problem, m: _Measured) -> float:
    """Smallest k such that |g + d / k²| <= limit at every measured sample; raise if gravity alone fails."""
    if m.gravity is None or m.dynamic is None or problem.effort is None:
        return 0.0
    g, d, limit = m.gravity, m.dynamic, problem.effort[None, :]
    over = np.abs(g) > limit * (1.0 + VERIFY_RTOL)
    if over.any():
        i, j = (int(v) for v in np.argwhere(over)[0])
        raise _gravity_error(problem, m.s[i], j, float(g[i, j]))
    target = np.where(np.abs(g) >= limit, limit * (1.0 + VERIFY_RTOL), limit)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.where(d > 0, (target - g) / d, np.where(d < 0, (target + g) / -d, np.inf))
    y_min = float(np.min(y))
    if not y_min > 0.0:
        i, j = (int(v) for v in np.unravel_index(int(np.argmin(y)), y.shape))
        raise _gravity_error(problem, m.s[i], j, float(g[i, j]))
    return 1.0 / math.sqrt(y_min) if math.isfinite(y_min) else 0.0


def _gravity_error(problem: _Problem, s: float, joint: int, value: float) -> InfeasibleError:
    name = problem.effort_names[joint]
    assert problem.effort is not None
    return InfeasibleError(
        f"gravity alone needs {value:.4g} N·m (or N) at joint {name!r} at path position s={s:.6g} "
        f"({_where(problem, s)}), beyond its torque limit {problem.effort[joint]:.4g} "
        f"(effort_limit × effort_scale {problem.effort_scale:g}); no timing can hold that posture, "
        "slowing down does not help: change the path or the effort scale",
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


def _check(kind: str, values: FloatArray, limit: FloatArray, times: FloatArray, names: Sequence[str],
           offset: float) -> LimitCheck:
    ratio = np.abs(values) / limit[None, :]
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
    return LimitCheck(kind, float(ratio[i, j]), names[j], float(times[i] + offset), float(limit[j]))


def _verify(problem: _Problem, m: _Measured, offset: float) -> tuple[LimitCheck, LimitCheck, LimitCheck | None]:
    velocity = _check("velocity", m.qd, problem.velocity, m.times, problem.names, offset)
    acceleration = _check("acceleration", m.qdd, problem.acceleration, m.times, problem.names, offset)
    torque = None
    if m.gravity is not None and m.dynamic is not None and problem.effort is not None:
        torque = _check("torque", m.gravity + m.dynamic, problem.effort, m.times, problem.effort_names, offset)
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
class _PathSpeedLimit(tc.LinearConstraint):
    """ṡ <= ṡ_d(s): the demonstrated path speed as an upper bound (keep-timing mode)."""

    def __init__(self, demo: _DemoLaw, dof: int) -> None:
        super().__init__()
        self.dof = dof
        self._demo = demo

    def compute_constraint_params(self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any) -> tuple:
        speed = np.minimum(self._demo.speed_at(np.asarray(gridpoints)), _SPEED_CAP)
        xbound = np.column_stack([np.zeros_like(speed), speed**2])
        return None, None, None, None, None, None, xbound


def _constraints(problem: _Problem) -> list[Any]:
    path_joints = problem.velocity.size
    constraints: list[Any] = [
        tc.JointVelocityConstraint(np.column_stack([-problem.velocity, problem.velocity])),
        tc.JointAccelerationConstraint(np.column_stack([-problem.acceleration, problem.acceleration])),
    ]
    if problem.dynamics is not None and problem.effort is not None:
        m = problem.effort.size
        stacked = np.vstack([np.eye(m), -np.eye(m)])
        bounds = np.concatenate([problem.effort, problem.effort])
        constraints.append(
            tc.SecondOrderConstraint(
                problem.dynamics,
                lambda _q: stacked,
                lambda _q: bounds,
                path_joints,
                discretization_scheme=tc.DiscretizationType.Interpolation,
            )
        )
    if problem.demo is not None:
        constraints.append(_PathSpeedLimit(problem.demo, path_joints))
    return constraints


def _solve_toppra(problem: _Problem, grid: FloatArray) -> _ConstAccelLaw:
    instance = toppra.algorithm.TOPPRA(
        _constraints(problem), problem.path, gridpoints=grid, solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )
    _, sd, _, controllable = instance.compute_parameterization(0.0, 0.0, return_data=True)
    code = instance.problem_data.return_code
    if code != toppra.algorithm.ParameterizationReturnCode.Ok or sd is None or np.isnan(sd).any():
        raise _diagnose(problem, grid, controllable, code)
    return _ConstAccelLaw(grid, np.asarray(sd, dtype=np.float64), problem.path.knots)


def _stage_rows(problem: _Problem, grid: FloatArray, i: int,
                next_set: FloatArray | None) -> list[tuple[str, str, float, float, float, float, float]]:
    """Rows lo <= α u + β x + γ <= hi of stage ``i`` (u = s̈, x = ṡ²) with labels and conflict ids."""
    s = np.array([grid[i]])
    p1, p2 = problem.path(s, 1)[0], problem.path(s, 2)[0]
    rows = []
    for j, name in enumerate(problem.names):
        v, a = problem.velocity[j], problem.acceleration[j]
        rows.append((f"velocity limit of joint {name!r} ({v:.4g})", f"velocity:{name}", 0.0, p1[j] ** 2, 0.0,
                     -(v**2), v**2))
        rows.append((f"acceleration limit of joint {name!r} ({a:.4g})", f"acceleration:{name}", p1[j], p2[j],
                     0.0, -a, a))
    if problem.dynamics is not None and problem.effort is not None:
        q = problem.path(s, 0)[0]
        g = problem.dynamics.gravity(q)
        a_row = problem.dynamics(q, np.zeros_like(q), p1) - g
        b_row = problem.dynamics(q, p1, p2) - g
        for j, name in enumerate(problem.effort_names):
            limit = problem.effort[j]
            label = f"torque limit of joint {name!r} ({limit:.4g}; gravity needs {g[j]:.4g} here)"
            rows.append((label, f"torque:{name}", a_row[j], b_row[j], g[j], -limit, limit))
    if problem.demo is not None:
        x_demo = float(min(problem.demo.speed_at(s)[0], _SPEED_CAP) ** 2)
        rows.append(("the demonstrated speed (keep_timing)", "demonstrated_speed", 0.0, 1.0, 0.0, -x_demo, x_demo))
    if next_set is not None and i + 1 < grid.size:
        delta = grid[i + 1] - grid[i]
        rows.append(("reaching the next grid point's controllable set", "controllable_set", 2.0 * delta, 1.0, 0.0,
                     float(next_set[0]), float(next_set[1])))
    return rows


def _binding(rows: list[tuple[str, str, float, float, float, float, float]],
             x_fixed: float | None) -> tuple[float, list[tuple[str, str]]]:
    """Elastic LP: min t s.t. every row holds when relaxed by t × its scale; rows with multipliers bind."""
    a_ub, b_ub = [], []
    for _, _, alpha, beta, gamma, lo, hi in rows:
        scale = max(abs(lo), abs(hi), 1e-12)
        a_ub.append([alpha / scale, beta / scale, -1.0])
        b_ub.append((hi - gamma) / scale)
        a_ub.append([-alpha / scale, -beta / scale, -1.0])
        b_ub.append((gamma - lo) / scale)
    x_bounds = (x_fixed, x_fixed) if x_fixed is not None else (0.0, None)
    res = linprog(np.array([0.0, 0.0, 1.0]), A_ub=np.array(a_ub), b_ub=np.array(b_ub),
                  bounds=[(None, None), x_bounds, (0.0, None)], method="highs")
    if res.status != 0 or res.fun is None:
        return 0.0, []
    marginals = np.asarray(res.ineqlin.marginals)
    active = sorted({k // 2 for k in np.flatnonzero(marginals < -1e-9)})
    return float(res.fun), [(rows[k][0], rows[k][1]) for k in active]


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
    return "; gravity alone exceeds the torque limit of " + ", ".join(parts) + ": no timing can fix that"


def _diagnose(problem: _Problem, grid: FloatArray, controllable: Any, code: Any) -> InfeasibleError:
    n = grid.size
    gravity = _gravity_ranges(problem, grid)
    K = None if controllable is None else np.asarray(controllable, dtype=np.float64)
    if K is not None and np.isnan(K).any():
        i = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())
        next_set = K[i + 1] if i + 1 < n else None
        what = "infeasible start" if i == 0 else "empty controllable set"
        t, binding = _binding(_stage_rows(problem, grid, i, None), None)
        if t <= 1e-9:
            t, binding = _binding(_stage_rows(problem, grid, i, next_set), None)
    elif K is not None and K[0, 0] > 1e-5:
        i, what = 0, "infeasible start"
        t, binding = _binding(_stage_rows(problem, grid, 0, K[1] if n > 1 else None), 0.0)
    else:
        return InfeasibleError(
            f"TOPP-RA failed numerically for robot {problem.robot.name!r} (return code {code}); "
            "try another grid_points, or fallback='scale'" + gravity,
            conflicts=("toppra",),
        )
    s = float(grid[i])
    limits = ", ".join(label for label, _ in binding) if binding else "none violated alone (numerical conditioning)"
    message = (
        f"no feasible timing for robot {problem.robot.name!r}: TOPP-RA reports an {what} at path position "
        f"s={s:.6g} of {problem.path.length:.6g} (grid point {i} of {n}, {_where(problem, s)}); "
        f"binding limits: {limits}{gravity}. Relax the limits (velocity_scale, acceleration_scale, "
        "effort_scale), change the path, or pass fallback='scale' to slow down uniformly instead"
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


def _limit_array(robot: Robot, values: np.ndarray, columns: NDArray[np.intp], what: str, scale: float) -> FloatArray:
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


def _build_problem(robot: Robot, motion: object, velocity_scale: float, acceleration_scale: float,
                   torque: bool, effort_scale: float, rate_hz: float, mode: str
                   ) -> tuple[_Problem, FloatArray | None, float]:
    if not isinstance(robot, Robot):
        raise InvalidInputError(f"robot must be a kinesynth Robot (ks.load_robot), got {type(robot).__name__}")
    names, waypoints, times, start = _inputs(robot, motion)
    unknown = [name for name in names if name not in robot.joint_names]
    if unknown:
        raise InvalidInputError(
            f"joint(s) {unknown} are not actuated joints of robot {robot.name!r}; its joints are "
            f"{', '.join(robot.joint_names)}"
        )
    columns = np.array([robot.joint_names.index(name) for name in names], dtype=np.intp)
    velocity = _limit_array(robot, robot.velocity_limit, columns, "velocity limit",
                            _scale(velocity_scale, "velocity_scale"))
    acceleration = _limit_array(robot, robot.acceleration_limit, columns, "acceleration limit",
                                _scale(acceleration_scale, "acceleration_scale"))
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
    outside = np.argwhere((waypoints < robot.lower[columns] - 1e-9) | (waypoints > robot.upper[columns] + 1e-9))
    if outside.size:
        k, j = (int(v) for v in outside[0])
        warnings.warn(
            f"waypoint {k} is outside the position limits of joint {names[j]!r} ({waypoints[k, j]!r} not in "
            f"[{robot.lower[columns[j]]!r}, {robot.upper[columns[j]]!r}]); time_parameterize keeps positions "
            "as given (use project_trajectory first)",
            KinesynthWarning,
            stacklevel=4,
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
    problem = _Problem(robot, list(names), source, path, velocity, acceleration, dynamics, effort,
                       list(robot.joint_names), effort_scale, period, demo)
    return problem, None if times is None else times[keep], start


def _grid(problem: _Problem, grid_points: object) -> FloatArray:
    if grid_points is None:
        return automatic_grid(problem.path)
    if isinstance(grid_points, bool) or not isinstance(grid_points, numbers.Integral) or not (
        3 <= int(grid_points) <= GRID_MAX_POINTS
    ):
        raise InvalidInputError(
            f"grid_points must be None (automatic) or an integer in [3, {GRID_MAX_POINTS}], got {grid_points!r}"
        )
    grid = np.linspace(0.0, problem.path.length, int(grid_points))
    grid[-1] = problem.path.length
    return grid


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
    problem, _, start = _build_problem(robot, motion, velocity_scale, acceleration_scale, torque, effort_scale,
                                       rate_hz, mode)
    jerk_limit = _jerk_limits(max_jerk, len(problem.names))
    if fallback not in FALLBACKS:
        raise InvalidInputError(f"fallback must be None or 'scale', got {fallback!r}")
    grid = _grid(problem, grid_points)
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
        warnings.warn(f"TOPP-RA failed, slowing down uniformly instead (fallback='scale'): {err}",
                      KinesynthWarning, stacklevel=2)
        method = "scale"
        law = problem.demo if problem.demo is not None else _BlendLaw(problem.path.length, problem.path.knots)
        minimum = 1.0 if problem.demo is not None else 0.0

    measured = _measure_law(problem, law)
    try:
        needed = max(_kinematic_stretch(problem, measured), _torque_stretch(problem, measured), minimum)
    except InfeasibleError as err:
        if reason is None:
            raise
        raise InfeasibleError(f"{reason}; fallback='scale' cannot help either: {err}", err.conflicts) from err
    if method != "scale" and needed > 1.0 + REPAIR_WARNING:
        warnings.warn(
            f"TOPP-RA's timing exceeds the limits between grid points by up to {100 * (needed**2 - 1):.2g}%; "
            f"slowed down uniformly by {needed:.4g} (more grid_points would avoid this)",
            KinesynthWarning,
            stacklevel=2,
        )
    law = _round_to_period(law, needed, period)
    measured = _measure_law(problem, law)
    velocity, acceleration, torque_check = _verify(problem, measured, start)
    motion_now = _Motion(problem.path, law)
    steps = round(law.duration / period)
    sample_times = np.arange(steps + 1) * period
    positions, _, _ = motion_now.joints(sample_times)
    positions[0], positions[-1] = problem.path.points[0], problem.path.points[-1]
    jerk_before = float(np.max(np.abs(finite_difference_jerk(sample_times, positions))))

    jerk_after = window = deviation = None
    if jerk_limit is not None:
        for _ in range(_SMOOTHING_ROUNDS):
            m = _measure_law(problem, law)
            periods = box_window(acceleration_spread(m.qdd), jerk_limit, period)
            smooth = box_smooth(_Motion(problem.path, law), period, periods)
            steps = smooth.positions.shape[0] - 1
            sample_times = np.arange(steps + 1) * period
            centre, _, _ = law.evaluate(np.clip(sample_times - 0.5 * smooth.window, 0.0, law.duration))
            sm = _measure(problem, sample_times, smooth.positions, smooth.velocities, smooth.accelerations, centre)
            k = max(_kinematic_stretch(problem, sm), _torque_stretch(problem, sm))
            if k <= 1.0:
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
        jerk_after = float(np.max(np.abs(finite_difference_jerk(sample_times, positions))))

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
