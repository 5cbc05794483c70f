"""Simulated skin streams that mix the three causes of a press (self, environment, user), for evaluating
``TouchClassifier`` (slides part 1, "Research topic 1").

The true cause of each press is decided here independently of the classifier's model, from exact
distances computed by coal between each sensor point (a sphere of radius ``POINT_RADIUS``) and

- every shape of the robot's collision model that forms an active collision pair with the sensor's shape
  (self-contact),
- the floor plane and the boxes of the scene (environment contact, a coal ``Box`` per box),

a sensor being pressed by a contact when that distance is at most ``press_depth``. A reading then adds
one to three presses by a person on sensors that no contact presses, with random strength. The
classifier is given the posture as the encoders would measure it (``encoder_noise``, rad).

Scenes (each reading draws one):

- ``standing``: the robot stands (default base pose) with its upper body moved at random; the floor is
  under its soles;
- ``self``: one sensor of an arm is brought onto another link of the body (a hand on the thigh, a hand on
  the other arm, a forearm on the torso) by least squares on the arm's joints;
- ``resting``: the robot lies or sits on the floor: a random base orientation and a random posture, the
  base lowered until its lowest point touches the floor (z = 0);
- ``table``: standing, with a table (a box) whose top is under a downward-facing sensor of an arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import bounding_radius, shape_points
from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.body import BodyKinematics
from kinesynth.synthesis.touch.teachers import watched_joints
from kinesynth.validation import FloatArray, check_count

__all__ = [
    "NONE",
    "SCENES",
    "Scene",
    "SkinReading",
    "contact_causes",
    "mixed_stream",
    "reach_contact",
]

#: Cause codes of ``SkinReading.causes``: the indices of ``TouchCauses.causes``, and NONE for no press.
SELF, ENVIRONMENT, USER, NONE = 0, 1, 2, -1
SCENES = ("standing", "self", "resting", "table")
POINT_RADIUS = 1e-4
#: How much of the joint range the upper body moves in ``standing`` and ``table`` scenes.
MOTION_FRACTION = 0.25
#: Tries at a self-contact (a sensor onto another link) before a reading falls back to standing.
SELF_ATTEMPTS = 6


@dataclass(frozen=True)
class Scene:
    """What a reading's environment is: the floor height (None: no floor) and the boxes."""

    floor_height: float | None
    boxes: tuple[tuple[FloatArray, FloatArray], ...] = ()


@dataclass(frozen=True)
class SkinReading:
    """One reading: the ``touch`` (S,), the true posture and base pose, the ``measured`` posture given to
    the classifier, the ``scene``, its kind, and the true cause of each sensor's press (S,) (codes
    SELF, ENVIRONMENT, USER, or NONE)."""

    touch: FloatArray
    posture: FloatArray
    base_pose: FloatArray | None
    measured: FloatArray
    scene: Scene
    kind: str
    causes: np.ndarray


class ContactGeometry:
    """Exact sensor-to-surface distances with coal (the ground truth of the module docstring)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.body = BodyKinematics(robot)
        self.objects = list(robot.collision_model.geometryObjects)
        partners: dict[int, set[int]] = {}
        for pair in robot.collision_model.collisionPairs:
            partners.setdefault(pair.first, set()).add(pair.second)
            partners.setdefault(pair.second, set()).add(pair.first)
        self.partners = [sorted(partners.get(int(g), ())) for g in robot.skin.geometry_ids]
        self.radii = np.array([bounding_radius(o.geometry) for o in self.objects])
        self.point = coal.Sphere(POINT_RADIUS)
        self.request = coal.DistanceRequest()

    def distance(self, shape: coal.CollisionGeometry, placement: FloatArray, point: FloatArray) -> float:
        result = coal.DistanceResult()
        frame = coal.Transform3s(placement[:3, :3], placement[:3, 3])
        here = coal.Transform3s(np.eye(3), point)
        return float(coal.distance(self.point, here, shape, frame, self.request, result)) + POINT_RADIUS

    def self_distance(
        self, sensor: int, points: FloatArray, placements: FloatArray, partners: list[int]
    ) -> float:
        """Distance from a sensor point to the nearest of ``partners`` (shape indices)."""
        return min(
            (self.distance(self.objects[h].geometry, placements[h], points[sensor]) for h in partners),
            default=np.inf,
        )

    def causes(
        self, q: FloatArray, base_pose: FloatArray | None, scene: Scene, press_depth: float
    ) -> np.ndarray:
        """The contact cause of each sensor (S,): SELF, ENVIRONMENT or NONE."""
        world = self.body.joints(q, base_pose)
        points, _ = self.body.skin(world)
        placements = self.body.shapes(world)
        out = np.full(len(points), NONE)
        centres = placements[:, :3, 3]
        for s in range(len(points)):
            reach = (
                np.linalg.norm(points[s] - centres[self.partners[s]], axis=1) - self.radii[self.partners[s]]
            )
            near = [h for h, r in zip(self.partners[s], reach, strict=True) if r <= press_depth]
            if self.self_distance(s, points, placements, near) <= press_depth:
                out[s] = SELF
        env = np.full(len(points), np.inf)
        if scene.floor_height is not None:
            env = points[:, 2] - scene.floor_height
        for center, extents in scene.boxes:
            box, frame = coal.Box(*(2.0 * extents)), np.eye(4)
            frame[:3, 3] = center
            env = np.minimum(env, [self.distance(box, frame, p) for p in points])
        out[(out == NONE) & (env <= press_depth)] = ENVIRONMENT
        return out


def contact_causes(
    robot: Robot, q: FloatArray, base_pose: FloatArray | None, scene: Scene, press_depth: float = 0.005
) -> np.ndarray:
    """The true contact cause (SELF, ENVIRONMENT or NONE) of each sensor of ``robot.skin`` (exact, coal)."""
    return ContactGeometry(robot).causes(q, base_pose, scene, press_depth)


def arm_joints(robot: Robot, sensor: int) -> np.ndarray:
    """Posture indices of the joints between the torso and a sensor's link (its chain, the first
    ``root_depth`` joints from the base left out): the joints that move the sensor's limb."""
    model = robot.model
    joint = model.frames[int(robot.skin.frame_ids[sensor])].parentJoint
    chain = []
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    actuated = {int(j): i for i, j in enumerate(robot.joint_ids)}
    indices = [actuated[j] for j in reversed(chain) if j in actuated]
    return np.array(indices[2:] if len(indices) > 4 else indices, dtype=int)


