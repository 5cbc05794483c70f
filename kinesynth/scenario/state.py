"""What the steps' run functions share: the products of one run so far and its results folder.

A step's ``run`` function (:mod:`kinesynth.scenario.steps`) reads earlier products from a
:class:`RunState` (example sets, verbs, keyframe motions, trajectories, each by name, or the latest of
a kind), adds its own, writes its files with :meth:`RunState.write` and converts the scenario's
numbers to SI with ``state.units``. The runner (:mod:`kinesynth.scenario.runner`) owns the state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from kinesynth.robots import Robot
from kinesynth.scenario.figures import Figures
from kinesynth.scenario.spec import KeyframeSpec, Units
from kinesynth.scenario.sweep import Variant
from kinesynth.synthesis.keyframes import KeyframeMotion
from kinesynth.synthesis.verbs import Verb
from kinesynth.trajectory import Trajectory

__all__ = [
    "DEFAULT_POSTURES",
    "ExampleSet",
    "FittedVerb",
    "Motion",
    "RunState",
    "default_posture",
    "example_number",
    "is_prismatic",
]

T = TypeVar("T")


def example_number(index: int) -> int:
    """The number of example ``index`` (0-based) in every scenario output: plots, ``metrics.json``,
    trajectory names and the README count examples from 1, as the thesis does."""
    return index + 1


#: named postures tried, in order, when a keyframe names none
DEFAULT_POSTURES = ("standing", "rest", "neutral")


def default_posture(robot: Robot) -> str:
    """The posture a keyframe without ``posture`` starts from."""
    return next(name for name in DEFAULT_POSTURES if name in robot.posture_names)


def is_prismatic(robot: Robot, name: str) -> bool:
    """Whether actuated joint ``name`` of ``robot`` is prismatic (its coordinate is a length)."""
    short = robot.model.joints[int(robot.joint_ids[robot.joint_index(name)])].shortname()
    return "Prismatic" in short or short.startswith("JointModelP")


@dataclass
class ExampleSet:
    """An example set: trajectories labelled by adverbs (SI) of the given kinds."""

    trajectories: list[Trajectory]
    adverbs: np.ndarray  #: SI, (E, A)
    kinds: tuple[str, ...]
    source: str  #: "teacher", "files" or "examples"
    teacher: str | None = None
    keytimes: list[np.ndarray] | None = None  #: examples given as keyframes: their keyframe times
    labels: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class FittedVerb:
    verb: Verb
    examples: str  #: the name of the example set it was fitted to


@dataclass(frozen=True)
class Motion:
    motion: KeyframeMotion
    rate_hz: float  #: the rate its trajectory is sampled at


class RunState:
    """The named products of one run (in step order), their metrics and the files written."""

    def __init__(
        self, scenario_name: str, variant: Variant, units: Units, seed: int, robot: Robot, out: Path | None
    ) -> None:
        self.scenario_name, self.variant, self.units, self.seed = scenario_name, variant, units, seed
        self.robot, self.out = robot, out
        self.examples: dict[str, ExampleSet] = {}
        self.verbs: dict[str, FittedVerb] = {}
        self.motions: dict[str, Motion] = {}
        self.trajectories: dict[str, Trajectory] = {}
        self.latest: dict[str, str] = {}
        self.order: list[str] = []
        self.trajectory_metrics: dict[str, dict[str, Any]] = {}
        self.paths: set[str] = set()  #: trajectories over named coordinates, not the robot's joints
        self.figures: dict[str, Figures] = {}
        self.files: list[str] = []

    @property
    def title(self) -> str:
        """The scenario's name, with the sweep point in brackets."""
        return self.scenario_name + (f" [{self.variant.label}]" if self.variant.values else "")

    # ------------------------------------------------------------------------------- products
    def add_examples(self, name: str, examples: ExampleSet) -> None:
        self.examples[name] = examples
        self.latest["examples"] = name

    def add_verb(self, name: str, verb: FittedVerb) -> None:
        self.verbs[name] = verb
        self.latest["verb"] = name

    def add_motion(self, name: str, motion: KeyframeMotion, rate_hz: float, made_by: str) -> None:
        """A keyframe motion, and its trajectory sampled at ``rate_hz`` under the same name."""
        self.motions[name] = Motion(motion, rate_hz)
        self.latest["motion"] = name
        self.add_trajectory(name, motion.sample(rate_hz), {"made_by": made_by})

    def add_trajectory(
        self, name: str, traj: Trajectory, detail: dict[str, Any] | None = None, timed: bool = False
    ) -> None:
        """A trajectory product; ``timed``: its times come from timing under the robot's limits (else
        they are the motion's own, and nothing says that it respects the velocity and acceleration limits)."""
        self.trajectories[name] = traj
        self.order.append(name)
        self.latest["trajectory"] = name
        self.trajectory_metrics.setdefault(name, {}).update({**(detail or {}), "timed": timed})

    def add_path(self, name: str, path: Trajectory, detail: dict[str, Any] | None = None) -> None:
        """A path: a trajectory whose columns are named coordinates (``x``, ``heading``, ...), not the
        robot's joints. Written and golden-checked like a trajectory; no later step reads it as a motion
        (it is not the latest trajectory) and it gets no joint-limit figures."""
        self.trajectories[name] = path
        self.order.append(name)
        self.paths.add(name)
        self.trajectory_metrics.setdefault(name, {}).update({**(detail or {}), "kind": "path"})

    def add_figures(self, name: str, figures: Figures) -> None:
        """Figures golden-checked under ``name`` (:mod:`kinesynth.scenario.figures`)."""
        self.figures[name] = figures

    def _pick(self, kind: str, name: str | None, store: dict[str, T]) -> tuple[str, T]:
        key = self.latest[kind] if name is None else name
        return key, store[key]

    def example_set(self, name: str | None) -> tuple[str, ExampleSet]:
        """The example set ``name`` (None: the latest), with its name."""
        return self._pick("examples", name, self.examples)

    def verb(self, name: str | None) -> tuple[str, FittedVerb]:
        return self._pick("verb", name, self.verbs)

    def motion(self, name: str | None) -> tuple[str, Motion]:
        return self._pick("motion", name, self.motions)

    def trajectory(self, name: str | None) -> tuple[str, Trajectory]:
        return self._pick("trajectory", name, self.trajectories)

    # ------------------------------------------------------------------------------- files
    def write(self, relative: str, writer: Callable[[Path], None]) -> None:
        """Write ``relative`` (in the results folder) with ``writer(path)``; nothing without a folder."""
        if self.out is None:
            return
        path = self.out / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        writer(path)
        self.files.append(relative)

    # ------------------------------------------------------------------------------- units and postures
    def joint_value(self, name: str, value: float) -> float:
        return self.units.joint(is_prismatic(self.robot, name), value)

    def adverbs_si(self, rows: list[list[float]], kinds: tuple[str, ...]) -> np.ndarray:
        return np.array(
            [[self.units.convert(kind, v) for kind, v in zip(kinds, row, strict=True)] for row in rows]
        )

    def posture(self, key: KeyframeSpec) -> np.ndarray:
        q = self.robot.posture(key.posture or default_posture(self.robot))
        for name, value in key.set.items():
            q[self.robot.joint_index(name)] = self.joint_value(name, value)
        for name, value in key.add.items():
            q[self.robot.joint_index(name)] += self.joint_value(name, value)
        return q

    def keyframe_motion(self, keyframes: list[KeyframeSpec], interpolation: str) -> KeyframeMotion:
        times = np.array([self.units.to_time(k.time) for k in keyframes])
        postures = np.array([self.posture(k) for k in keyframes])
        return KeyframeMotion(times - times[0], postures, self.robot.joint_names, interpolation=interpolation)

    def full(self, traj: Trajectory, fill: np.ndarray | None = None) -> Trajectory:
        """``traj`` over every joint of the robot (missing joints at ``fill``, default posture)."""
        if traj.joint_names == self.robot.joint_names:
            return traj
        fill = self.robot.posture(default_posture(self.robot)) if fill is None else fill
        positions = np.tile(fill, (traj.n_samples, 1))
        positions[:, [self.robot.joint_index(n) for n in traj.joint_names]] = traj.positions
        return Trajectory(traj.times, positions, self.robot.joint_names)
