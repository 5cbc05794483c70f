"""The body surface of a robot in the world, for one posture, with as few calls as possible: the world
positions and outward normals of every tactile sensor, the world placements of every collision shape and
the world positions of any other points fixed on the body ("marks", such as the soles' vertices).

Pinocchio's forward kinematics (one C++ call, joints only) gives the joint placements oMi = [R_i | t_i];
every sensor point, shape and mark is fixed in its parent joint's frame, so that their world placements
are all entries of one matrix product,

    [R_i | t_i] · [p̄_s; 1] = p_s,   [R_i | t_i] · [n̄_s; 0] = n_s,   [R_i | t_i] · [t̄_g; 1] = o_g,

p̄_s, n̄_s the sensor's point and normal in its joint's frame (from ``robot.skin`` and the frame
placements), jMg = [R̄_g | t̄_g] the shape's placement in its joint's frame: the 3 × 4 blocks of the joints
that carry something are stacked into W (3J, 4), the columns of every point, normal, shape origin and mark
into C (4, N), and the entries of W C that belong together are gathered with precomputed indices, and the shapes'
orientations R_i R̄_g are one batched product. Only
the joints that carry a sensor, a shape or a mark are read back from Pinocchio.

``BodyKinematics.pose`` keeps the poses of the last ``CACHE_SIZE`` postures (keyed by the exact bytes of
the posture and the base pose): a skin read faster than the encoders, or several presses classified at
one keyframe, reuse the placements.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kinesynth.robots.model import Robot
from kinesynth.validation import FloatArray

__all__ = ["CACHE_SIZE", "BodyKinematics", "BodyPose"]

#: Postures whose placements ``BodyKinematics.pose`` keeps.
CACHE_SIZE = 8


@dataclass(frozen=True)
class BodyPose:
    """The body at one posture: sensor ``points`` and ``normals`` (S, 3), shape origins ``centers`` (G, 3)
    and orientations ``rotations`` (G, 3, 3), ``marks`` (M, 3), the world placements ``joints`` (J, 3, 4) of
    ``BodyKinematics.joint_ids``, and ``memo``, a dictionary in which users of the pose keep what they
    derive from it (the classifier's self gaps)."""

    points: FloatArray
    normals: FloatArray
    centers: FloatArray
    rotations: FloatArray
    marks: FloatArray
    joints: FloatArray
    memo: dict

    def to_shape_frames(self, shapes: np.ndarray, offsets: FloatArray) -> FloatArray:
        """World vectors ``offsets`` (m, 3) in the frames of ``shapes`` (m,): R_gᵀ v."""
        return np.einsum("cji,cj->ci", self.rotations.take(shapes, axis=0), offsets)


class BodyKinematics:
    """World placements of ``robot``'s skin, collision shapes and ``marks`` (joint ids (M,), points (M, 3)
    in those joints' frames) for a posture (module docstring).

    Has its own Pinocchio ``Data``: it leaves ``robot.data`` and its cache alone.
    """

    def __init__(self, robot: Robot, marks: tuple[np.ndarray, FloatArray] | None = None) -> None:
        model, skin = robot.model, robot.skin
        self.robot = robot
        self.data = model.createData()
        self.buffer = pin.neutral(model)
        frames = [model.frames[int(f)] for f in skin.frame_ids]
        objects = list(robot.collision_model.geometryObjects)
        mark_joints, mark_points = marks if marks is not None else (np.zeros(0, int), np.zeros((0, 3)))
        sensor_joints = np.array([f.parentJoint for f in frames], dtype=int)
        shape_joints = np.array([o.parentJoint for o in objects], dtype=int)
        mark_joints = np.asarray(mark_joints, dtype=int)
        self.joint_ids = np.unique(np.concatenate([sensor_joints, shape_joints, mark_joints]))
        self.sensor_rows = np.searchsorted(self.joint_ids, sensor_joints)
        self.shape_rows = np.searchsorted(self.joint_ids, shape_joints)
        self.sensor_points = np.array(
            [f.placement.act(p) for f, p in zip(frames, skin.positions, strict=True)]
        ).reshape(-1, 3, 1)
        self.sensor_normals = np.array(
            [f.placement.rotation @ n for f, n in zip(frames, skin.normals, strict=True)]
        ).reshape(-1, 3, 1)
        self.shape_placements = np.array([o.placement.homogeneous for o in objects]).reshape(-1, 4, 4)
        self._gather(np.searchsorted(self.joint_ids, mark_joints), np.asarray(mark_points, float))
        self._cache: OrderedDict[bytes, BodyPose] = OrderedDict()

    def _gather(self, mark_rows: np.ndarray, mark_points: FloatArray) -> None:
        """The columns C (4, N) and the indices into W C (3J × N, flattened) of every output entry."""
        sensors, shapes, marks = len(self.sensor_rows), len(self.shape_rows), len(mark_rows)
        columns = [
            np.vstack([self.sensor_points[:, :, 0].T, np.ones(sensors)]),
            np.vstack([self.sensor_normals[:, :, 0].T, np.zeros(sensors)]),
            self.shape_placements[:, :, 3].T,
            np.vstack([mark_points.reshape(-1, 3).T, np.ones(marks)]),
        ]
        self.columns = np.hstack(columns)
        width = self.columns.shape[1]
        axis = np.arange(3)

        def entries(rows: np.ndarray, first: int) -> np.ndarray:
            """Indices (K, 3) of rows 1–3 of each item's column (the items' columns from ``first`` on)."""
            return (3 * rows[:, None] + axis[None]) * width + (first + np.arange(len(rows)))[:, None]

        self.point_index = entries(self.sensor_rows, 0)
        self.normal_index = entries(self.sensor_rows, sensors)
        self.shape_index = entries(self.shape_rows, 2 * sensors)
        self.mark_index = entries(mark_rows, 2 * sensors + shapes)
        self.shape_rotations = np.ascontiguousarray(self.shape_placements[:, :3, :3])

    def configuration(self, q: FloatArray, base_pose: FloatArray | None) -> FloatArray:
        """The Pinocchio configuration of a checked posture and base pose (default ``robot.base_pose``), in
        a buffer of this object (overwritten by the next call)."""
        robot = self.robot
        configuration = self.buffer
        configuration[robot.q_index] = q
        if robot.has_floating_base:
            configuration[:7] = robot.base_pose if base_pose is None else base_pose
        return configuration

    def joints(self, q: FloatArray, base_pose: FloatArray | None = None) -> FloatArray:
        """World placements (J, 4, 4) of the joints carrying a sensor, a shape or a mark (``joint_ids``),
        for a checked posture ``q`` and base pose."""
        pin.forwardKinematics(self.robot.model, self.data, self.configuration(q, base_pose))
        placements = self.data.oMi.tolist()  # one binding call; indexing oMi copies each placement
        return np.array([placements[j].homogeneous for j in self.joint_ids.tolist()])

    def pose(self, q: FloatArray, base_pose: FloatArray | None = None) -> BodyPose:
        """The ``BodyPose`` at a checked posture and base pose, from the cache when it was computed lately."""
        key = q.tobytes() + (b"" if base_pose is None else base_pose.tobytes())
        cached = self._cache.get(key)
        if cached is not None:
            self._cache.move_to_end(key)
            return cached
        joints = self.joints(q, base_pose)[:, :3, :]
        values = (joints.reshape(-1, 4) @ self.columns).ravel()
        pose = BodyPose(
            values.take(self.point_index),
            values.take(self.normal_index),
            values.take(self.shape_index),
            joints.take(self.shape_rows, axis=0)[:, :, :3] @ self.shape_rotations,
            values.take(self.mark_index),
            joints,
            {},
        )
        self._cache[key] = pose
        if len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)
        return pose

    def skin(self, world: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World sensor positions and outward normals (S, 3) for the joint placements ``world``."""
        frames = world[self.sensor_rows]
        rotations = frames[:, :3, :3]
        positions = (rotations @ self.sensor_points)[:, :, 0] + frames[:, :3, 3]
        return positions, (rotations @ self.sensor_normals)[:, :, 0]

    def shapes(self, world: FloatArray) -> FloatArray:
        """World placements (G, 4, 4) of the collision shapes for the joint placements ``world``."""
        return world[self.shape_rows] @ self.shape_placements
