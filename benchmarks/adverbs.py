"""Benchmark: ``ks.Verb`` fit and generate against a per-time-index loop over SciPy's ``RBFInterpolator``.

Cases (NumPoints = 1000 keytime-aligned samples in every case):

- ``isac_arm``, 6 DOF, 6 examples: the Appendix A reaches demonstrated by the simulated teacher
  (50-100 Hz, 100-230 samples each), and the same examples resampled to 1000 samples each;
- ``g1``, 29 DOF, 20 examples of a two-arm reach (3 adverbs: forward, height, spread of the hands;
  joint-space minimum-jerk motions from the standing posture to arm postures that vary smoothly
  and non-linearly with the adverbs; 1000 samples each);
- batch generation at 10,000 adverb points (isac_arm; ``--quick``: 1,000).

Both sides get the same segmentation and alignment (kinematic centroid, keytimes, eq. (1)), run
inside ``Verb.fit``; "fit" times include them for ours, and the peer's fit time is the same
preprocessing (measured as ``Verb.fit``'s keytime and alignment stages) plus its own loop:

- ours: ``Verb.fit(mode="augmented", kernel="gaussian")`` (one RBF system for every time index and
  joint) and ``verb.generate(adverbs, 100 Hz, project=False)`` (one matrix product, then the timing
  restored and resampled);
- peer: for each of the 1000 time indices, ``RBFInterpolator(adverbs, B[tt], kernel="gaussian",
  epsilon=same, degree=1)``; to generate, each interpolator is called at the new adverbs and the same
  timing restoration and resampling follow. Its output equals ours (the max difference is printed).

Times are medians over repeats (the two sides alternate). BLAS runs single-threaded for both sides
(``threadpoolctl``), so that two BLAS thread pools (NumPy's and SciPy's) do not contend. Targets
(6-DOF case): generate <= 0.2 ms, fit <= 10 ms, both >= 5x faster than the peer. For context
only, thesis Table 6 (a G4 under OS X 10.4, ``time`` utility, 1 s resolution): encode 0.65-2.5 s
real, interpolate 0.03-0.84 s real.

Issue 17 adds two sections. Fit time by alignment: ``Verb.fit`` with ``alignment="matched"`` against
``alignment="thesis"`` on the thesis' four verbs (the teacher's Appendix A demonstrations); targets:
at most 2x the thesis alignment, and <= 10 ms for the 6 examples x 6 DOF reach. Smoothness between the
examples: RMS against the true family at held-out adverbs inside the hull, for the three kernels and both
modes, on the synthetic families of :mod:`kinesynth.synthesis.families` (``--out DIR`` also writes the
table as a PNG bar chart); the kernel with the lowest mean is the default of ``Verb.fit`` (the mode: see
:mod:`kinesynth.synthesis.verbs`).

    python benchmarks/adverbs.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from scipy.interpolate import RBFInterpolator

import kinesynth as ks
from kinesynth.errors import KinesynthWarning
from kinesynth.synthesis.demonstrations import APPENDIX_A, Demonstrator, thesis_adverbs
from kinesynth.synthesis.families import SyntheticFamily
from kinesynth.synthesis.kernels import KERNELS, MODES, RadialBasisRegressor
from kinesynth.synthesis.segmentation import ChainKinematics, align, segment
from kinesynth.synthesis.verbs import Verb
from kinesynth.trajectory import uniform_times

try:
    from benchmarks.timers import median_seconds
except ImportError:  # run as a script: python benchmarks/adverbs.py
    from timers import median_seconds  # type: ignore[no-redef]

NUM_POINTS = 1000
RATE_HZ = 100.0
SEED = 0
TARGET_GENERATE_MS = 0.2
TARGET_FIT_MS = 10.0
TARGET_RATIO = 5.0
TARGET_ALIGNMENT_RATIO = 2.0

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
    threadpool_limits = None


class PerIndexPeer:
    """The straightforward implementation: one ``RBFInterpolator`` per time index (and one for timing)."""

    def __init__(self, verb: Verb) -> None:
        self.verb = verb
        z = verb.points
        epsilon = 1.0 / verb.widths[0]
        self.interpolators = [
            RBFInterpolator(z, verb.aligned_examples[:, tt, :], kernel="gaussian", epsilon=epsilon, degree=1)
            for tt in range(verb.num_points)
        ]
        durations = np.log(np.diff(np.array([verb.report.keytimes[i] for i in verb.report.kept]), axis=1))
        self.timing = RBFInterpolator(z, durations, kernel="gaussian", epsilon=epsilon, degree=1)

    def evaluate(self, adverbs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = (np.atleast_2d(adverbs) - self.verb.center) / self.verb.scale
        aligned = np.stack([f(z) for f in self.interpolators], axis=1)  # (M, P, n)
        return aligned, np.exp(self.timing(z))

    def generate(self, adverbs: np.ndarray, rate_hz: float) -> ks.Trajectory:
        aligned, durations = self.evaluate(adverbs)
        return restore(self.verb, aligned[0], durations[0], rate_hz)


def restore(verb: Verb, aligned: np.ndarray, durations: np.ndarray, rate_hz: float) -> ks.Trajectory:
    """The timing restoration and resampling of ``Verb.generate`` (same arithmetic)."""
    instants = np.concatenate([[0.0], np.cumsum(durations)])
    times = uniform_times(0.0, float(instants[-1]), rate_hz)
    index = np.interp(times, instants, verb.grid.astype(float))
    low = np.minimum(index.astype(int), verb.num_points - 2)
    frac = (index - low)[:, None]
    return ks.Trajectory(times, (1.0 - frac) * aligned[low] + frac * aligned[low + 1], verb.joint_names)


def fit_quiet(
    examples: Sequence[ks.Trajectory], adverbs: np.ndarray, robot: ks.Robot, **options: object
) -> Verb:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        return Verb.fit(examples, adverbs, robot=robot, num_points=NUM_POINTS, **options)


def preprocessing(examples: Sequence[ks.Trajectory], robot: ks.Robot, verb: Verb) -> Callable[[], object]:
    """Segmentation + alignment alone, as ``Verb.fit`` runs them (shared by both sides)."""
    kinematics = ChainKinematics(robot, verb.joint_names)
    pairs = [(e.times - e.start_time, e.positions) for e in examples]

    def run() -> list[np.ndarray]:
        indices = segment(kinematics, pairs, verb.settings)
        return [align(t, q, t[i], verb.grid) for (t, q), i in zip(pairs, indices, strict=True)]

    return run


def encoding(verb: Verb) -> Callable[[], object]:
    """Our encoding alone (eq. 8-12 for every time index at once), on the aligned examples."""
    durations = np.log(np.diff(np.array([verb.report.keytimes[i] for i in verb.report.kept]), axis=1))
    rhs = np.concatenate([verb.aligned_examples.reshape(verb.num_examples, -1), durations], axis=1)
    adverbs = verb.example_adverbs
    return lambda: RadialBasisRegressor(kernel=verb.kernel, mode="augmented").fit(adverbs, rhs)


def reach_examples(robot: ks.Robot, resample: int | None) -> tuple[list[ks.Trajectory], np.ndarray]:
    teacher = Demonstrator(robot)
    adverbs = thesis_adverbs("reach", APPENDIX_A["reach"])
    examples = teacher.demonstrate("reach", adverbs, seed=SEED)
    if resample:
        examples = [e.resample(np.linspace(e.start_time, e.end_time, resample)) for e in examples]
    return examples, adverbs


def g1_examples(
    robot: ks.Robot, count: int = 20, samples: int = 1000
) -> tuple[list[ks.Trajectory], np.ndarray]:
    """Two-arm reaches of g1: joint-space minimum-jerk from standing to adverb-dependent arm postures."""
    rng = np.random.default_rng(SEED)
    adverbs = rng.uniform([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], (count, 3))  # forward, height, spread
    start = robot.posture("standing")
    arms = [i for i, n in enumerate(robot.joint_names) if "shoulder" in n or "elbow" in n or "wrist" in n]
    lower, upper = robot.lower[arms], robot.upper[arms]
    phase = rng.uniform(0, 2 * np.pi, len(arms))
    out = []
    for a in adverbs:
        shape = 0.5 + 0.35 * np.sin(2.0 * a[0] + 1.5 * a[1] * np.cos(a[2] + phase) + phase)
        goal = start.copy()
        goal[arms] = lower + (upper - lower) * np.clip(shape, 0.05, 0.95)
        duration = 1.5 + 0.8 * a[0]
        times = np.linspace(0.0, duration, samples)
        s = times / duration
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        out.append(ks.Trajectory(times, start + np.outer(blend, goal - start), robot.joint_names))
    return out, adverbs


def case(
    label: str,
    robot: ks.Robot,
    examples: list[ks.Trajectory],
    adverbs: np.ndarray,
    repeats: int,
    targets: bool,
) -> bool:
    verb = fit_quiet(examples, adverbs, robot, mode="augmented", kernel="gaussian")
    peer = PerIndexPeer(verb)
    query = adverbs[list(verb.report.kept)].mean(axis=0)  # inside the hull: no warning to format
    ours_motion = verb.generate(query, RATE_HZ, project=False)
    peer_motion = peer.generate(query, RATE_HZ)
    difference = float(np.abs(ours_motion.positions - peer_motion.positions).max())

    fit_ours, fit_thesis, prep, encode_ours, encode_peer = median_seconds(
        [
            lambda: fit_quiet(examples, adverbs, robot, mode="augmented", kernel="gaussian"),
            lambda: fit_quiet(examples, adverbs, robot, mode="thesis", kernel="gaussian"),
            preprocessing(examples, robot, verb),
            encoding(verb),
            lambda: PerIndexPeer(verb),
        ],
        repeats,
    )
    fit_peer = prep + encode_peer
    encode_ratio = encode_peer / encode_ours
    gen_ours, gen_peer = median_seconds(
        [lambda: verb.generate(query, RATE_HZ, project=False), lambda: peer.generate(query, RATE_HZ)],
        repeats,
        block=20,
    )
    fit_ratio, gen_ratio = fit_peer / fit_ours, gen_peer / gen_ours
    ok = True
    if targets:
        ok = (
            gen_ours * 1e3 <= TARGET_GENERATE_MS
            and fit_ours * 1e3 <= TARGET_FIT_MS
            and fit_ratio >= TARGET_RATIO
            and gen_ratio >= TARGET_RATIO
        )
    samples = sum(e.n_samples for e in examples)
    print(
        f"| {label} | {robot.nq} | {verb.num_examples} | {samples} | {fit_ours * 1e3:.2f} | {fit_thesis * 1e3:.2f} | "
        f"{fit_peer * 1e3:.1f} ({prep * 1e3:.2f} + {encode_peer * 1e3:.1f}) | {fit_ratio:.1f} ({encode_ratio:.0f}) | "
        f"{gen_ours * 1e3:.3f} | {gen_peer * 1e3:.2f} | {gen_ratio:.0f} | {difference:.1e} |"
        + (f" {'ok' if ok else 'MISSED'} |" if targets else " - |")
    )
    return ok


def batch(robot: ks.Robot, count: int, repeats: int) -> None:
    examples, adverbs = reach_examples(robot, None)
    verb = fit_quiet(examples, adverbs, robot, mode="augmented", kernel="gaussian")
    peer = PerIndexPeer(verb)
    rng = np.random.default_rng(SEED)
    kept = adverbs[list(verb.report.kept)]
    weights = rng.dirichlet(np.ones(len(kept)), count)  # convex combinations: inside the hull
    points = weights @ kept
    block = 500

    def ours() -> list[ks.Trajectory]:
        return verb.generate_many(points, RATE_HZ, project=False)

    def ours_aligned() -> None:
        for start in range(0, count, block):
            verb.evaluate(points[start : start + block])

    def theirs() -> list[ks.Trajectory]:
        out = []
        for start in range(0, count, block):
            aligned, durations = peer.evaluate(points[start : start + block])
            out.extend(restore(verb, a, d, RATE_HZ) for a, d in zip(aligned, durations, strict=True))
        return out

    def theirs_aligned() -> None:
        for start in range(0, count, block):
            peer.evaluate(points[start : start + block])

    t_ours, t_peer, t_ours_eq, t_peer_eq = median_seconds(
        [ours, theirs, ours_aligned, theirs_aligned], repeats
    )
    check = max(
        float(np.abs(a.positions - b.positions).max())
        for a, b in zip(ours()[:50], theirs()[:50], strict=True)
    )
    print(
        f"\nBatch generation at {count} adverb points inside the hull (isac_arm reach, 100 Hz output), "
        f"median of {repeats}:\n"
    )
    print("| stage | ours (s) | per-index peer (s) | ratio | per point ours (µs) |")
    print("|---|---:|---:|---:|---:|")
    print(
        f"| eq. (15), {NUM_POINTS} x 6 per point | {t_ours_eq:.3f} | {t_peer_eq:.3f} | {t_peer_eq / t_ours_eq:.0f} | "
        f"{t_ours_eq / count * 1e6:.1f} |"
    )
    print(
        f"| + timing, resampling, Trajectory | {t_ours:.3f} | {t_peer:.3f} | {t_peer / t_ours:.1f} | "
        f"{t_ours / count * 1e6:.1f} |"
    )
    print(f"\nmax |ours - peer| over the first 50 motions: {check:.1e} rad")


# ----------------------------------------------------------------------------------------------------
# Alignment: fit time of the matched alignment against the thesis alignment (issue 17)
# ----------------------------------------------------------------------------------------------------
def alignment_times(robot: ks.Robot, repeats: int) -> bool:
    """Median ``Verb.fit`` time (default mode and kernel, NumPoints 1000) with ``alignment="matched"`` and
    ``alignment="thesis"`` on the thesis' four verbs demonstrated by the simulated teacher (Appendix A)."""
    teacher = Demonstrator(robot)
    print(
        f"\nFit time by alignment (isac_arm, the teacher's Appendix A demonstrations, seed {SEED}, "
        f"NumPoints {NUM_POINTS}, default mode and kernel), median of {repeats}:\n"
    )
    print("| verb | examples | kept matched / thesis | matched (ms) | thesis (ms) | ratio | target |")
    print("|---|---:|---:|---:|---:|---:|---|")
    ok = True
    for name in ("reach", "return", "handshake", "bicep_curl"):
        adverbs = thesis_adverbs(name, APPENDIX_A[name])
        examples = teacher.demonstrate(name, adverbs, seed=SEED)
        options = {"mode": "thesis"} if name == "bicep_curl" else {}  # one kept example: thesis mode
        matched, thesis = (
            fit_quiet(examples, adverbs, robot, alignment=a, **options) for a in ("matched", "thesis")
        )
        t_matched, t_thesis = median_seconds(
            [
                lambda e=examples, a=adverbs, o=options: fit_quiet(e, a, robot, alignment="matched", **o),
                lambda e=examples, a=adverbs, o=options: fit_quiet(e, a, robot, alignment="thesis", **o),
            ],
            repeats,
        )
        ratio = t_matched / t_thesis
        six = len(examples) == 6 and robot.nq == 6
        met = ratio <= TARGET_ALIGNMENT_RATIO and (not six or t_matched * 1e3 <= TARGET_FIT_MS)
        ok &= met
        target = f"<= {TARGET_ALIGNMENT_RATIO:g}x" + (f", <= {TARGET_FIT_MS:g} ms" if six else "")
        print(
            f"| {name} | {len(examples)} | {len(matched.report.kept)} / {len(thesis.report.kept)} | "
            f"{t_matched * 1e3:.2f} | {t_thesis * 1e3:.2f} | {ratio:.2f} | {target}: {'ok' if met else 'MISSED'} |"
        )
    return ok


