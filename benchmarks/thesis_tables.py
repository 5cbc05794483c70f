"""Reproduction of the thesis' experiments (ch. IV, Tables 2-5) on isac_arm, and a step beyond them.

For each of the thesis' four verbs (reach, handshake, return, bicep curl), in its order:

1. The simulated teacher (``kinesynth.synthesis.demonstrations``) demonstrates the Appendix A
   adverbs with human-like variability (seeded): these are the recorded examples.
2. ``ks.Verb.fit`` in thesis mode with the Gaussian kernel: which examples were kept, and why the
   others were dropped (kinematic-centroid segmentation, selection of the largest group with the
   same number of keytimes).
3. The Appendix B adverbs are generated. Where they equal an example's, the per-joint RMS between
   the generated motion (at the example's sample rate) and the recorded example is printed in the
   form of Tables 2-5 (the thesis reports 4e-6 to 4e-5 for these, 3.9 and more for the curl).
   ``eq. 15`` is the largest RMS of the same comparison in the keytime-aligned domain (the
   interpolation alone, without the resampling of NumPoints samples).
4. Beyond the thesis: the RMS against the teacher's noise-free ground truth at every Appendix B
   point, and leave-one-out over the examples (fit on all but one, generate the one left out,
   compare with the ground truth there) for each kernel and mode, with and without the teacher's
   variability; "copy nearest" is the error of returning the example nearest in adverb space.

RMS values are in radians. Generated motions are compared with the truth at the truth's duration
(``generate(..., duration=...)``), so the shape is compared; the generated durations are listed.
Appendix B return 3 is generated at 17 in (the printed 70 in is a transposition, see
``demonstrations``); the printed value is generated too, to show the extrapolation warning.

    python benchmarks/thesis_tables.py [--quick]
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Sequence

import numpy as np

import kinesynth as ks
from kinesynth.errors import KinesynthWarning
from kinesynth.synthesis.demonstrations import (
    APPENDIX_A,
    APPENDIX_B,
    APPENDIX_B_AS_PRINTED,
    Demonstrator,
    thesis_adverbs,
)
from kinesynth.synthesis.verbs import Verb

SEED = 0
RATE_HZ = 100.0
VERBS = ("reach", "handshake", "return", "bicep_curl")
TITLES = {"reach": "Reaching", "handshake": "Handshaking", "return": "Return", "bicep_curl": "Bicep-Curl"}
TABLE = {"reach": 2, "handshake": 3, "return": 4, "bicep_curl": 5}
VARIANTS_FULL = (
    ("thesis", "gaussian", 0.0),
    ("thesis", "bspline", 0.0),
    ("thesis", "thin_plate", 0.0),
    ("augmented", "gaussian", 0.0),
    ("augmented", "bspline", 0.0),
    ("augmented", "thin_plate", 0.0),
    ("augmented", "thin_plate", 0.1),
)
VARIANTS_QUICK = (("thesis", "gaussian", 0.0), ("augmented", "thin_plate", 0.0))


def fit(
    examples: Sequence[ks.Trajectory], adverbs: np.ndarray, robot: ks.Robot, **options: object
) -> tuple[Verb, list[str]]:
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always", KinesynthWarning)
        verb = Verb.fit(examples, adverbs, robot=robot, **options)
    return verb, [str(w.message) for w in record]


def generate(
    verb: Verb, adverbs: np.ndarray, rate_hz: float, duration: float | None = None
) -> tuple[ks.Trajectory, list[str]]:
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always", KinesynthWarning)
        motion = verb.generate(adverbs, rate_hz, duration=duration, project=False)
    return motion, [str(w.message) for w in record]


def shape_rms(motion: ks.Trajectory, truth: ks.Trajectory) -> np.ndarray:
    """Per-joint RMS of ``motion`` against ``truth`` after bringing both to the truth's duration."""
    phase = np.linspace(0.0, 1.0, 400)
    return np.sqrt(
        np.mean((motion.at(phase * motion.duration) - truth.at(phase * truth.duration)) ** 2, axis=0)
    )


def fmt(values: Sequence[float]) -> str:
    return " | ".join(f"{v:.3g}" for v in values)


