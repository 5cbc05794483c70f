"""Robot models: every built-in robot loads with consistent joints, limits, postures and base; the
kinesynth kinematics API agrees with Pinocchio on the raw URDF; bad input raises kinesynth's errors.

Joint names and limits are checked against the URDF read independently with ``xml.etree``; the floor
contact of a humanoid's standing posture against coal's distance to the half-space z <= 0.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.errors import InvalidInputError, KinesynthError, RobotLoadError

BUILTIN_ROBOTS = ("talos", "g1", "romeo", "icub", "ur5", "panda", "isac_arm")
HUMANOIDS = ("talos", "g1", "romeo", "icub")
ARMS = ("ur5", "panda", "isac_arm")
#: Robots whose velocity limits the registry overrides (iCub's URDF carries a 100 rad/s placeholder).
VELOCITY_OVERRIDE = {"icub": 10.0}


def urdf_joints(path: str) -> dict[str, ET.Element]:
    """Top-level ``<joint>`` elements of a URDF by name (transmissions also hold ``<joint>`` tags)."""
    return {joint.get("name"): joint for joint in ET.parse(path).getroot().findall("joint")}


def random_posture(robot: ks.Robot, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper)


# ------------------------------------------------------------------------------------------- registry
def test_list_robots_is_the_documented_set() -> None:
    assert sorted(ks.list_robots()) == sorted(BUILTIN_ROBOTS)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_loading_is_cached(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    assert isinstance(robot, ks.Robot)
    assert ks.load_robot(name) is robot
    assert robot.name == name


# --------------------------------------------------------------------------------------- joints/limits
@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_joint_names_are_the_urdf_movable_joints_in_model_order(
    robots: dict[str, ks.Robot], name: str
) -> None:
    robot = robots[name]
    joints = urdf_joints(robot.info.urdf_path)
    movable = {n for n, j in joints.items() if j.get("type") not in ("fixed",)}
    assert set(robot.joint_names) == movable
    assert len(robot.joint_names) == len(set(robot.joint_names)) == robot.nq
    model_order = [
        robot.model.names[j] for j in range(1, robot.model.njoints) if robot.model.joints[j].nq == 1
    ]
    assert robot.joint_names == model_order


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_limit_arrays(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    arrays = {
        "lower": robot.lower,
        "upper": robot.upper,
        "velocity": robot.velocity_limit,
        "effort": robot.effort_limit,
        "acceleration": robot.acceleration_limit,
    }
    for label, array in arrays.items():
        assert isinstance(array, np.ndarray) and array.shape == (robot.nq,), label
        assert np.all(np.isfinite(array)), label
    assert np.all(robot.lower < robot.upper)
    for label in ("velocity", "effort", "acceleration"):
        assert np.all(arrays[label] > 0), f"{name}: non-positive {label} limit"

    # The values are the URDF's (read independently), except documented velocity overrides.
    joints = urdf_joints(robot.info.urdf_path)
    for i, joint in enumerate(robot.joint_names):
        limit = joints[joint].find("limit")
        assert limit is not None, joint
        assert robot.lower[i] == pytest.approx(float(limit.get("lower")), abs=1e-12), joint
        assert robot.upper[i] == pytest.approx(float(limit.get("upper")), abs=1e-12), joint
        assert robot.effort_limit[i] == pytest.approx(float(limit.get("effort")), abs=1e-12), joint
        velocity = VELOCITY_OVERRIDE.get(name, float(limit.get("velocity")))
        assert robot.velocity_limit[i] == pytest.approx(velocity, abs=1e-12), joint


def test_panda_acceleration_limits_are_frankas() -> None:
    robot = ks.load_robot("panda")
    published = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
    for i, value in enumerate(published):
        assert robot.acceleration_limit[robot.joint_index(f"panda_joint{i + 1}")] == value


# ------------------------------------------------------------------------------------ base and posture
@pytest.mark.parametrize("name", HUMANOIDS)
def test_humanoid_stands_on_the_floor(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    assert robot.has_floating_base
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert robot.base_pose is not None and robot.base_pose.shape == (7,)
    assert "standing" in robot.posture_names

    configuration = robot.to_configuration(robot.posture("standing"))
    data = robot.model.createData()
    geometry_data = pin.GeometryData(robot.collision_model)
    pin.framesForwardKinematics(robot.model, data, configuration)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, geometry_data)
    floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    heights = []
    for obj, placement in zip(robot.collision_model.geometryObjects, geometry_data.oMg, strict=True):
        result = coal.DistanceResult()
        heights.append(
            coal.distance(
                obj.geometry,
                coal.Transform3s(placement.rotation, placement.translation),
                floor,
                coal.Transform3s(),
                coal.DistanceRequest(),
                result,
            )
        )
    lowest = min(heights)
    assert abs(lowest) < 1e-6, f"{name}: lowest collision point of the standing posture at z = {lowest}"


@pytest.mark.parametrize("name", ARMS)
def test_arms_have_a_fixed_base(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    assert not robot.has_floating_base
    assert robot.base_pose is None
    assert robot.model.nq == robot.nq
    with pytest.raises(InvalidInputError, match="fixed base"):
        robot.to_configuration(robot.posture("neutral"), base_pose=np.array([0, 0, 0, 0, 0, 0, 1.0]))


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_named_postures_within_limits(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    assert "neutral" in robot.posture_names
    for posture in robot.posture_names:
        q = robot.posture(posture)
        assert q.shape == (robot.nq,), posture
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper), f"{name} {posture!r} outside its limits"
    # A fresh copy: editing it does not change the stored posture.
    q = robot.posture("neutral")
    q += 1.0
    assert not np.array_equal(robot.posture("neutral"), q)


def test_srdf_group_states_become_postures() -> None:
    talos = ks.load_robot("talos")
    assert "half_sitting" in talos.posture_names
    np.testing.assert_array_equal(talos.posture("standing"), talos.posture("half_sitting"))
    isac = ks.load_robot("isac_arm")
    rest = isac.posture("rest")
    assert rest[isac.joint_index("right_elbow")] == pytest.approx(0.3)
    assert rest[isac.joint_index("right_wrist_yaw")] == pytest.approx(1.2)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_to_configuration_places_each_joint_at_its_index(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    model = robot.model
    q = random_posture(robot, seed=3)
    configuration = robot.to_configuration(q)
    assert configuration.shape == (model.nq,)
    for i, joint in enumerate(robot.joint_names):
        assert configuration[model.joints[model.getJointId(joint)].idx_q] == q[i], joint
    if robot.has_floating_base:
        np.testing.assert_array_equal(configuration[:7], robot.base_pose)
        assert np.linalg.norm(configuration[3:7]) == pytest.approx(1.0)
        pose = np.array([0.1, -0.2, 0.9, 0.0, 0.0, np.sin(0.3), np.cos(0.3)])
        np.testing.assert_array_equal(robot.to_configuration(q, base_pose=pose)[:7], pose)
        with pytest.raises(InvalidInputError, match="base_pose"):
            robot.to_configuration(q, base_pose=np.zeros(6))


# ------------------------------------------------------------------------- kinematics on the isac arm
@pytest.fixture(scope="module")
def raw_isac() -> pin.Model:
    """The isac_arm URDF shipped with the package, loaded directly with Pinocchio."""
    path = Path(str(resources.files("kinesynth.robots") / "data" / "isac_arm.urdf"))
    return pin.buildModelFromUrdf(str(path))


def raw_configuration(raw: pin.Model, robot: ks.Robot, q: np.ndarray) -> np.ndarray:
    configuration = pin.neutral(raw)
    for i, joint in enumerate(robot.joint_names):
        configuration[raw.joints[raw.getJointId(joint)].idx_q] = q[i]
    return configuration


def test_isac_urdf_is_the_packaged_one(robots: dict[str, ks.Robot]) -> None:
    path = Path(str(resources.files("kinesynth.robots") / "data" / "isac_arm.urdf"))
    assert Path(robots["isac_arm"].info.urdf_path).resolve() == path.resolve()


def test_isac_frames_exist(robots: dict[str, ks.Robot]) -> None:
    robot = robots["isac_arm"]
    for frame in ("right_shoulder", "right_hand"):
        assert robot.model.existFrame(frame)
        assert robot.model.frames[robot.frame_id(frame)].name == frame
    # The shoulder frame sits above every joint of the arm: it does not move with the posture.
    for seed in range(3):
        position = robot.frame_position(random_posture(robot, seed), "right_shoulder")
        np.testing.assert_allclose(position, robot.frame_position(robot.posture("neutral"), "right_shoulder"))


@pytest.mark.parametrize("seed", range(5))
def test_isac_frame_position_matches_pinocchio(
    robots: dict[str, ks.Robot], raw_isac: pin.Model, seed: int
) -> None:
    robot = robots["isac_arm"]
    q = random_posture(robot, seed)
    data = raw_isac.createData()
    pin.framesForwardKinematics(raw_isac, data, raw_configuration(raw_isac, robot, q))
    for frame in ("right_hand", "right_shoulder"):
        expected = data.oMf[raw_isac.getFrameId(frame)]
        np.testing.assert_allclose(robot.frame_position(q, frame), expected.translation, atol=1e-12)
        placement = robot.frame_placement(q, frame)
        np.testing.assert_allclose(placement.rotation, expected.rotation, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_isac_center_of_mass_matches_pinocchio(
    robots: dict[str, ks.Robot], raw_isac: pin.Model, seed: int
) -> None:
    robot = robots["isac_arm"]
    q = random_posture(robot, seed)
    expected = pin.centerOfMass(raw_isac, raw_isac.createData(), raw_configuration(raw_isac, robot, q))
    np.testing.assert_allclose(robot.center_of_mass(q), expected, atol=1e-12)
    # The cached kinematics must not go stale after a centre-of-mass call.
    np.testing.assert_allclose(
        robot.center_of_mass(robot.posture("neutral")), robot.center_of_mass(robot.posture("neutral"))
    )


def finite_difference_jacobian(robot: ks.Robot, q: np.ndarray, frame: str, step: float = 1e-6) -> np.ndarray:
    """Central differences of the frame's world position (rows 0-2) and orientation (rows 3-5)."""
    jacobian = np.zeros((6, robot.nq))
    for i in range(robot.nq):
        plus, minus = q.copy(), q.copy()
        plus[i] += step
        minus[i] -= step
        a, b = robot.frame_placement(plus, frame), robot.frame_placement(minus, frame)
        jacobian[:3, i] = (a.translation - b.translation) / (2 * step)
        jacobian[3:, i] = pin.log3(a.rotation @ b.rotation.T) / (2 * step)
    return jacobian


