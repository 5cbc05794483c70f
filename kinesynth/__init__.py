"""kinesynth: robot motion synthesis and editing by optimisation.

The public names are imported on first use (``ks.load_robot`` imports the robot models, ``ks.Verb``
the synthesis code), so that ``import kinesynth`` and ``kinesynth --help`` stay fast and pull in
neither the solvers nor matplotlib. To add a public name, add it to ``_MODULES`` (module -> names)
to the ``TYPE_CHECKING`` block and to ``__all__`` (a test checks that the three agree).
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
    from kinesynth.solvers.klinokinesis import (
        Klinokinesis,
        KlinokinesisResult,
        klinokinesis_maximize,
        klinokinesis_minimize,
    )
    from kinesynth.solvers.posture import PostureResult, apply_edit, project_posture, project_postures
    from kinesynth.solvers.sparse_projection import (
        SparseProjection,
        sparse_projection,
        sparse_projection_path,
    )
    from kinesynth.solvers.timing import time_parameterize
    from kinesynth.solvers.trajectory_projection import TrajectoryResult, project_motion, project_trajectory
    from kinesynth.synthesis.cpg import CPGStates, HopfNetwork
    from kinesynth.synthesis.keyframes import KeyframeMotion
    from kinesynth.synthesis.touch import (
        Teacher,
        TouchCauses,
        TouchClassifier,
        TouchDataset,
        TouchEditor,
        TouchInterpreter,
        run_session,
    )
    from kinesynth.synthesis.verbs import FitReport, Verb
    from kinesynth.trajectory import Trajectory

#: every public name, by the module it comes from
_MODULES: dict[str, tuple[str, ...]] = {
    "kinesynth.errors": (
        "InfeasibleError",
        "InvalidInputError",
        "KinesynthError",
        "KinesynthWarning",
        "RobotLoadError",
        "TrajectoryFileError",
    ),
    "kinesynth.robots": (
        "CollisionDistances",
        "Robot",
        "TactileSkin",
        "list_robots",
        "load_robot",
    ),
    "kinesynth.solvers.klinokinesis": (
        "Klinokinesis",
        "KlinokinesisResult",
        "klinokinesis_maximize",
        "klinokinesis_minimize",
    ),
    "kinesynth.solvers.posture": (
        "PostureResult",
        "apply_edit",
        "project_posture",
        "project_postures",
    ),
    "kinesynth.solvers.sparse_projection": (
        "SparseProjection",
        "sparse_projection",
        "sparse_projection_path",
    ),
    "kinesynth.solvers.timing": ("time_parameterize",),
    "kinesynth.solvers.trajectory_projection": (
        "TrajectoryResult",
        "project_motion",
        "project_trajectory",
    ),
    "kinesynth.synthesis.cpg": (
        "CPGStates",
        "HopfNetwork",
    ),
    "kinesynth.synthesis.keyframes": ("KeyframeMotion",),
    "kinesynth.synthesis.touch": (
        "Teacher",
        "TouchCauses",
        "TouchClassifier",
        "TouchDataset",
        "TouchEditor",
        "TouchInterpreter",
        "run_session",
    ),
    "kinesynth.synthesis.verbs": (
        "FitReport",
        "Verb",
    ),
    "kinesynth.trajectory": ("Trajectory",),
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}

__all__ = [
    "CPGStates",
    "CollisionDistances",
    "FitReport",
    "HopfNetwork",
    "InfeasibleError",
    "InvalidInputError",
    "KeyframeMotion",
    "KinesynthError",
    "KinesynthWarning",
    "Klinokinesis",
    "KlinokinesisResult",
    "PostureResult",
    "Robot",
    "RobotLoadError",
    "SparseProjection",
    "TactileSkin",
    "Teacher",
    "TouchCauses",
    "TouchClassifier",
    "TouchDataset",
    "TouchEditor",
    "TouchInterpreter",
    "Trajectory",
    "TrajectoryFileError",
    "TrajectoryResult",
    "Verb",
    "apply_edit",
    "klinokinesis_maximize",
    "klinokinesis_minimize",
    "list_robots",
    "load_robot",
    "project_motion",
    "project_posture",
    "project_postures",
    "project_trajectory",
    "run_session",
    "sparse_projection",
    "sparse_projection_path",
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