# ----------------------------------------------------------------------------------------------------
# Smoothness between the examples: kernels and modes on synthetic families (issue 17)
# ----------------------------------------------------------------------------------------------------
FAMILY_CASES = (
    ("isac_arm", "reach", 1, 0.6),
    ("isac_arm", "out_and_back", 2, 0.5),
    ("ur5", "out_and_back", 5, 0.6),
    ("panda", "reach", 4, 0.6),
    ("panda", "out_and_back", 4, 0.4),
)


def held_out_rms(out: Path | None) -> None:
    """RMS against the family's truth at 12 seeded held-out adverbs inside the hull of a 3 x 3 grid of
    examples (matched alignment, every example kept), for every kernel and mode; the generated motion
    is given the truth's duration, so that the figure is the shape's error."""
    grid = np.array(list(itertools.product([0.0, 0.5, 1.0], [0.0, 0.5, 1.0])))
    held = np.random.default_rng(SEED).uniform(0.05, 0.95, (12, 2))
    families = []
    for name, kind, seed, bump in FAMILY_CASES:
        robot = ks.load_robot(name)
        joints = robot.joint_names[:7] if name == "panda" else None
        family = SyntheticFamily(robot, kind, joint_names=joints, seed=seed, bump=bump)
        families.append((f"{name} {kind}", robot, family, family.examples(grid, RATE_HZ)))
    table: dict[tuple[str, str], list[float]] = {}
    for kernel, mode in itertools.product(KERNELS, MODES):
        row = []
        for _, robot, family, examples in families:
            verb = fit_quiet(examples, grid, robot, kernel=kernel, mode=mode)
            squares = []
            for adverbs in held:
                truth = family.motion(adverbs, RATE_HZ)
                motion = verb.generate(adverbs, RATE_HZ, duration=truth.duration, project=False)
                squares.append(np.mean((motion.positions - truth.positions) ** 2))
            row.append(float(np.sqrt(np.mean(squares))))
        table[kernel, mode] = row
    print(
        "\nRMS (rad) against the true family at 12 held-out adverbs inside the hull (3 x 3 examples, matched "
        "alignment, NumPoints 1000):\n"
    )
    print("| kernel | mode | " + " | ".join(label for label, *_ in families) + " | mean |")
    print("|---|---|" + "---:|" * (len(families) + 1))
    for (kernel, mode), row in table.items():
        print(f"| {kernel} | {mode} | " + " | ".join(f"{v:.4f}" for v in row) + f" | {np.mean(row):.4f} |")
    best = min(table, key=lambda key: np.mean(table[key]))
    kernel_means = {k: min(np.mean(table[k, m]) for m in MODES) for k in KERNELS}
    modes = [float(np.mean(table[best[0], m])) for m in MODES]
    print(
        f"\nlowest mean: kernel={best[0]!r}, mode={best[1]!r}; best mean per kernel: "
        + ", ".join(f"{k} {v:.4f}" for k, v in kernel_means.items())
        + f"; {best[0]}'s two modes differ by {abs(modes[0] - modes[1]) / min(modes):.0%}. Verb.fit's default "
        "is thin_plate in augmented mode (the well-posed form of a conditionally positive definite kernel): "
        "see kinesynth.synthesis.verbs"
    )
    if out is not None:
        plot_held_out(table, [label for label, *_ in families], out / "adverbs_held_out_rms.png")


