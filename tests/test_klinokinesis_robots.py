"""Klinokinesis applications: the two-wheel robot with a panoramic camera, and arm reaching."""

from __future__ import annotations

import math

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.synthesis.klinokinesis_arm import reach_targets
from kinesynth.synthesis.klinokinesis_mobile import (
    FAULTS,
    MobileRobot,
    PanoramicCamera,
    faulty_robot,
    move,
    reach_hemisphere,
    red_pixel_counts,
    render_panorama,
)


def ray_cast(camera: PanoramicCamera, pose: np.ndarray, radius: float) -> np.ndarray:
    """Brute force: one ray per pixel against the sphere at the origin, red if first met at z >= 0."""
    azimuth = pose[2] + camera.azimuths
    elevation = camera.elevation_max - (np.arange(camera.height) + 0.5) * camera.row_pitch
    el, az = np.meshgrid(elevation, azimuth, indexing="ij")
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    c = -np.array([pose[0], pose[1], camera.mount_height])  # sphere centre from the camera
    b = d @ c
    disc = b * b - (c @ c - radius * radius)
    t = b - np.sqrt(np.maximum(disc, 0.0))
    z = camera.mount_height + t * d[..., 2]
    red = (disc > 0) & (t > 0) & (z >= 0.0)
    return red & camera.visible_columns[None, :]


@pytest.mark.parametrize("obscured", [0.0, 0.2])
def test_panorama_matches_per_pixel_ray_casting(obscured: float) -> None:
    camera = PanoramicCamera(width=360, height=90, obscured=obscured)
    rng = np.random.default_rng(4)
    for _ in range(20):
        distance = rng.uniform(0.36, 3.0)
        bearing, heading = rng.uniform(-np.pi, np.pi, 2)
        pose = np.array([distance * math.cos(bearing), distance * math.sin(bearing), heading])
        image = render_panorama(camera, pose, np.zeros(2), 0.2)
        expected = ray_cast(camera, pose, 0.2)
        # pixels whose centre ray grazes the silhouette may differ by rounding; nothing else may
        assert np.sum(image != expected) <= 2
        assert red_pixel_counts(camera, pose[None], np.zeros(2), 0.2)[0] == image.sum()


def test_red_pixels_grow_as_the_robot_approaches_and_obscuring_hides_them() -> None:
    camera = PanoramicCamera()
    distances = np.linspace(3.0, 0.4, 12)
    poses = np.column_stack([distances, np.zeros_like(distances), np.zeros_like(distances)])
    counts = red_pixel_counts(camera, poses, np.zeros(2), 0.2)
    assert np.all(np.diff(counts) > 0)
    # the obscured sector spans azimuths [100°, 172°): turn the robot so that the target is in it
    blocked = PanoramicCamera(obscured=0.2)
    heading = math.pi - math.radians(136.0)  # target at azimuth 136°, the middle of the obscured sector
    pose = np.array([[1.0, 0.0, heading]])
    assert red_pixel_counts(camera, pose, np.zeros(2), 0.2)[0] > 0
    assert red_pixel_counts(blocked, pose, np.zeros(2), 0.2)[0] == 0


def test_intact_wheels_follow_differential_drive_kinematics() -> None:
    robot = MobileRobot()
    command = np.array([[4.0, 6.0]])
    after = move(robot, robot.body_velocity_map(), np.zeros((1, 3)), command, 1e-3)
    r, half = robot.wheel_radius[0], robot.half_axle
    assert after[0, 0] / 1e-3 == pytest.approx(r * 5.0, rel=1e-6)
    assert after[0, 2] / 1e-3 == pytest.approx(r * 2.0 / (2 * half), rel=1e-9)
    yawed = faulty_robot("wheel_axis")
    drift = move(yawed, yawed.body_velocity_map(), np.zeros((1, 3)), np.array([[5.0, 5.0]]), 1e-3)
    assert abs(drift[0, 1]) > 1e-6  # a yawed wheel pushes the robot sideways
    stuck = faulty_robot("wheel_uncontrollable")
    np.testing.assert_allclose(stuck.wheel_speeds(np.array([[-9.0, 3.0]])), [[6.0, 3.0]])


@pytest.mark.parametrize("fault", FAULTS[1:])
def test_mobile_robot_reaches_the_hemisphere_under_each_fault(fault: str) -> None:
    result = reach_hemisphere(faulty_robot(fault), eta=0.1, trials=40, seed=11)
    assert result.success_rate >= 0.9
    reached = result.success
    assert np.all(np.isfinite(result.time[reached])) and np.all(np.isinf(result.time[~reached]))
    final = result.path[-1]
    assert np.all(np.hypot(final[reached, 0], final[reached, 1]) <= 0.35 + 1e-12)
    assert np.all((result.efficiency > 0) <= 1.0)


def test_mobile_runs_repeat_with_their_seed() -> None:
    a = reach_hemisphere(MobileRobot(), eta=0.2, trials=10, seed=5, steps=50)
    b = reach_hemisphere(MobileRobot(), eta=0.2, trials=10, seed=5, steps=50)
    c = reach_hemisphere(MobileRobot(), eta=0.2, trials=10, seed=6, steps=50)
    np.testing.assert_array_equal(a.path, b.path)
    assert not np.array_equal(a.path[0], c.path[0])


def test_mobile_rejects_bad_arguments() -> None:
    with pytest.raises(ks.InvalidInputError, match="fault must be one of"):
        faulty_robot("flat_tyre")
    with pytest.raises(ks.InvalidInputError, match=r"camera\.obscured"):
        PanoramicCamera(obscured=1.5)
    with pytest.raises(ks.InvalidInputError, match=r"start_distance\[0\]"):
        reach_hemisphere(MobileRobot(), eta=0.1, start_distance=(0.1, 1.0))


def test_panda_reaches_three_targets_within_limits_and_clear_of_collisions() -> None:
    robot = ks.load_robot("panda")
    start = robot.posture("default")
    hand = robot.frame_position(start, "panda_hand_tcp")
    targets = hand + np.array([[0.12, 0.12, -0.08], [0.0, -0.15, 0.05], [-0.1, 0.1, 0.12]])
    result = reach_targets(
        robot, targets, "panda_hand_tcp", joints=robot.joint_names[:7], start=start, seed=1
    )
    assert result.success
    assert len(result.targets) == 3
    for report in result.targets:
        assert report.final_distance <= 0.02
        assert 0.0 < report.efficiency <= 1.0
    positions = result.trajectory.positions
    assert np.all(positions >= robot.lower - 1e-9) and np.all(positions <= robot.upper + 1e-9)
    step = np.abs(np.diff(positions, axis=0)) / 0.05
    assert np.all(step <= robot.velocity_limit + 1e-6)
    for q in positions[::10]:
        assert robot.collision_distances(q).min_distance >= 0.01 - 1e-6
    np.testing.assert_allclose(result.effector[-1], robot.frame_position(positions[-1], "panda_hand_tcp"))
