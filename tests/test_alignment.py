"""Matched alignment (kinesynth.synthesis.alignment): every example of a smooth family is kept even when
its centroid has spurious maxima; the verb reproduces its examples and interpolates between them; the
thesis alignment still drops them; the verb reports and warns about examples it does not reproduce.

Families (kinesynth.synthesis.families): minimum-jerk reaches and out-and-back motions with a bump that
grows with the adverbs, on a 3 x 3 adverb grid, on isac_arm, ur5 and panda (its 7 arm joints).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.errors import KinesynthWarning
from kinesynth.synthesis.alignment import MAX_MISMATCH, Peaks, align_examples, match_peaks
from kinesynth.synthesis.families import SyntheticFamily
from kinesynth.synthesis.verbs import Verb

GRID = np.array(list(itertools.product([0.0, 0.5, 1.0], [0.0, 0.5, 1.0])))
#: held-out adverbs strictly inside the hull of the grid
HELD_OUT = np.array([[0.25, 0.25], [0.25, 0.75], [0.75, 0.25], [0.75, 0.75], [0.4, 0.6], [0.9, 0.1]])
RATE_HZ = 100.0
#: (robot, kind, seed, bump): bumps whose extra centroid maxima stand out by 6 % to 45 % of the range
CASES = [
    ("isac_arm", "reach", 1, 0.6),
    ("isac_arm", "out_and_back", 2, 0.5),
    ("ur5", "out_and_back", 5, 0.6),
    ("panda", "reach", 4, 0.6),
    ("panda", "out_and_back", 4, 0.4),
]


@pytest.fixture(scope="module", params=CASES, ids=[f"{r}-{k}" for r, k, _, _ in CASES])
def family(request) -> tuple[ks.Robot, SyntheticFamily, list[ks.Trajectory]]:
    name, kind, seed, bump = request.param
    robot = ks.load_robot(name)
    joints = robot.joint_names[:7] if name == "panda" else None
    fam = SyntheticFamily(robot, kind, joint_names=joints, seed=seed, bump=bump)
    return robot, fam, fam.examples(GRID, RATE_HZ)


def test_every_example_is_kept_and_reproduced(family) -> None:
    robot, _, examples = family
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        counts = Verb.fit(examples, GRID, robot=robot, alignment="thesis").report.keytime_counts
    assert len(set(counts)) > 1, counts  # the family does have examples with spurious extra maxima
    with warnings.catch_warnings():
        warnings.simplefilter("error", KinesynthWarning)  # nothing dropped, nothing missed
        verb = Verb.fit(examples, GRID, robot=robot)
    report = verb.report
    assert report.kept == tuple(range(len(GRID))) and not report.dropped
    assert max(report.mismatch) <= MAX_MISMATCH
    assert max(report.example_rms) <= 1e-4, report.example_rms
    for adverbs, example in zip(GRID, examples, strict=True):
        motion = verb.generate(adverbs, RATE_HZ, project=False)
        assert abs(motion.duration - example.duration) <= 1.0 / RATE_HZ
        assert motion.n_samples == example.n_samples
        rms = float(np.sqrt(np.mean((motion.positions - example.positions) ** 2)))
        assert rms <= 1e-4
        assert rms == pytest.approx(
            report.example_rms[list(GRID.tolist()).index(adverbs.tolist())], abs=1e-12
        )


def test_held_out_adverbs_inside_the_hull(family) -> None:
    """RMS against the family's truth at adverbs between the examples (same duration, to compare the
    shape), and the generated duration against the truth's."""
    robot, fam, examples = family
    verb = Verb.fit(examples, GRID, robot=robot)
    assert np.all(verb.hull_distance(HELD_OUT) < 1e-9)
    for adverbs in HELD_OUT:
        truth = fam.motion(adverbs, RATE_HZ)
        with warnings.catch_warnings():
            warnings.simplefilter("error", KinesynthWarning)  # inside the hull: silent
            free = verb.generate(adverbs, RATE_HZ, project=False)
            timed = verb.generate(adverbs, RATE_HZ, duration=truth.duration, project=False)
        assert free.duration == pytest.approx(truth.duration, abs=1.0 / RATE_HZ)
        assert float(np.sqrt(np.mean((timed.positions - truth.positions) ** 2))) <= 2e-2


