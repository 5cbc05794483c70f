"""Robot models: loading, convex collision hulls, collision-pair filtering, tactile skin, registry.

The names are imported on first use (PEP 562), so that ``kinesynth robots`` can list the built-in robots
from :mod:`kinesynth.robots.catalog` without importing Pinocchio.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kinesynth.robots.catalog import list_robots
    from kinesynth.robots.collision import CollisionDistances
    from kinesynth.robots.model import Robot, check_robot
    from kinesynth.robots.registry import load_robot
    from kinesynth.robots.skin import TactileSkin

_SOURCES = {
    "CollisionDistances": "kinesynth.robots.collision",
    "Robot": "kinesynth.robots.model",
    "check_robot": "kinesynth.robots.model",
    "list_robots": "kinesynth.robots.catalog",
    "load_robot": "kinesynth.robots.registry",
    "TactileSkin": "kinesynth.robots.skin",
}

__all__ = ["CollisionDistances", "Robot", "TactileSkin", "check_robot", "list_robots", "load_robot"]


def __getattr__(name: str) -> Any:
    if name not in _SOURCES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_SOURCES[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