def reach_contact(
    robot: Robot,
    q: FloatArray,
    sensor: int,
    target: int,
    base_pose: FloatArray | None = None,
    geometry: ContactGeometry | None = None,
    tolerance: float = 0.005,
) -> tuple[FloatArray, float]:
    """A posture near ``q`` with sensor ``sensor``'s point on the surface of collision shape ``target``, no
    active pair overlapping by more than ``tolerance`` (least squares on the joints of the sensor's limb,
    within the limits: the gap and each overlap beyond the tolerance are residuals), and the exact gap
    left (m)."""
    geometry = geometry or ContactGeometry(robot)
    joints = arm_joints(robot, sensor)
    if not len(joints):
        raise InvalidInputError(f"sensor {sensor} sits on a link that no actuated joint moves")

    def posture(x: FloatArray) -> FloatArray:
        out = q.copy()
        out[joints] = x
        return out

    def gap(x: FloatArray) -> float:
        world = geometry.body.joints(posture(x), base_pose)
        points, _ = geometry.body.skin(world)
        return geometry.self_distance(sensor, points, geometry.body.shapes(world), [target])

    def residuals(x: FloatArray) -> FloatArray:
        pairs = robot.collision_distances(posture(x), 0.0, base_pose).distance
        return np.append(gap(x), np.maximum(-(pairs + tolerance), 0.0))

    lower, upper = robot.lower[joints], robot.upper[joints]
    start = np.clip(q[joints], lower + 1e-6, upper - 1e-6)
    fit = least_squares(residuals, start, bounds=(lower, upper), diff_step=1e-4, max_nfev=100)
    return posture(fit.x), gap(fit.x)


def lowest_point(robot: Robot, body: BodyKinematics, q: FloatArray, base_pose: FloatArray | None) -> float:
    """The height of the lowest vertex of the robot's collision shapes (round shapes by their radius)."""
    placements = body.shapes(body.joints(q, base_pose))
    lowest = np.inf
    for g, obj in enumerate(robot.collision_model.geometryObjects):
        geometry = obj.geometry
        if isinstance(geometry, coal.Sphere | coal.Capsule | coal.Cylinder):
            radius = float(geometry.radius) + float(getattr(geometry, "halfLength", 0.0))
            lowest = min(lowest, float(placements[g, 2, 3]) - radius)
            continue
        heights = shape_points(geometry) @ placements[g, 2, :3] + placements[g, 2, 3]
        lowest = min(lowest, float(heights.min()))
    return lowest


