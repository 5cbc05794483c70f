"""TouchClassifier (slides "Research topic 1"): self, environment and user presses told apart; the skin
kinematics and signed distances it stands on checked against Pinocchio and coal; the editor leaves out
presses that are not the user's."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.touch import TouchEditor, TouchInterpreter
from kinesynth.synthesis.touch.body import BodyKinematics
from kinesynth.synthesis.touch.classifier import TouchClassifier
from kinesynth.synthesis.touch.proximity import ShapeSet, box_distance
from kinesynth.synthesis.touch.streams import (
    ENVIRONMENT,
    NONE,
    SELF,
    USER,
    ContactGeometry,
    Scene,
    lowest_point,
    mixed_stream,
    reach_contact,
)


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


@pytest.fixture(scope="module")
def classifier(talos: ks.Robot) -> TouchClassifier:
    return TouchClassifier(talos)


def press(robot: ks.Robot, sensors: list[int], value: float = 0.7) -> np.ndarray:
    touch = np.zeros(len(robot.skin))
    touch[sensors] = value
    return touch


def shape_index(robot: ks.Robot, link: str) -> int:
    objects = robot.collision_model.geometryObjects
    return next(g for g, o in enumerate(objects) if robot.model.frames[o.parentFrame].name == link)


def test_skin_and_shape_placements_match_pinocchio(talos: ks.Robot) -> None:
    body = BodyKinematics(talos)
    rng = np.random.default_rng(3)
    q = rng.uniform(talos.lower, talos.upper)
    base = np.concatenate([[0.1, -0.2, 0.6], pin.Quaternion(pin.rpy.rpyToMatrix(0.4, -0.3, 1.1)).coeffs()])
    world = body.joints(q, base)
    points, normals = body.skin(world)
    expected_points, expected_normals = talos.skin_world(q, base)
    np.testing.assert_allclose(points, expected_points, atol=1e-12)
    np.testing.assert_allclose(normals, expected_normals, atol=1e-12)
    data = talos.update_kinematics(q, base)
    geometry_data = pin.GeometryData(talos.collision_model)
    pin.updateGeometryPlacements(talos.model, data, talos.collision_model, geometry_data)
    for g, placement in enumerate(body.shapes(world)):
        np.testing.assert_allclose(placement, geometry_data.oMg[g].homogeneous, atol=1e-12)


def test_signed_distances_bound_coal_from_below_and_are_exact_for_round_shapes() -> None:
    shapes = [coal.Box(0.2, 0.1, 0.4), coal.Sphere(0.05), coal.Capsule(0.04, 0.3), coal.Cylinder(0.05, 0.2)]
    hull = ks.load_robot("ur5").collision_model.geometryObjects[2].geometry
    shapes.append(hull)
    distances = ShapeSet(shapes)
    rng = np.random.default_rng(0)
    point, request = coal.Sphere(1e-9), coal.DistanceRequest()
    for g, shape in enumerate(shapes):
        local = rng.uniform(-0.3, 0.3, (60, 3))
        ours = distances.signed(np.full(60, g), local)
        for x, d in zip(local, ours, strict=True):
            exact = coal.distance(
                point,
                coal.Transform3s(np.eye(3), x),
                shape,
                coal.Transform3s(),
                request,
                coal.DistanceResult(),
            )
            if exact > 1e-6:  # outside: a lower bound, exact for the round shapes
                assert d <= exact + 1e-6
                if g in (1, 2, 3):
                    assert d == pytest.approx(exact, abs=1e-6)
            else:
                assert d <= 1e-6
    signed, normal = box_distance(np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.05]]), np.zeros(3), np.full(3, 0.1))
    np.testing.assert_allclose(signed, [0.4, -0.05])
    np.testing.assert_allclose(normal, [[0, 0, 1], [0, 0, 1]])


def test_a_hand_on_the_thigh_is_self_contact(talos: ks.Robot, classifier: TouchClassifier) -> None:
    sensor = next(s for s, link in enumerate(talos.skin.links) if link == "gripper_left_motor_double_link")
    q, gap = reach_contact(talos, talos.posture("standing"), sensor, shape_index(talos, "leg_left_3_link"))
    assert gap <= 0.008, "the hand did not reach the thigh"
    causes = classifier.classify(press(talos, [sensor]), q)
    assert causes.probabilities[sensor, 0] > 0.9
    assert causes.labels()[sensor] == "self"
    np.testing.assert_allclose(causes.probabilities[causes.pressed].sum(axis=1), 1.0)


def sitting(robot: ks.Robot) -> tuple[np.ndarray, np.ndarray]:
    q = robot.posture("standing")
    for side in ("left", "right"):
        q[robot.joint_index(f"leg_{side}_3_joint")] = -1.5
        q[robot.joint_index(f"leg_{side}_4_joint")] = 0.0
        q[robot.joint_index(f"leg_{side}_5_joint")] = 0.6
    base = robot.base_pose.copy()
    base[3:] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, -0.1, 0.0)).coeffs()
    base[2] = 0.0
    base[2] -= lowest_point(robot, BodyKinematics(robot), q, base)
    return q, base


def test_sitting_on_the_floor_is_environment_contact(talos: ks.Robot, classifier: TouchClassifier) -> None:
    q, base = sitting(talos)
    points, _ = talos.skin_world(q, base)
    on_floor = [int(s) for s in np.flatnonzero(points[:, 2] <= 0.008)]
    assert on_floor
    for model in (classifier, classifier.with_environment(floor_height=0.0)):
        causes = model.classify(press(talos, on_floor), q, base)
        assert np.all(causes.probabilities[on_floor, 1] > 0.9)
    # the same presses with the floor described far below are not explained by it
    causes = classifier.with_environment(floor_height=-0.5).classify(press(talos, on_floor), q, base)
    assert np.all(causes.probabilities[on_floor, 1] < 0.1)


def test_a_press_on_the_upper_arm_is_the_user(talos: ks.Robot, classifier: TouchClassifier) -> None:
    q = talos.posture("standing")
    arm = [s for s, link in enumerate(talos.skin.links) if link == "arm_right_3_link"]
    causes = classifier.classify(press(talos, arm[:1]), q)
    assert causes.probabilities[arm[0], 2] > 0.9
    assert causes.user().tolist() == [s == arm[0] for s in range(len(talos.skin))]
    assert not causes.pressed[arm[1:]].any() and np.all(causes.probabilities[~causes.pressed] == 0.0)


def test_a_hand_on_a_table_is_environment_contact(talos: ks.Robot, classifier: TouchClassifier) -> None:
    q = talos.posture("standing")
    points, _ = talos.skin_world(q)
    sensor = next(s for s, link in enumerate(talos.skin.links) if link == "gripper_right_base_link")
    half = np.array([0.3, 0.3, 0.02])
    table = classifier.with_environment(boxes=[(points[sensor] - [0.0, 0.0, half[2] + 0.002], half)])
    causes = table.classify(press(talos, [sensor]), q)
    assert causes.labels()[sensor] == "environment"
    assert classifier.classify(press(talos, [sensor]), q).labels()[sensor] == "user"


def test_the_editor_ignores_presses_that_are_not_the_users(
    talos: ks.Robot, classifier: TouchClassifier
) -> None:
    standing = talos.posture("standing")
    motion = ks.KeyframeMotion([0.0, 1.0], [standing, standing], talos.joint_names, "minimum_jerk")
    causes = ContactGeometry(talos).causes(standing, talos.base_pose, Scene(0.0), 0.008)
    soles = [int(s) for s in np.flatnonzero(causes == ENVIRONMENT)]
    assert soles, "no sole sensor is on the floor while standing"
    arm = next(s for s, link in enumerate(talos.skin.links) if link == "arm_left_5_link")
    touch = press(talos, [*soles, arm], 1.0)
    plain = TouchEditor(talos, motion, TouchInterpreter(talos, "passive"), fixed_frames="feet", balance=True)
    aware = TouchEditor(
        talos,
        motion,
        TouchInterpreter(talos, "passive"),
        fixed_frames="feet",
        balance=True,
        classifier=classifier,
    )
    with_floor, without_floor = plain.touch(1.0, touch), aware.touch(1.0, touch)
    assert np.all(without_floor.touch[soles] == 0.0) and without_floor.touch[arm] == 1.0
    assert np.any(with_floor.touch[soles] > 0.0)
    alone = aware.touch(1.0, press(talos, soles, 1.0))
    assert not alone.touch.any() and np.allclose(alone.prediction, 0.0)


def test_mixed_stream_truth_is_consistent(talos: ks.Robot) -> None:
    stream = mixed_stream(talos, 4, seed=5, kinds=("standing", "resting"))
    for reading in stream:
        pressed = reading.touch > 0
        assert np.array_equal(pressed, reading.causes != NONE)
        assert set(np.unique(reading.causes)) <= {SELF, ENVIRONMENT, USER, NONE}
        points, _ = talos.skin_world(reading.posture, reading.base_pose)
        floor = reading.scene.floor_height
        on_floor = reading.causes == ENVIRONMENT
        assert np.all(points[on_floor, 2] - floor <= 0.008 + 1e-9)


def test_bad_classifier_input_is_named(talos: ks.Robot, classifier: TouchClassifier) -> None:
    with pytest.raises(InvalidInputError, match="boxes"):
        TouchClassifier(talos, boxes=[((0, 0, 0),)])
    with pytest.raises(InvalidInputError, match="half_extents"):
        classifier.with_environment(boxes=[((0, 0, 0), (0.1, -0.1, 0.1))])
    with pytest.raises(InvalidInputError, match="floor_height"):
        TouchClassifier(talos, floor_height=float("nan"))
    with pytest.raises(InvalidInputError, match="sensor"):
        classifier.classify(np.zeros(3), talos.posture("standing"))
    with pytest.raises(InvalidInputError, match="posture"):
        classifier.classify(np.zeros(len(talos.skin)), np.zeros(3))
    with pytest.raises(InvalidInputError, match="classifier"):
        TouchEditor(
            talos,
            ks.KeyframeMotion([0.0, 1.0], [talos.posture("standing")] * 2, talos.joint_names),
            TouchInterpreter(talos, "passive"),
            classifier="yes",
        )


def test_body_pose_matches_the_joint_placements_and_is_cached(talos: ks.Robot) -> None:
    body = BodyKinematics(
        talos, marks=(np.array([talos.model.getJointId("arm_left_4_joint")]), np.ones((1, 3)))
    )
    rng = np.random.default_rng(5)
    q = rng.uniform(talos.lower, talos.upper)
    base = np.concatenate([[0.3, 0.1, 0.7], pin.Quaternion(pin.rpy.rpyToMatrix(-0.2, 0.5, 0.3)).coeffs()])
    pose = body.pose(q, base)
    world = body.joints(q, base)
    points, normals = body.skin(world)
    placements = body.shapes(world)
    np.testing.assert_allclose(pose.points, points, atol=1e-12)
    np.testing.assert_allclose(pose.normals, normals, atol=1e-12)
    np.testing.assert_allclose(pose.centers, placements[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(pose.rotations, placements[:, :3, :3], atol=1e-12)
    mark = talos.update_kinematics(q, base).oMi[talos.model.getJointId("arm_left_4_joint")].act(np.ones(3))
    np.testing.assert_allclose(pose.marks[0], mark, atol=1e-12)
    assert body.pose(q.copy(), base.copy()) is pose
    assert body.pose(q + 1e-9, base) is not pose


def test_broad_phase_keeps_every_pair_within_the_cutoff(talos: ks.Robot, classifier: TouchClassifier) -> None:
    pairs, rng = classifier.pairs, np.random.default_rng(7)
    cutoff = 0.05
    for _ in range(20):
        pose = classifier.body.pose(rng.uniform(talos.lower, talos.upper), None)
        offsets = pose.points[pairs.sensors] - pose.centers[pairs.shapes]
        truth = set(np.flatnonzero(np.linalg.norm(offsets, axis=1) - pairs.shape_radii <= cutoff).tolist())
        rows, found = pairs.near(pose.marks, pose.points, pose.centers, cutoff)
        assert set(rows.tolist()) == truth
        np.testing.assert_allclose(found, offsets[rows])
        some = rng.choice(len(talos.skin), 3, replace=False)
        rows, _ = pairs.near(pose.marks, pose.points, pose.centers, cutoff, some)
        assert set(rows.tolist()) == {r for r in truth if pairs.sensors[r] in some}


def test_coarse_bound_is_below_the_signed_distance() -> None:
    shapes = [coal.Box(0.2, 0.1, 0.4), coal.Sphere(0.05), coal.Capsule(0.04, 0.3), coal.Cylinder(0.05, 0.2)]
    shapes.append(ks.load_robot("ur5").collision_model.geometryObjects[2].geometry)
    distances = ShapeSet(shapes)
    rng = np.random.default_rng(1)
    for g in range(len(shapes)):
        local = rng.uniform(-0.4, 0.4, (200, 3))
        index = np.full(200, g)
        bound, exact = distances.bound(index, local), distances.signed(index, local)
        assert np.all(bound <= exact + 1e-12)
        assert np.any(bound > exact - 1e-3)  # the bound is tight somewhere (over a face)


def test_classify_computes_the_evidence_of_the_pressed_sensors(
    talos: ks.Robot, classifier: TouchClassifier
) -> None:
    q, base = sitting(talos)
    touch = press(talos, [0, 5, 40, 88])
    causes = classifier.classify(touch, q, base)
    self_gap, environment_gap = classifier.gaps(q, base)
    pressed = causes.pressed
    np.testing.assert_array_equal(causes.self_gap[pressed], self_gap[pressed])
    np.testing.assert_array_equal(causes.environment_gap[pressed], environment_gap[pressed])
    assert np.isnan(causes.self_gap[~pressed]).all()
    fresh = TouchClassifier(talos).gaps(q, base)  # a classifier without a cache gives the same gaps
    cutoff = classifier.contact_distance + 8.0 * classifier.width  # beyond it, gaps are lower bounds
    near = (fresh[0] < cutoff) | (self_gap < cutoff)
    assert near.any()
    np.testing.assert_allclose(fresh[0][near], self_gap[near], atol=1e-12)
    assert np.all(fresh[0][~near] >= cutoff) and np.all(self_gap[~near] >= cutoff)
    np.testing.assert_array_equal(fresh[1], environment_gap)
