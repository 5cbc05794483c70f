"""Telling a person's touch from self-contact and environment contact (slides part 1, "Research topic 1":
"distinguish between different type of touches: self — user — environment touch; probabilistic model
of the self — environment touches; identification of user's touches as highly improbable touches due
to other reasons").

For each pressed sensor s (reading above ``threshold``) the classifier weighs three causes of the press:

- **self**: the robot's own body. From the posture, the sensor's world point p_s (``robot.skin``) and the
  convex collision model, the gap d_self(s) = min over the shapes h that may touch the sensor's shape
  (the active collision pairs: adjacent links and pairs in contact by design are left out) of the signed
  distance from p_s to h (``kinesynth.synthesis.touch.proximity``).
- **environment**: the floor plane (``floor_height``; None puts it under the lowest point of the soles
  in the classified posture, so a standing or sitting robot rests on it) and the ``boxes`` (a table, a
  wall, a chair: axis-aligned, in the world frame of ``robot.update_kinematics(q, base_pose)``). The gap
  d_env(s, k) to each surface k, and whether the sensor faces it: φ(s, k) = (1 − n_s · N_k) / 2 ∈ [0, 1],
  n_s the sensor's outward normal and N_k the surface's at the nearest point (φ = 1 for a sole flat on
  the floor, ½ for a sensor side-on, 0 facing away). The load of the robot's weight presses down, so
  supporting surfaces below the robot (the floor under the feet, the seat under the pelvis, the
  floor under hands and knees when crawling) are where the posture predicts environment presses.
- **user**: anything else; a person can press any sensor.

The model of a press. A predicted contact presses its sensor with a likelihood that falls from 1 to 0 as
the gap grows past the contact distance δ (skin thickness and the error of the hull and of the measured
posture), over a width w:

    L(d) = 1 / (1 + exp((d − δ) / w)),
    ℓ_self(s) = L(d_self(s)),        ℓ_env(s) = maxₖ L(d_env(s, k)) φ(s, k),

and a person's press has the constant likelihood ratio u (``user_prior``: how probable a press by a
person is, at a sensor, against a press explained by a contact). By Bayes' rule

    P(c | s pressed) = ℓ_c(s) / (ℓ_self(s) + ℓ_env(s) + u),   c ∈ {self, environment},
    P(user | s pressed) = u / (ℓ_self(s) + ℓ_env(s) + u):

a user touch is one that no contact of the robot with itself or its surroundings explains. Far from any
contact (gap ≫ δ) P(user) → 1; in contact, P(user) ≈ u / (1 + u).

Sensors that read no press (≤ ``threshold``) get a row of zeros and ``pressed`` False.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import bounding_radius, shape_points
from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.body import BodyKinematics, BodyPose
from kinesynth.synthesis.touch.data import check_touch, require_skin
from kinesynth.synthesis.touch.pairs import SensorShapePairs
from kinesynth.synthesis.touch.proximity import POLYHEDRON, ROUND, ShapeSet, box_distance
from kinesynth.validation import (
    FloatArray,
    check_array,
    check_base_pose,
    check_positive,
    check_posture,
    check_real,
)

__all__ = ["CAUSES", "TouchCauses", "TouchClassifier"]

CAUSES = ("self", "environment", "user")
SELF, ENVIRONMENT, USER = range(3)
#: Beyond δ + ``FAR_WIDTHS`` w a contact's likelihood is below e^-8 ≈ 3e-4: such shapes are skipped.
FAR_WIDTHS = 8.0
#: Points sampled on each rim of a cylinder of the feet (its lowest point lies on a rim).
RIM_POINTS = 64


@dataclass(frozen=True)
class TouchCauses:
    """The cause of each sensor's press: ``probabilities`` (S, 3) over ``causes`` = (self, environment,
    user) for the ``pressed`` sensors (rows of zeros elsewhere); the evidence behind it, for the pressed
    sensors (NaN for the others; ``TouchClassifier.gaps`` gives every sensor's): ``self_gap`` and
    ``environment_gap`` (S,), the distances (m) from each sensor to the nearest other link that may touch
    it and to the nearest environment surface. A self gap beyond the classifier's cutoff δ + 8w is a lower
    bound of the distance (inf when no link is within the bounding balls)."""

    causes: tuple[str, str, str]
    probabilities: FloatArray
    pressed: np.ndarray
    self_gap: FloatArray
    environment_gap: FloatArray

    def user(self, threshold: float = 0.5) -> np.ndarray:
        """The pressed sensors (S,) whose press is the user's with probability above ``threshold``."""
        return self.pressed & (self.probabilities[:, USER] > threshold)

    def labels(self) -> tuple[str, ...]:
        """The most probable cause of each sensor's press, ``""`` for the sensors not pressed."""
        best = np.argmax(self.probabilities, axis=1)
        return tuple(CAUSES[int(b)] if p else "" for b, p in zip(best, self.pressed, strict=True))

    def user_touch(self, touch: FloatArray, threshold: float = 0.5) -> FloatArray:
        """``touch`` (S,) with every sensor that is not the user's set to 0."""
        return np.where(self.user(threshold), touch, 0.0)


def check_boxes(boxes: object) -> tuple[tuple[FloatArray, FloatArray], ...]:
    """Boxes as ((center (3,), half_extents (3,)), ...), half extents positive."""
    if isinstance(boxes, np.ndarray) or not isinstance(boxes, Sequence) or isinstance(boxes, str):
        raise InvalidInputError(
            f"boxes must be a sequence of (center (3,), half_extents (3,)) pairs, got {type(boxes).__name__}"
        )
    checked = []
    for i, box in enumerate(boxes):
        if not isinstance(box, Sequence) or len(box) != 2:
            raise InvalidInputError(
                f"boxes[{i}] must be a pair (center (3,), half_extents (3,)), got {box!r}"
            )
        center = check_array(box[0], f"boxes[{i}] center", shape=(3,))
        extents = check_array(box[1], f"boxes[{i}] half_extents", shape=(3,))
        if np.any(extents <= 0.0):
            raise InvalidInputError(f"boxes[{i}] half_extents must be positive (m), got {extents.tolist()}")
        checked.append((center, extents))
    return tuple(checked)


class TouchClassifier:
    """Classifies the presses of ``robot.skin`` as self, environment or user touches (module docstring).

    ``floor_height`` (m) or None for the plane under the lowest sole point of the classified posture (no
    floor for a robot without feet); ``boxes`` axis-aligned ((center, half_extents), ...) in the world;
    ``contact_distance`` δ and ``width`` w (m) of the contact likelihood; ``user_prior`` u; ``threshold``
    the reading above which a sensor is pressed.
    """

    def __init__(
        self,
        robot: Robot,
        floor_height: float | None = None,
        boxes: Sequence[tuple[ArrayLike, ArrayLike]] = (),
        *,
        contact_distance: float = 0.01,
        width: float = 0.003,
        user_prior: float = 0.02,
        threshold: float = 0.05,
    ) -> None:
        require_skin(robot)
        self.robot = robot
        self.floor_height = (
            None if floor_height is None else check_real(floor_height, "floor_height", unit="m")
        )
        self.boxes = check_boxes(boxes)
        self.contact_distance = check_real(contact_distance, "contact_distance", unit="m")
        self.width = check_positive(width, "width", unit="m")
        self.user_prior = check_positive(user_prior, "user_prior")
        self.threshold = check_real(threshold, "threshold", minimum=0.0, maximum=1.0, include_maximum=False)
        self.shapes = ShapeSet([o.geometry for o in robot.collision_model.geometryObjects])
        self.body = BodyKinematics(robot, marks=self._candidates(robot))
        self._soles(robot)

    def with_environment(
        self, floor_height: float | None = None, boxes: Sequence[tuple[ArrayLike, ArrayLike]] = ()
    ) -> TouchClassifier:
        """A classifier of the same robot and model in another environment (shares the robot's geometry)."""
        other = copy.copy(self)
        other.floor_height = (
            None if floor_height is None else check_real(floor_height, "floor_height", unit="m")
        )
        other.boxes = check_boxes(boxes)
        return other

    def __repr__(self) -> str:
        floor = "under the soles" if self.floor_height is None else f"{self.floor_height:g} m"
        return f"TouchClassifier({self.robot.name!r}, floor {floor}, {len(self.boxes)} boxes)"

    def _candidates(self, robot: Robot) -> tuple[np.ndarray, FloatArray]:
        """The broad phase over (sensor, shape) pairs (``pairs``, ``kinesynth.synthesis.touch.pairs``): the
        active collision pairs of the sensor's shape and another, with each shape's bounding radius about
        its origin; returns the marks (joint ids, points in the joints' frames) of its sensor groups."""
        shape_partners = np.zeros((len(self.shapes), len(self.shapes)), dtype=bool)
        for pair in robot.collision_model.collisionPairs:
            shape_partners[pair.first, pair.second] = shape_partners[pair.second, pair.first] = True
        skin_body = BodyKinematics(robot)
        radii = np.array([bounding_radius(o.geometry) for o in robot.collision_model.geometryObjects])
        self.pairs = SensorShapePairs(
            shape_partners[robot.skin.geometry_ids],
            skin_body.sensor_rows,
            skin_body.sensor_points[:, :, 0],
            radii,
        )
        return skin_body.joint_ids[self.pairs.group_rows], self.pairs.group_centers

    def _soles(self, robot: Robot) -> None:
        """Points of the shapes of the feet that include their lowest points in any orientation, with the
        radius to subtract below each (``sole_radii``): a polyhedron's hull vertices; the axis ends of a
        sphere or capsule; the rims of a cylinder (sampled). Kept as columns [p; 1] (4, M) in their joints'
        frames, so that their heights are one product with the z rows of those joints' placements."""
        joints = {robot.model.frames[robot.frame_id(f)].parentJoint for f in robot.feet}
        owners, points, radii = [], [], []
        for g, obj in enumerate(robot.collision_model.geometryObjects):
            if obj.parentJoint not in joints:
                continue
            kind, r, h = self.shapes.kinds[g], self.shapes.radius[g], self.shapes.half_length[g]
            if kind == POLYHEDRON:
                cloud, radius = shape_points(obj.geometry), 0.0
                cloud = cloud[ConvexHull(cloud).vertices]
            elif kind == ROUND:
                cloud, radius = np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), r
            else:
                angle = np.linspace(0.0, 2.0 * np.pi, RIM_POINTS, endpoint=False)
                rim = r * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], 1)
                cloud, radius = np.vstack([rim + np.array([0.0, 0.0, s * h]) for s in (-1.0, 1.0)]), 0.0
            owners += [obj.parentJoint] * len(cloud)
            points.append(cloud @ obj.placement.rotation.T + obj.placement.translation)
            radii += [radius] * len(cloud)
        self.sole_radii = np.array(radii)
        rows = np.searchsorted(self.body.joint_ids, np.array(owners, dtype=int))
        self.sole_rows, owner = np.unique(rows, return_inverse=True)
        cloud = np.vstack(points) if points else np.zeros((0, 3))
        self.sole_columns = np.vstack([cloud.T, np.ones(len(cloud))])
        self.sole_entries = owner * len(cloud) + np.arange(len(cloud))

    # ------------------------------------------------------------------------------------ evidence
    def likelihood(self, gap: FloatArray) -> FloatArray:
        """L(d) of the module docstring."""
        return 0.5 * (1.0 - np.tanh(0.5 * (gap - self.contact_distance) / self.width))

    def self_gaps(self, pose: BodyPose, sensors: np.ndarray | None = None) -> FloatArray:
        """d_self of ``sensors`` (indices; default every sensor): the signed distance from each sensor point
        to the nearest shape that may touch it, at the body ``pose``. Kept in the pose's memo (it does not
        depend on the environment), so that a sensor's gap is computed once per posture.

        Every (sensor, shape) pair is bounded first, all pairs at once: by bounding balls of the sensor's
        group and of the shape, then of the sensor point and the shape (``SensorShapePairs``), then by a
        polyhedron around the shape in its own frame (``ShapeSet.bound``: a coarse subset of a hull's
        planes, a round shape's box). Pairs whose bound
        is beyond δ + ``FAR_WIDTHS`` w (where L < 3e-4) get no exact distance: a sensor's gap is exact
        where it is below that cutoff, and else a lower bound of it, or inf when no shape is within the
        bounds."""
        key = ("self_gaps", self.contact_distance, self.width)
        known = pose.memo.get(key)
        if known is None:
            known = pose.memo[key] = np.full(len(pose.points), np.nan)
        wanted = np.arange(len(known)) if sensors is None else sensors
        missing = wanted.take(np.flatnonzero(np.isnan(known.take(wanted))))
        if len(missing):
            known[missing] = np.inf
            self._exact_gaps(pose, None if len(missing) == len(known) else missing, known)
        return known.take(wanted)

    def _exact_gaps(self, pose: BodyPose, sensors: np.ndarray | None, gaps: FloatArray) -> None:
        """Lower ``gaps`` (S,) to the distances of the pairs of ``sensors`` (all: None) that pass the
        bounds (``self_gaps``)."""
        cutoff = self.contact_distance + FAR_WIDTHS * self.width
        pairs = self.pairs
        rows, offsets = pairs.near(pose.marks, pose.points, pose.centers, cutoff, sensors)
        if not len(rows):
            return
        owners, shapes = pairs.sensors.take(rows), pairs.shapes.take(rows)
        local = pose.to_shape_frames(shapes, offsets)
        near = np.flatnonzero(self.shapes.bound(shapes, local) < cutoff)
        if len(near):
            distances = self.shapes.signed(shapes.take(near), local.take(near, axis=0))
            np.minimum.at(gaps, owners.take(near), distances)

    def floor(self, pose: BodyPose) -> float | None:
        """The floor's height: ``floor_height``, or the lowest sole point at this pose."""
        if self.floor_height is not None or not len(self.sole_radii):
            return self.floor_height
        heights = (pose.joints[self.sole_rows, 2, :] @ self.sole_columns).ravel().take(self.sole_entries)
        return float((heights - self.sole_radii).min())

    def environment(self, pose: BodyPose, sensors: np.ndarray | None = None) -> tuple[FloatArray, FloatArray]:
        """ℓ_env and the gap to the nearest environment surface of ``sensors`` (indices; default all)."""
        points, normals = pose.points, pose.normals
        if sensors is not None:
            points, normals = points.take(sensors, axis=0), normals.take(sensors, axis=0)
        likelihood = np.zeros(len(points))
        gap = np.full(len(points), np.inf)
        height = self.floor(pose)
        if height is not None:
            gap = points[:, 2] - height
            likelihood = self.likelihood(gap) * (0.5 * (1.0 - normals[:, 2]))  # φ with N = e_z
        for center, extents in self.boxes:
            distance, surface_normal = box_distance(points, center, extents)
            facing = 0.5 * (1.0 - np.einsum("si,si->s", normals, surface_normal))
            likelihood = np.maximum(likelihood, self.likelihood(distance) * facing)
            gap = np.minimum(gap, distance)
        return likelihood, gap

    # -------------------------------------------------------------------------------- classifying
    def classify(
        self, touch: ArrayLike, posture: ArrayLike, base_pose: ArrayLike | None = None
    ) -> TouchCauses:
        """The causes of the presses of ``touch`` (S,) at ``posture`` (n,) and ``base_pose`` (floating base;
        default ``robot.base_pose``)."""
        touch = check_touch(self.robot, touch)
        q, base_pose = self._context(posture, base_pose)
        return self.classify_checked(touch, q, base_pose)

    def gaps(self, posture: ArrayLike, base_pose: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """(self gap, environment gap) (S,) of every sensor at ``posture`` and ``base_pose`` (``classify``
        computes them for the pressed sensors only)."""
        q, base_pose = self._context(posture, base_pose)
        pose = self.body.pose(q, base_pose)
        return self.self_gaps(pose), self.environment(pose)[1]

    def _context(
        self, posture: ArrayLike, base_pose: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray | None]:
        robot = self.robot
        q = check_posture(posture, robot.joint_names, "posture", robot.name)
        if base_pose is not None:
            if not robot.has_floating_base:
                raise InvalidInputError(f"robot {robot.name!r} has a fixed base; base_pose must be None")
            base_pose = check_base_pose(base_pose)
        return q, base_pose

    def classify_checked(self, touch: FloatArray, q: FloatArray, base_pose: FloatArray | None) -> TouchCauses:
        """``classify`` for inputs already checked. The evidence is computed for the pressed sensors only:
        the others get a row of zeros whatever their gaps (NaN in ``self_gap`` and ``environment_gap``)."""
        pressed = touch > self.threshold
        sensors = np.flatnonzero(pressed)
        count = len(touch)
        probabilities = np.zeros((count, 3))
        self_gap, env_gap = np.full(count, np.nan), np.full(count, np.nan)
        if len(sensors):
            pose = self.body.pose(q, base_pose)
            self_gap[sensors] = self.self_gaps(pose, sensors)
            env_likelihood, env_gap[sensors] = self.environment(pose, sensors)
            weights = np.empty((len(sensors), 3))
            weights[:, SELF] = self.likelihood(self_gap[sensors])
            weights[:, ENVIRONMENT] = env_likelihood
            weights[:, USER] = self.user_prior
            probabilities[sensors] = weights / weights.sum(axis=1, keepdims=True)
        return TouchCauses(CAUSES, probabilities, pressed, self_gap, env_gap)
