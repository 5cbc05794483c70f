"""Tests for kinesynth.synthesis.keyframes: interpolation kinds, validation and sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.keyframes import KEYFRAME_INTERPOLATIONS, KeyframeMotion, minimum_jerk_blend
from kinesynth.trajectory import Trajectory

TIMES = np.array([0.0, 0.8, 1.5, 3.0])
POSTURES = np.array([[0.0, 1.0], [1.0, -0.5], [0.2, -0.5], [0.7, 2.0]])
NAMES = ["shoulder", "elbow"]


def motion(kind: str) -> KeyframeMotion:
    return KeyframeMotion(TIMES, POSTURES, NAMES, interpolation=kind)


@pytest.mark.parametrize("kind", KEYFRAME_INTERPOLATIONS)
def test_passes_through_keyframes(kind: str) -> None:
    m = motion(kind)
    np.testing.assert_allclose(m.at(TIMES), POSTURES, atol=1e-12)
    for time, posture in zip(TIMES, POSTURES, strict=True):
        np.testing.assert_allclose(m.at(time), posture, atol=1e-12)


@pytest.mark.parametrize("kind", KEYFRAME_INTERPOLATIONS)
def test_sample_includes_end_and_matches_at(kind: str) -> None:
    m = motion(kind)
    traj = m.sample(7.0)
    assert isinstance(traj, Trajectory)
    assert traj.joint_names == NAMES
    assert traj.times[0] == 0.0 and traj.times[-1] == 3.0
    np.testing.assert_allclose(traj.positions[-1], POSTURES[-1], atol=1e-12)
    np.testing.assert_allclose(traj.positions, m.at(traj.times))


def test_linear_midpoints() -> None:
    m = motion("linear")
    midpoints = (TIMES[:-1] + TIMES[1:]) / 2
    np.testing.assert_allclose(m.at(midpoints), (POSTURES[:-1] + POSTURES[1:]) / 2, atol=1e-14)


def test_minimum_jerk_blend_values() -> None:
    tau = np.linspace(0.0, 1.0, 101)
    s = minimum_jerk_blend(tau)
    assert s[0] == 0.0 and s[-1] == 1.0 and s[50] == pytest.approx(0.5)
    assert np.all(np.diff(s) >= 0)


def one_sided_velocity(m: KeyframeMotion, time: float, h: float = 1e-6) -> np.ndarray:
    if time + h <= m.end_time:
        return (m.at(time + h) - m.at(time)) / h
    return (m.at(time) - m.at(time - h)) / h


def one_sided_acceleration(m: KeyframeMotion, time: float, h: float = 1e-5) -> np.ndarray:
    sign = 1.0 if time + 2 * h <= m.end_time else -1.0
    return (m.at(time) - 2 * m.at(time + sign * h) + m.at(time + 2 * sign * h)) / h**2


def test_minimum_jerk_zero_velocity_and_acceleration_at_keyframes() -> None:
    m = motion("minimum_jerk")
    for time in TIMES:
        np.testing.assert_allclose(one_sided_velocity(m, time), 0.0, atol=1e-5)
        np.testing.assert_allclose(one_sided_acceleration(m, time), 0.0, atol=5e-3)
    # away from keyframes the motion does move
    assert np.abs(one_sided_velocity(m, 0.4)).max() > 0.5


def test_minimum_jerk_stays_within_each_segment() -> None:
    m = motion("minimum_jerk")
    for i in range(len(TIMES) - 1):
        times = np.linspace(TIMES[i], TIMES[i + 1], 501)
        values = m.at(times)
        lo = np.minimum(POSTURES[i], POSTURES[i + 1])
        hi = np.maximum(POSTURES[i], POSTURES[i + 1])
        assert np.all(values >= lo) and np.all(values <= hi)


@given(
    postures=arrays(np.float64, (5, 3), elements=st.floats(-10, 10)),
    gaps=arrays(np.float64, 4, elements=st.floats(1e-3, 5)),
)
@settings(max_examples=100, deadline=None)
def test_minimum_jerk_no_overshoot_property(postures: np.ndarray, gaps: np.ndarray) -> None:
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    m = KeyframeMotion(times, postures, ["a", "b", "c"], interpolation="minimum_jerk")
    for i in range(4):
        values = m.at(np.linspace(times[i], times[i + 1], 33))
        assert np.all(values >= np.minimum(postures[i], postures[i + 1]))
        assert np.all(values <= np.maximum(postures[i], postures[i + 1]))


def test_cubic_clamped_end_velocities_zero() -> None:
    m = motion("cubic")
    np.testing.assert_allclose(one_sided_velocity(m, TIMES[0], 1e-7), 0.0, atol=1e-5)
    np.testing.assert_allclose(one_sided_velocity(m, TIMES[-1], 1e-7), 0.0, atol=1e-5)
    # interior keyframes are passed through with non-zero velocity (a spline, not a blend)
    assert np.abs(one_sided_velocity(m, TIMES[1])).max() > 1e-2
    sampled = m.sample(1000.0)
    np.testing.assert_allclose(sampled.velocities()[[0, -1]], 0.0, atol=1e-2)


def test_two_keyframes_cubic_is_smoothstep() -> None:
    m = KeyframeMotion([0.0, 2.0], [[0.0], [1.0]], ["a"], interpolation="cubic")
    tau = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(m.at(2.0 * tau)[:, 0], 3 * tau**2 - 2 * tau**3, atol=1e-12)


def test_properties_and_conversion() -> None:
    m = motion("minimum_jerk")
    assert m.n_keyframes == 4 and m.n_joints == 2 and m.duration == 3.0
    assert m.interpolation == "minimum_jerk" and m.joint_names == NAMES
    assert "n_keyframes=4" in repr(m)
    with pytest.raises(ValueError):
        m.postures[0, 0] = 1.0
    traj = m.to_trajectory()
    np.testing.assert_array_equal(traj.positions, POSTURES)
    again = KeyframeMotion.from_trajectory(traj, interpolation="linear")
    np.testing.assert_array_equal(again.times, TIMES)
    assert again.interpolation == "linear"


@pytest.mark.parametrize(
    ("times", "postures", "names", "kind", "pattern"),
    [
        ([0.0], [[0.0]], ["a"], "cubic", r"times must hold at least 2 keyframes, got 1"),
        ([0.0, 1.0, 1.0], np.zeros((3, 1)), ["a"], "cubic", r"times\[2\]=1\.0 \(keyframe 2\) is not greater"),
        ([0.0, np.nan], np.zeros((2, 1)), ["a"], "cubic", r"times\[1\] \(keyframe 1\) is nan"),
        (
            [0.0, 1.0],
            np.zeros((3, 1)),
            ["a"],
            "cubic",
            r"postures must have shape \(2, 1\) \(one row per keyframe",
        ),
        (
            [0.0, 1.0],
            [[0.0], [np.inf]],
            ["a"],
            "cubic",
            r"postures\[1, 0\] \(keyframe 1 at t=1\.0, joint 'a'\)",
        ),
        ([0.0, 1.0], np.zeros((2, 2)), ["a", "a"], "cubic", r"joint_names must be unique: 'a'"),
        ([0.0, 1.0], np.zeros((2, 1)), ["a"], "spline", r"interpolation must be one of 'linear', 'cubic'"),
    ],
)
def test_invalid_keyframes(times, postures, names, kind, pattern) -> None:
    with pytest.raises(InvalidInputError, match=pattern):
        KeyframeMotion(times, postures, names, interpolation=kind)


def test_at_and_sample_reject_bad_input() -> None:
    m = motion("cubic")
    with pytest.raises(InvalidInputError, match=r"t=3\.5 is outside the time span \[0\.0, 3\.0\]"):
        m.at(3.5)
    with pytest.raises(InvalidInputError, match="rate_hz must be a finite number > 0"):
        m.sample(0.0)


def test_public_functions_check_their_arguments() -> None:
    """Issue 12: every argument of the keyframe functions is checked at the edge (InvalidInputError
    naming it), including a spline whose coefficients would overflow."""
    motion = KeyframeMotion(TIMES, POSTURES, NAMES)
    cases = [
        (lambda: KeyframeMotion(TIMES, POSTURES, NAMES, interpolation=None), "interpolation"),
        (lambda: KeyframeMotion.from_trajectory(None), "trajectory must be a kinesynth Trajectory"),
        (lambda: KeyframeMotion.from_trajectory(POSTURES), "trajectory"),
        (lambda: minimum_jerk_blend("x"), "tau"),
        (lambda: minimum_jerk_blend(None), "tau"),
        (lambda: minimum_jerk_blend(np.nan), "tau"),
        (lambda: minimum_jerk_blend([0.5, 1.5]), r"tau must lie in \[0, 1\].*got 1.5"),
        (lambda: motion.sample("10"), "rate_hz"),
        (lambda: motion.at(None), "t "),
        (lambda: KeyframeMotion([0.0, 1e308, 1.7e308], np.zeros((3, len(NAMES))), NAMES), "overflows"),
    ]
    for call, message in cases:
        with pytest.raises(InvalidInputError, match=message):
            call()
