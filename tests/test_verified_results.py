"""Valid random requests: every result marked solved is true, checked by an independent computation.

Issue 12. Seeded random requests go through posture projection (arms; humanoids with both feet held and
balance), trajectory projection and timing. Each result is re-checked here with Pinocchio and coal
directly, not with kinesynth's own evaluation: joint limits; every active pair's distance from
``pinocchio.computeDistances`` on a fresh ``GeometryData``; the held feet's placements from
``pinocchio.framesForwardKinematics``; the centre of mass (``pinocchio.centerOfMass``) over the hull of
the soles' lowest vertices; the velocity and acceleration of a timed trajectory from finite differences
of its samples. Every figure the result reports (``min_distance``, ``closest_pair``, ``iterations``,
``changed_samples``, the timing's limit ratios and duration) is compared with the independent value.

The ``verify_*`` functions return a list of the violations they found (empty when the result is true);
``benchmarks/soak.py`` runs them over thousands of requests.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cache

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import kinesynth as ks
from kinesynth.errors import InfeasibleError, KinesynthWarning
from kinesynth.solvers.timing import time_parameterize_detailed

#: What the solvers promise (DESIGN.md): the true distance may fall short of a pair's margin by 1e-4 m,
#: a held frame may move by 1e-4 m and 1e-3 rad; timing ratios are verified to 1e-3.
DISTANCE_TOLERANCE = 1e-4
FRAME_POSITION_TOLERANCE = 1e-4
FRAME_ROTATION_TOLERANCE = 1e-3
LIMIT_TOLERANCE = 1e-9
TIMING_RTOL = 1e-3
#: The documented tolerance of project_trajectory's step bounds (relative; its docstring states it).
STEP_BOUND_RTOL = 1e-6
#: A reported exact distance agrees with coal's own to this (m): both are GJK to its tolerance.
FIGURE_TOLERANCE = 1e-6
#: Finite-difference velocities and accelerations of the samples may exceed the limits by this much
#: more than TIMING_RTOL (the mean over an interval of the timing law between its verified samples).
DIFFERENCE_SLACK = 2e-2
#: Vertices this close to a sole's lowest point are its contact points (m).
CONTACT_BAND = 0.005
STILL = 1e-9


# ------------------------------------------------------------------------------ independent truth
@dataclass(frozen=True)
class Truth:
    """Independent distances (P,) and pair names at one configuration."""

    distance: np.ndarray
    names: tuple[tuple[str, str], ...]

    @property
    def min_distance(self) -> float:
        return float(self.distance.min()) if len(self.distance) else float("inf")


def full_configuration(robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray | None) -> np.ndarray:
    """Pinocchio configuration built here: the base's seven values first, then joints at their idx_q."""
    configuration = pin.neutral(robot.model)
    for value, joint_id in zip(q, robot.joint_ids, strict=True):
        configuration[robot.model.joints[int(joint_id)].idx_q] = value
    if robot.has_floating_base:
        configuration[:7] = robot.base_pose if base_pose is None else base_pose
    return configuration


def true_distances(robot: ks.Robot, configuration: np.ndarray) -> Truth:
    """coal's distance of every active pair, computed by Pinocchio on fresh data (no broad phase)."""
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    pin.computeDistances(model, data, geometry, geometry_data, configuration)
    distance = np.array([r.min_distance for r in geometry_data.distanceResults], dtype=float)
    frames = [model.frames[o.parentFrame].name for o in geometry.geometryObjects]
    names = tuple((frames[p.first], frames[p.second]) for p in geometry.collisionPairs)
    return Truth(distance, names)


@cache
def reference_clearance(name: str) -> np.ndarray:
    """Per pair, its smallest true distance over the robot's named postures (the documented margin cap)."""
    robot = ks.load_robot(name)
    rows = [
        true_distances(robot, full_configuration(robot, robot.posture(p), None)).distance
        for p in robot.posture_names
    ]
    return np.min(rows, axis=0)


def pair_margins(robot: ks.Robot, margin: float) -> np.ndarray:
    return np.minimum(margin, reference_clearance(robot.name))


def limit_problems(robot: ks.Robot, q: np.ndarray, where: str) -> list[str]:
    low = np.flatnonzero(q < robot.lower - LIMIT_TOLERANCE)
    high = np.flatnonzero(q > robot.upper + LIMIT_TOLERANCE)
    return [
        f"{where}: joint {robot.joint_names[i]} {q[i]:.6g} outside [{robot.lower[i]:.6g}, {robot.upper[i]:.6g}]"
        for i in [*low, *high]
    ]


