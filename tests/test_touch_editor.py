"""TouchEditor: every edited posture verified independently (Pinocchio and coal: limits, every pair's
distance, the feet, balance), accept/correct/undo/redo, keyframe insertion, sparse projection."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.errors import InvalidInputError
from kinesynth.robots.support import support_polygon
from kinesynth.synthesis.touch import TouchEditor, TouchInterpreter

MARGIN = 0.01
DISTANCE_TOLERANCE = 1e-4
FRAME_TOLERANCE = 1e-4


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


def press(robot: ks.Robot, sensors: list[int], value: float) -> np.ndarray:
    touch = np.zeros(len(robot.skin))
    touch[sensors] = value
    return touch


def arm_sensors(robot: ks.Robot, side: str) -> list[int]:
    return [i for i, link in enumerate(robot.skin.links) if link.startswith(f"arm_{side}")]


def talos_motion(robot: ks.Robot) -> ks.KeyframeMotion:
    standing = robot.posture("standing")
    raised = standing.copy()
    raised[robot.joint_index("arm_left_4_joint")] = -1.0
    raised[robot.joint_index("arm_right_2_joint")] = -0.3
    return ks.KeyframeMotion([0.0, 1.0, 2.0], [standing, raised, standing], robot.joint_names, "minimum_jerk")


def verify(robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray | None, feet: dict | None = None) -> None:
    """Independent checks with Pinocchio and coal: limits, every active pair's distance, the soles' placements
    and the centre of mass over the support polygon."""
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper), "joint limits"
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    configuration = robot.to_configuration(q, base_pose)
    pin.computeDistances(model, data, geometry, geometry_data, configuration)
    distances = np.array([r.min_distance for r in geometry_data.distanceResults])
    short = np.flatnonzero(distances < robot.pair_margins(MARGIN) - DISTANCE_TOLERANCE)
    assert not len(short), [robot.collision_pairs[k] for k in short]
    if feet is None:
        return
    pin.framesForwardKinematics(model, data, configuration)
    for frame, placement in feet.items():
        error = pin.log6(placement.actInv(data.oMf[model.getFrameId(frame)])).vector
        assert np.linalg.norm(error[:3]) < FRAME_TOLERANCE and np.linalg.norm(error[3:]) < 1e-3, frame
    ids = [model.getFrameId(f) for f in feet]
    polygon = support_polygon(model, geometry, data, ids)
    com = pin.centerOfMass(model, data, configuration)
    assert polygon.contains(com[:2], 1e-4), "centre of mass outside the support polygon"


def sole_placements(robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray | None) -> dict:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_configuration(q, base_pose))
    return {f: data.oMf[robot.model.getFrameId(f)].copy() for f in robot.feet}


def test_every_edit_is_feasible_with_feet_and_balance(talos: ks.Robot) -> None:
    motion = talos_motion(talos)
    editor = TouchEditor(talos, motion, TouchInterpreter(talos, "kernel"), fixed_frames="feet", balance=True)
    feet = sole_placements(talos, motion.postures[1], talos.base_pose)
    rng = np.random.default_rng(0)
    left, right = arm_sensors(talos, "left"), arm_sensors(talos, "right")
    for k in range(4):
        sensor = int(rng.choice(left if k % 2 else right))
        proposal = editor.touch(1.0, press(talos, [sensor], 1.0))
        assert proposal.keyframe == 1 and not proposal.inserted
        verify(talos, proposal.result.q, proposal.result.base_pose, feet)
        edit = editor.accept() if k < 3 else editor.correct(0.3 * proposal.prediction)
        assert np.array_equal(editor.motion.postures[1], edit.result.q)
    assert len(editor.history) == 4 and editor.history[-1].kind == "corrected"
    assert np.linalg.norm(editor.motion.postures[1] - motion.postures[1]) > 0.05  # the touches moved it
    np.testing.assert_array_equal(editor.motion.postures[[0, 2]], motion.postures[[0, 2]])


def test_undo_and_redo_restore_the_motion_exactly(talos: ks.Robot) -> None:
    motion = talos_motion(talos)
    editor = TouchEditor(talos, motion, TouchInterpreter(talos, "passive"), fixed_frames="feet", balance=True)
    states = [editor.motion]
    for time, sensor in [(0.9, arm_sensors(talos, "left")[0]), (2.0, arm_sensors(talos, "right")[1])]:
        editor.touch(time, press(talos, [sensor], 0.8))
        editor.accept()
        states.append(editor.motion)
    editor.touch(1.4, press(talos, [arm_sensors(talos, "left")[2]], 0.8), insert=True)
    editor.accept()
    states.append(editor.motion)
    assert editor.motion.n_keyframes == 4 and editor.motion.times[2] == 1.4
    for expected in reversed(states[:-1]):
        back = editor.undo()
        np.testing.assert_array_equal(back.postures, expected.postures)
        np.testing.assert_array_equal(back.times, expected.times)
    with pytest.raises(InvalidInputError, match="nothing to undo"):
        editor.undo()
    for expected in states[1:]:
        forward = editor.redo()
        np.testing.assert_array_equal(forward.postures, expected.postures)
        np.testing.assert_array_equal(forward.times, expected.times)
    with pytest.raises(InvalidInputError, match="nothing to redo"):
        editor.redo()
    # A new edit after an undo drops the undone ones.
    editor.undo()
    editor.touch(0.0, press(talos, [arm_sensors(talos, "right")[0]], 0.5))
    editor.accept()
    assert len(editor.history) == 3
    with pytest.raises(InvalidInputError, match="nothing to redo"):
        editor.redo()


def test_a_correction_is_taught_and_understood_next_time(talos: ks.Robot) -> None:
    motion = talos_motion(talos)
    interpreter = TouchInterpreter(talos, "kernel")
    editor = TouchEditor(talos, motion, interpreter, fixed_frames="feet", balance=True)
    touch = press(talos, arm_sensors(talos, "left")[:2], 0.7)
    editor.touch(1.0, touch)
    wanted = np.zeros(talos.nq)
    wanted[talos.joint_index("arm_left_1_joint")] = 0.25
    edit = editor.correct(wanted)
    assert interpreter.n_examples == 1
    np.testing.assert_array_equal(interpreter.dataset.responses[0], wanted)
    np.testing.assert_array_equal(interpreter.dataset.postures[0], motion.postures[1])
    verify(
        talos,
        edit.result.q,
        edit.result.base_pose,
        sole_placements(talos, motion.postures[1], talos.base_pose),
    )
    # The same touch on the same posture is now read as the correction (the prior keeps a 1 % share).
    editor.undo()
    again = editor.touch(1.0, touch)
    assert np.linalg.norm(again.prediction - wanted) < 0.02 * np.linalg.norm(wanted) + 0.01 * np.linalg.norm(
        TouchInterpreter(talos, "passive").predict(touch, motion.postures[1])
    )


def test_sparse_projection_edits_stay_in_the_span_of_the_primitives(talos: ks.Robot) -> None:
    motion = talos_motion(talos)
    editor = TouchEditor(
        talos,
        motion,
        TouchInterpreter(talos, "passive"),
        fixed_frames="feet",
        balance=True,
        sparse={"lam": 1e-3},
    )
    # Sensors that the elbow moves (the joint the motion's primitive changes most).
    elbow = talos.joint_index("arm_left_4_joint")
    passive = TouchInterpreter(talos, "passive")
    sensors = [
        s
        for s in arm_sensors(talos, "left")
        if abs(passive.predict(press(talos, [s], 1.0), motion.postures[0])[elbow]) > 1e-2
    ][:3]
    proposal = editor.touch(0.0, press(talos, sensors, 1.0))
    assert proposal.sparse is not None and proposal.primitives is not None
    F = proposal.primitives.matrix
    np.testing.assert_allclose(proposal.requested, F @ proposal.sparse.coefficients, atol=1e-12)
    assert 1 <= len(proposal.sparse.support) <= F.shape[1]
    verify(
        talos,
        proposal.result.q,
        proposal.result.base_pose,
        sole_placements(talos, motion.postures[0], talos.base_pose),
    )
    editor.accept()
    # An accepted edit is no taught response; a correction is, and becomes a primitive of the next edit.
    editor.touch(0.0, press(talos, sensors, 1.0))
    editor.correct(np.where(np.array(talos.joint_names) == "arm_left_2_joint", 0.2, 0.0))
    third = editor.touch(2.0, press(talos, arm_sensors(talos, "right")[:2], 1.0))
    assert "response 0" in third.primitives.labels


def test_fixed_arm_edits_are_feasible() -> None:
    robot = ks.load_robot("ur5")
    q0 = robot.posture("neutral")
    motion = ks.KeyframeMotion([0.0, 1.0], [q0, q0 + 0.3], robot.joint_names, "cubic")
    editor = TouchEditor(robot, motion, TouchInterpreter(robot, "passive", gain=40.0))
    touched = [i for i, link in enumerate(robot.skin.links) if link in ("forearm_link", "wrist_1_link")]
    for sensor in touched[:4]:
        proposal = editor.touch(0.6, press(robot, [sensor], 1.0))
        assert proposal.keyframe == 1 and proposal.result.base_pose is None
        verify(robot, proposal.result.q, None)
        editor.accept()
    assert editor.motion.interpolation == "cubic"


def test_bad_editor_use_is_named(talos: ks.Robot) -> None:
    motion = talos_motion(talos)
    editor = TouchEditor(talos, motion, TouchInterpreter(talos, "passive"), fixed_frames="feet", balance=True)
    with pytest.raises(InvalidInputError, match="nothing to accept"):
        editor.accept()
    with pytest.raises(InvalidInputError, match=r"time must be a finite number in \[0.0, 2.0\]"):
        editor.touch(3.0, np.zeros(len(talos.skin)))
    with pytest.raises(InvalidInputError, match=r"touch\[5\] \(sensor 5 on link"):
        editor.touch(1.0, np.where(np.arange(len(talos.skin)) == 5, 2.0, 0.0))
    with pytest.raises(InvalidInputError, match="interpreter must be a TouchInterpreter of robot 'talos'"):
        TouchEditor(talos, motion, TouchInterpreter(ks.load_robot("ur5")))
    with pytest.raises(InvalidInputError, match="motion's joints"):
        TouchEditor(ks.load_robot("ur5"), motion, TouchInterpreter(ks.load_robot("ur5")))
    with pytest.raises(InvalidInputError, match="sparse has no field 'lambda'"):
        TouchEditor(talos, motion, TouchInterpreter(talos), sparse={"lambda": 1.0})