def thesis_row(verb: str, row: np.ndarray) -> str:
    if verb in ("reach", "return"):
        return f"{row[0]:g} in, {row[1]:g} in, {row[2]:g} deg"
    return f"{row[0]:g} deg" if verb == "handshake" else f"{row[0]:g} reps"


def kept_table(verb: Verb, name: str) -> None:
    print(f"Examples ({TITLES[name]}): kept {len(verb.report.kept)} of {len(verb.report.keytime_counts)}\n")
    print("| example (index) | adverbs (Appendix A) | keytimes | kept | reason |")
    print("|---|---|---:|---|---|")
    reasons = dict(verb.report.dropped)
    for i, count in enumerate(verb.report.keytime_counts):
        kept = i in verb.report.kept
        print(
            f"| Ex{i + 1} ({i}) | {thesis_row(name, APPENDIX_A[name][i])} | {count} | {'yes' if kept else 'no'} | "
            f"{'' if kept else reasons[i]} |"
        )
    print()


def rms_table(name: str, verb: Verb, examples: list[ks.Trajectory], joints: int) -> None:
    """Table 2-5: generated motions whose adverbs equal an example's, against that example."""
    table_b, table_a = APPENDIX_B[name], APPENDIX_A[name]
    print(
        f"Table {TABLE[name]}: {TITLES[name]}, RMS values (rad) for generated motions and corresponding examples\n"
    )
    header = " | ".join(f"J{j + 1} RMS" for j in range(joints))
    print(f"| Example | Gen. Motion | {header} | eq. 15 | note |")
    print("|---:|---:|" + "---:|" * joints + "---:|---|")
    adverbs_b = thesis_adverbs(name, table_b)
    for g, row in enumerate(table_b):
        matches = [i for i in range(len(table_a)) if np.array_equal(table_a[i], row)]
        if not matches:
            continue
        i = matches[0]
        example = examples[i]
        rate = (example.n_samples - 1) / example.duration
        if verb.num_examples == 1 and i not in verb.report.kept:
            motion, _ = generate(verb, adverbs_b[g], rate, duration=example.duration)
            note = "example not kept: the verb gives its single example's motion"
        else:
            motion, _ = generate(verb, adverbs_b[g], rate)
            note = "" if i in verb.report.kept else "example not kept (dropped)"
        rms = shape_rms(motion, example) if note else motion.rms(example)
        aligned, _ = verb.evaluate(adverbs_b[g])
        if i in verb.report.kept:
            k = verb.report.kept.index(i)
            exact = float(np.sqrt(np.mean((aligned[0] - verb.aligned_examples[k]) ** 2, axis=0)).max())
            eq15 = f"{exact:.1e}"
        else:
            eq15 = "-"
        print(f"| {i + 1} | {g + 1} | {fmt(rms)} | {eq15} | {note} |")
    print()


def appendix_b_table(name: str, verb: Verb, teacher: Demonstrator) -> None:
    table = APPENDIX_B[name]
    adverbs = thesis_adverbs(name, table)
    truths = teacher.ground_truth(name, adverbs, rate_hz=RATE_HZ)
    print(f"{TITLES[name]}: Appendix B against the teacher's ground truth (beyond the thesis)\n")
    print(
        "| Gen. Motion | adverbs | outside hull (spreads) | duration gen / truth (s) | RMS mean (rad) | RMS max joint (rad) |"
    )
    print("|---:|---|---:|---:|---:|---:|")
    for g, (row, truth) in enumerate(zip(table, truths, strict=True)):
        free, _ = generate(verb, adverbs[g], RATE_HZ)
        timed, _ = generate(verb, adverbs[g], RATE_HZ, duration=truth.duration)
        rms = timed.rms(truth)
        outside = verb.hull_distance(adverbs[g : g + 1])[0] if verb.num_examples > 1 else float("nan")
        print(
            f"| {g + 1} | {thesis_row(name, row)} | {outside:.3g} | {free.duration:.2f} / {truth.duration:.2f} | "
            f"{np.sqrt(np.mean(rms**2)):.3g} | {rms.max():.3g} |"
        )
    print()
    if name == "return":
        printed = thesis_adverbs(name, APPENDIX_B_AS_PRINTED[name][2:3])[0]
        _, notes = generate(verb, printed, RATE_HZ)
        print(f"Return, Appendix B row 3 as printed (70 in): {notes[0] if notes else 'no warning'}\n")


