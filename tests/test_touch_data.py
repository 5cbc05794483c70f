"""Touch data: touch vectors checked sensor by sensor, gravity context, datasets saved as NPZ + JSON and
refused on another robot."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.touch import TouchDataset, TouchInterpreter, gravity_direction
from kinesynth.synthesis.touch.data import TouchDataFileError

BARE_URDF = """<robot name="bare">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


def test_bad_touch_vectors_name_the_sensor(talos: ks.Robot) -> None:
    interp = TouchInterpreter(talos, "passive")
    q = talos.posture("standing")
    S = len(talos.skin)
    link = talos.skin.links
    with pytest.raises(
        InvalidInputError,
        match=rf"shape \({S},\).*first sensor without a value is sensor 89 on link '{link[89]}'",
    ):
        interp.predict(np.zeros(S - 1), q)
    with pytest.raises(InvalidInputError, match=rf"shape \({S},\).*sensors are 0 to {S - 1}"):
        interp.predict(np.zeros(S + 2), q)
    for value in (1.5, -0.1, np.nan, np.inf):
        touch = np.zeros(S)
        touch[17] = value
        with pytest.raises(
            InvalidInputError, match=rf"touch\[17\] \(sensor 17 on link '{link[17]}'\).*in \[0, 1\]"
        ):
            interp.predict(touch, q)
    touches = np.zeros((4, S))
    touches[2, 40] = 2.0
    with pytest.raises(InvalidInputError, match=rf"touches\[2, 40\] \(sensor 40 on link '{link[40]}'\)"):
        TouchInterpreter(talos).fit(touches, np.tile(q, (4, 1)), np.zeros((4, talos.nq)))
    with pytest.raises(InvalidInputError, match=r"touch\[3\] \(sensor 3"):
        TouchInterpreter(talos).teach(np.where(np.arange(S) == 3, np.nan, 0.0), q, np.zeros(talos.nq))
    with pytest.raises(InvalidInputError, match="real numbers"):
        interp.predict(["a"] * S, q)


def test_a_robot_without_skin_cannot_be_touched(tmp_path: Path) -> None:
    urdf = tmp_path / "bare.urdf"
    urdf.write_text(BARE_URDF)
    robot = ks.load_robot(urdf)
    assert len(robot.skin) == 0
    with pytest.raises(InvalidInputError, match="robot 'bare' has no tactile skin"):
        TouchInterpreter(robot)
    with pytest.raises(InvalidInputError, match="no tactile skin"):
        TouchDataset.for_robot(robot)


def test_other_bad_arguments_are_named(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    touch = np.zeros(len(talos.skin))
    interp = TouchInterpreter(talos)
    with pytest.raises(InvalidInputError, match=r"posture.*shape \(32,\)"):
        interp.predict(touch, q[:5])
    with pytest.raises(InvalidInputError, match="arm_left_1_joint"):
        interp.teach(touch, q, np.where(np.array(talos.joint_names) == "arm_left_1_joint", np.nan, 0.0))
    with pytest.raises(InvalidInputError, match=r"gravity\[0\].*non-zero"):
        interp.predict(touch, q, gravity=[0.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match=r"responses must have shape \(2, 32\)"):
        interp.fit(np.zeros((2, len(talos.skin))), np.tile(q, (2, 1)), np.zeros((3, talos.nq)))


def test_gravity_comes_from_the_base_orientation() -> None:
    talos, arm = ks.load_robot("talos"), ks.load_robot("ur5")
    np.testing.assert_allclose(gravity_direction(talos), [0.0, 0.0, -1.0], atol=1e-12)
    # Lying on the back: the base pitched by +90° about y, so the torso's x axis points down.
    pose = talos.base_pose.copy()
    pose[3:] = [0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)]
    np.testing.assert_allclose(gravity_direction(talos, pose), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(gravity_direction(arm), [0.0, 0.0, -1.0])
    with pytest.raises(InvalidInputError, match="fixed base"):
        gravity_direction(arm, pose)


def test_dataset_saves_and_loads_without_pickle(talos: ks.Robot, tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    interp = TouchInterpreter(talos)
    for _ in range(7):
        interp.teach(
            rng.uniform(0, 1, len(talos.skin)),
            rng.normal(size=talos.nq),
            rng.normal(size=talos.nq),
            rng.normal(size=3),
        )
    path = tmp_path / "taught.npz"
    interp.dataset.save(path)
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == sorted(
            f"{k}.npy" for k in ("meta", "sensor_positions", "touches", "postures", "gravity", "responses")
        )
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
    assert meta["joint_names"] == talos.joint_names and meta["sensor_names"] == list(talos.skin.names)
    loaded = TouchDataset.load(path, robot=talos)
    for name in ("touches", "postures", "gravity", "responses"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(interp.dataset, name))
    again = TouchInterpreter(talos).fit_dataset(loaded)
    probe = rng.uniform(0, 1, len(talos.skin))
    np.testing.assert_array_equal(
        again.predict(probe, talos.posture("standing")), interp.predict(probe, talos.posture("standing"))
    )


def test_dataset_from_another_robot_is_refused(talos: ks.Robot, tmp_path: Path) -> None:
    interp = TouchInterpreter(talos)
    interp.teach(np.full(len(talos.skin), 0.5), talos.posture("standing"), np.zeros(talos.nq))
    path = tmp_path / "talos.npz"
    interp.dataset.save(path)
    g1 = ks.load_robot("g1")
    with pytest.raises(
        InvalidInputError, match=r"taught on robot 'talos' cannot be used on robot 'g1'.*joints differ"
    ):
        TouchDataset.load(path, robot=g1)
    with pytest.raises(InvalidInputError, match="cannot be used on robot 'g1'"):
        TouchInterpreter(g1).fit_dataset(TouchDataset.load(path))
    # Same joints, another skin (sensor names kept, positions moved): refused too.
    moved = TouchDataset(talos.name, tuple(talos.joint_names), talos.skin.names, talos.skin.positions + 1e-3)
    with pytest.raises(InvalidInputError, match=r"sensor 0 .* sits 0.00173 m"):
        moved.check_robot(talos)


def test_bad_dataset_files_are_named(tmp_path: Path) -> None:
    missing = tmp_path / "nothing.npz"
    with pytest.raises(TouchDataFileError, match="no such file"):
        TouchDataset.load(missing)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(TouchDataFileError, match="not a touch dataset"):
        TouchDataset.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array(json.dumps({"format": "something else"})))
    with pytest.raises(TouchDataFileError, match=r"not a kinesynth.touch_dataset version 1 file"):
        TouchDataset.load(other)
