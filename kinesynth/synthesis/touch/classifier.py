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
from scipy.spatial.distance import cdist

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import shape_points
from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.body import BodyKinematics
from kinesynth.synthesis.touch.data import check_touch, require_skin
from kinesynth.synthesis.touch.proximity import POLYHEDRON, ROUND, ShapeSet, box_distance, box_gap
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
UP = np.array([0.0, 0.0, 1.0])
#: Points sampled on each rim of a cylinder of the feet (its lowest point lies on a rim).
RIM_POINTS = 64


@dataclass(frozen=True)
class TouchCauses:
    """The cause of each sensor's press: ``probabilities`` (S, 3) over ``causes`` = (self, environment,
    user) for the ``pressed`` sensors (rows of zeros elsewhere); the evidence behind it: ``self_gap`` and
    ``environment_gap`` (S,), the distances (m) from each sensor to the nearest other link that may touch
    it and to the nearest environment surface (inf when none is near)."""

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
        self.body = BodyKinematics(robot)
        self.shapes = ShapeSet([o.geometry for o in robot.collision_model.geometryObjects])
        self._candidates(robot)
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

    def _candidates(self, robot: Robot) -> None:
        """``may_touch`` (S, G): whether sensor s and shape h form an active collision pair (the sensor's
        shape and h), and each shape's bounding radius about its origin."""
        shape_partners = np.zeros((len(self.shapes), len(self.shapes)), dtype=bool)
        for pair in robot.collision_model.collisionPairs:
            shape_partners[pair.first, pair.second] = shape_partners[pair.second, pair.first] = True
        self.may_touch = shape_partners[robot.skin.geometry_ids]
        self.radii = np.linalg.norm(self.shapes.half_extents, axis=1)

    def _soles(self, robot: Robot) -> None:
        """Points of the shapes of the feet, in their shape's frame, that include their lowest points in any
        orientation, with the radius to subtract below each: a polyhedron's vertices; the axis ends of a
        sphere or capsule; the rims of a cylinder (sampled)."""
        joints = {robot.model.frames[robot.frame_id(f)].parentJoint for f in robot.feet}
        objects = list(robot.collision_model.geometryObjects)
        shapes, points, radii = [], [], []
        for g, obj in enumerate(objects):
            if obj.parentJoint not in joints:
                continue
            kind, r, h = self.shapes.kinds[g], self.shapes.radius[g], self.shapes.half_length[g]
            if kind == POLYHEDRON:
                cloud, radius = shape_points(obj.geometry), 0.0
            elif kind == ROUND:
                cloud, radius = np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), r
            else:
                angle = np.linspace(0.0, 2.0 * np.pi, RIM_POINTS, endpoint=False)
                rim = r * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], 1)
                cloud, radius = np.vstack([rim + np.array([0.0, 0.0, s * h]) for s in (-1.0, 1.0)]), 0.0
            shapes += [g] * len(cloud)
            points.append(cloud)
            radii += [radius] * len(cloud)
        self.sole_shapes = np.array(shapes, dtype=int)
        self.sole_points = np.vstack(points) if points else np.zeros((0, 3))
        self.sole_radii = np.array(radii)

    # ------------------------------------------------------------------------------------ evidence
    def likelihood(self, gap: FloatArray) -> FloatArray:
        """L(d) of the module docstring."""
        return 0.5 * (1.0 - np.tanh(0.5 * (gap - self.contact_distance) / self.width))

    def self_gaps(self, points: FloatArray, placements: FloatArray) -> FloatArray:
        """d_self (S,): the signed distance from each sensor point to the nearest shape that may touch it.

        Shapes whose bounding sphere, then whose box, is farther than δ + ``FAR_WIDTHS`` w from the point
        (where L < 3e-4) are skipped; the others get their signed distance."""
        gaps = np.full(len(points), np.inf)
        cutoff = self.contact_distance + FAR_WIDTHS * self.width
        reach = cdist(points, placements[:, :3, 3]) - self.radii
        sensors, shapes = np.nonzero(self.may_touch & (reach < cutoff))
        frames = placements[shapes]
        local = np.einsum("cji,cj->ci", frames[:, :3, :3], points[sensors] - frames[:, :3, 3])
        near = box_gap(local, self.shapes.half_extents[shapes]) < cutoff
        if near.any():
            np.minimum.at(gaps, sensors[near], self.shapes.signed(shapes[near], local[near], cutoff))
        return gaps

    def floor(self, placements: FloatArray) -> float | None:
        """The floor's height: ``floor_height``, or the lowest sole point at these placements."""
        if self.floor_height is not None or not len(self.sole_shapes):
            return self.floor_height
        frames = placements[self.sole_shapes]
        heights = np.einsum("pi,pi->p", frames[:, 2, :3], self.sole_points) + frames[:, 2, 3]
        return float((heights - self.sole_radii).min())

    def environment(
        self, points: FloatArray, normals: FloatArray, placements: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """ℓ_env (S,) and the gap (S,) to the nearest environment surface."""
        likelihood = np.zeros(len(points))
        gap = np.full(len(points), np.inf)
        height = self.floor(placements)
        surfaces = []
        if height is not None:
            surfaces.append((points[:, 2] - height, np.broadcast_to(UP, points.shape)))
        surfaces += [box_distance(points, center, extents) for center, extents in self.boxes]
        for distance, surface_normal in surfaces:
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
        robot = self.robot
        touch = check_touch(robot, touch)
        q = check_posture(posture, robot.joint_names, "posture", robot.name)
        if base_pose is not None:
            if not robot.has_floating_base:
                raise InvalidInputError(f"robot {robot.name!r} has a fixed base; base_pose must be None")
            base_pose = check_base_pose(base_pose)
        return self.classify_checked(touch, q, base_pose)

    def classify_checked(self, touch: FloatArray, q: FloatArray, base_pose: FloatArray | None) -> TouchCauses:
        """``classify`` for inputs already checked."""
        world = self.body.joints(q, base_pose)
        points, normals = self.body.skin(world)
        placements = self.body.shapes(world)
        self_gap = self.self_gaps(points, placements)
        env_likelihood, env_gap = self.environment(points, normals, placements)
        weights = np.stack(
            [self.likelihood(self_gap), env_likelihood, np.full(len(touch), self.user_prior)], 1
        )
        pressed = touch > self.threshold
        probabilities = np.where(pressed[:, None], weights / weights.sum(axis=1, keepdims=True), 0.0)
        return TouchCauses(CAUSES, probabilities, pressed, self_gap, env_gap)