def test_thesis_alignment_drops_examples_and_says_so(family) -> None:
    """The thesis' selection keeps only the largest group with equal keytime counts; the verb then
    misses the dropped examples at their own adverbs, and the fit says so (report and warning)."""
    robot, _, examples = family
    with pytest.warns(KinesynthWarning) as record:
        verb = Verb.fit(examples, GRID, robot=robot, alignment="thesis")
    dropped = [i for i, _ in verb.report.dropped]
    assert dropped and verb.report.not_reproduced == tuple(dropped)
    assert all(verb.report.example_rms[i] > 1e-3 for i in dropped)
    message = next(str(w.message) for w in record if "does not reproduce" in str(w.message))
    for i in dropped:
        assert f"example {i} (dropped): RMS {verb.report.example_rms[i]:.3g} rad" in message
    for i in dropped:  # the report's figure is the RMS of generate() at that example's adverbs
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", KinesynthWarning)
            motion = verb.generate(GRID[i], RATE_HZ, project=False)
        times = np.minimum(examples[i].times, motion.end_time)
        rms = float(np.sqrt(np.mean((motion.at(times) - examples[i].positions) ** 2)))
        assert rms == pytest.approx(verb.report.example_rms[i], rel=1e-6, abs=1e-9)


def test_warning_when_smoothing_gives_up_exactness() -> None:
    robot = ks.load_robot("isac_arm")
    fam = SyntheticFamily(robot, "reach", bump=0.0)
    examples = fam.examples(GRID, RATE_HZ)
    with pytest.warns(KinesynthWarning, match=r"does not reproduce \d of 9 examples within 0.001 rad RMS"):
        verb = Verb.fit(examples, GRID, robot=robot, smoothing=10.0)
    assert verb.report.not_reproduced and all(
        verb.report.example_rms[i] > 1e-3 for i in verb.report.not_reproduced
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", KinesynthWarning)
        Verb.fit(examples, GRID, robot=robot, smoothing=10.0, tolerance=1.0)  # a looser tolerance: silent


# ------------------------------------------------------------------------------------ the matching
def peaks(phases: list[float], prominences: list[float], duration: float = 2.0) -> Peaks:
    return Peaks(np.array([0.0, *np.multiply(phases, duration), duration]), np.array(prominences))


def test_matching_leaves_the_small_extra_maximum_out() -> None:
    reference = peaks([0.5], [1.0])
    example = peaks([0.45, 0.7], [0.9, 0.15])  # a real maximum near 0.5 and a spurious one at 0.7
    assert match_peaks(reference, example) == ([(0, 0)], [], [1])
    # the spurious maximum nearer in phase but much smaller is still not taken for the real one
    assert match_peaks(reference, peaks([0.3, 0.52], [1.0, 0.1])) == ([(0, 0)], [], [1])
    # nothing closer than MAX_PHASE_SHIFT in phase: both unmatched
    assert match_peaks(reference, peaks([0.05], [1.0])) == ([], [0], [0])


def test_alignment_keeps_shared_maxima_and_drops_what_cannot_be_registered() -> None:
    examples = [
        peaks([0.3, 0.7], [1.0, 0.8]),
        peaks([0.32, 0.5, 0.72], [1.0, 0.1, 0.8]),  # spurious maximum at 0.5: kept, 0.5 not a keytime
        peaks([0.28, 0.69], [1.0, 0.7], duration=3.0),
        peaks([0.3], [1.0]),  # lacks the reference's second maximum (0.8 of its range): dropped
        peaks([0.31, 0.68], [0.9, 0.85]),
    ]
    result = align_examples(examples, "matched")
    assert result.kept == (0, 1, 2, 4) and [i for i, _ in result.dropped] == [3]
    # typical reference maximum: median(1.0, 0.8) = 0.9; the missing one: 0.8 / 0.9
    assert "mismatch 0.89" in result.dropped[0][1] and "no counterpart" in result.dropped[0][1]
    assert result.num_keytimes == 4
    np.testing.assert_allclose(result.keytimes[1], [0.0, 0.64, 1.44, 2.0])
    np.testing.assert_allclose(result.keytimes[2], [0.0, 0.84, 2.07, 3.0])
    assert result.mismatch[1] == pytest.approx(0.1 / 0.9) and result.mismatch[3] == pytest.approx(0.8 / 0.9)
    thesis = align_examples(examples, "thesis")
    assert thesis.kept == (0, 2, 4)
