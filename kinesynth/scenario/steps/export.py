"""``export``: a trajectory written to a file of the results folder (.csv, .json, .npz or a ROS 2
``joint_trajectory`` JSON message), through :meth:`kinesynth.trajectory.Trajectory.save`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from kinesynth.scenario.checking import TRAJECTORY_KINDS, CheckContext
from kinesynth.scenario.spec import Name, Spec, check_output
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType

__all__ = ["EXPORT_FORMATS", "STEP", "ExportSpec"]

#: format -> the suffix its file must have
EXPORT_FORMATS = {"csv": ".csv", "json": ".json", "npz": ".npz", "joint_trajectory": ".json"}
SUFFIXES = (".csv", ".json", ".npz")


class ExportSpec(Spec):
    trajectory: Name | None = None
    file: str  #: relative to the results folder
    format: Literal["csv", "json", "npz", "joint_trajectory"] | None = None  #: default: from the suffix

    @property
    def suffixes(self) -> list[str]:
        return [EXPORT_FORMATS[self.format]] if self.format else list(SUFFIXES)


def check(c: CheckContext, loc: Location, index: int, spec: ExportSpec) -> None:
    c.ref((*loc, "trajectory"), spec.trajectory, TRAJECTORY_KINDS, "trajectory")
    c.output((*loc, "file"), spec.file, spec.suffixes)


def run(state: RunState, spec: ExportSpec) -> dict[str, Any]:
    source, traj = state.trajectory(spec.trajectory)
    relative = check_output(spec.file, spec.suffixes)
    state.write(relative, lambda path: traj.save(path, format=spec.format))
    return {"trajectory": source, "file": relative, "format": spec.format or Path(relative).suffix[1:]}


STEP = StepType("export", ExportSpec, check, run)