def distance_problems(robot: ks.Robot, truth: Truth, margin: float, where: str) -> list[str]:
    short = truth.distance < pair_margins(robot, margin) - DISTANCE_TOLERANCE
    return [
        f"{where}: pair {truth.names[k]} at {truth.distance[k]:.6g} m, margin {margin:g} m"
        for k in np.flatnonzero(short)
    ]


def frame_placement(robot: ks.Robot, configuration: np.ndarray, frame: str) -> pin.SE3:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, configuration)
    return data.oMf[robot.model.getFrameId(frame)].copy()


def lowest_candidates(geometry: coal.CollisionGeometry, placement: pin.SE3) -> np.ndarray:
    """World points of a shape among which are its lowest: vertices of polyhedra; for round shapes the
    bottom of each end sphere (sphere, capsule) or points of the end rims (cylinder)."""
    if isinstance(geometry, coal.ConvexBase | coal.Box):
        if isinstance(geometry, coal.Box):
            corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            local = corners * np.asarray(geometry.halfSide, dtype=float)
        else:
            local = np.asarray(geometry.points(), dtype=float)
        return local @ placement.rotation.T + placement.translation
    if isinstance(geometry, coal.Sphere | coal.Capsule):
        half = float(getattr(geometry, "halfLength", 0.0))
        ends = np.array([placement.act(np.array([0.0, 0.0, s * half])) for s in (-1.0, 1.0)])
        return ends - [0.0, 0.0, float(geometry.radius)]
    if isinstance(geometry, coal.Cylinder):
        angle = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        rim = float(geometry.radius) * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
        local = np.vstack([rim + np.array([0.0, 0.0, s * float(geometry.halfLength)]) for s in (-1.0, 1.0)])
        return local @ placement.rotation.T + placement.translation
    raise AssertionError(f"no lowest points for {type(geometry).__name__}")


def sole_hull(robot: ks.Robot, configuration: np.ndarray) -> ConvexHull:
    """Convex hull (xy) of the lowest vertices of the collision shapes carried by the feet's joints."""
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    pin.framesForwardKinematics(model, data, configuration)
    pin.updateGeometryPlacements(model, data, geometry, geometry_data)
    points = []
    for frame in robot.feet:
        joint = model.frames[model.getFrameId(frame)].parentJoint
        cloud = np.vstack(
            [
                lowest_candidates(o.geometry, geometry_data.oMg[g])
                for g, o in enumerate(geometry.geometryObjects)
                if o.parentJoint == joint
            ]
        )
        points.append(cloud[cloud[:, 2] <= cloud[:, 2].min() + CONTACT_BAND, :2])
    return ConvexHull(np.vstack(points))


# ------------------------------------------------------------------------------------ verifiers
def verify_posture(
    robot: ks.Robot,
    result: ks.PostureResult,
    *,
    margin: float,
    start: np.ndarray,
    fixed_feet: bool,
    balance: bool,
    balance_margin: float = 0.01,
    max_iterations: int = 50,
) -> list[str]:
    """Violations of a posture result (any status but a raised error is a verified feasible posture)."""
    problems = limit_problems(robot, result.q, "posture")
    if robot.has_floating_base:
        quaternion = np.asarray(result.base_pose)[3:]
        if abs(np.linalg.norm(quaternion) - 1.0) > 1e-9:
            problems.append(f"base quaternion norm {np.linalg.norm(quaternion)!r}")
    configuration = full_configuration(robot, result.q, result.base_pose)
    truth = true_distances(robot, configuration)
    problems += distance_problems(robot, truth, margin, "posture")
    if abs(result.min_distance - truth.min_distance) > FIGURE_TOLERANCE:
        problems.append(f"min_distance {result.min_distance!r}, true {truth.min_distance!r}")
    if len(truth.distance):
        tied = {
            truth.names[k] for k in np.flatnonzero(truth.distance <= truth.min_distance + FIGURE_TOLERANCE)
        }
        if result.closest_pair not in tied:
            problems.append(f"closest_pair {result.closest_pair}, true {sorted(tied)}")
    if not (isinstance(result.iterations, int) and 0 <= result.iterations <= max_iterations):
        problems.append(f"iterations {result.iterations!r} not in [0, {max_iterations}]")
    if fixed_feet:
        before = full_configuration(robot, np.clip(start, robot.lower, robot.upper), None)
        for frame in robot.feet:
            held, now = frame_placement(robot, before, frame), frame_placement(robot, configuration, frame)
            moved = pin.log6(held.actInv(now))
            if np.linalg.norm(now.translation - held.translation) > FRAME_POSITION_TOLERANCE:
                problems.append(
                    f"foot {frame} moved {np.linalg.norm(now.translation - held.translation):.3g} m"
                )
            if np.linalg.norm(moved.angular) > FRAME_ROTATION_TOLERANCE:
                problems.append(f"foot {frame} turned {np.linalg.norm(moved.angular):.3g} rad")
    if balance:
        hull = sole_hull(robot, configuration)
        com = pin.centerOfMass(robot.model, robot.model.createData(), configuration)
        slack = -(hull.equations[:, :2] @ com[:2] + hull.equations[:, 2])
        if slack.min() < balance_margin - 1e-4:
            problems.append(
                f"centre of mass {slack.min():.4g} m inside the soles' hull, margin {balance_margin}"
            )
    return problems