@pytest.mark.parametrize(("name", "frame"), [("isac_arm", "right_hand"), ("talos", "arm_left_7_link")])
@pytest.mark.parametrize("seed", range(2))
def test_frame_jacobian_matches_finite_differences(
    robots: dict[str, ks.Robot], name: str, frame: str, seed: int
) -> None:
    robot = robots[name]
    q = random_posture(robot, seed)
    jacobian = robot.frame_jacobian(q, frame)
    assert jacobian.shape == (6, robot.nq)
    np.testing.assert_allclose(jacobian, finite_difference_jacobian(robot, q, frame), atol=1e-6)
    if robot.has_floating_base:
        assert robot.frame_jacobian(q, frame, include_base=True).shape == (6, robot.model.nv)
    # frame_position after frame_jacobian still reflects q (no stale kinematics).
    other = random_posture(robot, seed + 10)
    robot.frame_position(other, frame)
    robot.frame_jacobian(q, frame)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_configuration(other))
    np.testing.assert_allclose(
        robot.frame_position(other, frame), data.oMf[robot.frame_id(frame)].translation
    )


# --------------------------------------------------------------------------------------------- errors
def test_unknown_robot_name_lists_builtins() -> None:
    with pytest.raises(RobotLoadError) as error:
        ks.load_robot("not_a_robot")
    message = str(error.value)
    assert "not_a_robot" in message
    for name in BUILTIN_ROBOTS:
        assert name in message
    assert isinstance(error.value, KinesynthError)


