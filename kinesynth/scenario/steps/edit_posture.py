"""``edit_posture``: posture edits of a keyframe motion's keyframes, each projected onto the feasible set.

Each edit sets or offsets joints of one keyframe; :func:`kinesynth.solvers.posture.apply_edit` finds the
feasible posture closest to the request (joint limits, collision distances, frames held, balance). An
edit the solver could not meet in full is reported with its status and the constraints that conflict,
as a warning and in ``metrics.json``.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from pydantic import Field

from kinesynth.errors import KinesynthWarning
from kinesynth.robots import Robot
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import FiniteFloat, Name, NamedSpec, NonNegativeFloat, Spec
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType
from kinesynth.solvers.posture import PostureResult, apply_edit
from kinesynth.synthesis.keyframes import KeyframeMotion

__all__ = ["STEP", "EditPostureSpec", "EditSpec"]


class EditSpec(Spec):
    keyframe: int = Field(ge=0)  #: index of the keyframe to edit
    set: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> value of the edited posture
    add: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> change (the edit's delta)


class EditPostureSpec(NamedSpec):
    """Posture edits of a keyframe motion through ``apply_edit`` (projection onto the feasible set)."""

    name: Name = "edited"
    motion: Name | None = None  #: a keyframe motion (default: the latest)
    edits: list[EditSpec] = Field(min_length=1)
    margin: NonNegativeFloat = 0.01  #: units.length
    fixed_frames: list[str] = Field(default_factory=list)  #: frame names; "feet" for the robot's soles
    balance: bool = False


def check(c: CheckContext, loc: Location, index: int, spec: EditPostureSpec) -> None:
    name = c.ref((*loc, "motion"), spec.motion, ("motion",), "keyframe motion")
    count = c.products[name].keyframes if name is not None else 0
    for i, edit in enumerate(spec.edits):
        if name is not None and edit.keyframe >= count:
            c.add(
                (*loc, "edits", i, "keyframe"),
                f"motion {name!r} has keyframes 0 to {count - 1}, got {edit.keyframe}",
            )
        c.joint_values((*loc, "edits", i), edit.set, edit.add)
        if not edit.set and not edit.add:
            c.add((*loc, "edits", i), "an edit needs 'set' or 'add' (joint -> value)")
    for i, frame in enumerate(spec.fixed_frames):
        c.frame((*loc, "fixed_frames", i), frame)
    c.define(loc, spec.name, Product("motion", index, keyframes=count))


def _delta(state: RunState, edit: EditSpec, q: np.ndarray) -> np.ndarray:
    """The change the edit asks for, from the keyframe's posture ``q`` (SI)."""
    robot = state.robot
    delta = np.zeros(robot.nq)
    for name, value in edit.set.items():
        j = robot.joint_index(name)
        delta[j] = state.joint_value(name, value) - q[j]
    for name, value in edit.add.items():
        delta[robot.joint_index(name)] += state.joint_value(name, value)
    return delta


def _record(
    robot: Robot, i: int, edit: EditSpec, result: PostureResult, achieved: np.ndarray, delta: np.ndarray
) -> dict[str, Any]:
    record: dict[str, Any] = {
        "edit": i,
        "keyframe": edit.keyframe,
        "status": result.status,
        "iterations": result.iterations,
        "min_distance_m": float(result.min_distance),
        "closest_pair": list(result.closest_pair) if result.closest_pair else None,
        "active_constraints": list(result.active_constraints),
        "requested_violations": list(result.violations),
        "conflicts": list(result.conflicts),
        "requested_change_rad": float(np.linalg.norm(delta)),
        "shortfall_rad": float(np.linalg.norm(achieved - delta)),
    }
    if result.base_pose is not None and robot.base_pose is not None:
        record["base_shift_m"] = float(np.linalg.norm(result.base_pose[:3] - robot.base_pose[:3]))
    return record


def run(state: RunState, spec: EditPostureSpec) -> dict[str, Any]:
    source, motion = state.motion(spec.motion)
    postures = np.array(motion.motion.postures, dtype=float)
    robot = state.robot
    frames: list[str] = []
    for frame in spec.fixed_frames:
        frames.extend(robot.feet if frame == "feet" else [frame])
    edits = []
    for i, edit in enumerate(spec.edits):
        q = postures[edit.keyframe].copy()
        delta = _delta(state, edit, q)
        margin = state.units.to_length(spec.margin)
        result = apply_edit(robot, q, delta, margin=margin, fixed_frames=tuple(frames), balance=spec.balance)
        postures[edit.keyframe] = result.q
        edits.append(_record(robot, i, edit, result, result.q - q, delta))
        if not result.success:
            warnings.warn(
                f"edit {i} (keyframe {edit.keyframe}): apply_edit returned status {result.status!r}"
                + (f"; conflicts: {', '.join(result.conflicts)}" if result.conflicts else ""),
                KinesynthWarning,
                stacklevel=2,
            )
    original = motion.motion
    edited = KeyframeMotion(
        original.times, postures, original.joint_names, interpolation=original.interpolation
    )
    state.add_motion(spec.name, edited, motion.rate_hz, made_by="edit_posture")
    return {"motion": source, "edits": edits}


STEP = StepType("edit_posture", EditPostureSpec, check, run)
