"""Time laws s(t) on [0, duration] and the joint motion q(t) = p(s(t)).

TOPP-RA's constant-acceleration law (step 4 of :mod:`kinesynth.solvers.timing`), the minimum-jerk blend
of the fallback, the demonstrated law of keep-timing mode (step 6) and a uniform slowdown of any of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from kinesynth.errors import InfeasibleError
from kinesynth.solvers.timing.path import JointPath

FloatArray = NDArray[np.float64]

#: A demonstrated speed above this (path units / s) is no bound.
SPEED_CAP = 1e6
_BLOCK = 1024


class ConstAccelLaw:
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
        self.nodes = self.node_times  # where the path acceleration switches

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


class BlendLaw:
    """Minimum-jerk time law s = L·(10τ³ − 15τ⁴ + 6τ⁵), τ = t / duration: the fallback's reference."""

    def __init__(self, length: float, knots: FloatArray, duration: float = 1.0) -> None:
        self.length = length
        self.duration = duration
        self.breakpoints = self.jumps = self._crossings(knots[1:-1] / length) * duration
        self.nodes = np.array([0.0, duration])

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


class DemoLaw:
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
        self.breakpoints = self.jumps = self.nodes = np.asarray(times, dtype=np.float64)

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.clip(t, 0.0, self.duration)
        return np.clip(self._spline(t), 0.0, self.length), np.maximum(self._d1(t), 0.0), self._d2(t)

    def speed_at(self, s: FloatArray) -> FloatArray:
        """The demonstrated path speed ṡ_d at path positions ``s``."""
        return np.maximum(self._d1(np.clip(self._inverse(s), 0.0, self.duration)), 0.0)


class Stretched:
    """``law`` slowed down uniformly: s_k(t) = s(t / k)."""

    def __init__(self, law: Any, factor: float) -> None:
        self.base = law.base if isinstance(law, Stretched) else law
        self.factor = factor * (law.factor if isinstance(law, Stretched) else 1.0)
        self.duration = self.base.duration * self.factor
        self.breakpoints = self.base.breakpoints * self.factor
        self.jumps = self.base.jumps * self.factor
        self.nodes = self.base.nodes * self.factor

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, sd, sdd = self.base.evaluate(np.asarray(t) / self.factor)
        return s, sd / self.factor, sdd / self.factor**2


class Motion:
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
