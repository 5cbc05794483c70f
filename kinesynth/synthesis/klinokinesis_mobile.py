"""A two-wheel robot with an omnidirectional camera reaching a red hemisphere by klinokinesis.

Slides "Robustness to hardware damage" and "Results": the robot has no model of itself; its only
sensory information is the number of red pixels in its panoramic camera image, and the one-bit rule
(:class:`kinesynth.solvers.klinokinesis.Klinokinesis`) chooses the two wheels' angular velocities
from "did the count grow?". Four simulated hardware faults change the robot under the controller: a
wheel's size, a wheel's rotation axis, a wheel that ignores its command, 20 % of the camera obscured.

Camera model (:class:`PanoramicCamera`). A central panoramic camera (the omnidirectional mirror
unwrapped to a cylinder) at height ``mount_height`` above the robot's centre: image column j looks at
azimuth ``a_j = (j + ½) 2π / width`` (counter-clockwise from the robot's heading), row k at elevation
``e_k = elevation_max - (k + ½)(elevation_max - elevation_min) / height`` (row 0 at the top). A pixel is
red when the ray through its centre meets the hemisphere (a sphere of radius R centred on the floor,
z >= 0) before the floor. Columns ``obscured`` (a robot-fixed sector) never see red.

Rendering per column. The rays of column j span the vertical half-plane of azimuth A = heading + a_j.
It cuts the sphere in a disk of radius ρ = √(R² - w²), w being the sphere centre's distance to the plane,
centred at (s₀, -h) in the plane's (horizontal, vertical) coordinates from the camera. The rays that meet
the upper half of that disk before the floor are those with elevation between the direction of its near
floor point (s₀ - ρ, -h) and its upper tangent, atan2(-h, s₀) + asin(ρ / √(s₀² + h²)). A pixel is red iff
its centre's elevation lies in that interval, so a count is a sum over columns, O(width) per pose.

Wheels. Wheel i sits at (0, ±L) in the body frame with radius r_i and rolling direction at yaw α_i
(α = 0 nominally). Rolling without slip asks e_iᵀ v_i = r_i ω_i and n_iᵀ v_i = 0 for the contact
point's velocity v_i = (v_x - ω_z y_i, v_y + ω_z x_i); with a yawed wheel the four equations in the
three body velocities are inconsistent and the body moves with their least-squares solution (the
wheels slip). A wheel that is not controllable turns at its own fixed speed, whatever its command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InvalidInputError
from kinesynth.solvers.klinokinesis import Klinokinesis, generator
from kinesynth.validation import check_count, check_real

__all__ = [
    "FAULTS",
    "MobileReachResult",
    "MobileRobot",
    "PanoramicCamera",
    "faulty_robot",
    "reach_hemisphere",
    "red_pixel_counts",
    "render_panorama",
]

FloatArray = NDArray[np.float64]

#: The slide's four hardware faults, plus the intact robot.
FAULTS = ("none", "wheel_size", "wheel_axis", "wheel_uncontrollable", "camera_obscured")


@dataclass(frozen=True)
class PanoramicCamera:
    """The panoramic camera model (module docstring): sizes in pixels, angles in rad, height in m.

    ``obscured``: fraction of the columns (a contiguous robot-fixed sector starting at azimuth
    ``obscured_start``) that never see the scene.
    """

    width: int = 720
    height: int = 180
    elevation_min: float = -math.radians(60.0)
    elevation_max: float = math.radians(30.0)
    mount_height: float = 0.3
    obscured: float = 0.0
    obscured_start: float = math.radians(100.0)

    def __post_init__(self) -> None:
        check_count(self.width, "camera.width", minimum=4, maximum=100_000)
        check_count(self.height, "camera.height", minimum=1, maximum=100_000)
        check_real(self.elevation_min, "camera.elevation_min", minimum=-math.pi / 2, include_minimum=False)
        check_real(
            self.elevation_max,
            "camera.elevation_max",
            minimum=self.elevation_min,
            maximum=math.pi / 2,
            include_minimum=False,
        )
        check_real(self.mount_height, "camera.mount_height", minimum=0.0, include_minimum=False)
        check_real(self.obscured, "camera.obscured", minimum=0.0, maximum=1.0)

    @property
    def azimuths(self) -> FloatArray:
        """Azimuth of each column's centre relative to the heading (rad), (width,)."""
        return (np.arange(self.width) + 0.5) * (2.0 * np.pi / self.width)

    @property
    def row_pitch(self) -> float:
        """Elevation covered by one row (rad)."""
        return (self.elevation_max - self.elevation_min) / self.height

    @property
    def visible_columns(self) -> NDArray[np.bool_]:
        """Which columns are not obscured, (width,)."""
        start = self.obscured_start % (2.0 * np.pi)
        offset = (self.azimuths - start) % (2.0 * np.pi)
        return offset >= self.obscured * 2.0 * np.pi


