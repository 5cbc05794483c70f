"""Tests for kinesynth.trajectory: validation, interpolation, derivatives, RMS and file round trips."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinesynth import trajectory as trajectory_module
from kinesynth.errors import InvalidInputError, KinesynthError, TrajectoryFileError
from kinesynth.trajectory import Trajectory, uniform_times

NAMES = ["hip", "knee", "ankle"]


def random_trajectory(seed: int = 0, n_samples: int = 50, names: list[str] | None = None) -> Trajectory:
    rng = np.random.default_rng(seed)
    names = names or NAMES
    times = np.cumsum(rng.uniform(0.001, 0.1, n_samples)) + rng.uniform(-5, 5)
    positions = rng.normal(scale=2.0, size=(n_samples, len(names)))
    return Trajectory(times, positions, names)


# --- construction ------------------------------------------------------------------------------------
def test_construction_copies_and_is_read_only() -> None:
    times = np.array([0.0, 0.5, 1.0])
    positions = np.zeros((3, 2))
    traj = Trajectory(times, positions, ["a", "b"])
    times[0] = -1.0
    positions[0, 0] = 5.0
    assert traj.times[0] == 0.0 and traj.positions[0, 0] == 0.0
    assert traj.times.dtype == np.float64 and traj.positions.dtype == np.float64
    with pytest.raises(ValueError):
        traj.times[0] = 1.0
    with pytest.raises(ValueError):
        traj.positions[0, 0] = 1.0
    traj.joint_names.append("c")
    assert traj.joint_names == ["a", "b"]


def test_properties_and_repr() -> None:
    traj = Trajectory([1.0, 1.5, 3.0], np.zeros((3, 4)), ["a", "b", "c", "d"])
    assert traj.n_samples == 3 and traj.n_joints == 4
    assert traj.start_time == 1.0 and traj.end_time == 3.0 and traj.duration == 2.0
    text = repr(traj)
    assert "n_samples=3" in text and "n_joints=4" in text and len(text) < 120


def test_single_sample_allowed_but_not_resampled() -> None:
    traj = Trajectory([0.0], [[1.0, 2.0]], ["a", "b"])
    assert traj.duration == 0.0
    np.testing.assert_array_equal(traj.velocities(), np.zeros((1, 2)))
    with pytest.raises(InvalidInputError, match="at least 2 samples"):
        traj.sample(10.0)
    with pytest.raises(InvalidInputError, match="at least 2 samples"):
        traj.at(0.0)


@pytest.mark.parametrize(
    ("times", "positions", "names", "pattern"),
    [
        ([[0.0, 1.0]], [[0.0], [1.0]], ["a"], r"times must be 1-D .* shape \(1, 2\)"),
        ([], np.zeros((0, 1)), ["a"], r"times must hold at least 1 sample"),
        ([0.0, np.inf], [[0.0], [1.0]], ["a"], r"times\[1\] \(sample 1\) is inf"),
        ([0.0, np.nan, 2.0], [[0.0], [1.0], [2.0]], ["a"], r"times\[1\] \(sample 1\) is nan"),
        (
            [0.0, 1.0, 1.0, 2.0],
            np.zeros((4, 1)),
            ["a"],
            r"strictly increasing: times\[2\]=1\.0 \(sample 2\) is not greater than times\[1\]=1\.0",
        ),
        ([0.0, 2.0, 1.0], np.zeros((3, 1)), ["a"], r"times\[2\]=1\.0 .* times\[1\]=2\.0"),
        ([0.0, 1.0], np.zeros((3, 1)), ["a"], r"positions must have shape \(2, 1\) .* got shape \(3, 1\)"),
        ([0.0, 1.0], np.zeros((2, 2)), ["a"], r"positions must have shape \(2, 1\) .* got shape \(2, 2\)"),
        ([0.0, 1.0], np.zeros(2), ["a"], r"positions must have shape \(2, 1\) .* got shape \(2,\)"),
        (
            [0.0, 1.0, 2.0],
            [[0.0, 0.0], [0.0, 0.0], [0.0, np.nan]],
            ["a", "b"],
            r"positions\[2, 1\] \(sample 2 at t=2\.0, joint 'b'\) is nan",
        ),
        ([0.0, 1.0], [[0.0], [-np.inf]], ["a"], r"positions\[1, 0\] .* joint 'a'\) is -inf"),
        (
            [0.0, 1.0],
            np.zeros((2, 2)),
            ["a", "a"],
            r"unique: 'a' appears at joint_names\[0\] and joint_names\[1\]",
        ),
        ([0.0, 1.0], np.zeros((2, 2)), ["a", ""], r"joint_names\[1\] is ''; joint names must be non-empty"),
        ([0.0, 1.0], np.zeros((2, 2)), ["a", 3], r"joint_names\[1\] must be a string, got int 3"),
        ([0.0, 1.0], np.zeros((2, 1)), "a", r"joint_names must be a list of strings, got str 'a'"),
        ([0.0, 1.0], np.zeros((2, 0)), [], r"joint_names must name at least one joint"),
        (["x", "y"], np.zeros((2, 1)), ["a"], r"times must contain real numbers"),
        ([0.0, 1.0], [[0.0], [0.0, 1.0]], ["a"], r"positions cannot be read as a numeric array"),
    ],
)
def test_invalid_construction(times, positions, names, pattern) -> None:
    with pytest.raises(InvalidInputError, match=pattern) as info:
        Trajectory(times, positions, names)
    assert isinstance(info.value, ValueError) and isinstance(info.value, KinesynthError)


# --- interpolation -----------------------------------------------------------------------------------
def linear_data() -> Trajectory:
    times = np.array([0.0, 0.3, 0.35, 1.2, 2.0])
    return Trajectory(times, np.column_stack([2.0 * times - 1.0, -0.5 * times + 3.0]), ["a", "b"])


def test_linear_resampling_exact_for_linear_data() -> None:
    traj = linear_data()
    query = np.linspace(0.0, 2.0, 37)
    resampled = traj.resample(query)
    expected = np.column_stack([2.0 * query - 1.0, -0.5 * query + 3.0])
    np.testing.assert_allclose(resampled.positions, expected, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(traj.at(traj.times), traj.positions)


def test_at_shapes() -> None:
    traj = linear_data()
    assert traj.at(0.5).shape == (2,)
    assert traj.at([0.5, 1.0]).shape == (2, 2)
    assert traj.at(np.full((3, 4), 0.5), kind="cubic").shape == (3, 4, 2)


def test_cubic_resampling_close_to_sin() -> None:
    times = np.linspace(0.0, 2.0 * np.pi, 60)
    traj = Trajectory(times, np.column_stack([np.sin(times), np.cos(times)]), ["s", "c"])
    query = np.linspace(0.0, 2.0 * np.pi, 1001)
    cubic = traj.at(query, kind="cubic")
    np.testing.assert_allclose(cubic, np.column_stack([np.sin(query), np.cos(query)]), atol=1e-5)
    linear_error = np.max(np.abs(traj.at(query)[:, 0] - np.sin(query)))
    assert np.max(np.abs(cubic[:, 0] - np.sin(query))) < linear_error / 50


@pytest.mark.parametrize("rate", [10.0, 7.0, 3.3, 1000.0])
def test_sample_includes_end_point(rate: float) -> None:
    traj = Trajectory([0.1, 0.4, 1.3], np.zeros((3, 1)), ["a"])
    sampled = traj.sample(rate)
    assert sampled.times[0] == 0.1 and sampled.times[-1] == 1.3
    steps = np.diff(sampled.times)
    np.testing.assert_allclose(steps[:-1], 1.0 / rate, rtol=1e-9)
    assert 0 < steps[-1] <= 1.0 / rate * (1 + 1e-9)


def test_sample_uniform_when_span_is_whole_number_of_periods() -> None:
    traj = Trajectory([0.0, 1.0], [[0.0], [1.0]], ["a"])
    sampled = traj.sample(10.0)
    assert sampled.n_samples == 11
    np.testing.assert_allclose(np.diff(sampled.times), 0.1, rtol=1e-9)
    np.testing.assert_allclose(sampled.positions[:, 0], sampled.times, atol=1e-15)


def test_sample_absorbs_rounding_at_large_start_time() -> None:
    start = 1.0e6
    traj = Trajectory([start, start + 1.0], [[0.0], [1.0]], ["a"])
    sampled = traj.sample(10.0)
    assert sampled.n_samples == 11 and sampled.times[-1] == start + 1.0
    np.testing.assert_allclose(np.diff(sampled.times), 0.1, rtol=1e-6)


@given(
    start=st.floats(-100, 100),
    duration=st.floats(1e-3, 50),
    rate=st.floats(0.1, 500),
)
@settings(max_examples=200, deadline=None)
def test_uniform_times_properties(start: float, duration: float, rate: float) -> None:
    end = start + duration
    if end <= start:
        return
    grid = uniform_times(start, end, rate)
    assert grid[0] == start and grid[-1] == end
    assert np.all(np.diff(grid) > 0)
    assert np.all(np.diff(grid) <= 1.0 / rate * (1 + 1e-6))


@pytest.mark.parametrize("rate", [0.0, -1.0, np.inf, np.nan, "10", True])
def test_sample_rejects_bad_rate(rate) -> None:
    with pytest.raises(InvalidInputError, match="rate_hz must be a finite number > 0"):
        linear_data().sample(rate)


def test_sample_rejects_absurd_rate() -> None:
    with pytest.raises(InvalidInputError, match="use a lower rate"):
        linear_data().sample(1e12)


@pytest.mark.parametrize("query", [-0.1, 2.5, [0.5, 3.0], np.nan])
def test_at_rejects_times_outside_span(query) -> None:
    with pytest.raises(
        InvalidInputError, match=r"t(=.* is outside the time span \[0\.0, 2\.0\]| must be finite)"
    ):
        linear_data().at(query)


def test_resample_rejects_bad_times() -> None:
    with pytest.raises(InvalidInputError, match="outside the time span"):
        linear_data().resample([0.0, 2.1])
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        linear_data().resample([0.0, 1.0, 0.5])


def test_unknown_kind() -> None:
    with pytest.raises(InvalidInputError, match=r"kind must be one of 'linear', 'cubic'; got 'quadratic'"):
        linear_data().at(0.5, kind="quadratic")


# --- derivatives -------------------------------------------------------------------------------------
def test_velocities_and_accelerations_of_quadratic() -> None:
    rng = np.random.default_rng(3)
    times = np.sort(rng.uniform(0.0, 1.0, 200))
    traj = Trajectory(times, np.column_stack([3.0 * times, times**2]), ["lin", "quad"])
    vel, acc = traj.velocities(), traj.accelerations()
    assert vel.shape == acc.shape == (200, 2)
    np.testing.assert_allclose(vel[:, 0], 3.0, atol=1e-9)
    np.testing.assert_allclose(vel[1:-1, 1], 2.0 * times[1:-1], atol=1e-9)
    np.testing.assert_allclose(acc[2:-2, 1], 2.0, atol=1e-6)


# --- comparison --------------------------------------------------------------------------------------
def test_rms_known_case() -> None:
    times = np.linspace(0.0, 1.0, 5)
    a = Trajectory(times, np.zeros((5, 2)), ["a", "b"])
    b = Trajectory(times, np.column_stack([np.full(5, 0.5), [1.0, -1.0, 1.0, -1.0, 1.0]]), ["a", "b"])
    np.testing.assert_allclose(a.rms(b), [0.5, 1.0])
    np.testing.assert_array_equal(a.rms(a), [0.0, 0.0])


def test_rms_reorders_joints_and_resamples() -> None:
    times = np.linspace(0.0, 1.0, 11)
    a = Trajectory(times, np.column_stack([times, np.zeros(11)]), ["a", "b"])
    # other on a finer, shorter grid with swapped columns: a-joint 0.1 higher, b-joint 0.2 lower
    other_times = np.linspace(0.2, 1.5, 27)
    b = Trajectory(other_times, np.column_stack([np.full(27, -0.2), other_times + 0.1]), ["b", "a"])
    np.testing.assert_allclose(a.rms(b), [0.1, 0.2], atol=1e-12)


def test_rms_errors() -> None:
    a = Trajectory([0.0, 1.0], np.zeros((2, 2)), ["a", "b"])
    with pytest.raises(InvalidInputError, match=r"only in self \['b'\], only in other \['c'\]"):
        a.rms(Trajectory([0.0, 1.0], np.zeros((2, 2)), ["a", "c"]))
    with pytest.raises(InvalidInputError, match="time spans do not overlap"):
        a.rms(Trajectory([2.0, 3.0], np.zeros((2, 2)), ["a", "b"]))
    with pytest.raises(InvalidInputError, match="other must be a Trajectory"):
        a.rms(np.zeros((2, 2)))


def test_select() -> None:
    traj = random_trajectory()
    sub = traj.select(["ankle", "hip"])
    assert sub.joint_names == ["ankle", "hip"]
    np.testing.assert_array_equal(sub.positions, traj.positions[:, [2, 0]])
    with pytest.raises(InvalidInputError, match=r"unknown joint name\(s\) \['elbow'\]; available: \['hip'"):
        traj.select(["hip", "elbow"])


def test_allclose() -> None:
    traj = random_trajectory()
    shifted = Trajectory(traj.times, traj.positions + 1e-9, traj.joint_names)
    assert traj.allclose(shifted, atol=1e-8)
    assert not traj.allclose(shifted, atol=1e-10)
    assert not traj.allclose(traj.select(["knee", "hip", "ankle"]))


# --- files -------------------------------------------------------------------------------------------
def test_npz_round_trip_exact(tmp_path) -> None:
    traj = random_trajectory(seed=1)
    path = tmp_path / "traj.npz"
    traj.save(path)
    loaded = Trajectory.load(path)
    np.testing.assert_array_equal(loaded.times, traj.times)
    np.testing.assert_array_equal(loaded.positions, traj.positions)
    assert loaded.joint_names == traj.joint_names
    assert np.array_equal(loaded.positions, traj.positions)


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_text_round_trip(tmp_path, suffix: str) -> None:
    traj = random_trajectory(seed=2, n_samples=200, names=["j1", "j,2", 'j "3"', "jöint"])
    path = tmp_path / f"traj{suffix}"
    traj.save(path)
    loaded = Trajectory.load(path)
    assert loaded.joint_names == traj.joint_names
    assert loaded.allclose(traj, atol=1e-12)
    np.testing.assert_array_equal(loaded.positions, traj.positions)  # %.17g and repr are exact


def test_explicit_format_overrides_suffix(tmp_path) -> None:
    traj = random_trajectory()
    path = tmp_path / "traj.dat"
    traj.save(path, format="json")
    assert json.loads(path.read_text())["format"] == "kinesynth.trajectory"
    assert Trajectory.load(path, format="json").allclose(traj)


def test_csv_layout(tmp_path) -> None:
    path = tmp_path / "t.csv"
    Trajectory([0.0, 0.1], [[1.0, 2.0], [3.0, 4.0]], ["a", "b"]).save(path)
    lines = path.read_text().splitlines()
    assert lines[0] == "time,a,b"
    assert lines[2] == "0.10000000000000001,3,4"


def test_json_layout(tmp_path) -> None:
    path = tmp_path / "t.json"
    Trajectory([0.0, 0.1], [[1.0, 2.0], [3.0, 4.0]], ["a", "b"]).save(path)
    doc = json.loads(path.read_text())
    assert doc == {
        "joint_names": ["a", "b"],
        "times": [0.0, 0.1],
        "positions": [[1.0, 2.0], [3.0, 4.0]],
        "format": "kinesynth.trajectory",
        "version": 1,
    }


@pytest.mark.parametrize("fmt", ["yaml", 3])
def test_unsupported_format(tmp_path, fmt) -> None:
    traj = random_trajectory()
    with pytest.raises(InvalidInputError, match=r"unsupported trajectory format .*'csv', 'json', 'npz'"):
        traj.save(tmp_path / "t.json", format=fmt)
    with pytest.raises(InvalidInputError, match=r"valid formats: 'csv', 'json', 'npz'"):
        Trajectory.load(tmp_path / "t.json", format=fmt)


def test_unknown_suffix(tmp_path) -> None:
    with pytest.raises(InvalidInputError, match=r"suffix '\.txt'; valid suffixes: \.csv, \.json, \.npz"):
        random_trajectory().save(tmp_path / "t.txt")
    with pytest.raises(InvalidInputError, match=r"suffix ''"):
        Trajectory.load(tmp_path / "noext")
    assert list(tmp_path.iterdir()) == []


def test_load_missing_file(tmp_path) -> None:
    path = tmp_path / "missing.csv"
    with pytest.raises(TrajectoryFileError, match=re.escape(f"{path}: no such file")):
        Trajectory.load(path)


def test_load_directory(tmp_path) -> None:
    folder = tmp_path / "dir.csv"
    folder.mkdir()
    with pytest.raises(TrajectoryFileError, match="is a directory"):
        Trajectory.load(folder)


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        ("", r"empty file; expected a header row"),
        ("t,a\n0,1\n", r"line 1: first header column must be 'time', got 't'"),
        ("0.0,1.0\n1.0,2.0\n", r"line 1: first header column must be 'time', got '0\.0'"),
        ("time\n0\n1\n", r"line 1: header has no joint columns"),
        ("time,a,a\n0,1,2\n", r"line 1: header joint names must be unique: 'a'"),
        ("time,a,b\n0,1,2\n1,2\n", r"line 3: expected 3 columns \(time \+ joints\), found 2"),
        ("time,a,b\n0,1,2\n1,2,3,4\n", r"line 3: expected 3 columns"),
        ("time,a,b\n0,1,2\n1,x,3\n", r"line 3, column 2 \('a'\): 'x' is not a number"),
        ("time,a,b\n0,1,2\n\n1,2,\n", r"line 4, column 3 \('b'\): '' is not a number"),
        ("time,a,b\n0,1,2\n1,nan,3\n", r"line 3, column 2 \('a'\): 'nan' is not finite"),
        ("time,a\n", r"no data rows after the header"),
        ("time,a\n0,1\n0,2\n", r"invalid trajectory: times must be strictly increasing: times\[1\]"),
        ('time,a\n0,"1\n', r"line \d+: malformed CSV"),
    ],
)
def test_malformed_csv(tmp_path, content: str, pattern: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(TrajectoryFileError, match=re.escape(str(path)) + ".*" + pattern):
        Trajectory.load(path)


def test_csv_tolerates_spaces_around_numbers_blank_lines_and_bom(tmp_path) -> None:
    path = tmp_path / "hand.csv"
    path.write_text("\ufefftime,a,b\n0.0, 1.0, 2.0\n\n1.0, 3.0 ,4.0\n\n", encoding="utf-8")
    traj = Trajectory.load(path)
    assert traj.joint_names == ["a", "b"]
    np.testing.assert_array_equal(traj.positions, [[1.0, 2.0], [3.0, 4.0]])


def test_csv_keeps_joint_names_exactly(tmp_path) -> None:
    # issue 12 item 11: a joint named " a" came back as "a"
    traj = Trajectory([0.0, 1.0], [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], [" a", "b ", "c d"])
    traj.save(tmp_path / "names.csv")
    back = Trajectory.load(tmp_path / "names.csv")
    assert back.joint_names == [" a", "b ", "c d"]
    assert back.allclose(traj, atol=0.0)


@pytest.mark.parametrize("cell", ["1_000", "0x10", "1 000", "١٢"])
def test_csv_refuses_numbers_that_save_never_writes(tmp_path, cell: str) -> None:
    # issue 12 item 11: "1_000" was read as 1000 (Python's float() accepts digit separators)
    path = tmp_path / "odd.csv"
    path.write_text(f"time,a\n0,{cell}\n1,2\n", encoding="utf-8")
    with pytest.raises(TrajectoryFileError, match=rf"line 2, column 2 \('a'\): '{cell}' is not a number"):
        Trajectory.load(path)


def test_csv_refuses_a_truncated_last_row(tmp_path) -> None:
    # issue 12 item 11: a file cut inside its last number loaded silently
    traj = Trajectory([0.0, 0.5, 1.0], [[0.125], [0.25], [0.3759765625]], ["a"])
    traj.save(tmp_path / "full.csv")
    data = (tmp_path / "full.csv").read_bytes()
    (tmp_path / "cut.csv").write_bytes(data[:-4])  # "...,0.37597" : still a number, the right column count
    with pytest.raises(TrajectoryFileError, match="truncated"):
        Trajectory.load(tmp_path / "cut.csv")
    assert Trajectory.load(tmp_path / "full.csv").allclose(traj, atol=0.0)


def test_csv_not_utf8(tmp_path) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(b"time,a\n0,\xff\n")
    with pytest.raises(TrajectoryFileError, match="not UTF-8"):
        Trajectory.load(path)


GOOD_JSON = {
    "joint_names": ["a"],
    "times": [0.0, 1.0],
    "positions": [[0.0], [1.0]],
    "format": "kinesynth.trajectory",
    "version": 1,
}


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"format": "ros"}, r"field 'format' must be 'kinesynth.trajectory', got 'ros'"),
        ({"version": 2}, r"field 'version' must be 1, got 2"),
        ({"times": None}, r"missing field\(s\) \['times'\]"),
        ({"times": [0.0, "1"]}, r"field 'times\[1\]' must be a number, got '1'"),
        ({"positions": [[0.0], [1.0, 2.0]]}, r"field 'positions\[1\]' has 2 values, expected 1"),
        ({"positions": [[0.0], [True]]}, r"field 'positions\[1\]\[0\]' must be a number"),
        ({"joint_names": "a"}, r"field 'joint_names' must be a list of strings"),
        ({"times": [1.0, 0.0]}, r"invalid trajectory: times must be strictly increasing"),
        ({"joint_names": ["a", "b"]}, r"field 'positions\[0\]' has 1 values, expected 2"),
    ],
)
def test_malformed_json(tmp_path, change: dict, pattern: str) -> None:
    doc = {**GOOD_JSON, **change}
    doc = {key: value for key, value in doc.items() if value is not None}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(TrajectoryFileError, match=re.escape(str(path)) + ".*" + pattern):
        Trajectory.load(path)


def test_invalid_json_syntax_names_line(tmp_path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{\n  "times": [0.0,\n  ]\n}\n')
    with pytest.raises(TrajectoryFileError, match=r"bad\.json: line 3, column 3: invalid JSON"):
        Trajectory.load(path)


def test_json_nan_rejected(tmp_path) -> None:
    path = tmp_path / "nan.json"
    path.write_text(json.dumps({**GOOD_JSON, "positions": [[0.0], [float("nan")]]}))
    with pytest.raises(
        TrajectoryFileError, match=r"positions\[1, 0\] \(sample 1 at t=1\.0, joint 'a'\) is nan"
    ):
        Trajectory.load(path)


def test_malformed_npz(tmp_path) -> None:
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip archive")
    with pytest.raises(TrajectoryFileError, match=r"garbage\.npz: not a valid NPZ archive"):
        Trajectory.load(garbage)
    missing = tmp_path / "missing.npz"
    np.savez(missing, times=np.arange(2.0))
    with pytest.raises(TrajectoryFileError, match=r"missing array\(s\) \['positions', 'joint_names'\]"):
        Trajectory.load(missing)
    pickled = tmp_path / "pickled.npz"
    np.savez(
        pickled, times=np.arange(2.0), positions=np.zeros((2, 1)), joint_names=np.array(["a"], dtype=object)
    )
    with pytest.raises(TrajectoryFileError, match=r"pickled\.npz: cannot read array"):
        Trajectory.load(pickled)
    bad_shape = tmp_path / "shape.npz"
    np.savez(bad_shape, times=np.arange(2.0), positions=np.zeros((3, 1)), joint_names=np.array(["a"]))
    with pytest.raises(
        TrajectoryFileError, match=r"shape\.npz: invalid trajectory: positions must have shape"
    ):
        Trajectory.load(bad_shape)


def failing_writer(traj: Trajectory, fh) -> None:
    fh.write(b"time,half a file")
    raise RuntimeError("disk on fire")


@pytest.mark.parametrize("fmt", ["csv", "json", "npz"])
def test_atomic_write_failure_leaves_no_file(tmp_path, monkeypatch, fmt: str) -> None:
    monkeypatch.setitem(trajectory_module._WRITERS, fmt, failing_writer)
    path = tmp_path / f"new.{fmt}"
    with pytest.raises(RuntimeError, match="disk on fire"):
        random_trajectory().save(path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt", ["csv", "json", "npz"])
def test_atomic_write_failure_keeps_existing_file(tmp_path, monkeypatch, fmt: str) -> None:
    path = tmp_path / f"golden.{fmt}"
    original = random_trajectory(seed=5)
    original.save(path)
    before = path.read_bytes()
    monkeypatch.setitem(trajectory_module._WRITERS, fmt, failing_writer)
    with pytest.raises(RuntimeError):
        random_trajectory(seed=6).save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_save_overwrites_atomically_and_reports_missing_directory(tmp_path) -> None:
    path = tmp_path / "t.npz"
    random_trajectory(seed=1).save(path)
    second = random_trajectory(seed=2)
    second.save(path)
    np.testing.assert_array_equal(Trajectory.load(path).positions, second.positions)
    with pytest.raises(TrajectoryFileError, match=r"no_dir.*cannot create a temporary file"):
        second.save(tmp_path / "no_dir" / "t.csv")


def test_saved_file_permissions_follow_umask(tmp_path) -> None:
    if os.name != "posix":
        pytest.skip("POSIX permissions")
    path = tmp_path / "t.csv"
    random_trajectory().save(path)
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
