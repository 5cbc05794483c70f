"""Checks of a parsed robot model before kinesynth builds on it.

Pinocchio parses what urdfdom accepts; some of that cannot be moved, limited or checked for collisions:
a model without joints, position limits that are NaN or have lower > upper, negative velocity limits,
non-finite joint placements or inertias, collision shapes of non-finite size. Each problem is reported
with the file and the joint or link it concerns, instead of surfacing later as a NumPy error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from kinesynth.errors import RobotLoadError

#: Problems listed in one error message at most.
SHOWN = 6


def joint_problems(model: pin.Model, joint_ids: list[int]) -> list[str]:
    """Per actuated joint: position limits not finite or lower > upper; velocity or effort limit < 0."""
    problems = []
    for j in joint_ids:
        joint = model.joints[j]
        name = model.names[j]
        low, high = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
        velocity, effort = float(model.velocityLimit[joint.idx_v]), float(model.effortLimit[joint.idx_v])
        if not (np.isfinite(low) and np.isfinite(high) and np.isfinite(high - low)):
            problems.append(f"joint {name!r} has position limits [{low!r}, {high!r}]: both must be finite")
        elif low > high:
            problems.append(f"joint {name!r} has lower limit {low!r} > upper limit {high!r}")
        if not (np.isfinite(velocity) and velocity >= 0):
            problems.append(f"joint {name!r} has velocity limit {velocity!r}: it must be finite and >= 0")
        if not effort >= 0:
            problems.append(f"joint {name!r} has effort limit {effort!r}: it must be >= 0")
    return problems


def body_problems(model: pin.Model) -> list[str]:
    """Per joint: a non-finite placement, or a body with a non-finite or negative mass or inertia."""
    problems = []
    for j in range(1, model.njoints):
        name = model.names[j]
        if not np.isfinite(model.jointPlacements[j].homogeneous).all():
            problems.append(f"joint {name!r} has a non-finite origin (xyz / rpy)")
        inertia = model.inertias[j]
        values = np.concatenate([[inertia.mass], inertia.lever, inertia.inertia.ravel()])
        if not np.isfinite(values).all() or inertia.mass < 0:
            problems.append(f"the body of joint {name!r} has a non-finite or negative mass or inertia")
    return problems


def geometry_problems(model: pin.Model, geometry_model: pin.GeometryModel, radii: np.ndarray) -> list[str]:
    """Per collision shape: a non-finite placement or size."""
    problems = []
    for obj, radius in zip(geometry_model.geometryObjects, radii, strict=True):
        if not (np.isfinite(obj.placement.homogeneous).all() and np.isfinite(radius)):
            link = model.frames[obj.parentFrame].name
            problems.append(
                f"collision shape {obj.name!r} of link {link!r} has a non-finite placement or size"
            )
    return problems


def check_model(
    urdf: Path, model: pin.Model, geometry_model: pin.GeometryModel, joint_ids: list[int], radii: np.ndarray
) -> None:
    """Raise ``RobotLoadError`` naming ``urdf`` and every problem found (``radii``: shapes' bounding radii)."""
    if not joint_ids:
        raise RobotLoadError(
            f"URDF file {urdf} has no joint to move: kinesynth needs at least one revolute or prismatic "
            "joint with position limits"
        )
    problems = [
        *joint_problems(model, joint_ids),
        *body_problems(model),
        *geometry_problems(model, geometry_model, radii),
    ]
    if problems:
        more = f" (and {len(problems) - SHOWN} more)" if len(problems) > SHOWN else ""
        raise RobotLoadError(f"URDF file {urdf}: {'; '.join(problems[:SHOWN])}{more}")
