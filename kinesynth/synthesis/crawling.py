"""Crawling in MuJoCo: the objective a CPG is tuned on (slides, part 2, "Applications — humanoid robot").

The slides tune a CPG network's parameters with the one-bit rule to maximise a humanoid's crawling speed.
This module builds that objective from the project's own robot models.

Robot: g1 (``PRESETS``). iCub, the classic crawling robot, is not preset: under its convex collision
hulls the root link's hull meets the left thigh's hull beyond about 0.5 rad of hip flexion, so no
collision-free hands-and-knees posture exists for it in this model (a coarser hull set, not the robot).

Physics model (every choice stated):

- **Bodies** come from the robot's Pinocchio model, one MuJoCo body per joint, placed at the joint's
  placement, with the model's masses, centres of mass and inertia tensors (bodies lighter than
  ``MIN_MASS`` get ``MIN_MASS`` and a small isotropic inertia, since MuJoCo needs them positive). The
  floating base is a free joint. Joint axes are the Pinocchio joints' axes; ranges are the robot's
  position limits (enforced by MuJoCo as joint limits).
- **Geometry and contacts** are the robot's convex collision hulls ("enclosing convex polyhedra", the same
  shapes the projections use; no ``package://`` mesh is read), given to MuJoCo as inline meshes (boxes,
  spheres, cylinders and capsules as primitives). Only robot–floor contacts are simulated (robot geoms
  ``contype=1 conaffinity=0``, floor ``contype=0 conaffinity=1``): self-collision is the projection's job
  (``project_cycle``, with the self-collision margin), not the physics'. Floor: a plane at z = 0, friction
  ``FRICTION`` (sliding, torsional, rolling), MuJoCo's default soft-contact parameters, pyramidal cones,
  ``condim=3``.
- **Actuators**: one position servo per actuated joint, torque saturated at the robot's effort limit,
  stiffness kpᵢ = effortᵢ / ``SATURATION_ERROR`` (the servo reaches its effort limit at that position
  error), critically damped (MuJoCo's ``dampratio=1``), joint armature ``ARMATURE`` (reflected rotor
  inertia) and passive damping ``JOINT_DAMPING``.
- **Integration**: ``TIMESTEP`` (2 ms), MuJoCo's ``implicitfast`` integrator, gravity 9.81 m/s². Measured
  on four gaits: 1 ms changes the speeds by at most 0.005 m/s; 4 ms by up to 0.02 m/s (20 % of a fast
  gait), so the step stays at 2 ms (1,750 steps per evaluation; the steps dominate its cost).
- **Initial posture** (``crawling_posture``): hands and knees. The robot's preset (``PRESETS``) sets the
  knees flexed 90°, hips flexed 0.9 rad, arms forward (pointing down once the body is prone), shoulder
  and hip roll 0.4 and 0.35 rad: on g1's hulls, the hip roll link stays within 1.7 cm of the pelvis
  contour over the whole hip pitch range (the two are nearly coaxial), so the 1 cm margin forbids hip
  flexion beyond about 1.06 rad, and the shoulder roll link is within 1 cm of the torso below 0.2 rad of
  roll; the preset sits inside those bounds by more than the untuned amplitudes, so that the projection
  leaves the untuned gait unchanged (a preset at their edge had it clip 0.3 rad off the hip swing). The
  base is pitched
  about the robot's lateral axis until the lowest points of the hand hulls and of the knee hulls are at the
  same height, and lowered until they touch the floor (bisection on the pitch, exact heights from the hull
  vertices). The robot then settles for ``settle`` seconds while the servos move from that posture to the
  gait's first sample (linearly).
- **Objective** (``CrawlingObjective``): the forward speed of the torso (the root body), (xₜ − x₀)·e / T
  over the horizon T after settling, e the horizontal direction from knees to hands in the initial posture;
  m/s, larger is better. A gait is one period of a CPG's output, projected to a closed collision-free cycle
  (``project_cycle``) and repeated over the horizon; servo targets are linearly interpolated between samples.
- **Gait** (``CrawlingGait``): eight Hopf oscillators in the ``homologous`` structure, two per limb (limb
  pitch and roll: shoulder pitch/roll, hip pitch/roll), limbs in the order left arm, right arm, left leg,
  right leg; qᵢ = offsetᵢ + aᵢ xᵢ with μ = 1 (so aᵢ is the amplitude in rad). Tuned parameters:
  the frequency (Hz), the eight amplitudes (rad) and seven phases (rad, oscillator 0 fixed at 0), all
  within ``CrawlingGait.bounds``; a tuner sees them scaled to [0, 1]. Signs: a growing pitch output moves
  a hand or a knee backward (towards the feet) on both sides and both girdles; a growing roll output
  abducts (the right side's roll axes mirror the left's).
- **Untuned gait** (``DEFAULT_GAIT``): a lateral-sequence crawl, each leg π/4 ahead of the arm on its own
  side, sides in anti-phase, 0.75 Hz; about 0.09 m/s forward, unchanged by the projection. Trot-like
  patterns (each arm in phase with the opposite leg), tried with the roll at every quarter-period lag,
  drift *backward* in this model (−0.03 to −0.24 m/s at 0.6 Hz and the same amplitudes, also with
  near-vertical thighs), so the trot is not the default: a pitch swing of the knees, first order in the
  knee height with the thighs inclined, loads the flexing (forward-moving) knee.
- **Cost**: the objective keeps the last ``CYCLE_CACHE`` cycles by parameter values; a cycle already
  clear of the limits and margins skips the projection's QP (``project_cycle``: the closest feasible
  cycle is itself), so the cost is the MuJoCo steps plus one distance check per cycle sample.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

import cma
import coal
import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import shape_points
from kinesynth.robots.model import Robot
from kinesynth.solvers.klinokinesis import KlinokinesisResult, klinokinesis_maximize
from kinesynth.solvers.posture import project_posture
from kinesynth.synthesis.cpg import HopfNetwork, PeriodicProjection, project_cycle
from kinesynth.trajectory import Trajectory
from kinesynth.validation import check_array, check_count, check_nonnegative, check_positive

__all__ = [
    "PRESETS",
    "CrawlingGait",
    "CrawlingObjective",
    "CrawlingPreset",
    "CrawlingSimulation",
    "Rollout",
    "Tuning",
    "crawling_posture",
    "mjcf",
    "tune_gait",
    "tune_gait_cma",
]

FloatArray = NDArray[np.float64]

TIMESTEP = 0.002
FRICTION = (1.0, 0.005, 0.0001)
SATURATION_ERROR = 0.2
ARMATURE = 0.01
JOINT_DAMPING = 0.1
MIN_MASS = 1e-3
MIN_INERTIA = 1e-6
GRAVITY = 9.81
#: Cycles ``CrawlingObjective`` keeps (by parameter values) so that a revisited point is not projected again.
CYCLE_CACHE = 256


# ------------------------------------------------------------------------------------------- presets
@dataclass(frozen=True)
class CrawlingPreset:
    """How one robot crawls: its hands-and-knees joint angles, support links and gait joints."""

    posture: dict[str, float]
    hands: tuple[str, ...]
    knees: tuple[str, ...]
    lateral_axis: tuple[float, float, float]
    pitch_guess: float
    gait_joints: tuple[str, ...]
    mirror: dict[str, float] = field(default_factory=dict)

    def sign(self, joint: str) -> float:
        """+1, or −1 for a right-side joint whose axis mirrors its left twin's (see ``mirrored``)."""
        for name, value in self.mirror.items():
            if joint == f"right_{name}":
                return value
        return 1.0