def test_missing_urdf_path_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere" / "robot.urdf"
    with pytest.raises(RobotLoadError, match="does not exist") as error:
        ks.load_robot(missing)
    assert str(missing.resolve()) in str(error.value)


def test_garbage_urdf_is_named(tmp_path: Path) -> None:
    path = tmp_path / "garbage.urdf"
    path.write_text("this is <not xml at all")
    with pytest.raises(RobotLoadError) as error:
        ks.load_robot(path)
    assert str(path.resolve()) in str(error.value)


@pytest.mark.parametrize(
    "text",
    [
        '<?xml version="1.0"?>\n<notarobot><link name="a"/></notarobot>\n',
        '<?xml version="1.0"?>\n<robot name="empty"></robot>\n',
    ],
    ids=["not-a-robot-element", "robot-without-links"],
)
def test_well_formed_xml_that_is_not_a_urdf_robot(tmp_path: Path, text: str) -> None:
    path = tmp_path / "wrong.urdf"
    path.write_text(text)
    with pytest.raises(RobotLoadError) as error:
        ks.load_robot(path)
    assert str(path.resolve()) in str(error.value)


def test_continuous_joint_is_rejected_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "wheel.urdf"
    path.write_text(
        """<?xml version="1.0"?>
<robot name="wheel">
  <link name="base"/>
  <link name="wheel_link"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="wheel_link"/><axis xyz="0 0 1"/>
  </joint>
</robot>
"""
    )
    with pytest.raises(RobotLoadError, match="spin"):
        ks.load_robot(path)


