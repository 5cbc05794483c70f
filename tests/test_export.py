"""Export and import of timed trajectories: CSV, NPZ, our JSON and ROS 2 ``joint_trajectory`` JSON.

The ``joint_trajectory`` file is validated against ``tests/data/joint_trajectory.schema.json`` (JSON
Schema draft 2020-12 of trajectory_msgs/msg/JointTrajectory) with ``jsonschema`` when it is installed,
else with the small validator below, which implements the keywords that schema uses.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import toppra

import kinesynth as ks
from kinesynth.errors import InvalidInputError, TrajectoryFileError
from kinesynth.solvers.timing import JointPath, time_parameterize_detailed

SCHEMA_PATH = Path(__file__).parent / "data" / "joint_trajectory.schema.json"

try:
    import jsonschema
except ImportError:  # pragma: no cover - depends on the environment
    jsonschema = None


# --- a minimal JSON Schema validator for the keywords the schema uses --------------------------------
_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
}
_KNOWN = {
    "$schema",
    "$id",
    "$defs",
    "$ref",
    "title",
    "description",
    "type",
    "required",
    "properties",
    "additionalProperties",
    "items",
    "minItems",
    "uniqueItems",
    "minLength",
    "minimum",
    "maximum",
}


def _errors(value: Any, schema: dict, root: dict, where: str = "$") -> list[str]:
    unknown = set(schema) - _KNOWN
    assert not unknown, f"the minimal validator does not implement {unknown}"
    if "$ref" in schema:
        node: Any = root
        for part in schema["$ref"].removeprefix("#/").split("/"):
            node = node[part]
        return _errors(value, node, root, where)
    if "type" in schema and not _TYPES[schema["type"]](value):
        return [f"{where}: {value!r} is not of type {schema['type']}"]
    errors = []
    if isinstance(value, dict):
        errors += [f"{where}: missing {key!r}" for key in schema.get("required", []) if key not in value]
        properties = schema.get("properties", {})
        for key, item in value.items():
            if key in properties:
                errors += _errors(item, properties[key], root, f"{where}.{key}")
            elif schema.get("additionalProperties", True) is False:
                errors.append(f"{where}: unexpected property {key!r}")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0):
            errors.append(f"{where}: fewer than {schema['minItems']} items")
        if schema.get("uniqueItems") and len({json.dumps(v, sort_keys=True) for v in value}) != len(value):
            errors.append(f"{where}: items are not unique")
        if "items" in schema:
            for i, item in enumerate(value):
                errors += _errors(item, schema["items"], root, f"{where}[{i}]")
    if isinstance(value, str) and len(value) < schema.get("minLength", 0):
        errors.append(f"{where}: shorter than {schema['minLength']}")
    if _TYPES["number"](value):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append(f"{where}: {value} < {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            errors.append(f"{where}: {value} > {schema['maximum']}")
    return errors


def schema_errors(document: Any) -> list[str]:
    schema = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    if jsonschema is not None:
        jsonschema.Draft202012Validator.check_schema(schema)
        validator = jsonschema.Draft202012Validator(schema)
        return [error.message for error in validator.iter_errors(document)]
    return _errors(document, schema, schema)


# --- fixtures ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def timed() -> ks.Trajectory:
    robot = ks.load_robot("isac_arm")
    rng = np.random.default_rng(11)
    waypoints = rng.uniform(robot.lower, robot.upper, size=(4, robot.nq))
    out = ks.time_parameterize(robot, waypoints)
    shifted = out.times + 1.25  # a start time that is not 0
    return ks.Trajectory(shifted, out.positions, out.joint_names, out.velocities(), out.accelerations())


def test_joint_trajectory_validates_against_the_schema(timed: ks.Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "motion.json"
    timed.save(path, format="joint_trajectory")
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert schema_errors(doc) == []
    assert doc["joint_names"] == timed.joint_names
    assert len(doc["points"]) == timed.n_samples
    assert doc["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}  # "start now"
    first, last = doc["points"][0], doc["points"][-1]
    assert first["time_from_start"] == {"sec": 0, "nanosec": 0}
    total = last["time_from_start"]["sec"] * 10**9 + last["time_from_start"]["nanosec"]
    assert abs(total - round(timed.duration * 1e9)) <= 1
    np.testing.assert_array_equal([p["velocities"] for p in doc["points"]], timed.velocities("exact"))
    np.testing.assert_array_equal([p["accelerations"] for p in doc["points"]], timed.accelerations("exact"))
    assert all(p["effort"] == [] for p in doc["points"])


def test_schema_rejects_malformed_messages(timed: ks.Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "motion.json"
    timed.save(path, format="joint_trajectory")
    good = json.loads(path.read_text(encoding="utf-8"))

    def broken(change) -> dict:
        doc = json.loads(json.dumps(good))
        change(doc)
        return doc

    cases = [
        lambda d: d["points"][0]["time_from_start"].update(nanosec=10**9),
        lambda d: d["points"][0]["time_from_start"].update(sec=1.5),
        lambda d: d["points"][1].pop("velocities"),
        lambda d: d["points"][1].update(extra=1),
        lambda d: d.update(joint_names=[]),
        lambda d: d["header"].pop("frame_id"),
        lambda d: d["points"][2]["positions"].__setitem__(0, "x"),
    ]
    for change in cases:
        assert schema_errors(broken(change)), change


@pytest.mark.parametrize("fmt", ["joint_trajectory", "JOINT_TRAJECTORY"])
def test_joint_trajectory_round_trip(timed: ks.Trajectory, tmp_path: Path, fmt: str) -> None:
    path = tmp_path / "motion.ros.json"
    timed.save(path, format=fmt, stamp=timed.start_time)
    back = ks.Trajectory.load(path, format="joint_trajectory")
    assert back.joint_names == timed.joint_names
    np.testing.assert_array_equal(back.positions, timed.positions)  # exact float repr
    assert np.max(np.abs(back.times - timed.times)) <= 1e-9  # to 1 ns, from the stamp
    np.testing.assert_array_equal(back.velocities("exact"), timed.velocities("exact"))
    np.testing.assert_array_equal(back.accelerations("exact"), timed.accelerations("exact"))


def test_joint_trajectory_negative_start_and_nanosecond_times(tmp_path: Path) -> None:
    times = np.array([-2.000000001, -1.5, 0.0, 0.123456789, 7.0])
    traj = ks.Trajectory(times, np.arange(10.0).reshape(5, 2) / 7, ["a", "b"])
    path = tmp_path / "t.json"
    traj.save(path, format="joint_trajectory", derivatives="finite_differences")
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert doc["header"]["stamp"] == {"sec": 0, "nanosec": 0}  # no 1969 stamp from a negative start
    assert doc["points"][1]["time_from_start"] == {"sec": 0, "nanosec": 500_000_001}
    assert schema_errors(doc) == []
    back = ks.Trajectory.load(path, format="joint_trajectory")
    assert np.max(np.abs(back.times - (times - times[0]))) <= 1e-9
    np.testing.assert_array_equal(back.positions, traj.positions)


def test_joint_trajectory_refuses_times_closer_than_a_nanosecond(tmp_path: Path) -> None:
    traj = ks.Trajectory([0.0, 1e-10, 1.0], np.zeros((3, 1)), ["a"])
    path = tmp_path / "t.json"
    with pytest.raises(InvalidInputError, match="1 ns"):
        traj.save(path, format="joint_trajectory", derivatives="none")
    assert list(tmp_path.iterdir()) == []  # no half-written file, no temporary left


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_other_formats_round_trip_a_timed_trajectory(
    timed: ks.Trajectory, tmp_path: Path, suffix: str
) -> None:
    path = tmp_path / f"motion{suffix}"
    timed.save(path)
    back = ks.Trajectory.load(path)
    assert back.joint_names == timed.joint_names
    np.testing.assert_array_equal(back.times, timed.times)
    np.testing.assert_array_equal(back.positions, timed.positions)


def test_csv_has_a_header_row(timed: ks.Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "motion.csv"
    timed.save(path)
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header == ",".join(["time", *timed.joint_names])


def write(tmp_path: Path, doc: Any) -> Path:
    path = tmp_path / "bad.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return path


def good_doc() -> dict:
    point = {
        "positions": [0.0, 1.0],
        "velocities": [],
        "accelerations": [],
        "effort": [],
        "time_from_start": {"sec": 0, "nanosec": 5},
    }
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": ["a", "b"],
        "points": [point, {**point, "time_from_start": {"sec": 1, "nanosec": 0}}],
    }


def test_minimal_message_reads(tmp_path: Path) -> None:
    doc = good_doc()
    del doc["header"]
    for p in doc["points"]:
        del p["velocities"], p["accelerations"], p["effort"]
    back = ks.Trajectory.load(write(tmp_path, doc), format="joint_trajectory")
    np.testing.assert_allclose(back.times, [5e-9, 1.0])


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: d.pop("points"), "missing field"),
        (lambda d: d.update(points=[]), "non-empty"),
        (lambda d: d["points"][0].update(positions=[1.0]), r"points\[0\].positions' has 1 values"),
        (
            lambda d: d["points"][1]["time_from_start"].update(nanosec=-1),
            r"points\[1\].time_from_start.nanosec",
        ),
        (lambda d: d["points"][1]["time_from_start"].update(sec=True), r"points\[1\].time_from_start.sec"),
        (lambda d: d["points"][0].update(velocities=[1.0]), r"points\[0\].velocities' has 1 values"),
        (lambda d: d["points"][0].pop("time_from_start"), "time_from_start"),
        (lambda d: d["header"].update(stamp=3), "header.stamp"),
        (lambda d: d["points"][1].update(time_from_start={"sec": 0, "nanosec": 5}), "strictly increasing"),
        (lambda d: d.update(joint_names=["a", "a"]), "unique"),
    ],
)
def test_malformed_files_name_the_field(tmp_path: Path, change, match: str) -> None:
    doc = good_doc()
    change(doc)
    with pytest.raises(TrajectoryFileError, match=match):
        ks.Trajectory.load(write(tmp_path, doc), format="joint_trajectory")


def test_not_json_and_not_an_object(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryFileError, match="line 1"):
        ks.Trajectory.load(write(tmp_path, "{"), format="joint_trajectory")
    with pytest.raises(TrajectoryFileError, match="JSON object"):
        ks.Trajectory.load(write(tmp_path, "[1]"), format="joint_trajectory")


def test_json_suffix_alone_reads_the_kinesynth_format(timed: ks.Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "motion.json"
    timed.save(path, format="joint_trajectory")
    with pytest.raises(TrajectoryFileError, match="format"):
        ks.Trajectory.load(path)  # .json is kinesynth's own JSON; ROS 2 JSON needs format=


def test_exported_rest_to_rest_motion_carries_the_timing_laws_derivatives(tmp_path: Path) -> None:
    # issue 18 item 1: the export wrote np.gradient estimates, non-zero at the end of a rest-to-rest motion
    robot = ks.load_robot("isac_arm")
    waypoints = np.random.default_rng(5).uniform(robot.lower, robot.upper, size=(5, robot.nq))
    result = time_parameterize_detailed(robot, waypoints)
    timed = result.trajectory
    path = tmp_path / "motion.json"
    timed.save(path, format="joint_trajectory")
    doc = json.loads(path.read_text(encoding="utf-8"))
    velocities = np.array([p["velocities"] for p in doc["points"]])
    accelerations = np.array([p["accelerations"] for p in doc["points"]])
    for array in (velocities, accelerations):
        assert np.all(array[[0, -1]] == 0.0)
    # The timing law, rebuilt independently: toppra's own constant-acceleration parametrizer on the same
    # path, grid and path velocities, slowed down by the reported stretch k (q̇(t) = q̇_toppra(t / k) / k).
    law = toppra.parametrizer.ParametrizeConstAccel(JointPath(waypoints), result.grid, result.path_speed)
    k = result.stretch
    t = (timed.times - timed.start_time) / k
    np.testing.assert_allclose(timed.positions, law(t), rtol=0, atol=1e-9)
    np.testing.assert_allclose(velocities[1:-1], law(t[1:-1], 1) / k, rtol=0, atol=1e-9)
    # away from the grid points' times (where the path acceleration switches), accelerations too
    sd = result.path_speed
    switches = np.concatenate([[0.0], np.cumsum(2 * np.diff(result.grid) / (sd[:-1] + sd[1:]))])
    far = np.min(np.abs(t[1:-1, None] - switches[None, :]), axis=1) > 1e-9
    np.testing.assert_allclose(accelerations[1:-1][far], law(t[1:-1][far], 2) / k**2, rtol=0, atol=1e-7)


def test_an_untimed_trajectory_is_exported_only_by_an_explicit_choice(tmp_path: Path) -> None:
    traj = ks.Trajectory([0.0, 0.5, 1.0], [[0.0], [0.5], [2.0]], ["a"])
    with pytest.raises(InvalidInputError, match="derivatives='finite_differences'"):
        traj.save(tmp_path / "t.json", format="joint_trajectory")
    assert list(tmp_path.iterdir()) == []
    traj.save(tmp_path / "fd.json", format="joint_trajectory", derivatives="finite_differences")
    doc = json.loads((tmp_path / "fd.json").read_text(encoding="utf-8"))
    np.testing.assert_array_equal(
        [p["velocities"] for p in doc["points"]], traj.velocities("finite_differences")
    )
    traj.save(tmp_path / "none.json", format="joint_trajectory", derivatives="none", stamp=3.5)
    doc = json.loads((tmp_path / "none.json").read_text(encoding="utf-8"))
    assert all(p["velocities"] == [] and p["accelerations"] == [] for p in doc["points"])
    assert doc["header"]["stamp"] == {"sec": 3, "nanosec": 500_000_000}
    assert schema_errors(doc) == []
    for key, value in (("derivatives", "gradient"), ("stamp", -1.0), ("stamp", float("nan"))):
        options = {"derivatives": "none", key: value}
        with pytest.raises(InvalidInputError, match=key):
            traj.save(tmp_path / "bad.json", format="joint_trajectory", **options)
    with pytest.raises(InvalidInputError, match="joint_trajectory"):
        traj.save(tmp_path / "t.csv", stamp=1.0)


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_npz_and_json_keep_the_exact_derivatives(timed: ks.Trajectory, tmp_path: Path, suffix: str) -> None:
    timed.save(tmp_path / f"m{suffix}")
    back = ks.Trajectory.load(tmp_path / f"m{suffix}")
    assert back.has_derivatives
    np.testing.assert_array_equal(back.velocities("exact"), timed.velocities("exact"))
    np.testing.assert_array_equal(back.accelerations("exact"), timed.accelerations("exact"))
    timed.save(tmp_path / "m.csv")  # CSV holds positions only
    assert not ks.Trajectory.load(tmp_path / "m.csv").has_derivatives