def plot_held_out(table: dict[tuple[str, str], list[float]], labels: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    figure, axes = plt.subplots(figsize=(9, 4))
    width = 0.8 / len(table)
    for k, ((kernel, mode), row) in enumerate(table.items()):
        axes.bar(np.arange(len(labels)) + k * width, row, width, label=f"{kernel}, {mode}")
    axes.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels, rotation=15)
    axes.set_ylabel("held-out RMS (rad)")
    axes.set_title("Verb between its examples: RMS against the true family, by kernel and mode")
    axes.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    print(f"plot: {path}")


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description="Verb fit / generate against a per-time-index RBFInterpolator loop"
    )
    parser.add_argument("--quick", action="store_true", help="fewer repeats, 1,000 batch points")
    parser.add_argument("--out", type=Path, default=None, help="folder for the held-out RMS plot (PNG)")
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 21
    limits = threadpool_limits(1) if threadpool_limits is not None else contextlib.nullcontext()
    with limits:
        isac = ks.load_robot("isac_arm")
        g1 = ks.load_robot("g1")
        print(
            f"Verb (augmented, Gaussian) vs a per-time-index RBFInterpolator loop; NumPoints {NUM_POINTS}, "
            f"generation at {RATE_HZ:g} Hz, medians of {repeats} runs (generate: {repeats} rounds of 20 in a row); "
            f"BLAS threads: {'1' if threadpool_limits is not None else 'default'}\n"
        )
        print(
            "| case | DOF | examples | samples in | fit ours (ms) | fit thesis mode (ms) | fit peer (ms) "
            "(preprocessing + loop) | fit ratio (encoding only) | generate ours (ms) | generate peer (ms) | generate ratio | "
            "max diff (rad) | targets |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
        results = []
        examples, adverbs = reach_examples(isac, None)
        results.append(case("isac_arm reach, as recorded", isac, examples, adverbs, repeats, True))
        examples, adverbs = reach_examples(isac, NUM_POINTS)
        results.append(case("isac_arm reach, 1000 samples each", isac, examples, adverbs, repeats, True))
        examples, adverbs = g1_examples(g1)
        case("g1 two-arm reach", g1, examples, adverbs, max(repeats // 2, 3), False)
        print(
            f"\ntargets (isac_arm): generate <= {TARGET_GENERATE_MS} ms, fit <= {TARGET_FIT_MS:g} ms, both >= "
            f"{TARGET_RATIO:g}x faster than the peer: {'met' if all(results) else 'MISSED'}"
        )
        batch(isac, 1000 if args.quick else 10_000, 3 if args.quick else 5)
        aligned = alignment_times(isac, repeats)
        print(
            f"\ntargets (alignment): matched <= {TARGET_ALIGNMENT_RATIO:g}x thesis on the thesis verbs, <= "
            f"{TARGET_FIT_MS:g} ms for 6 examples x 6 DOF: {'met' if aligned else 'MISSED'}"
        )
        held_out_rms(args.out)
        print(
            "\nContext only, thesis Table 6 (G4, OS X 10.4, `time`, +-1 s resolution), real time: encode "
            "reaching 0.883 s, handshake 2.486 s, return 0.65 s, bicep curl 1.023 s; interpolate 0.528, "
            "0.844, 0.533, 0.03 s."
        )


if __name__ == "__main__":
    main()