def test_missing_srdf_is_named(tmp_path: Path) -> None:
    urdf = tmp_path / "one.urdf"
    urdf.write_text(
        """<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="tip"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="tip"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""
    )
    srdf = tmp_path / "absent.srdf"
    with pytest.raises(RobotLoadError, match=r"absent\.srdf"):
        ks.load_robot(urdf, srdf=srdf)


def test_builtin_rejects_urdf_options() -> None:
    with pytest.raises(InvalidInputError, match="ur5"):
        ks.load_robot("ur5", floating_base=True)


@pytest.mark.parametrize("name", ["talos", "isac_arm"])
def test_posture_of_wrong_shape(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    calls = {
        "to_configuration": robot.to_configuration,
        "collision_distances": robot.collision_distances,
        "frame_position": lambda q: robot.frame_position(q, robot.joint_names[0]),
        "center_of_mass": robot.center_of_mass,
        "skin_world": robot.skin_world,
    }
    for label, call in calls.items():
        for bad in (np.zeros(robot.nq - 1), np.zeros(robot.nq + 1), np.zeros((1, robot.nq))):
            with pytest.raises(InvalidInputError, match=rf"\({robot.nq},\)") as error:
                call(bad)
            assert name in str(error.value), label


@pytest.mark.parametrize("name", ["talos", "isac_arm"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_posture_names_the_joint(robots: dict[str, ks.Robot], name: str, value: float) -> None:
    robot = robots[name]
    index = robot.nq // 2
    q = robot.posture("neutral")
    q[index] = value
    for call in (robot.to_configuration, robot.collision_distances, robot.center_of_mass):
        with pytest.raises(InvalidInputError) as error:
            call(q)
        assert robot.joint_names[index] in str(error.value)


def test_unknown_posture_name(robots: dict[str, ks.Robot]) -> None:
    robot = robots["talos"]
    with pytest.raises(InvalidInputError) as error:
        robot.posture("moonwalk")
    message = str(error.value)
    assert "moonwalk" in message
    assert "neutral" in message and "standing" in message


def test_unknown_frame_name(robots: dict[str, ks.Robot]) -> None:
    robot = robots["ur5"]
    q = robot.posture("neutral")
    for call in (robot.frame_position, robot.frame_placement, robot.frame_jacobian):
        with pytest.raises(InvalidInputError, match="no_such_frame"):
            call(q, "no_such_frame")


def test_unknown_joint_name(robots: dict[str, ks.Robot]) -> None:
    with pytest.raises(InvalidInputError, match="elbow_joint_x"):
        robots["ur5"].joint_index("elbow_joint_x")


def test_non_finite_max_distance(robots: dict[str, ks.Robot]) -> None:
    robot = robots["ur5"]
    with pytest.raises(InvalidInputError, match="max_distance"):
        robot.collision_distances(robot.posture("neutral"), max_distance=np.inf)


# ------------------------------------------------------------------- issue 12: hostile input, robot side
ONE_JOINT = """<?xml version="1.0"?>
<robot name="hinge">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="tip"><collision><origin xyz="0 0 0.3"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="hinge" type="revolute">
    <origin xyz="0 0 0.1"/><parent link="base"/><child link="tip"/><axis xyz="0 1 0"/>
    <limit lower="LOWER" upper="UPPER" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def write_urdf(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("floating_base", [False, True])
def test_single_link_urdf_without_joints_is_refused_naming_the_file(
    tmp_path: Path, floating_base: bool
) -> None:
    """Issue 12, item 6: a URDF with one link and no joint gave an IndexError."""
    path = write_urdf(
        tmp_path,
        '<robot name="one"><link name="base"><collision><geometry><box size="1 1 1"/>'
        "</geometry></collision></link></robot>",
    )
    with pytest.raises(RobotLoadError, match="no joint to move") as error:
        ks.load_robot(path, floating_base=floating_base)
    assert str(path.resolve()) in str(error.value)


@pytest.mark.parametrize(("lower", "upper"), [("1.0", "-1.0"), ("0.5", "0.25")])
def test_joint_limit_lower_above_upper_names_the_joint(tmp_path: Path, lower: str, upper: str) -> None:
    """Issue 12, item 6: lower > upper gave NumPy's 'high - low < 0' naming no joint."""
    path = write_urdf(tmp_path, ONE_JOINT.replace("LOWER", lower).replace("UPPER", upper))
    with pytest.raises(RobotLoadError) as error:
        ks.load_robot(path)
    message = str(error.value)
    assert "'hinge'" in message and "lower limit" in message and lower in message
    assert str(path.resolve()) in message


def test_valid_one_joint_urdf_loads(tmp_path: Path) -> None:
    """The checks refuse only what is wrong: the same file with lower < upper loads."""
    robot = ks.load_robot(write_urdf(tmp_path, ONE_JOINT.replace("LOWER", "-1").replace("UPPER", "1")))
    assert robot.joint_names == ["hinge"]
    assert robot.lower.tolist() == [-1.0] and robot.upper.tolist() == [1.0]


def test_urdfdom_diagnostics_become_the_error_not_stderr(
    tmp_path: Path, capfd: pytest.CaptureFixture
) -> None:
    """Issue 12, item 6: urdfdom printed "Error: Could not find the 'robot' element" before the error."""
    path = write_urdf(tmp_path, '<?xml version="1.0"?>\n<notarobot><link name="a"/></notarobot>\n')
    with pytest.raises(RobotLoadError) as error:
        ks.load_robot(path)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    message = str(error.value)
    assert "Could not find the 'robot' element" in message
    assert "model.cpp" not in message and "\n" not in message  # the parser's source location is dropped


@pytest.mark.parametrize(
    "text",
    [
        '<robot name="one"><link name="base"/></robot>',
        ONE_JOINT.replace("LOWER", "1").replace("UPPER", "-1"),
        '<?xml version="1.0"?>\n<notarobot/>\n',
    ],
    ids=["no-joint", "lower-above-upper", "not-a-robot"],
)
def test_robots_show_of_a_bad_urdf_prints_one_line_and_exits_2(
    tmp_path: Path, capfd: pytest.CaptureFixture, text: str
) -> None:
    """Issue 12, item 6: ``kinesynth robots show FILE`` printed a traceback."""
    from kinesynth.cli import main

    path = write_urdf(tmp_path, text, "show_me.urdf")
    assert main(["robots", "show", str(path)]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("kinesynth: error: ")
    assert "show_me.urdf" in lines[0] and "Traceback" not in err


@pytest.mark.parametrize("name", ["", "   "])
def test_empty_robot_name_says_what_is_valid(name: str) -> None:
    """Issue 12, item 12: ``load_robot("")`` said the current folder "does not exist"."""
    with pytest.raises(InvalidInputError) as error:
        ks.load_robot(name)
    message = str(error.value)
    assert "does not exist" not in message
    assert "name_or_path" in message and "talos" in message and ".urdf" in message


def test_folder_given_as_urdf_path_is_called_a_folder(tmp_path: Path) -> None:
    """Issue 12, item 12: a folder got the same "does not exist" message."""
    for folder in (tmp_path, tmp_path / "looks_like.urdf"):
        folder.mkdir(exist_ok=True)
        with pytest.raises(RobotLoadError) as error:
            ks.load_robot(folder)
        assert "is a folder" in str(error.value) and "does not exist" not in str(error.value)


@pytest.mark.parametrize("bad", [None, 3, 2.5, b"talos", ["talos"]])
def test_robot_name_of_wrong_type(bad: object) -> None:
    with pytest.raises(InvalidInputError, match="name_or_path"):
        ks.load_robot(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", ["yes", 1, 0.5])
def test_floating_base_must_be_a_bool(tmp_path: Path, bad: object) -> None:
    path = write_urdf(tmp_path, ONE_JOINT.replace("LOWER", "-1").replace("UPPER", "1"))
    with pytest.raises(InvalidInputError, match="floating_base"):
        ks.load_robot(path, floating_base=bad)  # type: ignore[arg-type]


def posture_calls(robot: ks.Robot) -> dict:
    """Every public Robot method that takes a posture, as ``q -> result``."""
    frame = robot.model.frames[robot.model.nframes - 1].name
    return {
        "check_posture": robot.check_posture,
        "within_limits": robot.within_limits,
        "to_configuration": robot.to_configuration,
        "update_kinematics": robot.update_kinematics,
        "frame_placement": lambda q: robot.frame_placement(q, frame),
        "frame_position": lambda q: robot.frame_position(q, frame),
        "frame_jacobian": lambda q: robot.frame_jacobian(q, frame),
        "center_of_mass": robot.center_of_mass,
        "collision_distances": robot.collision_distances,
        "skin_world": robot.skin_world,
    }


@pytest.mark.parametrize("name", ["talos", "isac_arm"])
def test_posture_of_strings_or_ragged_list_names_the_argument(robots: dict[str, ks.Robot], name: str) -> None:
    """Issue 12, item 10: a posture of strings or a ragged list gave a NumPy error naming no argument."""
    robot = robots[name]
    strings = ["0.1"] * robot.nq
    ragged = [[0.0, 0.1]] + [0.0] * (robot.nq - 1)
    for label, call in posture_calls(robot).items():
        for bad in (strings, ragged, "0.1", None, [None] * robot.nq, [True] * robot.nq):
            with pytest.raises(InvalidInputError) as error:
                call(bad)
            message = str(error.value)
            argument = "posture" if label == "check_posture" else "q"
            assert message.startswith(argument), (label, message)


BAD_BASE_POSES = {
    "nan": np.full(7, np.nan),
    "inf-position": [np.inf, 0, 1, 0, 0, 0, 1],
    "zero-quaternion": [0, 0, 1, 0, 0, 0, 0],
    "non-unit-quaternion": [0, 0, 1, 0, 0, 0, 5],
    "slightly-non-unit": [0, 0, 1, 0, 0, 0, 1.001],
    "short": [0, 0, 1, 0, 0, 1],
    "strings": ["0"] * 7,
}


@pytest.mark.parametrize("bad", BAD_BASE_POSES.values(), ids=BAD_BASE_POSES.keys())
def test_bad_base_pose_is_refused_by_every_method(robots: dict[str, ks.Robot], bad: object) -> None:
    """Issue 12, item 1 (robot side): a NaN base pose gave min_distance 0.0; non-unit quaternions passed."""
    robot = robots["talos"]
    q = robot.posture("standing")
    calls = {
        "to_configuration": lambda: robot.to_configuration(q, bad),
        "update_kinematics": lambda: robot.update_kinematics(q, bad),
        "frame_placement": lambda: robot.frame_placement(q, robot.feet[0], bad),
        "frame_position": lambda: robot.frame_position(q, robot.feet[0], bad),
        "frame_jacobian": lambda: robot.frame_jacobian(q, robot.feet[0], base_pose=bad),
        "center_of_mass": lambda: robot.center_of_mass(q, bad),
        "collision_distances": lambda: robot.collision_distances(q, base_pose=bad),
        "skin_world": lambda: robot.skin_world(q, bad),
    }
    for label, call in calls.items():
        with pytest.raises(InvalidInputError, match="base_pose"):
            call()
        assert label


def test_unit_quaternion_base_pose_is_accepted_and_used(robots: dict[str, ks.Robot]) -> None:
    """A valid base pose moves the robot: the checks do not refuse it, nor lose it."""
    robot = robots["talos"]
    q = robot.posture("standing")
    half = np.sqrt(0.5)
    pose = np.array([0.3, -0.2, robot.base_pose[2], 0.0, 0.0, half, half])  # 90 degrees about z
    configuration = robot.to_configuration(q, pose)
    np.testing.assert_allclose(configuration[:7], pose, atol=1e-15)
    moved = robot.frame_position(q, robot.feet[0], pose) - pose[:3]
    still = robot.frame_position(q, robot.feet[0]) - robot.base_pose[:3]
    np.testing.assert_allclose(moved, [-still[1], still[0], still[2]], atol=1e-12)


def test_fixed_base_robot_refuses_a_base_pose(robots: dict[str, ks.Robot]) -> None:
    robot = robots["isac_arm"]
    with pytest.raises(InvalidInputError, match="fixed base"):
        robot.collision_distances(robot.posture("rest"), base_pose=[0, 0, 0, 0, 0, 0, 1])


@pytest.mark.parametrize("bad", ["0.01", None, np.nan, -0.01, [0.01]])
def test_pair_margins_checks_the_margin(robots: dict[str, ks.Robot], bad: object) -> None:
    with pytest.raises(InvalidInputError, match="margin"):
        robots["isac_arm"].pair_margins(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda r: r.posture(["rest"]), "posture"),
        (lambda r: r.frame_id(3), "frame"),
        (lambda r: r.joint_index(None), "name"),
        (lambda r: r.within_limits(r.posture("rest"), tolerance="0"), "tolerance"),
        (lambda r: r.within_limits(r.posture("rest"), tolerance=-1.0), "tolerance"),
        (lambda r: r.frame_jacobian(r.posture("rest"), "right_hand", reference="world"), "reference"),
        (lambda r: r.frame_jacobian(r.posture("rest"), "right_hand", include_base=None), "include_base"),
    ],
)
def test_name_and_option_arguments_are_checked(robots: dict[str, ks.Robot], call, argument: str) -> None:
    with pytest.raises(InvalidInputError, match=argument):
        call(robots["isac_arm"])