def leave_one_out(
    name: str,
    teacher: Demonstrator,
    variants: Sequence[tuple[str, str, float]],
    noisy_examples: list[ks.Trajectory],
) -> None:
    adverbs = thesis_adverbs(name, APPENDIX_A[name])
    truths = teacher.ground_truth(name, adverbs, rate_hz=RATE_HZ)
    joints = truths[0].n_joints
    print(
        f"{TITLES[name]}: leave-one-out over the {len(adverbs)} Appendix A examples, RMS (rad) against the ground truth\n"
    )
    header = " | ".join(f"J{j + 1}" for j in range(joints))
    print(f"| examples | mode | kernel | smoothing | {header} | all | copy nearest |")
    print("|---|---|---|---:|" + "---:|" * joints + "---:|---:|")
    scaled = (adverbs - adverbs.mean(axis=0)) / np.where(
        np.ptp(adverbs, axis=0) > 0, np.ptp(adverbs, axis=0), 1.0
    )
    for label, examples in (("noise-free", truths), ("demonstrated", noisy_examples)):
        baseline = []
        for i in range(len(adverbs)):
            others = [j for j in range(len(adverbs)) if j != i]
            nearest = others[int(np.argmin(np.linalg.norm(scaled[others] - scaled[i], axis=1)))]
            baseline.append(shape_rms(examples[nearest], truths[i]))
        copy = float(np.sqrt(np.mean(np.square(baseline))))
        for mode, kernel, smoothing in variants:
            errors = []
            for i in range(len(adverbs)):
                others = [j for j in range(len(adverbs)) if j != i]
                verb, _ = fit(
                    [examples[j] for j in others],
                    adverbs[others],
                    teacher.robot,
                    mode=mode,
                    kernel=kernel,
                    smoothing=smoothing,
                )
                motion, _ = generate(verb, adverbs[i], RATE_HZ, duration=truths[i].duration)
                errors.append(motion.rms(truths[i]))
            errors = np.array(errors)
            per_joint = np.sqrt(np.mean(errors**2, axis=0))
            print(
                f"| {label} | {mode} | {kernel} | {smoothing:g} | {fmt(per_joint)} | "
                f"{np.sqrt(np.mean(errors**2)):.3g} | {copy:.3g} |"
            )
    print()


def curl_table(verb: Verb, examples: list[ks.Trajectory], notes: list[str]) -> None:
    print("Bicep-Curl: the verb cannot generalise")
    for note in notes:
        print(f"- warning at fit: {note.splitlines()[0]}")
    _, warned = generate(verb, thesis_adverbs("bicep_curl", [[10]])[0], RATE_HZ)
    for note in warned:
        print(f"- warning at generate: {note}")
    durations = [f"{e.duration:.2f}" for e in examples]
    print(
        f"- example durations (s): {', '.join(durations)}; generated at 1 rep: "
        f"{generate(verb, thesis_adverbs('bicep_curl', [[1]])[0], RATE_HZ)[0].duration:.2f} s\n"
    )


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description="thesis Tables 2-5 on isac_arm, and leave-one-out generalisation"
    )
    parser.add_argument("--quick", action="store_true", help="two variants in the leave-one-out tables")
    args = parser.parse_args(argv)
    variants = VARIANTS_QUICK if args.quick else VARIANTS_FULL
    robot = ks.load_robot("isac_arm")
    teacher = Demonstrator(robot)
    print(
        f"Verbs and adverbs on isac_arm: the thesis' experiments (ch. IV). Teacher seed {SEED}; examples "
        f"recorded at 50-100 Hz with human-like variability; Verb.fit(mode='thesis', kernel='gaussian', "
        f"num_points=1000) for Tables 2-5.\n"
    )
    for name in VERBS:
        adverbs = thesis_adverbs(name, APPENDIX_A[name])
        examples = teacher.demonstrate(name, adverbs, seed=SEED)
        verb, notes = fit(examples, adverbs, robot, name=name)
        print(f"## {TITLES[name]}\n")
        kept_table(verb, name)
        rms_table(name, verb, examples, robot.nq)
        if name == "bicep_curl":
            curl_table(verb, examples, notes)
            continue
        appendix_b_table(name, verb, teacher)
        leave_one_out(name, teacher, variants, examples)


if __name__ == "__main__":
    main()
