"""kinesynth: robot motion synthesis and editing by optimisation."""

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
from kinesynth.solvers.sparse_projection import SparseProjection, sparse_projection, sparse_projection_path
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
