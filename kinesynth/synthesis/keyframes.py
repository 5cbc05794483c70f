"""Keyframe motions: timed postures and the interpolation between them.

Interpolation kinds:

- ``"linear"``: piecewise-linear between consecutive keyframes.
- ``"cubic"``: one C² cubic spline through all keyframes (SciPy ``CubicSpline``, ``bc_type="clamped"``), so
  the velocity is zero at the first and last keyframe.
- ``"minimum_jerk"``: per segment the minimum-jerk blend of Flash & Hogan (1985),
  ``q(t) = q_i + (q_{i+1} - q_i) s(τ)``, ``s(τ) = 10τ³ - 15τ⁴ + 6τ⁵``, ``τ = (t - t_i) / (t_{i+1} - t_i)``;
  velocity and acceleration are zero at every keyframe and each segment stays between its two keyframes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from kinesynth.errors import InvalidInputError
from kinesynth.trajectory import (
    FloatArray,
    JointTimeline,
    Trajectory,
    check_query_times,
    linear_interpolate,
    segment_index,
    uniform_times,
    validate_joint_names,
    validate_positions,
    validate_times,
)
from kinesynth.validation import check_array, check_choice, describe

__all__ = ["KEYFRAME_INTERPOLATIONS", "KeyframeMotion", "minimum_jerk_blend"]

KEYFRAME_INTERPOLATIONS = ("linear", "cubic", "minimum_jerk")


def _blend(tau: FloatArray) -> FloatArray:
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def minimum_jerk_blend(tau: ArrayLike) -> FloatArray:
    """The minimum-jerk phase ``s(τ) = 10τ³ - 15τ⁴ + 6τ⁵`` (Flash & Hogan 1985) for ``τ`` in [0, 1]."""
    phase = check_array(tau, "tau", finite=False)
    outside = np.flatnonzero(~((phase >= 0.0) & (phase <= 1.0)))  # NaN too
    if outside.size:
        raise InvalidInputError(
            f"tau must lie in [0, 1] (the phase of a segment); got {float(phase.flat[outside[0]])!r} "
            f"({outside.size} of {phase.size} values outside)"
        )
    return _blend(phase)


class KeyframeMotion(JointTimeline):
    """Postures (K, n) at strictly increasing times (K,), K >= 2, and an interpolation kind."""

    __slots__ = ("_interpolation", "_names", "_postures", "_spline", "_times")

    def __init__(
        self,
        times: ArrayLike,
        postures: ArrayLike,
        joint_names: Sequence[str],
        interpolation: str = "cubic",
    ) -> None:
        t = validate_times(times, item="keyframe", min_samples=2)
        names = validate_joint_names(joint_names)
        q = validate_positions(postures, t, names, field="postures", item="keyframe")
        self._interpolation = check_choice(interpolation, "interpolation", KEYFRAME_INTERPOLATIONS)
        t.setflags(write=False)
        q.setflags(write=False)
        self._times, self._postures, self._names = t, q, names
        self._spline = self._cubic(t, q) if interpolation == "cubic" else None

    @staticmethod
    def _cubic(t: FloatArray, q: FloatArray) -> CubicSpline:
        """The clamped cubic spline through the keyframes; refused when its coefficients overflow."""
        with np.errstate(all="ignore"):
            try:
                spline = CubicSpline(t, q, axis=0, bc_type="clamped")
            except ValueError:
                spline = None
        if spline is None or not np.all(np.isfinite(spline.c)):
            raise InvalidInputError(
                f"the cubic spline through these keyframes overflows (times {describe(t.tolist())}, postures "
                f"up to {float(np.abs(q).max())!r}); use times and postures of physical size (s, rad, m)"
            )
        return spline

    @classmethod
    def from_trajectory(cls, trajectory: Trajectory, interpolation: str = "cubic") -> KeyframeMotion:
        """Keyframes at every sample of ``trajectory``."""
        if not isinstance(trajectory, Trajectory):
            raise InvalidInputError(
                f"trajectory must be a kinesynth Trajectory, got {type(trajectory).__name__} {describe(trajectory)}"
            )
        return cls(trajectory.times, trajectory.positions, trajectory.joint_names, interpolation)

    def to_trajectory(self) -> Trajectory:
        """The keyframes themselves as a trajectory (no interpolation)."""
        return Trajectory(self._times, self._postures, self._names)

    @property
    def postures(self) -> FloatArray:
        """Keyframe postures (K, n), read-only."""
        return self._postures

    @property
    def interpolation(self) -> str:
        return self._interpolation

    @property
    def n_keyframes(self) -> int:
        return int(self._times.size)

    def __repr__(self) -> str:
        return (
            f"KeyframeMotion(n_keyframes={self.n_keyframes}, n_joints={self.n_joints}, "
            f"t=[{self.start_time:g}, {self.end_time:g}] s, interpolation={self._interpolation!r})"
        )

    def at(self, t: ArrayLike) -> FloatArray:
        """Posture(s) at time(s) ``t`` in [start_time, end_time]: (n,) for a scalar, ``t.shape + (n,)``."""
        q = check_query_times(t, self.start_time, self.end_time)
        if self._interpolation == "linear":
            return linear_interpolate(self._times, self._postures, q)
        if self._spline is not None:
            return np.asarray(self._spline(q), dtype=np.float64)
        return self._minimum_jerk(q)

    def _minimum_jerk(self, q: FloatArray) -> FloatArray:
        idx, tau = segment_index(self._times, q)
        s = _blend(tau)[..., None]
        a, b = self._postures[idx], self._postures[idx + 1]
        # Convex combination, exact at both keyframes; clipping removes rounding overshoot.
        return np.clip((1.0 - s) * a + s * b, np.minimum(a, b), np.maximum(a, b))

    def sample(self, rate_hz: float) -> Trajectory:
        """Sample uniformly at ``rate_hz`` from the first to the last keyframe, the end time included."""
        grid = uniform_times(self.start_time, self.end_time, rate_hz)
        return Trajectory(grid, self.at(grid), self._names)
