"""Verbs and adverbs (kinesynth.synthesis.verbs): exactness, generalisation, selection, input checks, files.

Examples come from the simulated teacher (kinesynth.synthesis.demonstrations) on isac_arm.
"""

from __future__ import annotations

import itertools
import json
import time
import warnings

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from kinesynth.errors import InvalidInputError, KinesynthWarning
from kinesynth.synthesis.demonstrations import APPENDIX_A, Demonstrator, thesis_adverbs
from kinesynth.synthesis.kernels import KERNELS, kernel_values
from kinesynth.synthesis.segmentation import (
    ChainKinematics,
    SegmentationSettings,
    find_keytimes,
    keytime_grid,
    segment,
)
from kinesynth.synthesis.verbs import Verb, VerbFileError
from kinesynth.trajectory import Trajectory


@pytest.fixture(scope="module")
def teacher() -> Demonstrator:
    return Demonstrator()


@pytest.fixture(scope="module")
def reach(teacher: Demonstrator) -> tuple[list[Trajectory], np.ndarray]:
    """Noise-free reaches to the Appendix A points."""
    adverbs = thesis_adverbs("reach", APPENDIX_A["reach"])
    return teacher.ground_truth("reach", adverbs), adverbs


def quiet_fit(*args, **kwargs) -> Verb:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        return Verb.fit(*args, **kwargs)


def shape_rms(a: Trajectory, b: Trajectory) -> float:
    """RMS joint difference after normalising both to the same duration."""
    phase = np.linspace(0.0, 1.0, 300)
    return float(np.sqrt(np.mean((a.at(phase * a.duration) - b.at(phase * b.duration)) ** 2)))


# ------------------------------------------------------------------------------------- exactness
@pytest.mark.parametrize("kernel", KERNELS)
def test_thesis_mode_reproduces_the_examples(teacher: Demonstrator, reach, kernel: str) -> None:
    """At an example's adverbs, eq. (15) gives back that example's keytime-aligned motion (<= 1e-8 rad)
    and its keytime instants; generate() then differs from the recording only by the resampling of
    the NumPoints grid (the thesis' Tables 2-4 report 4e-6 to 4e-5 for this comparison)."""
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot, kernel=kernel, mode="thesis")
    assert verb.report.kept == tuple(range(6)) and verb.num_keytimes == 2
    aligned, instants = verb.evaluate(adverbs)
    rms = np.sqrt(np.mean((aligned - verb.aligned_examples) ** 2, axis=1))
    assert rms.max() <= 1e-8
    np.testing.assert_allclose(instants, np.array(verb.report.keytimes), atol=1e-9)
    for example, a in zip(examples, adverbs, strict=True):
        motion = verb.generate(a, rate_hz=100.0, project=False)
        np.testing.assert_allclose(motion.times, example.times, atol=1e-9)  # timing restored exactly
        # The aligned grid (spacing h) samples the recording's piecewise-linear interpolant (knots
        # every dt); at a knot, interpolating between the two grid points around it misses the kink
        # by at most (change of slope) * h / 4 = max|second difference| / dt * h / 4.
        h = example.duration / (verb.num_points - 1)
        dt = float(np.diff(example.times).min())
        kink = np.abs(np.diff(example.positions, 2, axis=0)).max(axis=0) / dt
        assert np.all(motion.rms(example) <= kink * h / 4 + 1e-12)