def verify_trajectory(
    robot: ks.Robot,
    traj: ks.Trajectory,
    result: ks.TrajectoryResult,
    *,
    margin: float,
    check_velocity: bool = True,
) -> list[str]:
    """Violations of a projected trajectory: per sample limits and distances; velocity bounds; figures."""
    out = result.trajectory
    problems = []
    if not np.array_equal(out.times, traj.times):
        problems.append("times changed")
    columns = [traj.joint_names.index(name) for name in robot.joint_names]
    positions = out.select(robot.joint_names).positions
    for t, q in enumerate(positions):
        problems += limit_problems(robot, q, f"sample {t}")
        truth = true_distances(robot, full_configuration(robot, q, None))
        problems += distance_problems(robot, truth, margin, f"sample {t}")
        reported = float(result.min_distance[t])
        if reported > truth.min_distance + FIGURE_TOLERANCE:
            problems.append(f"sample {t}: min_distance {reported!r} above the true {truth.min_distance!r}")
    if check_velocity:
        problems += velocity_problems(robot, traj.positions[:, columns], positions, out.times, result)
    changed = int((np.abs(positions - traj.positions[:, columns]).max(axis=1) > STILL).sum())
    if result.changed_samples != changed:
        problems.append(f"changed_samples {result.changed_samples}, true {changed}")
    return problems


def velocity_problems(
    robot: ks.Robot, before: np.ndarray, after: np.ndarray, times: np.ndarray, result: ks.TrajectoryResult
) -> list[str]:
    """A projected trajectory meets the velocity limits, or reports each joint that exceeds them with its
    true worst ratio (``velocity_exceedance``), and is never faster there than its input was."""
    dt = np.diff(times)[:, None]
    ratio = np.abs(np.diff(after, axis=0)) / (robot.velocity_limit * dt)
    worst = ratio.max(axis=0, initial=0.0)
    reported = dict(getattr(result, "velocity_exceedance", None) or {})
    problems = []
    for j in np.flatnonzero(worst > 1 + TIMING_RTOL):
        name = robot.joint_names[j]
        if name not in reported:
            problems.append(f"velocity: joint {name} at {worst[j]:.4g} of its limit, not reported")
        elif abs(reported[name] - worst[j]) > 1e-6 * max(1.0, worst[j]):
            problems.append(f"velocity: joint {name} reported at {reported[name]!r}, true {worst[j]!r}")
        faster = np.abs(np.diff(after[:, j])) > np.maximum(
            robot.velocity_limit[j] * dt[:, 0] * (1 + TIMING_RTOL),
            np.abs(np.diff(before[:, j])) * (1 + STEP_BOUND_RTOL) + 1e-9,
        )
        if faster.any():
            problems.append(
                f"velocity: joint {name} faster than its input at interval {int(np.argmax(faster))}"
            )
    for name, value in reported.items():
        j = robot.joint_names.index(name) if name in robot.joint_names else None
        if j is None or worst[j] <= 1.0:
            problems.append(
                f"velocity_exceedance names {name!r} ({value!r}), which does not exceed its limit"
            )
    return problems


