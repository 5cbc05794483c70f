"""An arm reaching virtual targets in turn by klinokinesis (slide "Applications — pneumatic robot arm").

The controller chooses joint-velocity commands with the one-bit rule
(:class:`kinesynth.solvers.klinokinesis.Klinokinesis`); its only feedback is "the distance from the end
effector to the current target decreased". Every command is clipped to the joints' velocity limits,
integrated for ``dt`` and projected with :func:`kinesynth.solvers.posture.project_posture` (joint limits
and self-collision distances >= ``margin``, started at the current posture), so every posture the arm
passes through is feasible and verified. A target is reached when the distance falls below
``tolerance``; the arm then turns to the next one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinesynth.errors import InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers.klinokinesis import Klinokinesis
from kinesynth.solvers.posture import project_posture
from kinesynth.trajectory import Trajectory
from kinesynth.validation import check_count, check_real

__all__ = ["ArmReachResult", "TargetReach", "reach_targets"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TargetReach:
    """One target: ``reached`` within its budget, after ``steps`` commands (``time`` s); the end
    effector's ``path_length`` (m) against the ``straight_distance`` (m) from where it started to the
    target's tolerance ball; ``efficiency`` = straight_distance / path_length (0 if not reached)."""

    target: FloatArray
    reached: bool
    steps: int
    time: float
    final_distance: float
    straight_distance: float
    path_length: float
    efficiency: float


@dataclass(frozen=True)
class ArmReachResult:
    """The whole run: one :class:`TargetReach` per target, the posture trajectory (every projected
    posture, ``dt`` apart), the end-effector positions (T, 3), and the smallest collision distance (m)
    over the run (every posture is at least ``margin`` clear, as verified by the projection)."""

    targets: tuple[TargetReach, ...]
    trajectory: Trajectory
    effector: FloatArray
    min_distance: float

    @property
    def success(self) -> bool:
        """Every target reached."""
        return all(t.reached for t in self.targets)


def check_targets(targets: ArrayLike) -> FloatArray:
    """Targets as a finite (K, 3) array of positions in m."""
    array = np.asarray(targets, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 1 or not np.all(np.isfinite(array)):
        raise InvalidInputError(
            f"targets must be a finite (K, 3) array of positions (m), got shape {array.shape}"
        )
    return array


def joint_indices(robot: Robot, joints: Sequence[str] | None) -> NDArray[np.intp]:
    """Indices of the commanded joints (default: every actuated joint)."""
    if joints is None:
        return np.arange(robot.nq)
    if isinstance(joints, str) or len(joints) == 0:
        raise InvalidInputError(f"joints must be a non-empty list of joint names, got {joints!r}")
    return np.array([robot.joint_index(name) for name in joints])


def reach_targets(
    robot: Robot,
    targets: ArrayLike,
    frame: str,
    *,
    eta: float = 0.3,
    speed: float = 0.5,
    dt: float = 0.05,
    tolerance: float = 0.02,
    budget: int = 400,
    joints: Sequence[str] | None = None,
    start: ArrayLike | None = None,
    margin: float = 0.01,
    seed: int = 0,
    backend: str = "daqp",
) -> ArmReachResult:
    """Reach each of ``targets`` (K, 3) in turn with ``frame``, from "the distance decreased" alone.

    ``speed``: norm of the joint-velocity command (rad/s) before clipping to the velocity limits;
    ``budget``: most commands per target; ``joints``: the commanded joints (others hold still);
    ``start``: initial posture (default the robot's "neutral"); ``seed``: the rule's seed; ``backend``: the
    projection's QP backend (DAQP for these small dense QPs).
    """
    goals = check_targets(targets)
    columns = joint_indices(robot, joints)
    speed = check_real(speed, "speed", minimum=0.0, include_minimum=False)
    dt = check_real(dt, "dt", minimum=0.0, include_minimum=False)
    tolerance = check_real(tolerance, "tolerance", minimum=0.0, include_minimum=False)
    budget = check_count(budget, "budget", maximum=1_000_000)
    robot.frame_id(frame)
    q = robot.check_posture(robot.posture("neutral") if start is None else np.asarray(start, float), "start")
    q = project_posture(robot, q, margin=margin, backend=backend).q
    rule = Klinokinesis(columns.size, eta, step=speed, seed=seed)
    limit = robot.velocity_limit[columns]
    postures, effector, reports, min_distance = [q], [robot.frame_position(q, frame)], [], np.inf
    for goal in goals:
        distance = float(np.linalg.norm(effector[-1] - goal))
        begin, steps = len(effector) - 1, 0
        while distance > tolerance and steps < budget:
            desired = q.copy()
            desired[columns] += dt * np.clip(rule.ask(), -limit, limit)
            projected = project_posture(robot, desired, margin=margin, start=q, backend=backend)
            q = projected.q
            min_distance = min(min_distance, projected.min_distance)
            postures.append(q)
            effector.append(robot.frame_position(q, frame))
            new = float(np.linalg.norm(effector[-1] - goal))
            rule.tell(new < distance)
            distance, steps = new, steps + 1
        reports.append(target_report(goal, np.array(effector[begin:]), distance, tolerance, steps, dt))
    times = dt * np.arange(len(postures))
    trajectory = Trajectory(times, np.array(postures), robot.joint_names)
    return ArmReachResult(tuple(reports), trajectory, np.array(effector), float(min_distance))


def target_report(
    goal: FloatArray, path: FloatArray, distance: float, tolerance: float, steps: int, dt: float
) -> TargetReach:
    """The summary of one target from the end-effector path taken towards it."""
    reached = distance <= tolerance
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    straight = max(float(np.linalg.norm(path[0] - goal)) - tolerance, 0.0)
    efficiency = (straight / length if length > 0 else 1.0) if reached else 0.0
    return TargetReach(goal.copy(), reached, steps, steps * dt, distance, straight, length, efficiency)
