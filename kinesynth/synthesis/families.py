"""Synthetic verb families with a known truth: smooth two-adverb motions whose centroids grow spurious maxima.

The situation the thesis names as its main limitation (ch. V: "minor fluctuations in the kinematic
centroid trajectory that result in the detection of a local maxima"), made reproducible on any robot:
a motion of the family at adverbs ``a = (a0, a1)`` in [0, 1]² is, at phase ``s = t / T(a)``,

    ``q(s) = q0 + base(s) (g(a) - q0) + b(a) bump(s) u(a)``

with ``q0`` the robot's ``neutral`` posture over the chosen joints, ``g(a)`` a goal that varies smoothly
and non-linearly with the adverbs (a linear term in ``a0`` plus a sine of both), ``base`` the
minimum-jerk blend (``kind="reach"``) or ``sin²(π s)`` (``kind="out_and_back"``: out to the goal and
back, one real centroid maximum at the turn), and a Gaussian bump at ``bump_phase`` pushing back against
the motion (``u`` is minus the goal direction, plus a fixed transverse part). Its size
``b(a) = 0.02 + bump a0 a1`` grows with both adverbs, so that the examples at large adverbs have one or
two more centroid maxima than the others. The duration is ``T(a) = 1.5 + 0.5 a0`` s. Every quantity is a
smooth function of ``a``: the truth for held-out adverbs is the same formula.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.robots import Robot
from kinesynth.synthesis.keyframes import minimum_jerk_blend
from kinesynth.trajectory import FloatArray, Trajectory
from kinesynth.validation import check_array, check_choice, check_names, check_positive

__all__ = ["FAMILY_KINDS", "SyntheticFamily"]

FAMILY_KINDS = ("reach", "out_and_back")


@dataclass(frozen=True)
class SyntheticFamily:
    """A smooth two-adverb motion family on ``robot`` (see the module notes); adverbs in [0, 1]²."""

    robot: Robot
    kind: str = "reach"
    joint_names: Sequence[str] | None = None  #: default: every actuated joint
    bump: float = 0.6  #: how fast the bump grows with the adverbs (rad per unit of a0 a1)
    bump_phase: float = 0.55
    bump_width: float = 0.1  #: of the Gaussian bump, in phase
    seed: int = 1  #: draws the goal and bump directions
    _directions: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_choice(self.kind, "kind", FAMILY_KINDS)
        names = self.robot.joint_names if self.joint_names is None else self.joint_names
        object.__setattr__(
            self, "joint_names", check_names(names, "joint_names", valid=self.robot.joint_names)
        )
        check_positive(self.bump_width, "bump_width")
        rng = np.random.default_rng(self.seed)
        object.__setattr__(self, "_directions", rng.uniform(-1.0, 1.0, (3, len(self.joint_names))))

    @property
    def start(self) -> FloatArray:
        """``q0``: the neutral posture over the family's joints."""
        columns = [self.robot.joint_index(n) for n in self.joint_names]
        return self.robot.posture("neutral")[columns]

    def duration(self, adverbs: ArrayLike) -> float:
        """``T(a) = 1.5 + 0.5 a0`` (s)."""
        a = check_array(adverbs, "adverbs", shape=(2,))
        return 1.5 + 0.5 * float(a[0])

    def goal(self, adverbs: ArrayLike) -> FloatArray:
        """``g(a)``: smooth and non-linear in the adverbs (rad)."""
        a = check_array(adverbs, "adverbs", shape=(2,))
        linear, wave, _ = self._directions
        return self.start + 0.6 * linear * (0.6 + 0.4 * a[0]) + 0.3 * wave * math.sin(1.5 * a[1] + 0.5 * a[0])

    def at_phase(self, adverbs: ArrayLike, phase: ArrayLike) -> FloatArray:
        """Postures (P, n) of the motion at ``adverbs`` at phases ``phase`` (P,) in [0, 1]."""
        a = check_array(adverbs, "adverbs", shape=(2,))
        s = np.clip(check_array(phase, "phase", shape=(None,)), 0.0, 1.0)
        goal, start = self.goal(a), self.start
        base = minimum_jerk_blend(s) if self.kind == "reach" else np.sin(np.pi * s) ** 2
        center, width = self.bump_phase, self.bump_width
        gauss = np.exp(-(((s - center) / width) ** 2))
        ends = np.exp(-(((np.array([0.0, 1.0]) - center) / width) ** 2))
        bump = gauss - ends[0] * (1.0 - s) - ends[1] * s  # zero at both ends
        direction = (
            -(goal - start) / max(float(np.linalg.norm(goal - start)), 1e-12) + 0.3 * self._directions[2]
        )
        size = 0.02 + self.bump * a[0] * a[1]
        return start + base[:, None] * (goal - start) + size * bump[:, None] * direction

    def motion(self, adverbs: ArrayLike, rate_hz: float = 100.0) -> Trajectory:
        """The motion at ``adverbs`` sampled at ``rate_hz`` from 0 to ``T(a)`` (last sample at ``T``)."""
        rate = check_positive(rate_hz, "rate_hz", unit="Hz")
        total = self.duration(adverbs)
        times = np.arange(math.floor(total * rate + 1e-9) + 1) / rate
        if total - times[-1] > 1e-9:
            times = np.append(times, total)
        return Trajectory(times, self.at_phase(adverbs, times / total), self.joint_names)

    def examples(self, adverbs: ArrayLike, rate_hz: float = 100.0) -> list[Trajectory]:
        """One motion per row of ``adverbs`` (E, 2)."""
        rows = check_array(adverbs, "adverbs", shape=(None, 2))
        return [self.motion(a, rate_hz) for a in rows]