def difference_ratios(
    robot: ks.Robot, timed: ks.Trajectory, scale_v: float, scale_a: float
) -> tuple[float, float]:
    """Worst |Δq/Δt| / v_max and |Δ²q/Δt²| / a_max over the samples (uniform or not)."""
    columns = [robot.joint_index(name) for name in timed.joint_names]
    dt = np.diff(timed.times)
    velocity = np.diff(timed.positions, axis=0) / dt[:, None]
    acceleration = np.diff(velocity, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    v_ratio = np.abs(velocity) / (robot.velocity_limit[columns] * scale_v)
    a_ratio = np.abs(acceleration) / (robot.acceleration_limit[columns] * scale_a)
    return float(v_ratio.max(initial=0.0)), float(a_ratio.max(initial=0.0))


def verify_timing(
    robot: ks.Robot, path: ks.Trajectory, result: object, *, velocity_scale: float, acceleration_scale: float
) -> list[str]:
    """Violations of a timing result: finite-difference velocity and acceleration of the samples within the
    scaled limits; the reported ratios and duration agree; the motion starts and ends on the path's ends."""
    timed = result.trajectory  # type: ignore[attr-defined]
    problems = []
    v_ratio, a_ratio = difference_ratios(robot, timed, velocity_scale, acceleration_scale)
    bound = 1 + TIMING_RTOL + DIFFERENCE_SLACK
    if v_ratio > bound:
        problems.append(f"finite-difference velocity {v_ratio:.4f} of the limit")
    if a_ratio > bound:
        problems.append(f"finite-difference acceleration {a_ratio:.4f} of the limit")
    for check in (result.velocity, result.acceleration):  # type: ignore[attr-defined]
        if not check.ratio <= 1 + TIMING_RTOL:
            problems.append(f"reported {check.kind} ratio {check.ratio!r}")
    if v_ratio > result.velocity.ratio * (1 + DIFFERENCE_SLACK) + 1e-6:  # type: ignore[attr-defined]
        problems.append(f"velocity ratio reported {result.velocity.ratio:.4f}, samples show {v_ratio:.4f}")  # type: ignore[attr-defined]
    if abs(result.duration - timed.duration) > 1e-12:  # type: ignore[attr-defined]
        problems.append(f"duration {result.duration!r}, trajectory lasts {timed.duration!r}")  # type: ignore[attr-defined]
    ends = path.select(timed.joint_names).positions[[0, -1]]
    if not np.allclose(timed.positions[[0, -1]], ends, atol=1e-6):
        problems.append("the timed motion does not start and end at the path's ends")
    return problems


# -------------------------------------------------------------------------------------- requests
def random_posture(robot: ks.Robot, rng: np.random.Generator, beyond: float = 0.2) -> np.ndarray:
    """A posture drawn in the limits widened by ``beyond`` of each range (some requests exceed them)."""
    span = robot.upper - robot.lower
    return rng.uniform(robot.lower - beyond * span, robot.upper + beyond * span)


def humanoid_request(robot: ks.Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A standing start and an edit of a few joints by up to 0.5 rad."""
    start = robot.posture("standing")
    delta = np.zeros(robot.nq)
    joints = rng.choice(robot.nq, size=3, replace=False)
    delta[joints] = rng.uniform(-0.5, 0.5, size=3)
    return start, delta


def random_path(
    robot: ks.Robot, rng: np.random.Generator, waypoints: int, duration: float, rate: float
) -> ks.Trajectory:
    """A minimum-jerk keyframe motion through random in-limit postures, sampled at ``rate``."""
    postures = np.vstack(
        [robot.posture(robot.clearest_posture)]
        + [
            rng.uniform(robot.lower, robot.upper) * 0.5 + 0.5 * robot.posture(robot.clearest_posture)
            for _ in range(waypoints - 1)
        ]
    )
    times = np.linspace(0.0, duration, waypoints)
    return ks.KeyframeMotion(times, postures, robot.joint_names, "minimum_jerk").sample(rate)


def quietly(call, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        return call(*args, **kwargs)


# ------------------------------------------------------------------------------------------ tests
SETTINGS = settings(
    max_examples=6,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


@pytest.mark.parametrize("name", ["isac_arm", "panda"])
@SETTINGS
@given(seed=SEEDS, margin=st.sampled_from([0.0, 0.01, 0.03]), backend=st.sampled_from(["daqp", "osqp"]))
def test_posture_projection_without_feet_is_true(name: str, seed: int, margin: float, backend: str) -> None:
    robot = ks.load_robot(name)
    q = random_posture(robot, np.random.default_rng(seed))
    try:
        result = quietly(ks.project_posture, robot, q, margin=margin, backend=backend)
    except InfeasibleError:
        return
    assert verify_posture(robot, result, margin=margin, start=q, fixed_feet=False, balance=False) == []
    if result.success:
        # A request already feasible comes back unchanged (it is its own closest feasible posture).
        again = quietly(ks.project_posture, robot, result.q, margin=margin, backend=backend)
        np.testing.assert_allclose(again.q, result.q, atol=1e-6)


@pytest.mark.parametrize("name", ["talos", "g1"])
@SETTINGS
@given(seed=SEEDS, balance=st.booleans())
def test_posture_projection_with_feet_is_true(name: str, seed: int, balance: bool) -> None:
    robot = ks.load_robot(name)
    start, delta = humanoid_request(robot, np.random.default_rng(seed))
    try:
        result = quietly(ks.apply_edit, robot, start, delta, fixed_frames="feet", balance=balance)
    except InfeasibleError:
        return
    problems = verify_posture(robot, result, margin=0.01, start=start, fixed_feet=True, balance=balance)
    assert problems == []


@pytest.mark.parametrize("name", ["isac_arm", "g1"])
@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(seed=SEEDS, margin=st.sampled_from([0.005, 0.01]))
def test_trajectory_projection_is_true(name: str, seed: int, margin: float) -> None:
    robot = ks.load_robot(name)
    traj = random_path(robot, np.random.default_rng(seed), 3, 1.5, 20.0)
    try:
        result = quietly(ks.project_trajectory, robot, traj, margin=margin)
    except InfeasibleError:
        return
    assert result.success
    assert verify_trajectory(robot, traj, result, margin=margin) == []


@pytest.mark.parametrize("name", ["isac_arm", "panda", "talos"])
@SETTINGS
@given(
    seed=SEEDS,
    velocity_scale=st.floats(0.2, 1.0),
    acceleration_scale=st.floats(0.2, 1.0),
    waypoints=st.integers(2, 6),
)
def test_timing_is_true(
    name: str, seed: int, velocity_scale: float, acceleration_scale: float, waypoints: int
) -> None:
    robot = ks.load_robot(name)
    path = random_path(robot, np.random.default_rng(seed), waypoints, 2.0, 10.0)
    try:
        result = quietly(
            time_parameterize_detailed,
            robot,
            path,
            velocity_scale=velocity_scale,
            acceleration_scale=acceleration_scale,
            rate_hz=100.0,
        )
    except InfeasibleError:
        return
    problems = verify_timing(
        robot, path, result, velocity_scale=velocity_scale, acceleration_scale=acceleration_scale
    )
    assert problems == []


def test_the_verifiers_catch_false_results() -> None:
    """The independent checks are not vacuous: a posture in collision, a foot moved and a too fast timing
    are each reported."""
    robot = ks.load_robot("isac_arm")
    rest = robot.posture("rest")
    inside = rest.copy()
    inside[robot.joint_index("right_shoulder_pitch")] = 1.2
    inside[robot.joint_index("right_elbow")] = robot.upper[robot.joint_index("right_elbow")]
    truth = true_distances(robot, full_configuration(robot, inside, None))
    fake = ks.PostureResult(inside, "solved", 1, truth.min_distance + 0.05, ("a", "b"), (), ())
    problems = verify_posture(
        robot, fake, margin=truth.min_distance + 0.01, start=inside, fixed_feet=False, balance=False
    )
    assert any("pair" in p for p in problems) and any("min_distance" in p for p in problems)
    assert any("closest_pair" in p for p in problems)
    talos = ks.load_robot("talos")
    standing = talos.posture("standing")
    lifted = talos.base_pose.copy()
    lifted[2] += 0.01
    fake = ks.PostureResult(standing, "solved", 1, 0.0, None, (), (), lifted)
    problems = verify_posture(talos, fake, margin=0.0, start=standing, fixed_feet=True, balance=False)
    assert any("foot" in p for p in problems)
    path = random_path(robot, np.random.default_rng(0), 3, 2.0, 10.0)
    timed = quietly(time_parameterize_detailed, robot, path)
    fast = ks.Trajectory(
        timed.trajectory.times * 0.5, timed.trajectory.positions, timed.trajectory.joint_names
    )
    assert difference_ratios(robot, fast, 1.0, 1.0)[0] > 1.5
