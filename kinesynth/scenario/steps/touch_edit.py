"""``touch_edit``: a keyframe motion edited by touches on the robot's tactile skin (teaching by touching).

Each touch presses sensors of one link at a playback time: the sensors by their index among that link's
sensors (``robot.skin.names`` lists them as ``link/k``) or the sensor nearest a ``point`` on the link (in
the link's frame, ``units.length``), all with one ``strength`` in [0, 1]. The touch goes through
:class:`kinesynth.synthesis.touch.TouchEditor`: the interpreter's Δq, the optional sparse keyframe
projection, the projection onto the feasible set (limits, collision margin, frames held, balance); each
proposal is accepted. The step makes the edited motion, reports every edit in ``metrics.json`` and, with
``file``, plots the keyframes before and after.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from pydantic import Field

from kinesynth.errors import KinesynthError, KinesynthWarning
from kinesynth.robots import Robot
from kinesynth.scenario import plots
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import FiniteFloat, Name, NamedSpec, NonNegativeFloat, Spec, check_output
from kinesynth.scenario.state import RunState, is_prismatic
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.touch import TouchEdit, TouchEditor, TouchInterpreter

__all__ = ["STEP", "InterpreterSpec", "TouchEditSpec", "TouchSpec"]

SUFFIXES = (".png",)


class TouchSpec(Spec):
    time: FiniteFloat  #: playback time (units.time); the nearest keyframe is edited
    link: str  #: the touched link
    sensors: list[int] | None = None  #: indices among the link's sensors
    point: list[FiniteFloat] | None = Field(default=None, min_length=3, max_length=3)  #: link frame
    strength: float = Field(default=1.0, ge=0.0, le=1.0)
    insert: bool = False  #: insert a keyframe at ``time`` instead of editing the nearest


class InterpreterSpec(Spec):
    method: str = "passive"
    hyperparameters: dict[str, FiniteFloat] = Field(default_factory=dict)


class TouchEditSpec(NamedSpec):
    """Touches on the skin, interpreted and projected onto the feasible set by the ``TouchEditor``."""

    name: Name = "touched"
    motion: Name | None = None  #: a keyframe motion (default: the latest)
    interpreter: InterpreterSpec = Field(default_factory=InterpreterSpec)
    touches: list[TouchSpec] = Field(min_length=1)
    margin: NonNegativeFloat = 0.01  #: units.length
    fixed_frames: list[str] = Field(default_factory=list)  #: frame names; "feet" for the robot's soles
    balance: bool = False
    sparse: NonNegativeFloat | None = None  #: λ of the sparse keyframe projection (off when absent)
    file: str | None = None  #: a .png of the keyframes before and after


def link_sensors(robot: Robot, link: str) -> np.ndarray:
    """Indices in ``robot.skin`` of the sensors on ``link``, in their order there."""
    return np.flatnonzero(np.array(robot.skin.links) == link)


def check_touch(c: CheckContext, loc: Location, touch: TouchSpec) -> None:
    if (touch.sensors is None) == (touch.point is None):
        c.add(loc, "a touch names 'sensors' (indices among the link's sensors) or a 'point', not both")
    robot = c.robot
    if robot is None:
        return
    on_link = link_sensors(robot, touch.link)
    if not len(on_link):
        links = sorted(set(robot.skin.links))
        c.add(
            (*loc, "link"),
            f"robot {robot.name!r} has no tactile sensor on link {touch.link!r}; links with sensors: {', '.join(links)}",
        )
        return
    for i, sensor in enumerate(touch.sensors or []):
        if not 0 <= sensor < len(on_link):
            c.add(
                (*loc, "sensors", i),
                f"link {touch.link!r} carries sensors 0 to {len(on_link) - 1} (robot.skin.names: "
                f"{touch.link}/0 ...), got {sensor}",
            )


def check(c: CheckContext, loc: Location, index: int, spec: TouchEditSpec) -> None:
    name = c.ref((*loc, "motion"), spec.motion, ("motion",), "keyframe motion")
    count = c.products[name].keyframes if name is not None else 0
    if c.robot is not None:
        try:
            TouchInterpreter(c.robot, spec.interpreter.method, **spec.interpreter.hyperparameters)
        except KinesynthError as err:  # the interpreter's own message names the method or hyperparameter
            c.add((*loc, "interpreter"), str(err))
    for i, touch in enumerate(spec.touches):
        check_touch(c, (*loc, "touches", i), touch)
    for i, frame in enumerate(spec.fixed_frames):
        c.frame((*loc, "fixed_frames", i), frame)
    if spec.file is not None:
        c.output((*loc, "file"), spec.file, SUFFIXES)
    inserted = sum(touch.insert for touch in spec.touches)
    c.define(loc, spec.name, Product("motion", index, keyframes=count + inserted))


def touch_vector(state: RunState, touch: TouchSpec) -> np.ndarray:
    """The sensor values of one touch (S,)."""
    robot = state.robot
    on_link = link_sensors(robot, touch.link)
    if touch.sensors is not None:
        chosen = on_link[touch.sensors]
    else:
        point = np.array([state.units.to_length(v) for v in touch.point or ()])
        chosen = on_link[[int(np.argmin(np.linalg.norm(robot.skin.positions[on_link] - point, axis=1)))]]
    values = np.zeros(len(robot.skin))
    values[chosen] = touch.strength
    return values


def record(i: int, touch: TouchSpec, edit: TouchEdit, robot: Robot) -> dict[str, Any]:
    result = edit.result
    pressed = np.flatnonzero(edit.touch > 0)
    return {
        "touch": i,
        "keyframe": edit.keyframe,
        "time_s": edit.time,
        "inserted": edit.inserted,
        "sensors": [robot.skin.names[s] for s in pressed],
        "status": result.status,
        "iterations": result.iterations,
        "min_distance_m": float(result.min_distance),
        "active_constraints": list(result.active_constraints),
        "conflicts": list(result.conflicts),
        "predicted_change_rad": float(np.linalg.norm(edit.prediction)),
        "applied_change_rad": float(np.linalg.norm(edit.delta)),
        "sparse_support": None
        if edit.sparse is None
        else [edit.primitives.labels[k] for k in edit.sparse.support],
    }


def run(state: RunState, spec: TouchEditSpec) -> dict[str, Any]:
    source, motion = state.motion(spec.motion)
    robot = state.robot
    frames: list[str] = []
    for frame in spec.fixed_frames:
        frames.extend(robot.feet if frame == "feet" else [frame])
    interpreter = TouchInterpreter(robot, spec.interpreter.method, **spec.interpreter.hyperparameters)
    editor = TouchEditor(
        robot,
        motion.motion,
        interpreter,
        fixed_frames=tuple(frames),
        balance=spec.balance,
        sparse=spec.sparse,
        margin=state.units.to_length(spec.margin),
    )
    edits = []
    for i, touch in enumerate(spec.touches):
        editor.touch(state.units.to_time(touch.time), touch_vector(state, touch), insert=touch.insert)
        edit = editor.accept()
        edits.append(record(i, touch, edit, robot))
        if not edit.result.success:
            warnings.warn(
                f"touch {i} (keyframe {edit.keyframe}): the projection returned status {edit.result.status!r}"
                + (f"; conflicts: {', '.join(edit.result.conflicts)}" if edit.result.conflicts else ""),
                KinesynthWarning,
                stacklevel=2,
            )
    state.add_motion(spec.name, editor.motion, motion.rate_hz, made_by="touch_edit")
    detail: dict[str, Any] = {"motion": source, "edits": edits}
    if spec.file is not None and state.out is not None:
        relative = check_output(spec.file, SUFFIXES)
        before, after = motion.motion, editor.motion
        times = np.union1d(before.times, after.times)
        change = np.abs(after.at(times) - before.at(times)).max(axis=0)
        joints = [robot.joint_names[j] for j in np.flatnonzero(change > 1e-9)] or robot.joint_names[:1]
        title = f"{state.title} ({robot.name}): keyframes of {source!r} before and after the touches"
        scale = {j: plots.joint_scale(is_prismatic(robot, j)) for j in joints}
        limits = {
            j: (float(robot.lower[robot.joint_index(j)]), float(robot.upper[robot.joint_index(j)]))
            for j in joints
        }
        curves = [("before", before.to_trajectory()), ("after", after.to_trajectory())]
        figure = plots.joints_figure(curves, joints, title, scale, limits=limits)
        state.write(relative, lambda path: plots.save_png(figure, path))
        detail["file"] = relative
    return detail


STEP = StepType("touch_edit", TouchEditSpec, check, run)
