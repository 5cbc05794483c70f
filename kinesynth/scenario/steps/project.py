"""``project``: a trajectory made collision-free and within limits by trajectory projection.

The trajectory is extended to every joint of the robot (the others held at its default posture) and
handed to :func:`kinesynth.solvers.trajectory_projection.project_trajectory` (one sparse QP over all
samples, iterated until the true distances hold); the result keeps the input's joints.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinesynth.scenario.checking import TRAJECTORY_KINDS, CheckContext, Product
from kinesynth.scenario.spec import Name, NamedSpec, NonNegativeFloat
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType
from kinesynth.solvers.trajectory_projection import project_trajectory

__all__ = ["STEP", "ProjectSpec"]


class ProjectSpec(NamedSpec):
    name: Name = "projected"
    input: Name | None = None
    margin: NonNegativeFloat = 0.01  #: units.length
    smoothness: NonNegativeFloat | None = None


def check(c: CheckContext, loc: Location, index: int, spec: ProjectSpec) -> None:
    c.ref((*loc, "input"), spec.input, TRAJECTORY_KINDS, "trajectory")
    c.define(loc, spec.name, Product("trajectory", index))


def run(state: RunState, spec: ProjectSpec) -> dict[str, Any]:
    source, traj = state.trajectory(spec.input)
    options: dict[str, Any] = {}
    if spec.smoothness is not None:
        options["smoothness"] = spec.smoothness
    margin = state.units.to_length(spec.margin)
    result = project_trajectory(state.robot, state.full(traj), margin=margin, **options)
    projected = result.trajectory.select(traj.joint_names)
    state.add_trajectory(spec.name, projected, {"made_by": "project"})
    distances = np.asarray(result.min_distance, dtype=float)
    same_samples = projected.n_samples == traj.n_samples
    return {
        "input": source,
        "status": result.status,
        "iterations": int(result.iterations),
        "min_distance_m": float(distances.min()) if distances.size else None,
        "max_change_rad": float(np.abs(projected.positions - traj.positions).max()) if same_samples else None,
        "changed_samples": int(result.changed_samples),
        "active_constraints": list(result.active_constraints),
    }


STEP = StepType("project", ProjectSpec, check, run)
