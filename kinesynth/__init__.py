"""kinesynth: robot motion synthesis and editing by optimisation.

The public names are imported on first use (``ks.load_robot`` imports the robot models, ``ks.Verb``
the synthesis code), so that ``import kinesynth`` and ``kinesynth --help`` stay fast and pull in
neither the solvers nor matplotlib. To add a public name, add it to ``_EXPORTS`` (name -> module),
to the ``TYPE_CHECKING`` block and to ``__all__``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kinesynth.errors import (
        InfeasibleError,
        InvalidInputError,
        KinesynthError,
        KinesynthWarning,
        RobotLoadError,
        TrajectoryFileError,
    )
    from kinesynth.robots import CollisionDistances, Robot, TactileSkin, list_robots, load_robot
    from kinesynth.solvers.posture import PostureResult, apply_edit, project_posture, project_postures
    from kinesynth.solvers.timing import time_parameterize
    from kinesynth.solvers.trajectory_projection import TrajectoryResult, project_trajectory
    from kinesynth.synthesis.keyframes import KeyframeMotion
    from kinesynth.synthesis.verbs import FitReport, Verb
    from kinesynth.trajectory import Trajectory

#: every public name and the module it comes from
_EXPORTS = {
    "InfeasibleError": "kinesynth.errors",
    "InvalidInputError": "kinesynth.errors",
    "KinesynthError": "kinesynth.errors",
    "KinesynthWarning": "kinesynth.errors",
    "RobotLoadError": "kinesynth.errors",
    "TrajectoryFileError": "kinesynth.errors",
    "CollisionDistances": "kinesynth.robots",
    "Robot": "kinesynth.robots",
    "TactileSkin": "kinesynth.robots",
    "list_robots": "kinesynth.robots",
    "load_robot": "kinesynth.robots",
    "PostureResult": "kinesynth.solvers.posture",
    "apply_edit": "kinesynth.solvers.posture",
    "project_posture": "kinesynth.solvers.posture",
    "project_postures": "kinesynth.solvers.posture",
    "time_parameterize": "kinesynth.solvers.timing",
    "TrajectoryResult": "kinesynth.solvers.trajectory_projection",
    "project_trajectory": "kinesynth.solvers.trajectory_projection",
    "KeyframeMotion": "kinesynth.synthesis.keyframes",
    "FitReport": "kinesynth.synthesis.verbs",
    "Verb": "kinesynth.synthesis.verbs",
    "Trajectory": "kinesynth.trajectory",
}

__all__ = [
    "CollisionDistances",
    "FitReport",
    "InfeasibleError",
    "InvalidInputError",
    "KeyframeMotion",
    "KinesynthError",
    "KinesynthWarning",
    "PostureResult",
    "Robot",
    "RobotLoadError",
    "TactileSkin",
    "Trajectory",
    "TrajectoryFileError",
    "TrajectoryResult",
    "Verb",
    "apply_edit",
    "list_robots",
    "load_robot",
    "project_posture",
    "project_postures",
    "project_trajectory",
    "time_parameterize",
]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'kinesynth' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