@dataclass(frozen=True)
class MobileRobot:
    """A two-wheel robot: wheel radii (m), half axle length (m), wheel axis yaws (rad), top wheel speed.

    ``controllable[i]`` False makes wheel i turn at ``free_speed[i]`` (rad/s) whatever it is commanded.
    ``radius`` is the robot's footprint radius (m): it has reached the hemisphere when its footprint
    touches it. Index 0 is the left wheel, 1 the right.
    """

    wheel_radius: tuple[float, float] = (0.05, 0.05)
    half_axle: float = 0.15
    wheel_yaw: tuple[float, float] = (0.0, 0.0)
    controllable: tuple[bool, bool] = (True, True)
    free_speed: tuple[float, float] = (0.0, 0.0)
    max_wheel_speed: float = 10.0
    radius: float = 0.15
    camera: PanoramicCamera = field(default_factory=PanoramicCamera)

    def __post_init__(self) -> None:
        for i in range(2):
            check_real(self.wheel_radius[i], f"wheel_radius[{i}]", minimum=0.0, include_minimum=False)
            check_real(
                self.wheel_yaw[i],
                f"wheel_yaw[{i}]",
                minimum=-math.pi / 2,
                maximum=math.pi / 2,
                include_minimum=False,
            )
        check_real(self.half_axle, "half_axle", minimum=0.0, include_minimum=False)
        check_real(self.max_wheel_speed, "max_wheel_speed", minimum=0.0, include_minimum=False)
        check_real(self.radius, "radius", minimum=0.0, include_minimum=False)

    def body_velocity_map(self) -> FloatArray:
        """The (3, 2) map from rolling speeds r_i ω_i to the least-squares body velocity (v_x, v_y, ω_z)."""
        rows, rhs = [], []
        for i, y in enumerate((self.half_axle, -self.half_axle)):
            e = np.array([math.cos(self.wheel_yaw[i]), math.sin(self.wheel_yaw[i])])
            n = np.array([-e[1], e[0]])
            # contact point velocity at (0, y): (v_x - ω y, v_y)
            rows += [[e[0], e[1], -e[0] * y], [n[0], n[1], -n[0] * y]]
            rhs += [np.eye(2)[i], np.zeros(2)]
        return np.linalg.pinv(np.array(rows)) @ np.array(rhs)

    def wheel_speeds(self, command: FloatArray) -> FloatArray:
        """Wheel angular velocities (B, 2) actually turning, for commanded ones (B, 2), rad/s."""
        mask = np.array(self.controllable)
        return np.where(mask, np.clip(command, -self.max_wheel_speed, self.max_wheel_speed), self.free_speed)


def faulty_robot(fault: str, robot: MobileRobot | None = None) -> MobileRobot:
    """``robot`` (default: the intact one) with one of :data:`FAULTS`.

    "wheel_size": the right wheel 1.5 times larger; "wheel_axis": the right wheel's axis yawed by 30°;
    "wheel_uncontrollable": the left wheel turns at 60 % of the top speed whatever it is told;
    "camera_obscured": 20 % of the panorama (a 72° sector) sees nothing.
    """
    base = robot or MobileRobot()
    if fault == "none":
        return base
    if fault == "wheel_size":
        return replace(base, wheel_radius=(base.wheel_radius[0], 1.5 * base.wheel_radius[1]))
    if fault == "wheel_axis":
        return replace(base, wheel_yaw=(base.wheel_yaw[0], math.radians(30.0)))
    if fault == "wheel_uncontrollable":
        return replace(base, controllable=(False, True), free_speed=(0.6 * base.max_wheel_speed, 0.0))
    if fault == "camera_obscured":
        return replace(base, camera=replace(base.camera, obscured=0.2))
    raise InvalidInputError(f"fault must be one of {', '.join(map(repr, FAULTS))}; got {fault!r}")