def mirrored(values: dict[str, float], sign: dict[str, float]) -> dict[str, float]:
    """Left joint angles ``left_<joint>`` copied to ``right_<joint>`` (times ``sign[joint]``, default 1)."""
    out = {f"left_{joint}": value for joint, value in values.items()}
    out |= {f"right_{joint}": sign.get(joint, 1.0) * value for joint, value in values.items()}
    return out


#: G1's roll and yaw axes are mirrored between its sides (the same angle abducts one side, adducts the other).
G1_MIRROR = {
    "hip_roll_joint": -1.0,
    "shoulder_roll_joint": -1.0,
    "hip_yaw_joint": -1.0,
    "shoulder_yaw_joint": -1.0,
}

PRESETS: dict[str, CrawlingPreset] = {
    "g1": CrawlingPreset(
        posture=mirrored(
            {
                "hip_pitch_joint": -0.9,
                "hip_roll_joint": 0.35,
                "knee_joint": 1.57,
                "shoulder_pitch_joint": -1.4,
                "shoulder_roll_joint": 0.4,
                "elbow_joint": 1.2,
            },
            G1_MIRROR,
        ),
        hands=("left_rubber_hand", "right_rubber_hand"),
        knees=("left_knee_link", "right_knee_link"),
        lateral_axis=(0.0, 1.0, 0.0),
        pitch_guess=np.pi / 2,
        gait_joints=tuple(
            f"{side}_{joint}"
            for limb in (
                ("shoulder_pitch_joint", "shoulder_roll_joint"),
                ("hip_pitch_joint", "hip_roll_joint"),
            )
            for side in ("left", "right")
            for joint in limb
        ),
        mirror=G1_MIRROR,
    ),
}


