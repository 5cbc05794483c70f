"""The timing problem: the arguments of ``time_parameterize`` checked and gathered with the robot's
limits and dynamics (RNEA, step 3 of :mod:`kinesynth.solvers.timing`).
"""

from __future__ import annotations

import numbers
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from kinesynth.errors import InvalidInputError, KinesynthWarning
from kinesynth.robots.model import Robot
from kinesynth.solvers.timing.laws import DemoLaw
from kinesynth.solvers.timing.path import JointPath
from kinesynth.trajectory import Trajectory, check_rate

FloatArray = NDArray[np.float64]

MODES = ("time_optimal", "keep_timing", "jerk_limited")


_PACKAGE = __name__.rpartition(".")[0]


def warn(message: str) -> None:
    """``warnings.warn(message, KinesynthWarning)`` pointing at the first caller outside this package."""
    frame, level = sys._getframe(1), 2
    while frame is not None and str(frame.f_globals.get("__name__", "")).startswith(_PACKAGE + "."):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, KinesynthWarning, stacklevel=level)


#: Waypoints closer than this × the path length (joint-space chord) to the last kept one are merged.
MERGE_TOLERANCE = 1e-7


def merge_close_waypoints(waypoints: FloatArray) -> NDArray[np.bool_]:
    """Which waypoints the path keeps: the first, the last, and each one whose chord length along the
    waypoints since the last kept one exceeds MERGE_TOLERANCE × L (L the whole chord length; at least
    1e-12 × the largest position).

    A densely sampled motion that slows to a stop or reverses has samples nanometres apart; PCHIP through
    them has p'' of order 1 / spacing on pieces TOPP-RA cannot resolve. Merging them moves the path by at
    most the tolerance (1e-7 L: 2.5e-7 rad on a 2.5 rad path).
    """
    steps = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    floor = 1e-12 * max(1.0, float(np.max(np.abs(waypoints))))
    tolerance = max(MERGE_TOLERANCE * float(steps.sum()), floor)
    keep = np.concatenate([[True], steps > tolerance])
    if keep.all():
        return keep
    since = 0.0
    for k, step in enumerate(steps.tolist(), start=1):  # chord length since the last kept waypoint
        since = step if keep[k - 1] else since + step
        keep[k] = since > tolerance
    if not keep[-1] and steps.sum() > floor:
        kept = np.flatnonzero(keep)
        if kept.size > 1:
            keep[kept[-1]] = False  # the end replaces the last kept waypoint near it
        keep[-1] = True
    return keep


class Dynamics:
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
class TimingProblem:
    robot: Robot
    names: list[str]
    source_index: NDArray[np.intp]  # input waypoint index of each path knot
    path: JointPath
    velocity: FloatArray
    acceleration: FloatArray
    dynamics: Dynamics | None
    effort: FloatArray | None
    effort_names: list[str]
    effort_scale: float
    period: float
    demo: DemoLaw | None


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


def jerk_limits(max_jerk: object, n: int) -> FloatArray | None:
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


def build_problem(
    robot: Robot,
    motion: object,
    velocity_scale: float,
    acceleration_scale: float,
    torque: bool,
    effort_scale: float,
    rate_hz: float,
    mode: str,
) -> tuple[TimingProblem, float]:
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
    if torque and mode == "jerk_limited":
        raise InvalidInputError(
            "mode='jerk_limited' limits velocity, acceleration and jerk; torque=True is not supported with it "
            "(use mode='time_optimal' with torque=True and max_jerk= for the smoothing pass)"
        )
    if torque:
        if robot.has_floating_base:
            raise InvalidInputError(
                f"torque=True needs a fixed-base robot; {robot.name!r} has a floating base, whose joint torques "
                "depend on contact forces that time_parameterize does not model"
            )
        all_joints = np.arange(robot.nq, dtype=np.intp)
        effort = _limit_array(robot, robot.effort_limit, all_joints, "effort limit", effort_scale)
        dynamics = Dynamics(robot, columns, robot.posture("neutral"))
    outside = np.argwhere(
        (waypoints < robot.lower[columns] - 1e-9) | (waypoints > robot.upper[columns] + 1e-9)
    )
    if outside.size:
        k, j = (int(v) for v in outside[0])
        warn(
            f"waypoint {k} is outside the position limits of joint {names[j]!r} ({float(waypoints[k, j])!r} not in "
            f"[{float(robot.lower[columns[j]])!r}, {float(robot.upper[columns[j]])!r}]); time_parameterize keeps positions "
            "as given (use project_trajectory first)"
        )
    keep = merge_close_waypoints(waypoints)
    source = np.flatnonzero(keep)
    if source.size < 2:
        raise InvalidInputError(
            f"the motion has no extent: all {waypoints.shape[0]} waypoints are the same posture; "
            "time_parameterize needs at least two distinct waypoints"
        )
    path = JointPath(waypoints[keep], smooth=mode == "jerk_limited")
    demo = None
    if mode == "keep_timing":
        if times is None:
            raise InvalidInputError(
                "mode='keep_timing' needs a demonstrated timing: pass a Trajectory or a KeyframeMotion, not an "
                "array of waypoints"
            )
        demo = DemoLaw(times[keep] - times[0], path.knots)
    problem = TimingProblem(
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