class StreamMaker:
    """Draws the readings of ``mixed_stream`` (one scene a reading)."""

    def __init__(
        self, robot: Robot, rng: np.random.Generator, press_depth: float, encoder_noise: float
    ) -> None:
        if not robot.has_floating_base or not robot.feet:
            raise InvalidInputError(
                f"mixed streams need a humanoid with feet (robot {robot.name!r} has none): they stand, "
                "sit and lie on the floor"
            )
        self.robot, self.rng = robot, rng
        self.press_depth, self.encoder_noise = press_depth, encoder_noise
        self.geometry = ContactGeometry(robot)
        self.standing = robot.posture("standing")
        skin = robot.skin
        self.arm_sensors = [s for s in range(len(skin)) if len(arm_joints(robot, s)) >= 4]
        self.upper = watched_joints(robot)

    def moved(self, q: FloatArray, joints: np.ndarray) -> FloatArray:
        robot, out = self.robot, q.copy()
        span = MOTION_FRACTION * (robot.upper[joints] - robot.lower[joints])
        out[joints] = np.clip(
            q[joints] + self.rng.uniform(-0.5, 0.5, len(joints)) * span,
            robot.lower[joints],
            robot.upper[joints],
        )
        return out

    def floor_scene(self, q: FloatArray, base: FloatArray | None) -> Scene:
        return Scene(lowest_point(self.robot, self.geometry.body, q, base))

    def scene(self, kind: str) -> tuple[FloatArray, FloatArray | None, Scene]:
        robot, rng = self.robot, self.rng
        base = robot.base_pose.copy()
        if kind == "standing":
            q = self.moved(self.standing, self.upper)
            return q, base, self.floor_scene(q, base)
        if kind == "self":
            return self.self_scene(base)
        if kind == "resting":
            return self.resting_scene(base)
        q = self.moved(self.standing, self.upper)
        points, normals = robot.skin_world(q, base)
        down = [s for s in self.arm_sensors if normals[s, 2] < -0.5] or self.arm_sensors
        sensor = int(rng.choice(down))
        extents = np.array([0.08, 0.08, 0.02])
        center = points[sensor] + np.append(rng.uniform(-0.03, 0.03, 2), -extents[2])
        floor = self.floor_scene(q, base).floor_height
        return q, base, Scene(floor, ((center, extents),))

    def resting_scene(self, base: FloatArray) -> tuple[FloatArray, FloatArray | None, Scene]:
        """Lying or sitting: a random sensor turned to face straight down and lowered onto the floor (z = 0),
        kept when no part of the body then goes through the floor by more than ``press_depth``."""
        robot, rng = self.robot, self.rng
        for _ in range(50):
            q = self.moved(self.standing, np.arange(robot.nq))
            sensor = int(rng.integers(len(robot.skin)))
            _, normals = robot.skin_world(q, base)
            turn = pin.Quaternion.FromTwoVectors(normals[sensor], np.array([0.0, 0.0, -1.0])).matrix()
            yaw = pin.rpy.rpyToMatrix(0.0, 0.0, rng.uniform(-np.pi, np.pi))
            rotation = yaw @ turn @ pin.XYZQUATToSE3(base).rotation
            pose = base.copy()
            pose[3:] = pin.Quaternion(rotation).coeffs()
            points, _ = robot.skin_world(q, pose)
            pose[2] -= points[sensor, 2]
            if lowest_point(robot, self.geometry.body, q, pose) >= -self.press_depth:
                return q, pose, Scene(0.0)
        q = self.moved(self.standing, self.upper)
        return q, base, self.floor_scene(q, base)

    def self_scene(self, base: FloatArray) -> tuple[FloatArray, FloatArray | None, Scene]:
        for _ in range(SELF_ATTEMPTS):
            sensor = int(self.rng.choice(self.arm_sensors))
            partners = self.geometry.partners[sensor]
            if not partners:
                continue
            q0 = self.moved(self.standing, self.upper)
            q, gap = reach_contact(
                self.robot, q0, sensor, int(self.rng.choice(partners)), base, self.geometry
            )
            through = self.robot.collision_distances(q, 0.0, base).min_distance < -self.press_depth
            if gap <= self.press_depth and not through:
                return q, base, self.floor_scene(q, base)
        q = self.moved(self.standing, self.upper)
        return q, base, self.floor_scene(q, base)

    def reading(self, kind: str) -> SkinReading:
        robot, rng = self.robot, self.rng
        q, base, scene = self.scene(kind)
        causes = self.geometry.causes(q, base, scene, self.press_depth)
        touch = np.where(causes != NONE, rng.uniform(0.2, 1.0, len(causes)), 0.0)
        free = np.flatnonzero(causes == NONE)
        if rng.random() < 0.7 and len(free):
            users = rng.choice(free, size=min(len(free), int(rng.integers(1, 4))), replace=False)
            touch[users] = rng.uniform(0.1, 1.0, len(users))
            causes[users] = USER
        measured = np.clip(q + rng.normal(0.0, self.encoder_noise, robot.nq), robot.lower, robot.upper)
        return SkinReading(touch, q, base, measured, scene, kind, causes)


def mixed_stream(
    robot: Robot,
    count: int,
    seed: int = 0,
    *,
    press_depth: float = 0.008,
    encoder_noise: float = 0.002,
    kinds: tuple[str, ...] = SCENES,
) -> list[SkinReading]:
    """``count`` readings of a humanoid, each from a scene drawn from ``kinds`` (module docstring)."""
    count = check_count(count, "count")
    unknown = [k for k in kinds if k not in SCENES]
    if unknown or not kinds:
        raise InvalidInputError(f"kinds must be scenes among {', '.join(SCENES)}, got {kinds!r}")
    rng = np.random.default_rng(check_count(seed, "seed", minimum=0))
    maker = StreamMaker(robot, rng, press_depth, encoder_noise)
    return [maker.reading(str(rng.choice(kinds))) for _ in range(count)]