# ------------------------------------------------------------------------------------------- MJCF
def numbers(values: ArrayLike) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    quat = pin.Quaternion(rotation)
    return np.array([quat.w, quat.x, quat.y, quat.z])


def joint_axis(model: pin.Model, joint: int) -> tuple[str, np.ndarray]:
    """MuJoCo joint type and axis (in the joint frame) of a 1-DOF Pinocchio joint, from its motion subspace."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    subspace = np.asarray(data.joints[joint].S).reshape(6)
    linear, angular = subspace[:3], subspace[3:]
    if np.linalg.norm(angular) > 1e-9:
        return "hinge", angular / np.linalg.norm(angular)
    return "slide", linear / np.linalg.norm(linear)


def add_inertial(body: ET.Element, inertia: pin.Inertia) -> None:
    mass = float(inertia.mass)
    if mass < MIN_MASS:
        ET.SubElement(body, "inertial", pos=numbers(inertia.lever), mass=numbers([MIN_MASS]),
                      diaginertia=numbers([MIN_INERTIA] * 3))  # fmt: skip
        return
    tensor = np.asarray(inertia.inertia)
    values = np.linalg.eigvalsh(tensor)
    tensor = tensor + np.eye(3) * max(MIN_INERTIA - values.min(), 0.0)
    full = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
    ET.SubElement(
        body, "inertial", pos=numbers(inertia.lever), mass=numbers([mass]), fullinertia=numbers(full)
    )


def add_geometry(body: ET.Element, asset: ET.Element, obj: pin.GeometryObject, index: int) -> None:
    """One collision geometry of the robot as a MuJoCo geom (a convex hull becomes an inline mesh)."""
    geometry = obj.geometry
    placement = obj.placement
    attributes = {
        "name": obj.name,
        "pos": numbers(placement.translation),
        "quat": numbers(quaternion_wxyz(placement.rotation)),
        "contype": "1",
        "conaffinity": "0",
        "condim": "3",
        "friction": numbers(FRICTION),
        "group": "1",
    }
    if isinstance(geometry, coal.Sphere):
        attributes |= {"type": "sphere", "size": numbers([geometry.radius])}
    elif isinstance(geometry, coal.Cylinder | coal.Capsule):
        kind = "cylinder" if isinstance(geometry, coal.Cylinder) else "capsule"
        attributes |= {"type": kind, "size": numbers([geometry.radius, geometry.halfLength])}
    elif isinstance(geometry, coal.Box):
        attributes |= {"type": "box", "size": numbers(geometry.halfSide)}
    else:
        mesh = f"hull_{index}"
        ET.SubElement(asset, "mesh", name=mesh, vertex=numbers(shape_points(geometry)))
        attributes |= {"type": "mesh", "mesh": mesh}
    ET.SubElement(body, "geom", attributes)


def mjcf(robot: Robot, timestep: float = TIMESTEP) -> str:
    """The MJCF text of ``robot`` on a floor (see the module docstring for every modelling choice).

    Body and joint names are the Pinocchio joint names; there is one position actuator per actuated joint,
    in ``robot.joint_names`` order.
    """
    timestep = check_positive(timestep, "timestep", unit="s")
    model = robot.model
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", boundmass=numbers([MIN_MASS]))
    ET.SubElement(root, "option", timestep=numbers([timestep]), integrator="implicitfast",
                  gravity=numbers([0, 0, -GRAVITY]), cone="pyramidal")  # fmt: skip
    ET.SubElement(root, "default").append(
        ET.Element("joint", armature=numbers([ARMATURE]), damping=numbers([JOINT_DAMPING]))
    )
    asset = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", name="floor", type="plane", size="50 50 0.1", contype="0", conaffinity="1",
                  friction=numbers(FRICTION), condim="3")  # fmt: skip
    bodies: dict[int, ET.Element] = {0: world}
    for j in range(1, model.njoints):
        placement = model.jointPlacements[j]
        body = ET.SubElement(bodies[model.parents[j]], "body", name=model.names[j],
                             pos=numbers(placement.translation),
                             quat=numbers(quaternion_wxyz(placement.rotation)))  # fmt: skip
        bodies[j] = body
        add_inertial(body, model.inertias[j])
        if model.joints[j].nq == 7:
            ET.SubElement(body, "freejoint", name=model.names[j])
        else:
            kind, axis = joint_axis(model, j)
            i = robot.joint_index(model.names[j])
            ET.SubElement(body, "joint", name=model.names[j], type=kind, axis=numbers(axis), limited="true",
                          range=numbers([robot.lower[i], robot.upper[i]]))  # fmt: skip
    for index, obj in enumerate(robot.collision_model.geometryObjects):
        add_geometry(bodies[obj.parentJoint], asset, obj, index)
    actuators = ET.SubElement(root, "actuator")
    for i, name in enumerate(robot.joint_names):
        effort = float(robot.effort_limit[i])
        ET.SubElement(actuators, "position", name=name, joint=name, kp=numbers([effort / SATURATION_ERROR]),
                      dampratio="1", forcelimited="true", forcerange=numbers([-effort, effort]))  # fmt: skip
    return ET.tostring(root, encoding="unicode")


# -------------------------------------------------------------------------------- initial posture
def lowest_point(robot: Robot, q: np.ndarray, base: np.ndarray, links: tuple[str, ...] | None) -> float:
    """Lowest z (m) of the collision hulls attached to the joints of frames ``links`` (None: every hull)."""
    data = robot.update_kinematics(q, base)
    joints = (
        None if links is None else {robot.model.frames[robot.frame_id(link)].parentJoint for link in links}
    )
    lowest = np.inf
    for obj in robot.collision_model.geometryObjects:
        if joints is None or obj.parentJoint in joints:
            lowest = min(lowest, lowest_z(obj.geometry, data.oMi[obj.parentJoint] * obj.placement))
    return lowest


def lowest_z(geometry: coal.CollisionGeometry, placement: pin.SE3) -> float:
    """Lowest world z of one placed shape (exact for hulls, boxes, spheres, cylinders and capsules)."""
    centre = float(placement.translation[2])
    tilt = abs(float(placement.rotation[2, 2]))  # |z component of the shape's axis|
    if isinstance(geometry, coal.Sphere):
        return centre - float(geometry.radius)
    if isinstance(geometry, coal.Capsule):
        return centre - float(geometry.halfLength) * tilt - float(geometry.radius)
    if isinstance(geometry, coal.Cylinder):
        return (
            centre
            - float(geometry.halfLength) * tilt
            - float(geometry.radius) * np.sqrt(max(1 - tilt**2, 0.0))
        )
    points = shape_points(geometry) @ placement.rotation.T + placement.translation
    return float(points[:, 2].min())


def pitched_base(axis: np.ndarray, pitch: float, height: float) -> np.ndarray:
    quat = pin.Quaternion(pin.AngleAxis(pitch, axis).toRotationMatrix())
    return np.array([0.0, 0.0, height, quat.x, quat.y, quat.z, quat.w])


def crawling_posture(
    robot: Robot, preset: CrawlingPreset | None = None, margin: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """The hands-and-knees posture (actuated joints) and base pose (x, y, z, qx, qy, qz, qw) of ``robot``.

    Joints the preset does not name stay at the neutral posture; the posture is then made feasible
    (``project_posture`` with ``margin``: limits, self-collision). The base pitch about the preset's
    lateral axis is the root, nearest the preset's guess (within ±0.6 rad), of "hands as low as knees";
    the base height puts both on the floor.
    """
    preset = preset_of(robot) if preset is None else preset
    q = robot.posture("neutral")
    for name, value in preset.posture.items():
        q[robot.joint_index(name)] = value
    q = project_posture(robot, np.clip(q, robot.lower, robot.upper), margin=margin).q
    axis = np.asarray(preset.lateral_axis, dtype=float)

    def level(pitch: float) -> float:
        base = pitched_base(axis, pitch, 0.0)
        return lowest_point(robot, q, base, preset.hands) - lowest_point(robot, q, base, preset.knees)

    grid = preset.pitch_guess + np.linspace(-0.6, 0.6, 25)
    values = np.array([level(p) for p in grid])
    crossings = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    if not len(crossings):
        raise InvalidInputError(
            f"robot {robot.name!r}: no base pitch near {preset.pitch_guess:.2f} rad levels hands and knees"
        )
    k = crossings[np.argmin(np.abs(grid[crossings] - preset.pitch_guess))]
    pitch = brentq(level, grid[k], grid[k + 1], xtol=1e-10)
    base = pitched_base(axis, pitch, 0.0)
    base[2] = -lowest_point(robot, q, base, None)
    return q, base


def preset_of(robot: Robot) -> CrawlingPreset:
    if robot.name not in PRESETS:
        raise InvalidInputError(
            f"no crawling preset for robot {robot.name!r}; presets exist for: {', '.join(PRESETS)} "
            "(or pass a CrawlingPreset)"
        )
    if not robot.has_floating_base:
        raise InvalidInputError(f"robot {robot.name!r} has a fixed base; crawling needs a floating base")
    return PRESETS[robot.name]


# ------------------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class Rollout:
    """One simulation: ``times`` (S,) s from the start, ``base`` (S, 7) root poses (x, y, z, qx, qy, qz, qw),
    ``joints`` (S, n) actuated joint angles (robot order); ``start`` the sample where the gait began;
    ``speed`` the forward torso speed (m/s) from ``start`` to the end."""

    times: FloatArray
    base: FloatArray
    joints: FloatArray
    start: int
    speed: float


class CrawlingSimulation:
    """The MuJoCo model of ``robot`` on the floor, reset to the hands-and-knees posture for every run."""

    def __init__(
        self,
        robot: Robot,
        preset: CrawlingPreset | None = None,
        timestep: float = TIMESTEP,
        posture: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        """``posture``: the initial (joint posture, base pose); default ``crawling_posture``."""
        self.robot = robot
        self.preset = preset_of(robot) if preset is None else preset
        self.xml = mjcf(robot, timestep)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.q0, self.base0 = crawling_posture(robot, self.preset) if posture is None else posture
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in robot.joint_names]
        self.qpos_index = self.model.jnt_qposadr[ids]
        self.root = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, robot.model.names[1])
        root_address = self.model.jnt_qposadr[self.root]
        self.base_index = np.arange(root_address, root_address + 7)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @cached_property
    def forward(self) -> np.ndarray:
        """Unit horizontal direction from the knees to the hands in the initial posture."""
        hands = np.mean(
            [self.robot.frame_position(self.q0, f, self.base0) for f in self.preset.hands], axis=0
        )
        knees = np.mean(
            [self.robot.frame_position(self.q0, f, self.base0) for f in self.preset.knees], axis=0
        )
        direction = (hands - knees) * np.array([1.0, 1.0, 0.0])
        return direction / np.linalg.norm(direction)

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        qpos = self.data.qpos
        qpos[self.base_index[:3]] = self.base0[:3]
        qpos[self.base_index[3:]] = self.base0[[6, 3, 4, 5]]  # MuJoCo: w, x, y, z
        qpos[self.qpos_index] = self.q0
        self.data.ctrl[:] = self.q0
        mujoco.mj_forward(self.model, self.data)

    def base_pose(self) -> np.ndarray:
        """The root's pose now (x, y, z, qx, qy, qz, qw)."""
        qpos = self.data.qpos[self.base_index]
        return np.concatenate([qpos[:3], qpos[[4, 5, 6, 3]]])

    def run(self, targets: FloatArray, start: int, record_every: int = 1) -> Rollout:
        """From the initial posture, servo targets ``targets`` (S, n), one row per physics step; the speed
        is measured from step ``start`` on. States are recorded every ``record_every`` steps."""
        self.reset()
        times, bases, joints = [], [], []
        begin = None
        for step, target in enumerate(targets):
            if step == start:
                begin = self.data.qpos[self.base_index[:3]].copy()
            if step % record_every == 0:
                times.append(step * self.timestep)
                bases.append(self.base_pose())
                joints.append(self.data.qpos[self.qpos_index].copy())
            self.data.ctrl[:] = target
            mujoco.mj_step(self.model, self.data)
        end = self.data.qpos[self.base_index[:3]]
        duration = (len(targets) - start) * self.timestep
        speed = float((end - begin) @ self.forward / duration) if begin is not None and duration > 0 else 0.0
        return Rollout(np.array(times), np.array(bases), np.array(joints), start // record_every, speed)


# ------------------------------------------------------------------------------------------------ gait
@dataclass(frozen=True)
class GaitBounds:
    frequency: tuple[float, float] = (0.3, 1.2)
    amplitude: tuple[float, float] = (0.0, 0.5)
    phase: tuple[float, float] = (-np.pi, np.pi)


@dataclass(frozen=True)
class DefaultGait:
    """The untuned crawl (see ``CrawlingGait.initial_parameters``): frequency (Hz), amplitudes (rad),
    the roll's phase relative to its limb's pitch and the legs' lead on the ipsilateral arms (rad)."""

    frequency: float = 0.75
    arm_pitch: float = 0.3
    arm_roll: float = 0.15
    leg_pitch: float = 0.12
    leg_roll: float = 0.1
    arm_roll_lag: float = 0.0
    leg_roll_lag: float = -np.pi / 2
    leg_lead: float = np.pi / 4


DEFAULT_GAIT = DefaultGait()


@dataclass
class CrawlingGait:
    """A crawling CPG: eight Hopf oscillators (two per limb) in the homologous structure, see the module
    docstring. ``parameters`` vectors are [frequency (Hz), amplitudes (8, rad), phases of oscillators 1..7 (rad)]."""

    robot: Robot
    preset: CrawlingPreset
    coupling: float = 0.25
    gamma: float = 10.0
    rate_hz: float = 50.0
    margin: float = 0.01
    bounds: GaitBounds = field(default_factory=GaitBounds)

    @property
    def n(self) -> int:
        return len(self.preset.gait_joints)

    @property
    def dimension(self) -> int:
        return 1 + self.n + self.n - 1

    def initial_parameters(self) -> FloatArray:
        """The untuned gait (``DEFAULT_GAIT``): a lateral-sequence crawl at 0.75 Hz, each leg a quarter of
        π (1/8 period) ahead of the arm on its side, the two sides in anti-phase (left leg, left arm, right
        leg, right arm); arm pitch ±0.3 rad with its roll in phase, hip pitch ±0.12 rad with its roll a
        quarter period behind (roll ±0.15 rad on the arms, ±0.1 rad on the legs)."""
        g = DEFAULT_GAIT
        # limbs: left arm, right arm, left leg, right leg
        pitch = np.array([0.0, np.pi, g.leg_lead, np.pi + g.leg_lead])
        roll = np.array([g.arm_roll_lag, g.arm_roll_lag, g.leg_roll_lag, g.leg_roll_lag])
        phases = np.column_stack([pitch, pitch + roll]).ravel()
        amplitudes = np.repeat([[g.arm_pitch, g.arm_roll], [g.leg_pitch, g.leg_roll]], 2, axis=0).ravel()
        return np.concatenate([[g.frequency], amplitudes, wrap_phase(phases[1:])])

    def lower_upper(self) -> tuple[FloatArray, FloatArray]:
        b = self.bounds
        lower = np.concatenate(
            [[b.frequency[0]], np.full(self.n, b.amplitude[0]), np.full(self.n - 1, b.phase[0])]
        )
        upper = np.concatenate(
            [[b.frequency[1]], np.full(self.n, b.amplitude[1]), np.full(self.n - 1, b.phase[1])]
        )
        return lower, upper

    def to_unit(self, parameters: ArrayLike) -> FloatArray:
        lower, upper = self.lower_upper()
        return (self.check(parameters) - lower) / (upper - lower)

    def from_unit(self, z: ArrayLike) -> FloatArray:
        """Parameters from a point of [0, 1]^d (clipped into it)."""
        lower, upper = self.lower_upper()
        z = np.clip(check_array(z, "z", shape=(self.dimension,)), 0.0, 1.0)
        return lower + z * (upper - lower)

    def check(self, parameters: ArrayLike) -> FloatArray:
        p = check_array(parameters, "parameters", shape=(self.dimension,))
        lower, upper = self.lower_upper()
        bad = np.flatnonzero((p < lower - 1e-12) | (p > upper + 1e-12))
        if len(bad):
            i = int(bad[0])
            raise InvalidInputError(f"parameters[{i}] = {p[i]!r} is outside [{lower[i]:.4g}, {upper[i]:.4g}]")
        return p

    @cached_property
    def posture(self) -> tuple[FloatArray, FloatArray]:
        """The hands-and-knees posture and base pose (``crawling_posture``)."""
        return crawling_posture(self.robot, self.preset)

    def network(self, parameters: ArrayLike) -> HopfNetwork:
        p = self.check(parameters)
        phases = np.concatenate([[0.0], p[1 + self.n :]])
        return HopfNetwork("homologous", self.n, 1.0, 2 * np.pi * p[0], gamma=self.gamma, coupling=self.coupling,
                           phases=phases, limbs=4)  # fmt: skip

    def cycle(self, parameters: ArrayLike) -> Trajectory:
        """One period of the CPG's joint trajectory (all robot joints, the others at the crawl posture)."""
        p = self.check(parameters)
        states = self.network(p).limit_cycle(self.rate_hz, settle=2.0 / p[0], substeps=2)
        q0 = self.posture[0]
        signs = np.array([self.preset.sign(joint) for joint in self.preset.gait_joints])
        offsets = [q0[self.robot.joint_index(j)] for j in self.preset.gait_joints]
        traj = states.to_trajectory(
            self.robot, self.preset.gait_joints, offsets, p[1 : 1 + self.n] * signs, self.rate_hz, q0
        )
        positions = traj.positions.copy()
        positions[-1] = positions[0]  # the last state repeats the first up to the locking error
        return Trajectory(traj.times, positions, traj.joint_names)

    def projected_cycle(self, parameters: ArrayLike) -> PeriodicProjection:
        return project_cycle(self.robot, self.cycle(parameters), self.margin)


def wrap_phase(angle: ArrayLike) -> FloatArray:
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


# ----------------------------------------------------------------------------------------- objective
class CrawlingObjective:
    """Forward torso speed (m/s) of a crawling gait: ``objective(parameters)``; see the module docstring.

    ``horizon`` s of gait after ``settle`` s of settling; ``project``: whether the CPG's cycle goes through
    ``project_cycle`` first (the slides' collision prevention; on by default).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        horizon: float = 3.0,
        settle: float = 0.5,
        project: bool = True,
        gait: CrawlingGait | None = None,
        timestep: float = TIMESTEP,
    ) -> None:
        self.gait = CrawlingGait(robot, preset_of(robot)) if gait is None else gait
        self.simulation = CrawlingSimulation(robot, self.gait.preset, timestep, self.gait.posture)
        self.horizon = check_positive(horizon, "horizon", unit="s")
        self.settle = check_nonnegative(settle, "settle", unit="s")
        self.project = bool(project)
        self.evaluations = 0
        self.cycles: OrderedDict[bytes, Trajectory] = OrderedDict()

    @property
    def dimension(self) -> int:
        return self.gait.dimension

    def gait_cycle(self, parameters: ArrayLike) -> Trajectory:
        """The (projected) cycle of ``parameters``; the last ``CYCLE_CACHE`` are kept, keyed by the exact
        parameter values (a tuner clipped to the box's faces revisits points)."""
        p = self.gait.check(parameters)
        key = p.tobytes()
        if key in self.cycles:
            self.cycles.move_to_end(key)
            return self.cycles[key]
        cycle = self.gait.projected_cycle(p).trajectory if self.project else self.gait.cycle(p)
        self.cycles[key] = cycle
        if len(self.cycles) > CYCLE_CACHE:
            self.cycles.popitem(last=False)
        return cycle

    def targets(self, cycle: Trajectory) -> tuple[FloatArray, int]:
        """Servo targets for every physics step: settling ramp, then the cycle repeated; and the gait's first step."""
        dt = self.simulation.timestep
        settle_steps = round(self.settle / dt)
        gait_steps = round(self.horizon / dt)
        period = cycle.duration
        phase = np.mod(np.arange(gait_steps) * dt, period)
        gait = cycle.at(np.minimum(cycle.start_time + phase, cycle.end_time))
        ramp = np.linspace(0.0, 1.0, settle_steps)[:, None]
        settling = (1 - ramp) * self.simulation.q0 + ramp * gait[0]
        return np.vstack([settling, gait]), settle_steps

    def rollout(self, parameters: ArrayLike, record_every: int = 1) -> Rollout:
        targets, start = self.targets(self.gait_cycle(parameters))
        return self.simulation.run(targets, start, check_count(record_every, "record_every"))

    def __call__(self, parameters: ArrayLike) -> float:
        self.evaluations += 1
        return self.rollout(parameters, record_every=10**9).speed

    def unit(self, z: ArrayLike) -> float:
        """The objective at the parameters ``gait.from_unit(z)`` (z in [0, 1]^d, clipped)."""
        return self(self.gait.from_unit(z))


def rollout_trajectory(rollout: Rollout, robot: Robot) -> tuple[Trajectory, FloatArray]:
    """The simulated joint angles as a ``Trajectory`` and the base poses (S, 7) beside it."""
    return Trajectory(rollout.times, rollout.joints, robot.joint_names), rollout.base.copy()


# -------------------------------------------------------------------------------------------- tuning
@dataclass(frozen=True)
class Tuning:
    """What ``tune_gait`` (or ``tune_gait_cma``) did: the best ``parameters`` and their ``speed`` (m/s),
    the untuned gait's ``initial_speed``, the speed of every evaluation in order (``history``), and the
    one-bit rule's own result (None for CMA-ES)."""

    parameters: FloatArray
    speed: float
    initial_speed: float
    history: FloatArray
    result: KlinokinesisResult | None

    @property
    def evaluations(self) -> int:
        return len(self.history)


def tune_gait(
    objective: CrawlingObjective,
    budget: int,
    *,
    eta: float = 0.5,
    step: float = 0.05,
    seed: int = 0,
    start: ArrayLike | None = None,
) -> Tuning:
    """Klinokinesis on the crawling speed (slides, part 2, "Applications — humanoid robot").

    The one-bit rule walks the gait parameters scaled to [0, 1] (``CrawlingGait.to_unit``; a point outside
    is clipped into the box when evaluated) from ``start`` (default: the untuned gait), ``step`` the length
    of one move in those units, ``eta`` the noise on a kept direction; ``budget`` evaluations in all, the
    first at the start. Only "faster than the previous evaluation or not" reaches the rule.
    """
    budget = check_count(budget, "budget", maximum=100_000)
    gait = objective.gait
    z0 = gait.to_unit(gait.initial_parameters() if start is None else start)
    result = klinokinesis_maximize(objective.unit, z0, eta, step, budget, seed)
    return Tuning(gait.from_unit(result.x), result.value, float(result.history[0]), result.history, result)


def tune_gait_cma(
    objective: CrawlingObjective,
    budget: int,
    *,
    sigma: float = 0.1,
    seed: int = 0,
    start: ArrayLike | None = None,
) -> Tuning:
    """CMA-ES (``cma``) on the same objective and evaluation budget, the peer of ``tune_gait``.

    It searches the same unit box (bounds [0, 1]) from the same start, initial step ``sigma`` in those
    units, its default population; it sees the speeds themselves, not one bit. ``budget`` evaluations in
    all, the first at the start; a last generation cut short by the budget is evaluated but not told.
    """
    budget = check_count(budget, "budget", maximum=100_000)
    sigma = check_positive(sigma, "sigma")
    seed = check_count(seed, "seed", minimum=0, maximum=2**31 - 2)
    gait = objective.gait
    z0 = gait.to_unit(gait.initial_parameters() if start is None else start)
    history = [objective.unit(z0)]
    best, best_z = history[0], z0
    strategy = cma.CMAEvolutionStrategy(z0, sigma, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9})
    while len(history) < budget:
        candidates = strategy.ask()[: budget - len(history)]
        values = [objective.unit(z) for z in candidates]
        history += values
        for z, value in zip(candidates, values, strict=True):
            if value > best:
                best, best_z = value, np.asarray(z)
        if len(candidates) == strategy.popsize:
            strategy.tell(candidates, [-v for v in values])
    return Tuning(gait.from_unit(best_z), float(best), float(history[0]), np.array(history), None)
