"""The body surface of a robot in the world, for one posture, with as few calls as possible: the world
positions and outward normals of every tactile sensor and the world placements of every collision shape.

Pinocchio's forward kinematics (one C++ call, joints only) gives the joint placements oMi; every sensor
point and every collision shape is fixed in its parent joint's frame, so that their world placements
follow in two batched NumPy products,

    p_s = R_i(s) p̄_s + t_i(s),   n_s = R_i(s) n̄_s,    oMg = oMi(g) · jMg,

p̄_s, n̄_s the sensor's point and normal in its joint's frame (from ``robot.skin`` and the frame
placements), jMg the shape's placement in its joint's frame. Only the joints that carry a sensor or a
shape are read back from Pinocchio (one binding call each).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kinesynth.robots.model import Robot
from kinesynth.validation import FloatArray

__all__ = ["BodyKinematics"]


class BodyKinematics:
    """World placements of ``robot``'s skin and collision shapes for a posture (module docstring).

    Has its own Pinocchio ``Data``: it leaves ``robot.data`` and its cache alone.
    """

    def __init__(self, robot: Robot) -> None:
        model, skin = robot.model, robot.skin
        self.robot = robot
        self.data = model.createData()
        self.template = pin.neutral(model)
        frames = [model.frames[int(f)] for f in skin.frame_ids]
        objects = list(robot.collision_model.geometryObjects)
        sensor_joints = np.array([f.parentJoint for f in frames], dtype=int)
        shape_joints = np.array([o.parentJoint for o in objects], dtype=int)
        self.joint_ids = np.unique(np.concatenate([sensor_joints, shape_joints]))
        self.sensor_rows = np.searchsorted(self.joint_ids, sensor_joints)
        self.shape_rows = np.searchsorted(self.joint_ids, shape_joints)
        self.sensor_points = np.array(
            [f.placement.act(p) for f, p in zip(frames, skin.positions, strict=True)]
        ).reshape(-1, 3, 1)
        self.sensor_normals = np.array(
            [f.placement.rotation @ n for f, n in zip(frames, skin.normals, strict=True)]
        ).reshape(-1, 3, 1)
        self.shape_placements = np.array([o.placement.homogeneous for o in objects]).reshape(-1, 4, 4)

    def configuration(self, q: FloatArray, base_pose: FloatArray | None) -> FloatArray:
        """The Pinocchio configuration of a checked posture and base pose (default ``robot.base_pose``)."""
        robot = self.robot
        configuration = self.template.copy()
        configuration[robot.q_index] = q
        if robot.has_floating_base:
            configuration[:7] = robot.base_pose if base_pose is None else base_pose
        return configuration

    def joints(self, q: FloatArray, base_pose: FloatArray | None = None) -> FloatArray:
        """World placements (J, 4, 4) of the joints carrying a sensor or a shape (``joint_ids``), for a
        checked posture ``q`` and base pose."""
        pin.forwardKinematics(self.robot.model, self.data, self.configuration(q, base_pose))
        placements = self.data.oMi
        return np.array([placements[int(j)].homogeneous for j in self.joint_ids])

    def skin(self, world: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World sensor positions and outward normals (S, 3) for the joint placements ``world``."""
        frames = world[self.sensor_rows]
        rotations = frames[:, :3, :3]
        positions = (rotations @ self.sensor_points)[:, :, 0] + frames[:, :3, 3]
        return positions, (rotations @ self.sensor_normals)[:, :, 0]

    def shapes(self, world: FloatArray) -> FloatArray:
        """World placements (G, 4, 4) of the collision shapes for the joint placements ``world``."""
        return world[self.shape_rows] @ self.shape_placements
