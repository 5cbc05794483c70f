"""Robot models: loading, convex collision hulls, collision-pair filtering, tactile skin, registry."""

from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot, check_robot
from kinesynth.robots.registry import list_robots, load_robot
from kinesynth.robots.skin import TactileSkin

__all__ = ["CollisionDistances", "Robot", "TactileSkin", "check_robot", "list_robots", "load_robot"]
