"""The ISAC arm URDF against an independent Denavit-Hartenberg model of the same arm.

The URDF (kinesynth/robots/data/isac_arm.urdf) is loaded with Pinocchio; its forward kinematics must
agree with a hand-written standard DH table (A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)) computed
with plain numpy 4x4 products. The SRDF's named postures must be collision-free.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

JOINTS = (
    "right_shoulder_pitch",
    "right_shoulder_roll",
    "right_shoulder_yaw",
    "right_elbow",
    "right_wrist_pitch",
    "right_wrist_yaw",
)
LOWER = np.array([-1.0, -1.4, -1.5, 0.0, -1.2, -1.5])
UPPER = np.array([3.0, 0.35, 1.5, 2.4, 1.2, 1.5])

UPPER_ARM, FOREARM, HAND = 0.30, 0.28, 0.10
SHOULDER = np.array([0.0, -0.20, 1.20])  # in the torso frame (origin on the floor)

# Standard DH table: (theta offset, d, a, alpha); theta_i = q_i + offset_i.
# Frame 0 sits at the shoulder with z0 along the pitch axis (-y torso), x0 down the hanging arm.
DH = (
    (0.0, 0.0, 0.0, -np.pi / 2),  # 1 shoulder pitch: z1 = roll axis (+x torso at q = 0)
    (-np.pi / 2, 0.0, 0.0, np.pi / 2),  # 2 shoulder roll: z2 = upper-arm axis (+z, elbow -> shoulder)
    (np.pi / 2, -UPPER_ARM, 0.0, np.pi / 2),  # 3 shoulder yaw: down the arm to the elbow, z3 = -y
    (-np.pi / 2, 0.0, FOREARM, 0.0),  # 4 elbow: along the forearm (x4) to the wrist, z4 = -y
    (np.pi / 2, 0.0, 0.0, -np.pi / 2),  # 5 wrist pitch: z5 = hand axis (+z); frame 5 = torso axes at q = 0
    (0.0, -HAND, 0.0, 0.0),  # 6 wrist yaw: down the hand axis to the grasp point
)
# Torso -> DH frame 0: columns are x0 = -z, y0 = +x, z0 = -y of the torso.
BASE = np.eye(4)
BASE[:3, :3] = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
BASE[:3, 3] = SHOULDER
TOOL = np.eye(4)  # DH frame 6 is the right_hand frame


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_chain(q: np.ndarray) -> list[np.ndarray]:
    """World (torso) poses of DH frames 0..6, the last one times the tool transform."""
    frames = [BASE]
    for qi, (offset, d, a, alpha) in zip(q, DH, strict=True):
        frames.append(frames[-1] @ dh_matrix(qi + offset, d, a, alpha))
    frames[-1] = frames[-1] @ TOOL
    return frames


def dh_points(q: np.ndarray) -> dict[str, np.ndarray]:
    frames = dh_chain(q)
    return {
        "elbow": frames[3][:3, 3],
        "wrist": frames[5][:3, 3],
        "hand": frames[6][:3, 3],
        "hand_rotation": frames[6][:3, :3],
    }


def data_path(name: str) -> Path:
    return Path(str(resources.files("kinesynth.robots") / "data" / name))


URDF = data_path("isac_arm.urdf")
SRDF = data_path("isac_arm.srdf")


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF))


def pin_points(model: pin.Model, q: np.ndarray) -> dict[str, np.ndarray]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    hand = data.oMf[model.getFrameId("right_hand", pin.BODY)]
    return {
        "elbow": data.oMf[model.getFrameId("right_elbow", pin.JOINT)].translation.copy(),
        "wrist": data.oMf[model.getFrameId("right_wrist_pitch", pin.JOINT)].translation.copy(),
        "hand": hand.translation.copy(),
        "hand_rotation": hand.rotation.copy(),
        "shoulder": data.oMf[model.getFrameId("right_shoulder", pin.BODY)].translation.copy(),
    }


def random_postures(count: int = 50, seed: int = 20240613) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(LOWER, UPPER, size=(count, len(JOINTS)))


POSTURES = np.vstack([np.zeros((1, len(JOINTS))), random_postures()])


def test_joint_names_order_and_limits(model: pin.Model) -> None:
    assert model.nq == model.nv == 6
    assert tuple(model.names)[1:] == JOINTS
    np.testing.assert_allclose(model.lowerPositionLimit, LOWER)
    np.testing.assert_allclose(model.upperPositionLimit, UPPER)
    assert np.all((model.velocityLimit >= 1.5) & (model.velocityLimit <= 3.0))
    assert model.velocityLimit[0] <= model.velocityLimit[3] <= model.velocityLimit[5]
    np.testing.assert_allclose(model.effortLimit, [40.0, 40.0, 30.0, 25.0, 6.0, 6.0])


def test_fixed_base_and_frames(model: pin.Model) -> None:
    # no free flyer: six one-DOF revolute joints in a chain from the universe (the torso)
    assert all(
        joint.nq == joint.nv == 1 and joint.shortname().startswith("JointModelR")
        for joint in model.joints[1:]
    )
    assert list(model.parents) == [0, 0, 1, 2, 3, 4, 5]
    for frame in ("torso", "right_shoulder", "right_upper_arm", "right_forearm", "right_hand"):
        assert model.existFrame(frame), frame


@pytest.mark.parametrize("index", range(len(POSTURES)))
def test_forward_kinematics_matches_dh(model: pin.Model, index: int) -> None:
    q = POSTURES[index]
    got, want = pin_points(model, q), dh_points(q)
    for key in ("elbow", "wrist", "hand"):
        np.testing.assert_allclose(got[key], want[key], rtol=0.0, atol=1e-9, err_msg=f"{key} at q={q}")
    np.testing.assert_allclose(got["hand_rotation"], want["hand_rotation"], rtol=0.0, atol=1e-9)


def test_hanging_arm_at_zero(model: pin.Model) -> None:
    points = pin_points(model, np.zeros(6))
    np.testing.assert_allclose(points["elbow"], SHOULDER + np.array([0.0, 0.0, -0.30]), atol=1e-12)
    np.testing.assert_allclose(points["wrist"], SHOULDER + np.array([0.0, 0.0, -0.58]), atol=1e-12)
    np.testing.assert_allclose(points["hand"], SHOULDER + np.array([0.0, 0.0, -0.68]), atol=1e-12)
    np.testing.assert_allclose(points["hand_rotation"], np.eye(3), atol=1e-12)


def test_sign_conventions(model: pin.Model) -> None:
    def hand(**values: float) -> np.ndarray:
        q = np.array([values.get(name, 0.0) for name in JOINTS])
        return pin_points(model, q)["hand"] - SHOULDER

    assert hand(right_shoulder_pitch=0.5)[0] > 0.1  # flexion raises the arm forward
    assert hand(right_shoulder_roll=-0.5)[1] < -0.1  # negative roll = abduction, out to the right
    assert hand(right_shoulder_roll=0.3)[1] > 0.1  # positive roll = toward the body
    # positive humeral rotation is internal: with the elbow bent the forearm swings toward the body
    assert hand(right_elbow=1.57, right_shoulder_yaw=0.5)[1] > 0.1
    assert hand(right_elbow=1.0)[0] > 0.1  # elbow flexion brings the forearm forward


def test_link_lengths_and_shoulder_height(model: pin.Model) -> None:
    for q in POSTURES:
        points = pin_points(model, q)
        assert np.linalg.norm(points["elbow"] - points["shoulder"]) == pytest.approx(UPPER_ARM, abs=1e-9)
        assert np.linalg.norm(points["wrist"] - points["elbow"]) == pytest.approx(FOREARM, abs=1e-9)
        assert np.linalg.norm(points["hand"] - points["wrist"]) == pytest.approx(HAND, abs=1e-9)
        np.testing.assert_allclose(points["shoulder"], SHOULDER, atol=1e-12)
    assert SHOULDER[2] == pytest.approx(1.2, abs=0.02)


def srdf_posture(name: str) -> np.ndarray:
    root = ET.parse(SRDF).getroot()
    (state,) = [s for s in root.iter("group_state") if s.get("name") == name]
    assert state.get("group") == "right_arm"
    values = {j.get("name"): float(j.get("value")) for j in state.iter("joint")}
    assert set(values) == set(JOINTS)
    return np.array([values[name] for name in JOINTS])


def test_srdf_group_and_postures() -> None:
    root = ET.parse(SRDF).getroot()
    (group,) = [g for g in root.iter("group") if g.get("name") == "right_arm"]
    assert tuple(j.get("name") for j in group.iter("joint")) == JOINTS
    np.testing.assert_array_equal(srdf_posture("neutral"), np.zeros(6))
    rest = srdf_posture("rest")
    assert np.all((rest >= LOWER) & (rest <= UPPER))
    assert rest[JOINTS.index("right_elbow")] == pytest.approx(0.3, abs=0.1)


@pytest.mark.parametrize("posture", ["neutral", "rest"])
def test_named_postures_collision_free(model: pin.Model, posture: str) -> None:
    geom = pin.buildGeomFromUrdf(model, str(URDF), pin.COLLISION)
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, str(SRDF))
    names = {
        (geom.geometryObjects[p.first].name, geom.geometryObjects[p.second].name) for p in geom.collisionPairs
    }
    # adjacent pairs are disabled by the SRDF; the torso must still be checked against the whole arm
    assert ("right_upper_arm_0", "right_forearm_0") not in names
    assert ("right_forearm_0", "right_hand_0") not in names
    for link in ("right_upper_arm_0", "right_forearm_0", "right_hand_0"):
        assert ("torso_0", link) in names
    data, geom_data = model.createData(), pin.GeometryData(geom)
    pin.computeDistances(model, data, geom, geom_data, srdf_posture(posture))
    distances = {
        pair: result.min_distance
        for pair, result in zip(
            [
                (geom.geometryObjects[p.first].name, geom.geometryObjects[p.second].name)
                for p in geom.collisionPairs
            ],
            geom_data.distanceResults,
            strict=True,
        )
    }
    closest = min(distances, key=distances.get)
    assert distances[closest] > 0.02, f"{posture}: {closest} only {distances[closest]:.4f} m apart"