def test_generation_error_at_examples_falls_with_num_points(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    errors = []
    for num_points in (250, 1000):
        verb = quiet_fit(examples, adverbs, robot=teacher.robot, num_points=num_points)
        errors.append(
            max(
                verb.generate(a, 100.0, project=False).rms(e).max()
                for e, a in zip(examples, adverbs, strict=True)
            )
        )
    assert errors[1] < errors[0] / 3  # first order in the grid spacing (see above): 4x points, ~4x less


def reference_thesis(verb: Verb, query: np.ndarray) -> np.ndarray:
    """Eq. (8)-(15) literally, one time index at a time (the thesis' MATLAB loop)."""
    z = (verb.example_adverbs - verb.center) / verb.scale
    zq = (query - verb.center) / verb.scale
    design = np.hstack([np.ones((len(z), 1)), z])
    gram = kernel_values(verb.kernel, np.linalg.norm(z[:, None] - z[None], axis=2), verb.widths)
    new_a = np.hstack([np.ones((len(zq), 1)), zq])
    new_d = kernel_values(verb.kernel, np.linalg.norm(zq[:, None] - z[None], axis=2), verb.widths)
    out = np.empty((len(query), verb.num_points, len(verb.joint_names)))
    for tt in range(verb.num_points):
        b = verb.aligned_examples[:, tt, :]
        x = np.linalg.lstsq(design, b, rcond=None)[0]  # eq. (8)
        residual = b - design @ x  # eq. (10)
        r = np.linalg.solve(gram, residual)  # eq. (12)
        out[:, tt, :] = new_d @ r + new_a @ x  # eq. (15)
    return out


@pytest.mark.parametrize("kernel", KERNELS)
def test_vectorised_encoding_equals_the_per_index_formulas(teacher: Demonstrator, reach, kernel: str) -> None:
    examples, adverbs = reach
    query = thesis_adverbs("reach", [[7, 45, 80], [12, 30, 110], [6, 38, 100]])
    thesis = quiet_fit(examples, adverbs, robot=teacher.robot, kernel=kernel, num_points=200, mode="thesis")
    np.testing.assert_allclose(thesis.evaluate(query)[0], reference_thesis(thesis, query), atol=1e-9)
    if kernel == "bspline":
        return  # not a SciPy kernel
    augmented = quiet_fit(
        examples, adverbs, robot=teacher.robot, kernel=kernel, num_points=200, mode="augmented"
    )
    z = (adverbs - augmented.center) / augmented.scale
    zq = (query - augmented.center) / augmented.scale
    name = {"gaussian": "gaussian", "thin_plate": "thin_plate_spline"}[kernel]
    epsilon = 1.0 / augmented.widths[0] if kernel == "gaussian" else 1.0
    expected = np.stack(
        [
            RBFInterpolator(z, augmented.aligned_examples[:, tt], kernel=name, epsilon=epsilon, degree=1)(zq)
            for tt in range(augmented.num_points)
        ],
        axis=1,
    )
    np.testing.assert_allclose(augmented.evaluate(query)[0], expected, atol=1e-9)


# -------------------------------------------------------------------------------- generalisation
def test_leave_one_out_generalisation_for_reach(teacher: Demonstrator) -> None:
    """Leave-one-out over a 3 x 3 x 3 reach design (range 4/8/12 in, elevation 35/40/45 in, azimuth
    80/100/120 deg), thesis mode, Gaussian kernel, against the teacher's noise-free ground truth.

    Bound and why: neighbouring examples are 4 in, 5 in or 20 deg apart and their motions differ by
    about 0.12-0.14 rad RMS, which is the error of copying the nearest example. Interpolation by a
    linear term plus RBFs has an error of second order in that spacing, so for the 19 held-out
    examples inside or on the hull of the others the verb must do at least 3x better than copying
    the nearest example, and 0.02 rad (1.1 deg) on average: about the joint-space effect of the
    teacher's own 5 mm target error at 0.4 m. The 8 corners are extrapolations (outside the hull
    of the other 26); there only the linear term carries the verb, and 0.05 rad on average is asked.
    The generated duration follows the adverbs: within 5 % of the truth's.
    """
    design = np.array(list(itertools.product([4, 8, 12], [35, 40, 45], [80, 100, 120])), dtype=float)
    adverbs = thesis_adverbs("reach", design)
    truth = teacher.ground_truth("reach", adverbs)
    inside, corner = [], []
    for i in range(len(adverbs)):
        keep = [j for j in range(len(adverbs)) if j != i]
        verb = quiet_fit(
            [truth[j] for j in keep],
            adverbs[keep],
            robot=teacher.robot,
            num_points=300,
            kernel="gaussian",
            mode="thesis",
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", KinesynthWarning)  # the corners are outside the hull
            free = verb.generate(adverbs[i], 100.0, project=False)
            timed = verb.generate(adverbs[i], 100.0, duration=truth[i].duration, project=False)
        assert free.duration == pytest.approx(truth[i].duration, rel=0.05)
        error = float(np.sqrt(np.mean(timed.rms(truth[i]) ** 2)))
        z = (adverbs - adverbs.mean(axis=0)) / np.ptp(adverbs, axis=0)
        nearest = keep[int(np.argmin(np.linalg.norm(z[keep] - z[i], axis=1)))]
        copy_error = shape_rms(truth[nearest], truth[i])
        (inside if verb.hull_distance(adverbs[i : i + 1])[0] < 1e-6 else corner).append((error, copy_error))
    inside, corner = np.array(inside), np.array(corner)
    assert len(inside) == 19 and len(corner) == 8
    assert np.all(inside[:, 0] <= inside[:, 1] / 3), inside
    assert inside[:, 0].mean() <= 0.02
    assert corner[:, 0].mean() <= 0.05


def test_kernels() -> None:
    d = np.array([[0.0, 0.5, 1.0, 2.0, 3.0]])
    np.testing.assert_allclose(kernel_values("gaussian", d, np.full(5, 2.0)), np.exp(-((d / 2.0) ** 2)))
    # Rose et al.: support = twice the nearest-neighbour distance (1 here): 1 at 0, 1/4 at the neighbour
    np.testing.assert_allclose(kernel_values("bspline", d, np.full(5, 2.0)), [[1.0, 23 / 32, 0.25, 0.0, 0.0]])
    np.testing.assert_allclose(
        kernel_values("thin_plate", d, np.ones(5)),
        [[0.0, 0.25 * np.log(0.5), 0.0, 4 * np.log(2), 9 * np.log(3)]],
    )


def test_widths_come_from_the_data(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    z = (adverbs - adverbs.mean(axis=0)) / np.ptp(adverbs, axis=0)
    d = np.linalg.norm(z[:, None] - z[None], axis=2)
    np.fill_diagonal(d, np.inf)
    gaussian = quiet_fit(examples, adverbs, robot=teacher.robot, kernel="gaussian", num_points=50)
    np.testing.assert_allclose(gaussian.widths, d.min(axis=1).mean())
    bspline = quiet_fit(examples, adverbs, robot=teacher.robot, kernel="bspline", num_points=50)
    np.testing.assert_allclose(bspline.widths, 2 * d.min(axis=1))


def test_given_keytimes_need_no_robot() -> None:
    """Synthetic examples with known keytimes: q(t) = a * sin(pi t / T) on [0, T], peak at T / 2."""
    amplitudes = np.array([0.5, 1.0, 1.5])
    durations = np.array([1.0, 1.5, 2.0])
    examples, keytimes = [], []
    for a, d in zip(amplitudes, durations, strict=True):
        t = np.linspace(0.0, d, 101)
        examples.append(Trajectory(t, np.column_stack([a * np.sin(np.pi * t / d)] * 2), ["j1", "j2"]))
        keytimes.append([0.0, d / 2, d])
    verb = Verb.fit(examples, np.column_stack([amplitudes, durations]), keytimes=keytimes, num_points=101)
    # 101 samples over 1.5 s, keytimes on samples 0, 50, 100 = eq. (1)'s grid: reproduced exactly
    motion = verb.generate([1.0, 1.5], 100.0 / 1.5, project=False)
    np.testing.assert_allclose(motion.times, examples[1].times, atol=1e-12)
    np.testing.assert_allclose(motion.positions, examples[1].positions, atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        between = verb.generate([1.25, 1.75], 100.0, project=False)
    assert between.duration == pytest.approx(1.75, abs=0.05) and between.positions.max() == pytest.approx(
        1.25, abs=0.05
    )
    with pytest.raises(InvalidInputError, match="no robot"):
        verb.generate([1.0, 1.5], 100.0)


# -------------------------------------------------------------------------------------- segmentation
def test_segmentation_of_fast_recordings_matches_the_full_rate_peaks(teacher: Demonstrator) -> None:
    """At 1 kHz the centroid is computed every 10th sample, then each maximum refined at full rate:
    the keytimes are those of the full-rate centroid."""
    truth = teacher.ground_truth("handshake", thesis_adverbs("handshake", [[90]]), rate_hz=1000.0)[0]
    kinematics = ChainKinematics(teacher.robot, truth.joint_names)
    settings = SegmentationSettings()
    full = find_keytimes(kinematics.centroid_distance(truth.positions), truth.times, settings)
    (fast,) = segment(kinematics, [(truth.times, truth.positions)], settings)
    assert len(full) == 6
    np.testing.assert_array_equal(fast, full)
    grid = keytime_grid(6, 1000)
    np.testing.assert_array_equal(grid, [0, 200, 400, 599, 799, 999])  # eq. (1): floor(k / 5 * 999 + 0.5)


# ----------------------------------------------------------------------------------------- selection
def test_an_extra_curl_is_dropped_by_the_thesis_alignment_and_kept_by_matching(teacher: Demonstrator) -> None:
    """Five takes of a two-curl motion, labelled by an intended tempo; in take 3 the teacher curls
    three times. The thesis alignment drops that take (one more keytime), with its reason. The matched
    alignment registers it: its third curl's centroid maximum stands out by only a quarter of the
    centroid range (0.4 of the reference's typical maximum, under MAX_MISMATCH), it is left out of the
    keytime set, the take is kept and reproduced at its adverbs."""
    reps = [2, 2, 2, 3, 2]
    takes = [teacher.demonstrate("bicep_curl", [[n]], seed=10 + i)[0] for i, n in enumerate(reps)]
    tempo = np.array([[0.8], [0.9], [1.0], [1.1], [1.2]])
    with pytest.warns(KinesynthWarning) as record:
        verb = Verb.fit(takes, tempo, robot=teacher.robot, alignment="thesis")
    messages = [str(w.message) for w in record]
    assert any("1 of 5 examples dropped" in m for m in messages)
    assert any("does not reproduce 1 of 5 examples" in m and "example 3 (dropped)" in m for m in messages)
    assert verb.report.kept == (0, 1, 2, 4)
    assert [i for i, _ in verb.report.dropped] == [3]
    reason = verb.report.dropped[0][1]
    assert "example 3 has 5 keytimes" in reason and "have 4" in reason
    assert verb.report.keytime_counts == (4, 4, 4, 5, 4)
    assert "dropped example 3" in str(verb.report)
    assert verb.report.not_reproduced == (3,)

    with warnings.catch_warnings():
        warnings.simplefilter("error", KinesynthWarning)  # nothing dropped, every example reproduced
        matched = Verb.fit(takes, tempo, robot=teacher.robot)
    report = matched.report
    assert report.kept == (0, 1, 2, 3, 4) and report.num_keytimes == 4 and report.alignment == "matched"
    # the third curl stands out by a quarter of the range, the reference's typical maximum by 0.63
    assert 0.35 < report.mismatch[3] < 0.45 and max(report.mismatch[i] for i in (0, 1, 2, 4)) < 0.05
    assert max(report.example_rms) <= 1e-3 and not report.not_reproduced
    # take 3's shared keytimes are two of its three maxima, each within a sample of a found maximum
    found = verb.report.keytimes[3]
    assert all(min(abs(k - f) for f in found) < 1e-9 for k in report.keytimes[3])


def test_bicep_curl_repetitions_cannot_generalise(teacher: Demonstrator) -> None:
    adverbs = thesis_adverbs("bicep_curl", APPENDIX_A["bicep_curl"])
    examples = teacher.ground_truth("bicep_curl", adverbs)
    with pytest.warns(KinesynthWarning) as record:
        verb = Verb.fit(
            examples, adverbs, robot=teacher.robot, alignment="thesis", mode="thesis", kernel="gaussian"
        )
    messages = " ".join(str(w.message) for w in record)
    assert "4 of 5 examples dropped" in messages and "cannot generalise" in messages
    assert verb.num_examples == 1 and verb.report.kept == (4,)  # the most keytimes wins the tie
    assert len(verb.report.dropped) == 4
    with pytest.warns(KinesynthWarning, match="cannot generalise"):
        one = verb.generate([1.0], 100.0, duration=examples[0].duration, project=False)
    assert shape_rms(one, examples[0]) > 0.05  # Table 5: far from the one-curl example
    assert "does not reproduce 4 of 5 examples" in messages and verb.report.not_reproduced == (0, 1, 2, 3)
    # the matched alignment cannot register different numbers of curls either: whole curls are unmatched
    matched = quiet_fit(examples, adverbs, robot=teacher.robot)
    assert matched.report.kept == (4,) and all(matched.report.mismatch[i] > 0.9 for i in range(4))
    assert all(
        "cannot be registered" in reason and "mismatch 1.00" in reason for _, reason in matched.report.dropped
    )


# -------------------------------------------------------------------------------------- extrapolation
def test_warns_outside_the_convex_hull(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        verb.generate(adverbs.mean(axis=0), 100.0, project=False)  # inside: silent
        verb.generate(adverbs[2], 100.0, project=False)  # a vertex: silent
    far = adverbs[2] + np.array([0.05, 0.0, 0.0])
    distance = verb.hull_distance(far[None])[0]
    assert distance > 0
    with pytest.warns(KinesynthWarning, match="outside the convex hull") as record:
        verb.generate(far, 100.0, project=False)
    assert f"{distance:.3g} example spreads" in str(record[0].message)
    nearest = verb.nearest_in_hull(far[None])[0]
    assert np.linalg.norm(far - nearest) < np.linalg.norm(far - adverbs.mean(axis=0))


def test_duration_and_batch_generation(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot)
    query = np.vstack([adverbs.mean(axis=0), 0.5 * (adverbs[0] + adverbs[5])])
    motion = verb.generate(query[0], 50.0, duration=3.0, project=False)
    assert motion.duration == pytest.approx(3.0) and np.allclose(np.diff(motion.times)[:-1], 0.02)
    many = verb.generate_many(query, 50.0, project=False)
    for single, batched in zip([verb.generate(q, 50.0, project=False) for q in query], many, strict=True):
        np.testing.assert_array_equal(single.times, batched.times)
        np.testing.assert_allclose(single.positions, batched.positions, atol=1e-12)


# --------------------------------------------------------------------------------------- input checks
def test_bad_examples_are_rejected_naming_the_example(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    robot = teacher.robot
    pairs = [(e.times, e.positions.copy()) for e in examples]
    pairs[2][1][10, 3] = np.nan
    with pytest.raises(InvalidInputError, match=r"examples\[2\].*nan"):
        Verb.fit(pairs, adverbs, robot=robot)
    short = list(examples)
    short[1] = Trajectory(examples[1].times[:3], examples[1].positions[:3], examples[1].joint_names)
    with pytest.raises(InvalidInputError, match=r"examples\[1\] has 3 samples"):
        Verb.fit(short, adverbs, robot=robot)
    fewer = list(examples)
    fewer[4] = examples[4].select(examples[4].joint_names[:5])
    with pytest.raises(InvalidInputError, match=r"examples\[4\] has 5 joints, examples\[0\] has 6"):
        Verb.fit(fewer, adverbs, robot=robot)
    with pytest.raises(InvalidInputError, match=r"shape \(E, A\) = \(6, A\).*\(5, 3\)"):
        Verb.fit(examples, adverbs[:5], robot=robot)
    with pytest.raises(InvalidInputError, match=r"shape \(E, A\)"):
        Verb.fit(examples, adverbs[None], robot=robot)
    bad = adverbs.copy()
    bad[3, 1] = np.inf
    with pytest.raises(InvalidInputError, match=r"adverbs\[3, 1\] \(example 3\)"):
        Verb.fit(examples, bad, robot=robot)
    twin = adverbs.copy()
    twin[4] = twin[1]
    with pytest.raises(InvalidInputError, match="examples 1 and 4 have the same adverbs"):
        Verb.fit(examples, twin, robot=robot)
    with pytest.raises(InvalidInputError, match="robot="):
        Verb.fit(examples, adverbs)
    with pytest.raises(InvalidInputError, match="kernel"):
        Verb.fit(examples, adverbs, robot=robot, kernel="multiquadric")
    verb = quiet_fit(examples, adverbs, robot=robot)
    with pytest.raises(InvalidInputError, match=r"shape \(3,\)"):
        verb.generate([0.1, 0.2], 100.0, project=False)


def test_reordered_joints_are_matched_by_name(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    shuffled = list(examples)
    shuffled[3] = examples[3].select(examples[3].joint_names[::-1])
    a = quiet_fit(examples, adverbs, robot=teacher.robot)
    b = quiet_fit(shuffled, adverbs, robot=teacher.robot)
    np.testing.assert_allclose(a.coefficients, b.coefficients, atol=1e-12)


# ---------------------------------------------------------------------------------------------- files
@pytest.mark.parametrize(
    ("mode", "kernel"), [("thesis", "gaussian"), ("thesis", "bspline"), ("augmented", "thin_plate")]
)
def test_save_and_load_give_identical_generation(
    teacher: Demonstrator, reach, tmp_path, mode: str, kernel: str
) -> None:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot, mode=mode, kernel=kernel, name="reach")
    path = tmp_path / "reach.verb.npz"
    verb.save(path)
    loaded = Verb.load(path)
    assert loaded.report == verb.report and loaded.joint_names == verb.joint_names and loaded.name == "reach"
    for query in (adverbs.mean(axis=0), adverbs[1]):
        a = verb.generate(query, 80.0, project=False)
        b = loaded.generate(query, 80.0, project=False)
        np.testing.assert_array_equal(a.times, b.times)
        np.testing.assert_array_equal(a.positions, b.positions)
    with np.load(path, allow_pickle=False) as data:  # plain arrays and a JSON header: no pickle
        assert "meta" in data.files


def test_load_rejects_other_files(tmp_path) -> None:
    with pytest.raises(VerbFileError, match="no such file"):
        Verb.load(tmp_path / "missing.npz")
    other = tmp_path / "trajectory.npz"
    np.savez(other, times=np.zeros(3))
    with pytest.raises(VerbFileError, match="missing array"):
        Verb.load(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(VerbFileError, match="not a verb file"):
        Verb.load(junk)


# ----------------------------------------------------------------------------------------- projection
def infeasible_query(adverbs: np.ndarray) -> np.ndarray:
    return adverbs[2] + np.array([0.0, 0.3, 0.0])  # 0.3 m above the highest example: out of the limits


def check_feasible(robot, raw: Trajectory, motion: Trajectory) -> None:
    assert not np.all((raw.positions >= robot.lower) & (raw.positions <= robot.upper))
    np.testing.assert_array_equal(motion.times, raw.times)
    q = motion.positions
    assert np.all(q >= robot.lower - 1e-6) and np.all(q <= robot.upper + 1e-6)
    assert min(robot.collision_distances(x).distance.min() for x in q) >= 0.01 - 1e-3


def test_projected_generation_is_feasible(teacher: Demonstrator, reach) -> None:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        raw = verb.generate(infeasible_query(adverbs), 20.0, project=False)
        motion = verb.generate(infeasible_query(adverbs), 20.0, project=True)
    check_feasible(teacher.robot, raw, motion)


# ----------------------------------------------------------------------------- hostile input (issue 12)
def saved_verb(teacher: Demonstrator, reach, tmp_path) -> tuple[Verb, bytes]:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot, num_points=100)
    verb.save(tmp_path / "good.npz")
    return verb, (tmp_path / "good.npz").read_bytes()


def rewritten(tmp_path, good: bytes, header: dict | None = None, **arrays: np.ndarray) -> bytes:
    """The verb file ``good`` with some header fields or arrays replaced (a well-formed archive)."""
    (tmp_path / "in.npz").write_bytes(good)
    with np.load(tmp_path / "in.npz", allow_pickle=False) as data:
        content = {key: data[key] for key in data.files}
    meta = json.loads(str(content["meta"]))
    meta.update(header or {})
    content.update(arrays, meta=np.array(json.dumps(meta)))
    np.savez(tmp_path / "out.npz", **content)
    return (tmp_path / "out.npz").read_bytes()


def test_corrupt_verb_files_raise_verb_file_errors(teacher: Demonstrator, reach, tmp_path) -> None:
    """Issue 12 item 8: truncated, corrupted in the middle, zip magic then garbage, plain garbage, NaN
    coefficients, an all-zero scale, duplicate joint names: each a VerbFileError saying what is wrong."""
    verb, good = saved_verb(teacher, reach, tmp_path)
    middle = bytearray(good)
    offset = good.find(b"coefficients.npy") + 300  # inside that member's data: its CRC-32 no longer matches
    middle[offset] ^= 0xFF
    coefficients = np.array(verb.coefficients)
    coefficients[2, 7] = np.nan
    joint_names = list(verb.joint_names)
    joint_names[3] = joint_names[1]
    cases = {
        "truncated": (good[: len(good) // 2], "damaged or truncated"),
        "crc": (bytes(middle), "CRC-32"),
        "zip magic": (b"PK\x03\x04garbage", "damaged or truncated"),
        "garbage": (b"this is no verb" * 10, "NPZ \\(zip\\) archive, this file starts with b'this'"),
        "nan": (rewritten(tmp_path, good, coefficients=coefficients), r"'coefficients' has nan at \[2, 7\]"),
        "zero scale": (rewritten(tmp_path, good, scale=np.zeros(3)), "'scale' has 0.0 .* must be > 0"),
        "joints": (
            rewritten(tmp_path, good, {"joint_names": joint_names}),
            f"names {joint_names[1]!r} twice",
        ),
        "short grid": (rewritten(tmp_path, good, grid=np.array([0])), "'grid' must start at 0"),
        "kept": (rewritten(tmp_path, good, {"report": {**verb.report.to_dict(), "kept": [0, 9]}}), "kept"),
    }
    for label, (content, message) in cases.items():
        path = tmp_path / f"{label}.npz"
        path.write_bytes(content)
        with pytest.raises(VerbFileError, match=message) as caught:
            Verb.load(path)
        assert str(path) in str(caught.value) and "pickle" not in str(caught.value), label
    loaded = Verb.load(tmp_path / "good.npz")  # the untouched file still loads
    np.testing.assert_array_equal(loaded.coefficients, verb.coefficients)
    with pytest.raises(InvalidInputError, match="path"):
        Verb.load(None)


def test_absurd_adverbs_and_sizes_are_refused_before_work(teacher: Demonstrator, reach) -> None:
    """Issue 12 item 9: adverbs of 1e9 give an infinite extrapolated duration: a clear error naming the
    adverbs (not OverflowError); num_points=10**7 is refused at once, saying how to stay under the cap."""
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot, num_points=100)
    for query in ([1e9] * 3, [1e300] * 3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", KinesynthWarning)
            warnings.simplefilter("error", RuntimeWarning)  # no NumPy overflow chatter either
            with pytest.raises(
                InvalidInputError,
                match=r"adverbs \[1[0-9e.+]+, .*(more than the 10,000,000 samples|eq. \(15\) overflows)",
            ):
                verb.generate(query, project=False)
            with pytest.raises(InvalidInputError, match="adverbs"):
                verb.generate_many([query], project=False)
    start = time.perf_counter()
    with pytest.raises(
        InvalidInputError, match=r"num_points must be at most 100,000, got 10,000,000; .*1000"
    ):
        Verb.fit(examples, adverbs, robot=teacher.robot, num_points=10**7)
    assert time.perf_counter() - start < 1.0  # checked before segmentation and allocation


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda v, a: v.generate(a, rate_hz="100", project=False), "rate_hz"),
        (lambda v, a: v.generate(a, rate_hz=np.nan, project=False), "rate_hz"),
        (lambda v, a: v.generate(a, duration=-1.0, project=False), "duration"),
        (lambda v, a: v.generate(a, project="no"), "project"),
        (lambda v, a: v.generate(["a", "b", "c"], project=False), "adverbs"),
        (lambda v, a: v.generate([[1, 2], [3]], project=False), "adverbs"),
        (lambda v, a: v.generate_many(a[None], duration=np.inf, project=False), "duration"),
        (lambda v, a: v.evaluate([np.nan, 0.0, 0.0]), "adverbs"),
        (lambda v, a: v.hull_distance("far"), "adverbs"),
        (lambda v, a: v.nearest_in_hull(None), "adverbs"),
        (lambda v, a: v.save(3), "path"),
    ],
)
def test_every_verb_method_checks_its_arguments(teacher: Demonstrator, reach, call, message: str) -> None:
    examples, adverbs = reach
    verb = quiet_fit(examples, adverbs, robot=teacher.robot, num_points=50)
    with pytest.raises(InvalidInputError, match=message):
        call(verb, adverbs.mean(axis=0))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"mode": None}, "mode"),
        ({"kernel": 3}, "kernel"),
        ({"num_points": 2.5}, "num_points"),
        ({"num_points": "1000"}, "num_points"),
        ({"width": np.nan}, "width"),
        ({"smoothing": None}, "smoothing"),
        ({"smoothing": -1.0}, "smoothing"),
        ({"scale": [1.0, 0.0, 1.0]}, "scale"),
        ({"scale": "minmax"}, "scale"),
        ({"segmentation": {"prominence": 0.1}}, "segmentation"),
        ({"keytimes": "0 1"}, "keytimes"),
        ({"keytimes": [["a", "b"]] * 6}, r"keytimes\[0\]"),
        ({"chain": [1, 2]}, r"chain\[0\]"),
        ({"joint_names": ["a", "a"]}, "joint_names"),
        ({"name": None}, "name"),
        ({"robot": "isac_arm"}, "robot"),
    ],
)
def test_fit_checks_every_argument(teacher: Demonstrator, reach, options: dict, message: str) -> None:
    examples, adverbs = reach
    kwargs = {"robot": teacher.robot, **options}
    with pytest.raises(InvalidInputError, match=message):
        Verb.fit(examples, adverbs, **kwargs)
