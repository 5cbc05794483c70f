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
from kinesynth.synthesis.keyframes import KeyframeMotion
from kinesynth.trajectory import Trajectory

__all__ = [
    "CollisionDistances",
    "InfeasibleError",
    "InvalidInputError",
    "KeyframeMotion",
    "KinesynthError",
    "KinesynthWarning",
    "Robot",
    "RobotLoadError",
    "TactileSkin",
    "Trajectory",
    "TrajectoryFileError",
    "list_robots",
    "load_robot",
]
__version__ = "0.1.0"
