"""``klinokinesis``: the one-bit rule driving one of the slides' two applications (slides, part 2).

- ``application: arm``: the scenario's robot reaches ``targets`` (offsets from ``frame``'s start
  position, units.length) in turn with joint-velocity commands, feedback "the distance decreased"
  (:func:`kinesynth.synthesis.klinokinesis_arm.reach_targets`; every posture projected onto the
  limits and collision distances). The postures are the step's trajectory (compared by ``check``).
- ``application: mobile``: the simulated two-wheel robot with a panoramic camera reaches a red
  hemisphere under ``fault`` in ``trials`` seeded trials
  (:func:`kinesynth.synthesis.klinokinesis_mobile.reach_hemisphere`). It is not the scenario's robot, so
  it makes no joint trajectory. Its outputs (:mod:`kinesynth.scenario.figures`), both compared by
  ``check``: the planar path of the first ``paths`` trials, a path named after the step with
  coordinates ``trial<k>_x``, ``trial<k>_y`` (m) and ``trial<k>_heading`` (rad) every 0.1 s (a trial
  that reached the target stays where it stopped), and the figures :data:`MOBILE_TOLERANCES` (success
  rate, median time to the target, mean travel efficiency), which also go to ``metrics.json``.

``plot`` (a .png) draws the hand's distance to each target over time (arm) or the trials' paths (mobile).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from pydantic import Field

from kinesynth.scenario import plots
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.figures import Figures
from kinesynth.scenario.spec import (
    FiniteFloat,
    Name,
    NamedSpec,
    NonNegativeFloat,
    PositiveFloat,
    check_output,
)
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.klinokinesis_arm import ArmReachResult, reach_targets
from kinesynth.synthesis.klinokinesis_mobile import MobileReachResult, faulty_robot, reach_hemisphere
from kinesynth.trajectory import Trajectory

__all__ = ["MOBILE_TOLERANCES", "STEP", "KlinokinesisSpec"]

SUFFIXES = (".png",)
HEMISPHERE_RADIUS = 0.2  #: m, the red hemisphere at the origin (mobile)
Fault = Literal["none", "wheel_size", "wheel_axis", "wheel_uncontrollable", "camera_obscured"]
MOBILE_DT = 0.1  #: s, the mobile robot's command period
#: the mobile figures ``check`` compares and their absolute tolerances: a success rate is a ratio of
#: counts (exact), a time a whole number of 0.1 s steps, an efficiency a ratio of lengths and times
MOBILE_TOLERANCES = {"success_rate": 0.0, "median_time_s": 1e-9, "mean_efficiency": 1e-9}


class KlinokinesisSpec(NamedSpec):
    name: Name = "klinokinesis"
    application: Literal["arm", "mobile"]
    eta: NonNegativeFloat = 0.3  #: the rule's noise (relative to the unit command)
    plot: str | None = None  #: a .png, relative to the results folder
    # arm
    frame: str | None = None  #: arm: the frame that reaches
    targets: list[list[FiniteFloat]] | None = (
        None  #: arm: offsets (x, y, z) from the frame's start, units.length
    )
    joints: list[str] | None = None  #: arm: commanded joints (default: every joint)
    start: str | None = None  #: arm: named start posture (default "neutral")
    speed: PositiveFloat = 0.5  #: arm: command norm, rad/s
    dt: PositiveFloat = 0.05  #: arm: command period, units.time
    tolerance: PositiveFloat = 0.02  #: arm: reached within this distance, units.length
    budget: int = Field(default=400, ge=1, le=100_000)  #: arm: most commands per target
    margin: NonNegativeFloat = 0.01  #: arm: collision margin, units.length
    # mobile
    fault: Fault = "none"  #: mobile: the hardware fault
    trials: int = Field(default=20, ge=1, le=10_000)  #: mobile: seeded trials
    steps: int = Field(default=600, ge=1, le=100_000)  #: mobile: most steps (0.1 s each) per trial
    paths: int = Field(default=3, ge=0, le=100)  #: mobile: trials whose path is the step's product


def check(c: CheckContext, loc: Location, index: int, spec: KlinokinesisSpec) -> None:
    if spec.plot is not None:
        c.output((*loc, "plot"), spec.plot, SUFFIXES)
    arm_keys = ("frame", "targets", "joints", "start")
    if spec.application == "mobile":
        for key in arm_keys:
            if getattr(spec, key) is not None:
                c.add((*loc, key), f"'{key}' is for application 'arm'; remove it")
        if spec.paths > spec.trials:
            c.add((*loc, "paths"), f"'paths' ({spec.paths}) cannot exceed 'trials' ({spec.trials})")
        elif spec.paths:
            c.define(loc, spec.name, Product("path", index))
        return
    if spec.frame is None:
        c.add(loc, "application 'arm' needs 'frame' (the frame that reaches)")
    else:
        c.frame((*loc, "frame"), spec.frame)
    if not spec.targets:
        c.add(loc, "application 'arm' needs 'targets': a list of [x, y, z] offsets")
    for i, target in enumerate(spec.targets or []):
        if len(target) != 3:
            c.add((*loc, "targets", i), f"a target is [x, y, z], got {len(target)} numbers")
    for i, joint in enumerate(spec.joints or []):
        c.joint((*loc, "joints", i), joint)
    c.posture((*loc, "start"), spec.start)
    c.define(loc, spec.name, Product("trajectory", index))


def run_arm(state: RunState, spec: KlinokinesisSpec) -> tuple[dict[str, Any], Figure]:
    robot, units = state.robot, state.units
    start = robot.posture(spec.start or "neutral")
    frame = str(spec.frame)  # both checked before the run
    offsets = np.array([[units.to_length(v) for v in t] for t in spec.targets or []])
    result = reach_targets(
        robot,
        robot.frame_position(start, frame) + offsets,
        frame,
        eta=spec.eta,
        speed=spec.speed,
        dt=units.to_time(spec.dt),
        tolerance=units.to_length(spec.tolerance),
        budget=spec.budget,
        joints=spec.joints,
        start=start,
        margin=units.to_length(spec.margin),
        seed=state.seed,
    )
    state.add_trajectory(spec.name, result.trajectory, {"made_by": "klinokinesis"})
    metrics = {
        "success": result.success,
        "min_distance_m": result.min_distance,
        "targets": [
            {
                "reached": t.reached,
                "steps": t.steps,
                "time_s": t.time,
                "final_distance_m": t.final_distance,
                "path_efficiency": t.efficiency,
            }
            for t in result.targets
        ],
    }
    return metrics, arm_figure(state, spec, result)


def arm_figure(state: RunState, spec: KlinokinesisSpec, result: ArmReachResult) -> Figure:
    figure = Figure(figsize=(6, 3.5))
    ax = figure.subplots()
    begin = 0
    for k, target in enumerate(result.targets):
        path = result.effector[begin : begin + target.steps + 1]
        times = result.trajectory.times[begin : begin + target.steps + 1]
        ax.plot(times, np.linalg.norm(path - target.target, axis=1), label=f"target {k + 1}")
        begin += target.steps
    ax.set(xlabel="time (s)", ylabel="distance to target (m)", title=f"{state.title}: {spec.name}")
    ax.legend()
    return figure


def run_mobile(state: RunState, spec: KlinokinesisSpec) -> tuple[dict[str, Any], Figure]:
    result = reach_hemisphere(
        faulty_robot(spec.fault),
        eta=spec.eta,
        trials=spec.trials,
        seed=state.seed,
        steps=spec.steps,
        dt=MOBILE_DT,
        hemisphere_radius=HEMISPHERE_RADIUS,
    )
    reached = result.time[result.success]
    figures = {
        "success_rate": result.success_rate,
        "median_time_s": float(np.median(reached)) if reached.size else None,
        "mean_efficiency": float(result.efficiency.mean()),
    }
    state.add_figures(spec.name, Figures(figures, dict(MOBILE_TOLERANCES)))
    if spec.paths:
        state.add_path(spec.name, trial_paths(result, spec.paths), {"made_by": "klinokinesis"})
    metrics = {"fault": spec.fault, "trials": spec.trials, **figures}
    return metrics, mobile_figure(state, spec, result)


def trial_paths(result: MobileReachResult, trials: int) -> Trajectory:
    """The (x, y, heading) path of the first ``trials`` trials as one trajectory over named coordinates."""
    poses = result.path[:, :trials, :]  # (T, trials, 3)
    names = [f"trial{k + 1}_{c}" for k in range(trials) for c in ("x", "y", "heading")]
    times = MOBILE_DT * np.arange(poses.shape[0])
    return Trajectory(times, poses.reshape(poses.shape[0], 3 * trials), names)


def mobile_figure(state: RunState, spec: KlinokinesisSpec, result: MobileReachResult) -> Figure:
    figure = Figure(figsize=(5, 5))
    ax = figure.subplots()
    for trial in range(result.path.shape[1]):
        ax.plot(result.path[:, trial, 0], result.path[:, trial, 1], lw=0.8)
    ax.add_patch(Circle((0.0, 0.0), HEMISPHERE_RADIUS, color="r"))
    ax.set_aspect("equal")
    ax.set(
        xlabel="x (m)",
        ylabel="y (m)",
        title=f"{state.title}: {spec.fault}, {result.success_rate:.0%} reached",
    )
    return figure


def run(state: RunState, spec: KlinokinesisSpec) -> dict[str, Any]:
    metrics, figure = (run_arm if spec.application == "arm" else run_mobile)(state, spec)
    if spec.plot is not None and state.out is not None:
        relative = check_output(spec.plot, SUFFIXES)
        state.write(relative, lambda path: plots.save_png(figure, path))
        metrics["plot"] = relative
    return {"application": spec.application, "eta": spec.eta, **metrics}


STEP = StepType("klinokinesis", KlinokinesisSpec, check, run)
