"""The simulated teacher (kinesynth.synthesis.demonstrations): units, reachability, variability, structure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.demonstrations import (
    APPENDIX_A,
    APPENDIX_B,
    APPENDIX_B_AS_PRINTED,
    INCH,
    NOISE_FREE,
    VERB_NAMES,
    Demonstrator,
    Variability,
    Workspace,
    curl_adverbs,
    elbow_targets,
    handshake_adverbs,
    reach_adverbs,
    thesis_adverbs,
)
from kinesynth.synthesis.segmentation import ChainKinematics, SegmentationSettings, find_keytimes


@pytest.fixture(scope="module")
def teacher() -> Demonstrator:
    return Demonstrator()


def keytime_count(teacher: Demonstrator, traj) -> int:
    kin = ChainKinematics(teacher.robot, traj.joint_names)
    return len(find_keytimes(kin.centroid_distance(traj.positions), traj.times, SegmentationSettings()))


# ---------------------------------------------------------------------------------------------- units
def test_thesis_units_become_si() -> None:
    a = reach_adverbs(9, 30, 65)
    np.testing.assert_allclose(a, [9 * 0.0254, 30 * 0.0254, 65 * math.pi / 180])
    assert reach_adverbs([1, 2], 30, [60, 90]).shape == (2, 3)
    np.testing.assert_allclose(handshake_adverbs([90, 180])[:, 0], [math.pi / 2, math.pi])
    np.testing.assert_array_equal(curl_adverbs([1, 2])[:, 0], [1.0, 2.0])
    si = thesis_adverbs("reach", APPENDIX_A["reach"])
    assert si.shape == (6, 3)
    np.testing.assert_allclose(si[:, :2] / INCH, APPENDIX_A["reach"][:, :2])
    with pytest.raises(InvalidInputError, match=r"shape \(E, 1\)"):
        thesis_adverbs("handshake", APPENDIX_A["reach"])
    with pytest.raises(InvalidInputError, match="unknown verb"):
        thesis_adverbs("wave", APPENDIX_A["reach"])


def test_appendix_b_return_typo_is_documented() -> None:
    # Table 4 pairs generated return motion 3 with example 6 = (17, 40, 114); Appendix B prints 70.
    np.testing.assert_array_equal(APPENDIX_B["return"][2], APPENDIX_A["return"][5])
    assert APPENDIX_B_AS_PRINTED["return"][2, 0] == 70


def test_workspace_maps_polar_adverbs_around_the_shoulder(teacher: Demonstrator) -> None:
    ws = Workspace()
    shoulder = teacher.shoulder
    ahead = ws.point(shoulder, 0.0, 1.0, math.pi / 2)  # 90 deg: straight ahead (+x)
    np.testing.assert_allclose(ahead, [shoulder[0] + ws.range_offset, shoulder[1], 1.0], atol=1e-12)
    right = ws.point(shoulder, 0.1, 1.0, math.pi)  # 180 deg: to the robot's right (-y)
    expected = [shoulder[0], shoulder[1] - (ws.range_offset + ws.range_scale * 0.1)]
    np.testing.assert_allclose(right[:2], expected, atol=1e-12)


def test_every_thesis_target_is_within_reach(teacher: Demonstrator) -> None:
    reach = 0.30 + 0.28 + 0.10
    for verb in ("reach", "return", "handshake"):
        for table in (APPENDIX_A, APPENDIX_B):
            for row in thesis_adverbs(verb, table[verb]):
                distance = np.linalg.norm(teacher.target(verb, row) - teacher.shoulder)
                assert distance < 0.9 * reach, (verb, row, distance)


# ------------------------------------------------------------------------------------- ground truth
@pytest.mark.parametrize("verb", VERB_NAMES)
def test_ground_truth_is_feasible_and_follows_the_plan(teacher: Demonstrator, verb: str) -> None:
    robot = teacher.robot
    hand = ChainKinematics(robot, robot.joint_names, ["right_hand"])
    adverbs = thesis_adverbs(verb, APPENDIX_A[verb])
    for row, truth in zip(adverbs, teacher.ground_truth(verb, adverbs, rate_hz=50.0), strict=True):
        q = truth.positions
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
        # collision-free with clearance (every 5th sample, enough at 50 Hz for these speeds)
        clearance = min(robot.collision_distances(x).distance.min() for x in q[::5])
        assert clearance > 0.01, (verb, row, clearance)
        positions = hand.positions(q)[:, 0]
        if verb == "reach":
            np.testing.assert_allclose(q[0], robot.posture("rest"), atol=1e-9)
            np.testing.assert_allclose(positions[-1], teacher.target(verb, row), atol=1e-4)
        elif verb == "return":
            np.testing.assert_allclose(positions[0], teacher.target(verb, row), atol=1e-4)
            np.testing.assert_allclose(positions[-1], teacher.rest_hand, atol=1e-4)
        else:
            np.testing.assert_allclose(positions[[0, -1]], [teacher.rest_hand] * 2, atol=1e-4)
        # the nominal duration is the sum of the plan's segments
        assert truth.duration == pytest.approx(sum(s.duration for s in teacher.plan(verb, row)), abs=0.021)


def test_elbow_targets_are_an_upper_arm_away(teacher: Demonstrator) -> None:
    hands = np.array([teacher.target("reach", row) for row in thesis_adverbs("reach", APPENDIX_A["reach"])])
    elbows = elbow_targets(teacher.shoulder, hands)
    np.testing.assert_allclose(np.linalg.norm(elbows - teacher.shoulder, axis=1), 0.30, atol=1e-9)
    assert np.all(elbows[:, 1] < teacher.shoulder[1])  # outward, off the torso


# -------------------------------------------------------------------------------------- variability
def test_demonstrations_are_deterministic_per_seed(teacher: Demonstrator) -> None:
    adverbs = thesis_adverbs("reach", APPENDIX_A["reach"][:2])
    a = teacher.demonstrate("reach", adverbs, seed=7)
    b = teacher.demonstrate("reach", adverbs, seed=7)
    c = teacher.demonstrate("reach", adverbs, seed=8)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.times, y.times)
        np.testing.assert_array_equal(x.positions, y.positions)
    assert any(
        x.n_samples != z.n_samples or not np.array_equal(x.positions, z.positions)
        for x, z in zip(a, c, strict=True)
    )


def test_human_variability(teacher: Demonstrator) -> None:
    var = Variability()
    adverbs = np.repeat(thesis_adverbs("reach", APPENDIX_A["reach"][:1]), 8, axis=0)
    truth = teacher.ground_truth("reach", adverbs[:1])[0]
    examples = teacher.demonstrate("reach", adverbs, seed=3)
    rates = np.array([1.0 / np.diff(e.times).mean() for e in examples])
    assert np.all((rates >= 50.0 - 1e-6) & (rates <= 100.0 + 1e-6)) and np.ptp(rates) > 5.0
    ratio = np.array([e.duration for e in examples]) / truth.duration
    assert np.all((ratio > 0.8 * 0.8 - 0.02) & (ratio < 1.2 * 1.2 + 0.02)) and np.ptp(ratio) > 0.1
    for e in examples:  # encoder quantisation: every value is a whole number of encoder steps
        steps = e.positions / var.quantum
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    # path deviations and timing: a noisy example differs from the truth, but stays close to it
    first = examples[0]
    phase = np.linspace(0.0, 1.0, 200)
    gap = first.at(phase * first.duration) - truth.at(phase * truth.duration)
    assert 1e-3 < np.sqrt(np.mean(gap**2)) < 0.15


def test_tremor_is_physiological(teacher: Demonstrator) -> None:
    """Tremor alone (all else off, 100 Hz): per joint a sinusoid of 8-12 Hz, amplitude at most 1 mrad."""
    tremor_only = Variability(0.0, 0.0, 0.0, 0.0, 0.001, (8.0, 12.0), 0.0, (100.0, 100.0))
    adverbs = thesis_adverbs("reach", APPENDIX_A["reach"][:1])
    noisy = Demonstrator(teacher.robot, variability=tremor_only).demonstrate("reach", adverbs, seed=5)[0]
    truth = teacher.ground_truth("reach", adverbs, rate_hz=100.0)[0]
    np.testing.assert_array_equal(noisy.times, truth.times)
    tremor = noisy.positions - truth.positions
    assert np.abs(tremor).max() <= 0.001 + 1e-12 and np.abs(tremor).max(axis=0).min() > 0.0004
    spectrum = np.abs(np.fft.rfft(tremor, axis=0))
    frequencies = np.fft.rfftfreq(len(tremor), d=0.01)
    peaks = frequencies[np.argmax(spectrum, axis=0)]
    assert np.all((peaks >= 7.5) & (peaks <= 12.5)), peaks


def test_noise_free_has_no_variability() -> None:
    assert NOISE_FREE.is_noise_free and not Variability().is_noise_free
    with pytest.raises(InvalidInputError, match="timing"):
        Variability(timing=1.5)


# ------------------------------------------------------------------------------------------ structure
def test_keytime_structure_of_the_four_verbs(teacher: Demonstrator) -> None:
    for seed in (None, 1):
        for verb, expected in (("reach", 2), ("return", 2), ("handshake", 6)):
            adverbs = thesis_adverbs(verb, APPENDIX_A[verb])
            examples = (
                teacher.ground_truth(verb, adverbs)
                if seed is None
                else teacher.demonstrate(verb, adverbs, seed)
            )
            assert [keytime_count(teacher, e) for e in examples] == [expected] * len(adverbs), verb
        curls = (
            teacher.ground_truth("bicep_curl", [[1], [3]])
            if seed is None
            else teacher.demonstrate("bicep_curl", [[1], [3]], seed)
        )
        # one centroid maximum per curl, plus the first and last sample
        assert [keytime_count(teacher, e) for e in curls] == [3, 5]


def test_bad_adverbs_are_rejected(teacher: Demonstrator) -> None:
    with pytest.raises(InvalidInputError, match=r"shape \(E, 3\)"):
        teacher.demonstrate("reach", [[0.1, 0.9]])
    with pytest.raises(InvalidInputError, match="whole number"):
        teacher.demonstrate("bicep_curl", [[1.5]])
    with pytest.raises(InvalidInputError, match="finite"):
        teacher.ground_truth("handshake", [[np.nan]])
