"""``plot``: a PNG of trajectories' joints, of a verb's examples against generated motions, or of the
kinematic centroid of an example set with its keytimes (the thesis' figures; :mod:`kinesynth.scenario.plots`).
"""

from __future__ import annotations

from typing import Any, Literal

from matplotlib.figure import Figure

from kinesynth.scenario import plots
from kinesynth.scenario.checking import TRAJECTORY_KINDS, CheckContext
from kinesynth.scenario.spec import Name, Spec, check_output
from kinesynth.scenario.state import ExampleSet, RunState, example_number, is_prismatic
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.segmentation import ChainKinematics, SegmentationSettings, segment, select_examples
from kinesynth.trajectory import Trajectory

__all__ = ["STEP", "PlotSpec"]

SUFFIXES = (".png",)


class PlotSpec(Spec):
    file: str  #: a .png, relative to the results folder
    kind: Literal["joints", "examples", "centroid"] = "joints"
    trajectories: list[Name] | None = None  #: default: the latest trajectory
    examples: Name | None = None  #: kinds examples and centroid (default: the latest example set)
    joints: list[str] | None = None  #: default: the joints that move
    title: str | None = None


def check(c: CheckContext, loc: Location, index: int, spec: PlotSpec) -> None:
    c.output((*loc, "file"), spec.file, SUFFIXES)
    if spec.kind == "centroid":
        if spec.trajectories is not None:
            c.add((*loc, "trajectories"), "a centroid plot shows an example set; remove 'trajectories'")
    elif spec.trajectories is None:
        c.ref((*loc, "trajectories"), None, TRAJECTORY_KINDS, "trajectory")
    else:
        for i, name in enumerate(spec.trajectories):
            c.ref((*loc, "trajectories", i), name, TRAJECTORY_KINDS, "trajectory")
    if spec.kind in ("examples", "centroid"):
        c.ref((*loc, "examples"), spec.examples, ("examples",), "example set")
    elif spec.examples is not None:
        c.add((*loc, "examples"), "'examples' is for kinds 'examples' and 'centroid'")
    for i, joint in enumerate(spec.joints or []):
        c.joint((*loc, "joints", i), joint)


def adverb_label(state: RunState, examples: ExampleSet, row: Any) -> str:
    """An example's adverbs in the scenario's units (``9 in, 30 in, 65 deg``)."""
    units = state.units
    out = []
    for kind, value in zip(examples.kinds, row, strict=True):
        if kind == "none":
            out.append(f"{value:g}")
        else:
            out.append(f"{value / units.convert(kind, 1.0):.3g} {units.unit(kind)}")
    return ", ".join(out)


def _default_title(state: RunState, kind: str, names: list[str], examples: str | None) -> str:
    if kind == "examples":
        return f"{state.title} ({state.robot.name}): {', '.join(names)} against the examples of {examples!r}"
    return f"{state.title} ({state.robot.name}): {', '.join(names)}"


def _kept(state: RunState, name: str) -> set[int] | None:
    """The examples (0-based) that the latest verb fitted to example set ``name`` kept (None: no verb)."""
    fitted = [f.verb for f in state.verbs.values() if f.examples == name]
    return set(fitted[-1].report.kept) if fitted else None


def _label(state: RunState, examples: ExampleSet, i: int) -> str:
    return f"example {example_number(i)}: {adverb_label(state, examples, examples.adverbs[i])}"


def _centroid_figure(state: RunState, name: str, spec: PlotSpec) -> Figure:
    examples = state.examples[name]
    fitted = [f.verb for f in state.verbs.values() if f.examples == name]
    joints = examples.trajectories[0].joint_names
    chain = fitted[-1].chain if fitted else None
    kinematics = ChainKinematics(state.robot, joints, chain)
    if fitted:
        report = fitted[-1].report
        keytimes = [list(k) for k in report.keytimes]
        kept = set(report.kept)
    else:
        indices = segment(
            kinematics, [(t.times, t.positions) for t in examples.trajectories], SegmentationSettings()
        )
        keytimes = [
            list(t.times[i] - t.start_time) for t, i in zip(examples.trajectories, indices, strict=True)
        ]
        kept = set(select_examples([len(k) for k in keytimes]).kept)
    panels = []
    for i, traj in enumerate(examples.trajectories):
        distance = kinematics.centroid_distance(traj.positions)
        panels.append(
            (_label(state, examples, i), traj.times - traj.start_time, distance, keytimes[i], i in kept)
        )
    title = (
        spec.title
        or f"{state.scenario_name} ({state.robot.name}): kinematic centroid of {name!r} and its keytimes"
    )
    return plots.centroid_figure(panels, title, plots.joint_scale(prismatic=True))


def _joints_figure(state: RunState, spec: PlotSpec) -> tuple[Figure, dict[str, Any]]:
    names = spec.trajectories or [state.latest["trajectory"]]
    curves = [(n, state.trajectories[n]) for n in names]
    examples: list[tuple[str, Trajectory, bool]] = []
    example_name = None
    if spec.kind == "examples":
        example_name, example_set = state.example_set(spec.examples)
        kept = _kept(state, example_name)
        examples = [
            (_label(state, example_set, i), t, kept is None or i in kept)
            for i, t in enumerate(example_set.trajectories)
        ]
    everything = [t for _, t in curves] + [t for _, t, _ in examples]
    joints = spec.joints or plots.moving_joints(everything)
    note = None if spec.joints else plots.left_out_note(everything, joints)
    title = spec.title or _default_title(state, spec.kind, names, example_name)
    robot = state.robot
    scale = {j: plots.joint_scale(is_prismatic(robot, j)) for j in joints}
    limits = {
        j: (float(robot.lower[robot.joint_index(j)]), float(robot.upper[robot.joint_index(j)]))
        for j in joints
    }
    figure = plots.joints_figure(curves, joints, title, scale, examples, limits=limits, note=note)
    return figure, {
        "trajectories": names,
        "joints": joints,
        "units": {"angle": plots.ANGLE_UNIT, "length": plots.LENGTH_UNIT},
    }


def run(state: RunState, spec: PlotSpec) -> dict[str, Any]:
    if state.out is None:
        return {"skipped": "check"}
    relative = check_output(spec.file, SUFFIXES)
    if spec.kind == "centroid":
        name, _ = state.example_set(spec.examples)
        figure = _centroid_figure(state, name, spec)
        detail: dict[str, Any] = {"examples": name}
    else:
        figure, detail = _joints_figure(state, spec)
    state.write(relative, lambda path: plots.save_png(figure, path))
    return {"file": relative, "kind": spec.kind, **detail}


STEP = StepType("plot", PlotSpec, check, run)
