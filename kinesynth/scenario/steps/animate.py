"""``animate``: a 3-D animation page (meshcat, offline HTML) of a trajectory on the robot."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from kinesynth.scenario import animation
from kinesynth.scenario.checking import TRAJECTORY_KINDS, CheckContext
from kinesynth.scenario.spec import Name, Spec, check_output
from kinesynth.scenario.state import RunState, default_posture
from kinesynth.scenario.step import Location, StepType

__all__ = ["STEP", "AnimateSpec"]

SUFFIXES = (".html",)


class AnimateSpec(Spec):
    file: str  #: a .html, relative to the results folder
    trajectory: Name | None = None
    fps: Annotated[float, Field(gt=0, le=120)] = 30.0
    geometry: Literal["visual", "collision"] = "visual"
    posture: str | None = None  #: named posture for joints the trajectory lacks
    repeat: bool = True
    title: str | None = None


def check(c: CheckContext, loc: Location, index: int, spec: AnimateSpec) -> None:
    c.output((*loc, "file"), spec.file, SUFFIXES)
    c.ref((*loc, "trajectory"), spec.trajectory, TRAJECTORY_KINDS, "trajectory")
    c.posture((*loc, "posture"), spec.posture)


def run(state: RunState, spec: AnimateSpec) -> dict[str, Any]:
    if state.out is None:
        return {"skipped": "check"}
    source, traj = state.trajectory(spec.trajectory)
    relative = check_output(spec.file, SUFFIXES)
    robot = state.robot
    fill = robot.posture(spec.posture or default_posture(robot))
    title = spec.title or f"{state.scenario_name}: {source} on {robot.name}"
    caption = (
        f"kinesynth · {state.title} · {source} on {robot.name} · {traj.duration:.2f} s · "
        "drag to orbit, Open Controls › Animations to pause"
    )
    page = animation.animation_page(
        robot,
        traj,
        fps=spec.fps,
        geometry=spec.geometry,
        fill=fill,
        repeat=spec.repeat,
        title=title,
        caption=caption,
    )
    state.write(relative, lambda path: animation.write_animation(path, page))
    return {
        "file": relative,
        "trajectory": source,
        "bytes": len(page.encode("utf-8")),
        "geometry": spec.geometry,
    }


STEP = StepType("animate", AnimateSpec, check, run)