def red_intervals(
    camera: PanoramicCamera, poses: FloatArray, target: FloatArray, radius: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
    """The columns that see red and their elevation interval [low, high] (rad) of red rays.

    Returns (pose index, column index, low, high), one entry per (pose, column) whose half-plane cuts the
    hemisphere in front of the camera; every other column sees no red.
    """
    h = camera.mount_height
    dx, dy = target[0] - poses[:, 0], target[1] - poses[:, 1]
    cos_h, sin_h = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    forward, left = dx * cos_h + dy * sin_h, -dx * sin_h + dy * cos_h  # target in the body frame
    cos_a, sin_a = np.cos(camera.azimuths), np.sin(camera.azimuths)
    w = left[:, None] * cos_a[None, :] - forward[:, None] * sin_a[None, :]
    s0 = forward[:, None] * cos_a[None, :] + left[:, None] * sin_a[None, :]
    pose, column = np.nonzero((np.abs(w) < radius) & (s0 > 0.0) & camera.visible_columns[None, :])
    s0, w = s0[pose, column], w[pose, column]
    rho = np.sqrt(radius * radius - w * w)
    high = np.arctan2(-h, s0) + np.arcsin(np.minimum(rho / np.sqrt(s0 * s0 + h * h), 1.0))
    low = np.arctan2(-h, s0 - rho)
    return pose, column, low, high


def red_pixel_counts(
    camera: PanoramicCamera, poses: FloatArray, target: FloatArray, radius: float
) -> NDArray[np.int64]:
    """Number of red pixels in the panorama of each pose (x, y, heading), (B,)."""
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    pose, _, low, high = red_intervals(camera, poses, np.asarray(target, dtype=float), radius)
    # row k is red iff e_k in [low, high], e_k = elevation_max - (k + ½) pitch, k = 0..height-1
    pitch = camera.row_pitch
    first = np.clip(np.ceil((camera.elevation_max - high) / pitch - 0.5), 0, camera.height)
    last = np.clip(np.floor((camera.elevation_max - low) / pitch - 0.5), -1, camera.height - 1)
    rows = np.maximum(last - first + 1.0, 0.0)
    return np.bincount(pose, weights=rows, minlength=poses.shape[0]).astype(np.int64)


def render_panorama(
    camera: PanoramicCamera, pose: FloatArray, target: FloatArray, radius: float
) -> NDArray[np.bool_]:
    """The panoramic image (height, width) of one pose: True where a pixel is red."""
    poses = np.atleast_2d(np.asarray(pose, dtype=float))
    _, column, low, high = red_intervals(camera, poses, np.asarray(target, dtype=float), radius)
    rows = camera.elevation_max - (np.arange(camera.height) + 0.5) * camera.row_pitch
    image = np.zeros((camera.height, camera.width), dtype=bool)
    image[:, column] = (rows[:, None] >= low[None, :]) & (rows[:, None] <= high[None, :])
    return image


@dataclass(frozen=True)
class MobileReachResult:
    """Seeded trials of the robot reaching the hemisphere.

    ``success`` (trials,): reached within the budget; ``time`` (trials,): time to contact in s (``inf``
    if not reached); ``start_distance`` (trials,): initial centre-to-centre distance (m); ``efficiency``
    (trials,): the shortest possible time (start gap over the top speed) over the time taken, 0 when not
    reached; ``path`` (steps + 1, trials, 3): every pose (x, y, heading); ``counts`` (steps + 1, trials).
    """

    success: NDArray[np.bool_]
    time: FloatArray
    start_distance: FloatArray
    efficiency: FloatArray
    path: FloatArray
    counts: NDArray[np.int64]

    @property
    def success_rate(self) -> float:
        """Fraction of trials that reached the target."""
        return float(self.success.mean())


def start_poses(trials: int, distance: tuple[float, float], rng: np.random.Generator) -> FloatArray:
    """Trial starts: target at the origin, robot at a distance uniform in ``distance``, random bearing and heading."""
    d = rng.uniform(distance[0], distance[1], trials)
    bearing = rng.uniform(-np.pi, np.pi, trials)
    heading = rng.uniform(-np.pi, np.pi, trials)
    return np.column_stack([d * np.cos(bearing), d * np.sin(bearing), heading])


def move(
    robot: MobileRobot, body_map: FloatArray, poses: FloatArray, command: FloatArray, dt: float
) -> FloatArray:
    """Poses after ``dt`` s of the wheel command (B, 2), integrated at the mid-step heading.

    ``body_map`` is ``robot.body_velocity_map()`` (computed once by the caller).
    """
    rolling = robot.wheel_speeds(command) * np.array(robot.wheel_radius)
    body = rolling @ body_map.T  # (B, 3): v_x, v_y, ω_z in the body frame
    heading = poses[:, 2] + 0.5 * dt * body[:, 2]
    c, s = np.cos(heading), np.sin(heading)
    step = np.column_stack([c * body[:, 0] - s * body[:, 1], s * body[:, 0] + c * body[:, 1], body[:, 2]])
    return poses + dt * step


def reach_hemisphere(
    robot: MobileRobot,
    *,
    eta: float,
    trials: int = 50,
    seed: int = 0,
    steps: int = 600,
    dt: float = 0.1,
    hemisphere_radius: float = 0.2,
    start_distance: tuple[float, float] = (1.5, 2.5),
) -> MobileReachResult:
    """Run ``trials`` seeded trials (vectorised) of the robot driving to a hemisphere at the origin.

    Each step the rule's 2-D command (``max_wheel_speed`` times a unit direction) drives the wheels for
    ``dt`` s; the rule is told "improved" iff the red-pixel count grew. A trial ends when the footprint
    touches the hemisphere (centre distance <= ``radius + hemisphere_radius``).
    """
    trials = check_count(trials, "trials", maximum=100_000)
    steps = check_count(steps, "steps", maximum=1_000_000)
    dt = check_real(dt, "dt", minimum=0.0, include_minimum=False)
    radius = check_real(
        hemisphere_radius,
        "hemisphere_radius",
        minimum=0.0,
        maximum=robot.camera.mount_height,
        include_minimum=False,
    )
    low = check_real(
        start_distance[0], "start_distance[0]", minimum=robot.radius + radius, include_minimum=False
    )
    high = check_real(start_distance[1], "start_distance[1]", minimum=low)
    rng = generator(seed)
    rule = Klinokinesis(2, eta, step=robot.max_wheel_speed, seed=rng, batch=trials)
    target = np.zeros(2)
    poses = start_poses(trials, (low, high), rng)
    path, counts = [poses], [red_pixel_counts(robot.camera, poses, target, radius)]
    contact = robot.radius + radius
    body_map = robot.body_velocity_map()
    done_at = np.full(trials, -1)
    for t in range(1, steps + 1):
        active = done_at < 0
        moved = move(robot, body_map, poses, rule.ask(), dt)
        poses = np.where(active[:, None], moved, poses)
        count = red_pixel_counts(robot.camera, poses, target, radius)
        rule.tell(count > counts[-1])
        path.append(poses)
        counts.append(count)
        done_at[active & (np.hypot(poses[:, 0], poses[:, 1]) <= contact)] = t
        if np.all(done_at >= 0):
            break
    return summarise(robot, np.array(path), np.array(counts), done_at, dt, contact)


def summarise(
    robot: MobileRobot,
    path: FloatArray,
    counts: NDArray[np.int64],
    done_at: NDArray[np.int64],
    dt: float,
    contact: float,
) -> MobileReachResult:
    """The result of the trials from their poses and the step each reached the target (-1: never)."""
    success = done_at >= 0
    time = np.where(success, done_at * dt, np.inf)
    start = np.hypot(path[0, :, 0], path[0, :, 1])
    top_speed = robot.max_wheel_speed * max(robot.wheel_radius)
    efficiency = np.where(success, (start - contact) / top_speed / np.where(success, time, 1.0), 0.0)
    return MobileReachResult(success, time, start, efficiency, path, counts)
