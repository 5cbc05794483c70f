"""`Robot`: a Pinocchio model with its convex collision model, actuated joints, limits, postures, skin.

Postures are 1-D arrays over the actuated joints (the 1-DOF joints of the model, in model order). A
floating base, when the model has one, is not part of a posture: it is held at ``robot.base_pose``
(standing on the floor) unless a call passes another base pose explicitly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from kinesynth import validation
from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import CollisionChecker, CollisionDistances, PairFilterReport, sweep_radii
from kinesynth.robots.skin import TactileSkin, build_skin

#: Default acceleration limit rule: a joint reaches its velocity limit in this time (s), that is
#: a_max = v_max / ACCELERATION_RISE_TIME. URDFs carry no acceleration limits; robots override it.
ACCELERATION_RISE_TIME = 0.2
#: Default jerk limit rule: a joint reaches its acceleration limit in this time (s), that is
#: j_max = a_max / JERK_RISE_TIME (rad/s³). URDFs carry no jerk limits; robots override it (panda).
JERK_RISE_TIME = 0.05


@dataclass(frozen=True)
class RobotInfo:
    """Where a robot came from and how it was set up."""

    name: str
    kind: str
    source: str
    urdf_path: str
    srdf_path: str | None
    pair_filter: PairFilterReport
    skin_count: int
    feet: tuple[str, ...] = ()


class Robot:
    """A loaded robot. Build it with ``kinesynth.load_robot``; instances are shared per process."""

    def __init__(
        self,
        model: pin.Model,
        collision_model: pin.GeometryModel,
        configurations: Mapping[str, np.ndarray],
        info: RobotInfo,
        velocity_override: Mapping[str, float] | None = None,
        acceleration_override: Mapping[str, float] | None = None,
        jerk_override: Mapping[str, float] | None = None,
    ) -> None:
        """``configurations``: named full configurations (base included); ``*_override``: per joint
        name, or ``"*"`` for every joint, a limit replacing the URDF's (velocity) or the default rule."""
        self.model = model
        self.collision_model = collision_model
        self.info = info
        self.name = info.name
        self.data = model.createData()
        actuated = actuated_joints(model)
        self.joint_ids = np.array(actuated, dtype=int)
        self.joint_names = [model.names[j] for j in actuated]
        self.q_index = np.array([model.joints[j].idx_q for j in actuated], dtype=int)
        self.v_index = np.array([model.joints[j].idx_v for j in actuated], dtype=int)
        self.lower = model.lowerPositionLimit[self.q_index].copy()
        self.upper = model.upperPositionLimit[self.q_index].copy()
        velocity = override(self.joint_names, model.velocityLimit[self.v_index], velocity_override)
        self.velocity_limit = velocity
        self.effort_limit = model.effortLimit[self.v_index].copy()
        self.acceleration_limit = override(
            self.joint_names, default_acceleration_limit(velocity), acceleration_override
        )
        self.jerk_limit = override(
            self.joint_names, np.asarray(self.acceleration_limit) / JERK_RISE_TIME, jerk_override
        )
        floating = model.joints[1].nq == 7 if model.njoints > 1 else False
        neutral = configurations["neutral"]
        self.base_pose = np.array(neutral[:7]) if floating else None
        self._postures = {name: np.array(q)[self.q_index] for name, q in configurations.items()}
        self._checker = CollisionChecker(model, collision_model)
        self._configuration_template = pin.neutral(model)
        self._fk_key: bytes | None = None
        for array in (
            self.lower,
            self.upper,
            self.velocity_limit,
            self.effort_limit,
            self.acceleration_limit,
            self.jerk_limit,
        ):
            array.setflags(write=False)

    # ----------------------------------------------------------------------------------- basics
    @property
    def nq(self) -> int:
        """Number of actuated joints (the length of a posture)."""
        return len(self.joint_names)

    @property
    def feet(self) -> tuple[str, ...]:
        """Frames of the soles (humanoids): the frames ``fixed_frames="feet"`` holds."""
        return self.info.feet

    @property
    def has_floating_base(self) -> bool:
        return self.base_pose is not None

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, {self.nq} joints, {len(self._checker.pairs)} collision pairs)"

    def joint_index(self, name: str) -> int:
        """Position of joint ``name`` in a posture."""
        validation.check_name(name, "name", what="joint name")
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InvalidInputError(
                f"robot {self.name!r} has no actuated joint {name!r}; joints are: {', '.join(self.joint_names)}"
            ) from None

    def check_posture(self, q: np.ndarray, what: str = "posture") -> np.ndarray:
        """``q`` as a float array of the right length, finite; raises naming ``what`` and what is wrong."""
        return validation.check_posture(q, self.joint_names, name=what, robot=self.name)

    def check_base_pose(self, base_pose: np.ndarray | None, what: str = "base_pose") -> np.ndarray | None:
        """``base_pose`` (x, y, z, qx, qy, qz, qw) checked (finite, unit quaternion), or None for the default.

        A fixed-base robot takes no base pose.
        """
        if base_pose is None:
            return None
        if not self.has_floating_base:
            raise InvalidInputError(
                f"robot {self.name!r} has a fixed base; {what} must be None, "
                f"got {validation.describe(base_pose)}"
            )
        return validation.check_base_pose(base_pose, what)

    def within_limits(self, q: np.ndarray, tolerance: float = 0.0) -> bool:
        """Whether posture ``q`` lies within the position limits widened by ``tolerance`` (≥ 0)."""
        q = self.check_posture(q, "q")
        tolerance = validation.check_nonnegative(tolerance, "tolerance")
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))

    # --------------------------------------------------------------------------------- postures
    @property
    def posture_names(self) -> list[str]:
        return sorted(self._postures)

    def posture(self, name: str) -> np.ndarray:
        """A named posture (a fresh copy): ``neutral`` always, ``standing`` on humanoids, SRDF states."""
        if not isinstance(name, str) or name not in self._postures:
            raise InvalidInputError(
                f"robot {self.name!r} has no posture {name!r}; known postures: {', '.join(self.posture_names)}"
            )
        return self._postures[name].copy()

    def to_configuration(self, q: np.ndarray, base_pose: np.ndarray | None = None) -> np.ndarray:
        """Full Pinocchio configuration for posture ``q``; the base at ``base_pose`` or the default."""
        q = self.check_posture(q, "q")
        pose = self.check_base_pose(base_pose)
        configuration = self._configuration_template.copy()
        configuration[self.q_index] = q
        if self.has_floating_base:
            configuration[:7] = self.base_pose if pose is None else pose
        return configuration

    # ------------------------------------------------------------------------------- kinematics
    def update_kinematics(self, q: np.ndarray, base_pose: np.ndarray | None = None) -> pin.Data:
        """Forward kinematics and frame placements for ``q`` into ``self.data`` (cached on ``q``)."""
        configuration = self.to_configuration(q, base_pose)
        key = configuration.tobytes()
        if key != self._fk_key:
            pin.framesForwardKinematics(self.model, self.data, configuration)
            self._fk_key = key
        return self.data

    def invalidate_kinematics(self) -> None:
        """Forget which configuration ``self.data`` holds: call after writing into ``self.data`` with
        Pinocchio directly (Jacobians, centre of mass), so that the next ``update_kinematics`` recomputes."""
        self._fk_key = None

    def frame_id(self, frame: str) -> int:
        """Pinocchio id of frame ``frame``."""
        validation.check_name(frame, "frame", what="frame name")
        if not self.model.existFrame(frame):
            raise InvalidInputError(f"robot {self.name!r} has no frame {frame!r}")
        return int(self.model.getFrameId(frame))

    def frame_placement(self, q: np.ndarray, frame: str, base_pose: np.ndarray | None = None) -> pin.SE3:
        """World placement of ``frame`` at posture ``q``."""
        frame_id = self.frame_id(frame)
        return self.update_kinematics(q, base_pose).oMf[frame_id].copy()

    def frame_position(self, q: np.ndarray, frame: str, base_pose: np.ndarray | None = None) -> np.ndarray:
        return self.frame_placement(q, frame, base_pose).translation.copy()

    def frame_jacobian(
        self,
        q: np.ndarray,
        frame: str,
        reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
        include_base: bool = False,
        base_pose: np.ndarray | None = None,
    ) -> np.ndarray:
        """Frame Jacobian (6, n): linear rows first; columns over actuated joints (and the base's six)."""
        validation.check_instance(reference, "reference", pin.ReferenceFrame, "a pinocchio.ReferenceFrame")
        include_base = validation.check_bool(include_base, "include_base")
        configuration = self.to_configuration(q, base_pose)
        jacobian = pin.computeFrameJacobian(
            self.model, self.data, configuration, self.frame_id(frame), reference
        )
        self._fk_key = None
        return jacobian if include_base else jacobian[:, self.v_index]

    def center_of_mass(self, q: np.ndarray, base_pose: np.ndarray | None = None) -> np.ndarray:
        """Centre of mass in the world (m)."""
        self._fk_key = None
        return pin.centerOfMass(self.model, self.data, self.to_configuration(q, base_pose)).copy()

    # -------------------------------------------------------------------------------- collision
    @property
    def collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """Link names of the active collision pairs, in the order of ``collision_distances``."""
        return self._checker.pair_names

    def collision_distances(
        self,
        q: np.ndarray,
        max_distance: float | None = None,
        base_pose: np.ndarray | None = None,
        known_bounds: np.ndarray | None = None,
        reference: CollisionDistances | None = None,
    ) -> CollisionDistances:
        """Signed distances, witness points and normals of every active pair at ``q``.

        A pair skips the narrow phase when a bound proves it at least ``max_distance`` away: its
        bounding spheres' gap, its ``known_bounds`` entry (proven lower bounds at ``q``, one per pair,
        for example from ``pair_sweep``), or its distance in ``reference`` (the distances at another
        posture) less how far the pair has moved since.
        """
        if max_distance is not None:
            max_distance = validation.check_real(max_distance, "max_distance", unit="m (or None)")
        if known_bounds is not None:
            known_bounds = self.check_known_bounds(known_bounds)
        if reference is not None and not isinstance(reference, CollisionDistances):
            raise InvalidInputError(
                f"reference must be a CollisionDistances of robot {self.name!r} or None, "
                f"got {type(reference).__name__}"
            )
        if reference is not None and (
            reference.pair_names is not self._checker.pair_names or reference.placements is None
        ):
            raise InvalidInputError(
                f"reference must be distances of robot {self.name!r} returned by collision_distances"
            )
        data = self.update_kinematics(q, base_pose)
        return self._checker.distances(data, max_distance, known_bounds, reference)

    def check_known_bounds(self, known_bounds: np.ndarray) -> np.ndarray:
        """``known_bounds`` as (P,) lower bounds, one per active pair: real, no NaN, -inf when unknown."""
        pairs = len(self._checker.pairs)
        bounds = validation.check_array(known_bounds, "known_bounds", shape=(pairs,), finite=False)
        if np.isnan(bounds).any() or np.isposinf(bounds).any():
            raise InvalidInputError(
                f"known_bounds must be {pairs} lower bounds (one per collision pair, -inf when unknown), "
                f"with no NaN or +inf; got {validation.describe(known_bounds)}"
            )
        return bounds

    @cached_property
    def reference_clearance(self) -> np.ndarray:
        """Per active pair, its smallest distance over the named postures (m).

        Some pairs sit closer than a typical safety margin by design (a shoulder link beside the
        torso); projections cap a pair's margin at this clearance so the robot's own postures stay
        feasible.
        """
        distances = [d.distance for d in self._named_distances.values()]
        return np.min(distances, axis=0) if distances else np.zeros(0)

    @cached_property
    def clearest_posture(self) -> str:
        """The named posture with the largest minimum clearance (a safe place to start from)."""
        return max(self.posture_names, key=lambda name: self._named_distances[name].min_distance)

    @cached_property
    def _named_distances(self) -> dict[str, CollisionDistances]:
        """Exact distances of every pair at each named posture."""
        return {name: self.collision_distances(self._postures[name]) for name in self.posture_names}

    @cached_property
    def pair_sweep(self) -> np.ndarray:
        """(nq, P): a bound on how much each active pair's distance can change per radian of each joint,
        whatever the posture: |Δd| ≤ |Δq| @ pair_sweep. Only joints between the two bodies count."""
        per_geometry = sweep_radii(self.model, self.collision_model, self._checker.radii, self.joint_ids)
        first, second = per_geometry[:, self._checker.pairs[:, 0]], per_geometry[:, self._checker.pairs[:, 1]]
        # A joint above both bodies moves them together: it cannot change their distance.
        common = (first > 0) & (second > 0)
        return np.where(common, 0.0, first + second)

    def pair_margins(self, margin: float) -> np.ndarray:
        """The safety margin applied to each active pair: ``margin``, capped at its reference clearance."""
        margin = validation.check_nonnegative(margin, "margin", unit="m")
        return np.minimum(margin, self.reference_clearance)

    # ------------------------------------------------------------------------------------- skin
    @cached_property
    def skin(self) -> TactileSkin:
        """Tactile sensors on the collision hulls (count set per robot in the registry)."""
        return build_skin(self.model, self.collision_model, self.info.skin_count)

    def skin_world(self, q: np.ndarray, base_pose: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World positions and outward normals (S, 3) of every tactile sensor at ``q``."""
        return self.skin.world(self.update_kinematics(q, base_pose))


def default_acceleration_limit(velocity_limit: np.ndarray) -> np.ndarray:
    """Acceleration limits when the model has none: v_max / ACCELERATION_RISE_TIME."""
    return np.asarray(velocity_limit, dtype=float) / ACCELERATION_RISE_TIME


def actuated_joints(model: pin.Model) -> list[int]:
    """Ids of the 1-DOF joints of ``model`` (a free-flyer root is not actuated)."""
    return [j for j in range(1, model.njoints) if model.joints[j].nq == 1 and model.joints[j].nv == 1]


def override(names: list[str], values: np.ndarray, overrides: Mapping[str, float] | None) -> np.ndarray:
    """``values`` with entries replaced per joint name (or ``"*"`` for all)."""
    out = np.array(values, dtype=float)
    for i, joint in enumerate(names):
        if overrides:
            out[i] = overrides.get(joint, overrides.get("*", out[i]))
    return out


def check_robot(value: object, name: str = "robot") -> Robot:
    """``value`` if it is a :class:`Robot` (from ``ks.load_robot``); a clear error otherwise."""
    return validation.check_instance(value, name, Robot, "a Robot from ks.load_robot(name or URDF path)")
