"""``time``: a trajectory timed under the robot's limits (TOPP-RA, or its own timing kept and checked).

:func:`kinesynth.solvers.timing.time_parameterize_detailed` times the path under velocity,
acceleration and, with ``torque``, effort limits (scaled by the ``*_scale`` factors); ``max_jerk``
smooths the result. The step reports the method used, the durations and the worst verified ratio to
each limit with its joint and time.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from kinesynth.scenario.checking import TRAJECTORY_KINDS, CheckContext, Product
from kinesynth.scenario.spec import Name, NamedSpec, PositiveFloat
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType
from kinesynth.solvers.timing import LimitCheck, time_parameterize_detailed

__all__ = ["STEP", "TimeSpec"]

Scale = Annotated[float, Field(gt=0, le=1)]


class TimeSpec(NamedSpec):
    name: Name = "timed"
    input: Name | None = None
    mode: Literal["time_optimal", "keep_timing"] = "time_optimal"
    velocity_scale: Scale = 1.0
    acceleration_scale: Scale = 1.0
    torque: bool = False
    effort_scale: Scale = 1.0
    rate_hz: PositiveFloat = 100.0
    fallback: Literal["none", "scale"] = "none"
    grid_points: int | None = Field(None, ge=2, le=50_000)
    max_jerk: PositiveFloat | None = None  #: units.angle / units.time³


def check(c: CheckContext, loc: Location, index: int, spec: TimeSpec) -> None:
    c.ref((*loc, "input"), spec.input, TRAJECTORY_KINDS, "trajectory")
    if spec.torque and c.robot is not None and c.robot.has_floating_base:
        c.add(
            (*loc, "torque"), f"torque limits need a fixed-base robot; {c.robot.name!r} has a floating base"
        )
    c.define(loc, spec.name, Product("trajectory", index))


def _limit(check: LimitCheck | None) -> dict[str, Any] | None:
    if check is None:
        return None
    return {"ratio": check.ratio, "joint": check.joint, "time_s": check.time, "limit": check.limit}


def run(state: RunState, spec: TimeSpec) -> dict[str, Any]:
    source, traj = state.trajectory(spec.input)
    units = state.units
    max_jerk = None if spec.max_jerk is None else units.to_angle(spec.max_jerk) / units.to_time(1.0) ** 3
    result = time_parameterize_detailed(
        state.robot,
        traj,
        velocity_scale=spec.velocity_scale,
        acceleration_scale=spec.acceleration_scale,
        torque=spec.torque,
        effort_scale=spec.effort_scale,
        rate_hz=spec.rate_hz,
        mode=spec.mode,
        fallback=None if spec.fallback == "none" else spec.fallback,
        grid_points=spec.grid_points,
        max_jerk=max_jerk,
    )
    state.add_trajectory(spec.name, result.trajectory, {"made_by": "time"}, timed=True)
    return {
        "input": source,
        "method": result.method,
        "duration_s": result.duration,
        "input_duration_s": traj.duration,
        "toppra_duration_s": result.toppra_duration,
        "stretch": result.stretch,
        "velocity": _limit(result.velocity),
        "acceleration": _limit(result.acceleration),
        "torque": _limit(result.torque),
        "jerk_before": result.jerk_before,
        "jerk_after": result.jerk_after,
        "fallback_reason": result.fallback_reason,
    }


STEP = StepType("time", TimeSpec, check, run)
