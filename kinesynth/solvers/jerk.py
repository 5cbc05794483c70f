"""Jerk bounding after timing: a moving-average (box) filter of the timed motion.

TOPP-RA's solution switches the path acceleration bang-bang between grid points, so the joint
acceleration jumps and the jerk is unbounded (it has no jerk limit). The smoothing pass replaces the
timed motion q(t), held at rest before its start and after its end, by its moving average over a window
of width w (the motion is delayed by w/2 and lasts w longer):

    q_w(t) = (1/w) ∫_{t-w}^{t} q(τ) dτ,    q̇_w(t) = (q(t) - q(t-w)) / w,
    q̈_w(t) = (q̇(t) - q̇(t-w)) / w,        q⃛_w(t) = (q̈(t) - q̈(t-w)) / w.

Properties used (each follows from q_w being an average of q with non-negative weights summing to one):

- velocity and acceleration of q_w are averages of q̇ and q̈, so symmetric box limits (the velocity and
  acceleration limits, the position limits) that hold for q hold for q_w: smoothing cannot push them over;
- the jerk is bounded: |q⃛_w,j| <= (max q̈_j - min q̈_j) / w, so w = max_j (range of q̈_j) / J_j bounds the
  jerk of every joint j by J_j. The window is rounded up to a whole number of output periods;
- q_w starts and ends at rest (zero velocity and acceleration) at the original first and last postures;
  in between it cuts corners: it no longer passes exactly through the waypoints (the deviation is reported);
- torque is not an average of torques (dynamics are nonlinear), so the caller verifies it again.

The integral is evaluated with 4-point Gauss-Legendre quadrature on sub-intervals split at the motion's
breakpoints (where its acceleration may jump), on which the motion is a low-degree polynomial: exact to
rounding there, so finite differences of the output are not polluted by quadrature noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "SmoothedSamples",
    "TimedMotion",
    "acceleration_spread",
    "box_smooth",
    "box_window",
    "finite_difference_jerk",
]

FloatArray = NDArray[np.float64]

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)
_SUBDIVISION = 4  # quadrature sub-intervals per output period (besides the motion's breakpoints)


class TimedMotion(Protocol):
    """A timed joint motion on [0, duration]: what the smoothing pass needs from the timing module."""

    @property
    def duration(self) -> float: ...

    @property
    def breakpoints(self) -> FloatArray:
        """Times in [0, duration] where the acceleration may jump (the motion is smooth in between)."""
        ...

    def joints(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Positions, velocities and accelerations (len(t), n) at times ``t`` in [0, duration]."""
        ...


@dataclass(frozen=True)
class SmoothedSamples:
    """The smoothed motion sampled every ``period`` from 0 to duration + window (both included)."""

    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    window: float
    deviation: float  # max |q_w(t) - q(t - w/2)| over samples and joints


def finite_difference_jerk(spacing: float | FloatArray, positions: FloatArray) -> FloatArray:
    """Jerk (T, n) by three nested ``np.gradient``: the derivative of ``Trajectory.accelerations("finite_differences")``.

    ``spacing``: the sample times (T,), or the period of uniform samples.
    """
    if positions.shape[0] < 3:
        return np.zeros_like(positions)
    velocities = np.gradient(positions, spacing, axis=0)
    accelerations = np.gradient(velocities, spacing, axis=0)
    return np.gradient(accelerations, spacing, axis=0)


def acceleration_spread(accelerations: FloatArray) -> FloatArray:
    """Per joint, max q̈_j - min q̈_j over samples (S, n), 0 included (the motion rests outside its span).

    The samples must be dense enough to find the extremes (both sides of every jump).
    """
    return np.maximum(accelerations.max(axis=0), 0.0) - np.minimum(accelerations.min(axis=0), 0.0)


def box_window(spread: FloatArray, max_jerk: FloatArray, period: float) -> int:
    """Window length in whole periods with spread_j / w <= max_jerk_j for every joint (at least 1)."""
    needed = float(np.max(spread / max_jerk)) / period
    return max(1, math.ceil(needed - 1e-9))


def box_smooth(motion: TimedMotion, period: float, periods: int) -> SmoothedSamples:
    """Moving average of ``motion`` over ``periods`` output periods, sampled every ``period``.

    ``motion`` must start and end at rest (the timing module's motions do) and last a whole number of
    periods (the timing module rounds its duration up).
    """
    duration = motion.duration
    steps = round(duration / period)
    m = int(periods)
    window = m * period
    edges = np.arange(steps + 1) * period
    fine = np.arange(_SUBDIVISION * steps + 1) / _SUBDIVISION * period
    inner = motion.breakpoints[(motion.breakpoints > 0.0) & (motion.breakpoints < duration)]
    points = np.unique(np.concatenate([fine, inner]))
    points[-1] = duration
    lo, hi = points[:-1], points[1:]
    half = 0.5 * (hi - lo)
    nodes = (0.5 * (lo + hi))[:, None] + half[:, None] * _GAUSS_NODES[None, :]
    q_nodes, _, _ = motion.joints(np.clip(nodes.ravel(), 0.0, duration))
    n = q_nodes.shape[1]
    integrals = half[:, None] * np.einsum("k,ikn->in", _GAUSS_WEIGHTS, q_nodes.reshape(lo.size, 4, n))
    antiderivative = np.vstack([np.zeros((1, n)), np.cumsum(integrals, axis=0)])
    at_edges = antiderivative[np.minimum(np.searchsorted(points, edges), points.size - 1)]
    at_edges[-1] = antiderivative[-1]

    q_ends, _, _ = motion.joints(np.array([0.0, duration]))
    k = np.arange(-m, steps + m + 1)  # the extended antiderivative at k * period

    def extended(index: NDArray[np.intp]) -> FloatArray:
        """∫_0^{k period} q, with q held at its first posture before 0 and its last after the end."""
        t = index * period
        inside = at_edges[np.clip(index, 0, steps)]
        before = q_ends[0][None, :] * np.minimum(t, 0.0)[:, None]
        after = q_ends[1][None, :] * np.maximum(t - duration, 0.0)[:, None]
        return inside + before + after

    big_q = extended(k)
    out = np.arange(steps + m + 1)
    positions = (big_q[out + m] - big_q[out]) / window
    now = np.clip(out * period, 0.0, duration)
    before = np.clip(out * period - window, 0.0, duration)
    q_now, qd_now, _ = motion.joints(now)
    q_before, qd_before, _ = motion.joints(before)
    zero_before = (out * period - window <= 0.0)[:, None]
    zero_after = (out * period >= duration)[:, None]
    qd_now = np.where(zero_after, 0.0, qd_now)
    qd_before = np.where(zero_before, 0.0, qd_before)
    velocities = (q_now - q_before) / window
    accelerations = (qd_now - qd_before) / window
    positions[0], positions[-1] = q_ends[0], q_ends[1]
    velocities[0] = velocities[-1] = 0.0
    accelerations[0] = accelerations[-1] = 0.0
    centre = np.clip(out * period - 0.5 * window, 0.0, duration)
    q_centre, _, _ = motion.joints(centre)
    deviation = float(np.max(np.abs(positions - q_centre)))
    return SmoothedSamples(positions, velocities, accelerations, window, deviation)
