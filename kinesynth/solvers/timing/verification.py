"""Verification of a timed motion against the limits (step 5 of :mod:`kinesynth.solvers.timing`).

Velocities, accelerations and torques evaluated analytically at the output samples, at the time law's
breakpoints and on both sides of every jump; the uniform slowdown that removes an excess.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.solvers.timing.laws import Motion
from kinesynth.solvers.timing.problem import TimingProblem
from kinesynth.trajectory import MAX_SAMPLES

FloatArray = NDArray[np.float64]

#: Relative tolerance of the final verification against the limits.
VERIFY_RTOL = 1e-3
#: Where between consecutive breakpoints of the time law the limits are checked (fractions of the time).
CHECK_FRACTIONS = (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)
#: Largest output: samples × joints (the check points hold several arrays of that size).
MAX_VALUES = 20_000_000
_BLOCK = 1024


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


@dataclass
class Measured:
    times: FloatArray
    s: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    gravity: FloatArray | None
    dynamic: FloatArray | None


def measure(
    problem: TimingProblem, times: FloatArray, q: FloatArray, qd: FloatArray, qdd: FloatArray, s: FloatArray
) -> Measured:
    g = d = None
    if problem.dynamics is not None:
        g, d = problem.dynamics.split(q, qd, qdd)
    return Measured(times, s, q, qd, qdd, g, d)


def check_sample_count(duration: float, period: float, joints: int) -> int:
    """The number of output samples of a motion lasting ``duration``, checked against the caps
    (``MAX_SAMPLES`` samples, ``MAX_VALUES`` samples × joints) before anything of that size exists."""
    count = duration / period + 1.0
    if not math.isfinite(count) or count > MAX_SAMPLES or count * joints > MAX_VALUES:
        cap = min(MAX_SAMPLES, MAX_VALUES // max(joints, 1))
        raise InvalidInputError(
            f"the timed motion lasts {duration:.6g} s: {count:.4g} samples at rate_hz={1.0 / period:.6g} for "
            f"{joints} joints, more than the {cap:,} samples allowed ({MAX_VALUES:,} values); use a "
            f"rate_hz of at most {max(cap - 1, 1) / duration:.6g}, or larger velocity/acceleration scales"
        )
    return math.floor(duration / period + 1e-9) + 1


def check_times(law: Any, period: float, joints: int) -> FloatArray:
    """Where the limits are verified: the output sample times, every breakpoint of the time law (the
    TOPP-RA grid points, where the path acceleration switches), the eighths (``CHECK_FRACTIONS``) between
    consecutive grid points (where TOPP-RA does not constrain the motion) and both sides of every time where p'' or
    s̈ jumps inside an interval (waypoints between grid points; the demonstration's samples)."""
    duration = float(law.duration)
    samples = np.arange(check_sample_count(duration, period, joints)) * period
    eps = 1e-9 * max(1.0, duration)
    nodes = np.unique(np.concatenate([[0.0, duration], law.nodes]))
    inner = [nodes[:-1] + f * np.diff(nodes) for f in CHECK_FRACTIONS]
    points = np.concatenate([samples, nodes, law.breakpoints, *inner, law.jumps - eps])
    return np.unique(np.clip(points, 0.0, duration))


def measure_law(problem: TimingProblem, law: Any) -> Measured:
    times = check_times(law, problem.period, len(problem.names))
    q, qd, qdd, s = Motion(problem.path, law).evaluate(times)
    return measure(problem, times, q, qd, qdd, s)


@dataclass
class Checked:
    """The limits at the check points, reduced over the joints: per point the worst |q̇_j| / v_j and
    |q̈_j| / a_j and the joints where they are; the torques (S, m) in full (gravity and the rest, which
    scales as 1/k² in time) when they are limited."""

    times: FloatArray
    s: FloatArray
    velocity: FloatArray
    velocity_joint: NDArray[np.intp]
    acceleration: FloatArray
    acceleration_joint: NDArray[np.intp]
    gravity: FloatArray | None
    dynamic: FloatArray | None

    @classmethod
    def of(cls, problem: TimingProblem, m: Measured) -> Checked:
        velocity, velocity_joint = _worst(m.qd, 1.0 / problem.velocity)
        acceleration, acceleration_joint = _worst(m.qdd, 1.0 / problem.acceleration)
        return cls(
            m.times, m.s, velocity, velocity_joint, acceleration, acceleration_joint, m.gravity, m.dynamic
        )

    def kinematic_stretch(self) -> float:
        """The uniform slowdown that brings every point within the velocity and acceleration limits."""
        return max(float(np.max(self.velocity)), math.sqrt(float(np.max(self.acceleration))))


def _worst(values: FloatArray, inverse_limit: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    """Per row of ``values`` (S, n), the largest |value_j| × inverse_limit_j and its joint."""
    ratio = np.abs(values) * inverse_limit
    joint = np.argmax(ratio, axis=1)
    return ratio[np.arange(ratio.shape[0]), joint], joint


def check_law(problem: TimingProblem, law: Any) -> Checked:
    """``law`` checked at :func:`check_times` (the values of :func:`measure_law`, reduced over the joints
    block by block without the positions; in full where torques are limited)."""
    if problem.dynamics is not None:
        return Checked.of(problem, measure_law(problem, law))
    times = check_times(law, problem.period, len(problem.names))
    s, sd, sdd = law.evaluate(times)
    inverse_velocity, inverse_acceleration = 1.0 / problem.velocity, 1.0 / problem.acceleration
    velocity, acceleration = np.empty(s.size), np.empty(s.size)
    velocity_joint, acceleration_joint = np.empty(s.size, np.intp), np.empty(s.size, np.intp)
    for a in range(0, s.size, _BLOCK):  # blocks keep the temporaries in cache
        b = min(a + _BLOCK, s.size)
        p1, p2 = problem.path.derivatives(s[a:b])
        v, u = sd[a:b, None], sdd[a:b, None]
        velocity[a:b], velocity_joint[a:b] = _worst(p1 * v, inverse_velocity)
        acceleration[a:b], acceleration_joint[a:b] = _worst(p2 * (v * v) + p1 * u, inverse_acceleration)
    return Checked(times, s, velocity, velocity_joint, acceleration, acceleration_joint, None, None)


def check_stretched(problem: TimingProblem, c: Checked, law: Any, ratio: float) -> tuple[Checked, Measured]:
    """The check of ``law``, the law checked in ``c`` slowed down uniformly by ``ratio``, and its output
    samples in full.

    Exact without evaluating the path again at the check points: at time ratio·t the motion is where it
    was at t, its velocity ratios divided by ratio, its acceleration ratios (and the non-gravity part of
    the torques) by ratio². Only the output samples of the slower law (new times) are evaluated; they
    replace any check point at the same time.
    """
    samples = np.arange(check_sample_count(law.duration, problem.period, len(problem.names))) * problem.period
    q, qd, qdd, s = Motion(problem.path, law).evaluate(samples)
    fresh = measure(problem, samples, q, qd, qdd, s)
    new = Checked.of(problem, fresh)
    times, first = np.unique(np.concatenate([samples, c.times * ratio]), return_index=True)

    def merged(values: FloatArray | None, previous: FloatArray | None) -> Any:
        if values is None or previous is None:
            return None
        return np.concatenate([values, previous])[first]

    dynamic = None if c.dynamic is None else c.dynamic / ratio**2
    checked = Checked(
        times,
        merged(new.s, c.s),
        merged(new.velocity, c.velocity / ratio),
        merged(new.velocity_joint, c.velocity_joint),
        merged(new.acceleration, c.acceleration / ratio**2),
        merged(new.acceleration_joint, c.acceleration_joint),
        merged(fresh.gravity, c.gravity),
        merged(fresh.dynamic, dynamic),
    )
    return checked, fresh


def verify_checked(
    problem: TimingProblem, c: Checked, offset: float
) -> tuple[LimitCheck, LimitCheck, LimitCheck | None]:
    """:func:`verify` on a :class:`Checked`: the worst point of each kind of limit, or InfeasibleError."""

    def worst(kind: str, ratio: FloatArray, joint: NDArray[np.intp], limit: FloatArray) -> LimitCheck:
        i = int(np.argmax(ratio))
        j = int(joint[i])
        return LimitCheck(
            kind, float(ratio[i]), problem.names[j], float(c.times[i] + offset), float(limit[j])
        )

    velocity = worst("velocity", c.velocity, c.velocity_joint, problem.velocity)
    acceleration = worst("acceleration", c.acceleration, c.acceleration_joint, problem.acceleration)
    torque = None
    if c.gravity is not None and c.dynamic is not None and problem.effort is not None:
        torque = limit_check(
            "torque", c.gravity + c.dynamic, problem.effort, c.times, problem.effort_names, offset
        )
    require_within([velocity, acceleration, torque])
    return velocity, acceleration, torque


def kinematic_stretch(problem: TimingProblem, m: Measured) -> float:
    rv = float(np.max(np.abs(m.qd) / problem.velocity))
    ra = float(np.max(np.abs(m.qdd) / problem.acceleration))
    return max(rv, math.sqrt(ra))


def torque_stretch(problem: TimingProblem, m: Measured | Checked, k_min: float) -> float:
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
        f"({where(problem, float(m.s[i]))}): gravity alone needs {g[i, j]:.4g} there",
        conflicts=(f"torque:{name}",),
    )


def where(problem: TimingProblem, s: float) -> str:
    knots = problem.path.knots
    k = int(np.clip(np.searchsorted(knots, s, side="right") - 1, 0, knots.size - 2))
    a, b = (int(problem.source_index[k]), int(problem.source_index[k + 1]))
    fraction = 100.0 * s / problem.path.length
    if abs(s - knots[k]) <= 1e-9 * max(1.0, problem.path.length):
        return f"{fraction:.0f}% along the path, at waypoint {a}"
    return f"{fraction:.0f}% along the path, between waypoints {a} and {b}"


def limit_check(
    kind: str, values: FloatArray, limit: FloatArray, times: FloatArray, names: Sequence[str], offset: float
) -> LimitCheck:
    ratio = np.abs(values) / limit[None, :]
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
    return LimitCheck(kind, float(ratio[i, j]), names[j], float(times[i] + offset), float(limit[j]))


def verify(
    problem: TimingProblem, m: Measured, offset: float
) -> tuple[LimitCheck, LimitCheck, LimitCheck | None]:
    """The worst point of each kind of limit over the measured samples, or InfeasibleError."""
    return verify_checked(problem, Checked.of(problem, m), offset)


def require_within(checks: Sequence[LimitCheck | None]) -> None:
    """Raise the InfeasibleError naming every check over 1 + VERIFY_RTOL."""
    failed = [c for c in checks if c is not None and c.ratio > 1.0 + VERIFY_RTOL]
    if failed:
        raise InfeasibleError(
            "the timed trajectory fails verification against the limits (relative tolerance "
            f"{VERIFY_RTOL:g}): " + "; ".join(map(str, failed)),
            conflicts=tuple(f"{c.kind}:{c.joint}" for c in failed),
        )
