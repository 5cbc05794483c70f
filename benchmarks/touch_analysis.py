"""Benchmark and report: teaching by touching evaluated on simulated teachers, side by side with the slides
(part 1: "Results", "Mapping linearity", "Mapping sparsity", "Keyframes selection", "User dependency",
"Active - passive", "Research topic 1").

Writes ``report.md`` and PNG plots into ``--out`` (default ``results/touch_analysis``) and prints the report:

- sessions: talos develops a greeting (nine keyframes, feet held, balance) by touch for teachers of every
  convention (passive, active, symbolic, mixtures); effort (touches, taught instructions, a person's time)
  against the slides' 96 instructions / 867 touches / 6 h; the learning curve (corrections per 10 touches);
  sessions per minute of wall time;
- generalisation: held-out error of ridge, kernel, tree and elastic net for each convention, standing and
  lying (the slides: ridge often two orders of magnitude worse than kernel regression);
- sparsity: Gini index of the touches and of the responses (slides: > 0.96 and 0.82);
- sparse keyframe projection: the kernel's held-out prediction projected on keyframe and response
  primitives against λ (the slides: a subset of keyframes improves it);
- teachers: dist(u1, u2) = −log(mean cosine of their responses to the same touches) and its MDS map;
- touch-type discrimination: precision and recall on user presses over mixed streams, and the
  classifier's latency per skin reading against one all-pairs narrow phase of talos.

    python benchmarks/touch_analysis.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from sklearn.manifold import MDS
from threadpoolctl import threadpool_limits

import kinesynth as ks
from kinesynth.synthesis.touch import motion_primitives
from kinesynth.synthesis.touch.streams import USER, mixed_stream
from kinesynth.synthesis.touch.teachers import (
    PER_CORRECTION_SECONDS,
    PER_TOUCH_SECONDS,
    ActiveConvention,
    ContextSwitch,
    MixedConvention,
    PassiveConvention,
    SymbolicConvention,
    Teacher,
    gini_index,
    run_session,
    target_motion,
    teacher_distance,
    watched_joints,
)

SEED = 0
METHODS = ("ridge", "kernel", "tree", "elastic_net")
SLIDES = {"instructions": 96, "touches": 867, "hours": 6.0, "gini_in": 0.96, "gini_out": 0.82}


def population(robot: ks.Robot, rng: np.random.Generator) -> dict[str, object]:
    """Conventions of the simulated teachers: passive to active, symbolic, and mixtures of levels."""
    joints = watched_joints(robot)

    def stiffness() -> np.ndarray:
        return 20.0 * np.exp(rng.normal(0.0, 0.3, robot.nq))

    passive, active = PassiveConvention(robot, stiffness()), ActiveConvention(robot, stiffness())
    symbolic = SymbolicConvention.random(robot, rng, joints)
    sensors = len(robot.skin)
    return {
        "passive": passive,
        "passive 2": PassiveConvention(robot, stiffness()),
        "passive 75 / active 25": MixedConvention.random([passive, active], [0.75, 0.25], sensors, rng),
        "passive 50 / symbolic 50": MixedConvention.random([passive, symbolic], [0.5, 0.5], sensors, rng),
        "symbolic": symbolic,
        "symbolic 2": SymbolicConvention.random(robot, rng, joints),
        "active 75 / passive 25": MixedConvention.random([active, passive], [0.75, 0.25], sensors, rng),
        "active 2": ActiveConvention(robot, stiffness()),
        "active": active,
    }


def sessions(robot: ks.Robot, conventions: dict, max_touches: int) -> tuple[list, float]:
    start, target = target_motion(robot, "greeting")
    results, began = [], time.perf_counter()
    for k, (name, convention) in enumerate(conventions.items()):
        rng = np.random.default_rng(SEED + k)
        teacher = Teacher.create(robot, name, convention, rng)
        results.append(run_session(robot, teacher, start, target, max_touches=max_touches, seed=SEED + k))
    return results, time.perf_counter() - began


def effort_table(results: list, minutes: float) -> list[str]:
    lines = [
        "| teacher | reached | touches | taught instructions | corrections | person's time (h) |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(
            f"| {r.teacher} | {'yes' if r.reached else 'no'} | {r.touches} | {r.instructions} | "
            f"{r.corrections} | {r.seconds / 3600:.2f} |"
        )
    mean = lambda key: statistics.mean(getattr(r, key) for r in results)  # noqa: E731
    lines.append(
        f"| **mean** | {sum(r.reached for r in results)}/{len(results)} | {mean('touches'):.0f} | "
        f"{mean('instructions'):.0f} | {mean('corrections'):.0f} | {mean('seconds') / 3600:.2f} |"
    )
    lines.append("| slides (4 subjects) | | 867 (436-2332) | 96 (60-157) | | 6 (4:20-7:30) |")
    lines.append("")
    for r in results:
        if not r.reached:
            lines.append(f"- {r.teacher}: {r.why}.")
    lines.append("")
    lines.append(
        f"A person's time is {PER_TOUCH_SECONDS:g} s a touch and {PER_CORRECTION_SECONDS:g} s a correction "
        f"(stated; chosen so that the slides' means take their 6 h). {len(results)} sessions took "
        f"{minutes:.1f} min of wall time: {len(results) / minutes:.2f} sessions per minute (one process)."
    )
    return lines


def learning_curve(results: list, out: Path) -> tuple[list[str], str]:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    firsts, seconds = [], []
    for r in results:
        curve = r.corrections_per(10)
        if len(curve):
            ax.plot(10 * np.arange(1, len(curve) + 1), curve, alpha=0.6, label=r.teacher)
        half = r.touches // 2
        firsts.append(int(r.corrected[:half].sum()))
        seconds.append(int(r.corrected[half:].sum()))
    ax.set_xlabel("touches")
    ax.set_ylabel("corrections per 10 touches")
    ax.set_title("learning curve (slide 'Results': the user teaches less and less)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=120)
    plt.close(fig)
    falling = sum(s < f for f, s in zip(firsts, seconds, strict=True))
    text = (
        f"Corrections in the first half of each session: {sum(firsts)}, in the second half: {sum(seconds)}; "
        f"fewer in the second half for {falling} of {len(results)} teachers."
    )
    return [text], "learning_curve.png"


def context_data(
    robot: ks.Robot, convention: object, units: np.ndarray, count: int, rng: np.random.Generator
):
    """Touches of a teacher's instructions at random strength around the standing posture, standing or
    lying (gravity along or across the torso), with the convention's responses."""
    picks = rng.integers(0, len(units), count)
    touches = units[picks] * rng.uniform(0.3, 1.0, (count, 1))
    postures = robot.posture("standing") + rng.normal(0.0, 0.05, (count, robot.nq))
    lying = rng.random(count) < 0.5
    gravity = np.where(lying[:, None], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0])
    return touches, postures, gravity, convention.meaning(touches, postures, gravity)


def generalisation(robot: ks.Robot, conventions: dict, units: np.ndarray, count: int) -> list[str]:
    rng = np.random.default_rng(SEED + 1)
    symbolic = conventions["symbolic"]
    chosen = {
        "passive": conventions["passive"],
        "active": conventions["active"],
        "symbolic": symbolic,
        "passive 50 / symbolic 50": conventions["passive 50 / symbolic 50"],
        "context (symbolic standing, reversed lying)": ContextSwitch(
            symbolic, SymbolicConvention(-symbolic.associations), [0.0, 0.0, -1.0]
        ),
    }
    lines = [
        "| convention | " + " | ".join(METHODS) + " | ridge / kernel |",
        "|---|" + "---|" * (len(METHODS) + 1),
    ]
    for name, convention in chosen.items():
        train = context_data(robot, convention, units, count, rng)
        test = context_data(robot, convention, units, count // 3, rng)
        errors = {}
        for method in METHODS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                interpreter = ks.TouchInterpreter(robot, method).fit(train[0], train[1], train[3], train[2])
                predicted = interpreter.predict_many(test[0], test[1], test[2])
            errors[method] = float(np.mean(np.sum((predicted - test[3]) ** 2, axis=1)))
        cells = " | ".join(f"{errors[m]:.2e}" for m in METHODS)
        lines.append(f"| {name} | {cells} | {errors['ridge'] / errors['kernel']:.0f}x |")
    lines.append("")
    lines.append(
        f"Mean squared held-out error (rad²), {count} training and {count // 3} held-out touches of the "
        "teachers' instructions, half standing and half lying; ridge and elastic net on the touch, tree on "
        "touch and context, kernel as in the interpreter. Slides: ridge errors often two orders of "
        "magnitude above kernel regression."
    )
    return lines


def sparsity(results: list) -> list[str]:
    lines = ["| teacher | Gini of touches | Gini of responses |", "|---|---|---|"]
    inputs, outputs = [], []
    for r in results:
        g_in, g_out = float(gini_index(r.readings).mean()), float(gini_index(r.responses).mean())
        inputs.append(g_in)
        outputs.append(g_out)
        lines.append(f"| {r.teacher} | {g_in:.3f} | {g_out:.3f} |")
    lines.append(f"| **mean** | {np.mean(inputs):.3f} | {np.mean(outputs):.3f} |")
    lines.append(f"| slides | > {SLIDES['gini_in']} | {SLIDES['gini_out']} |")
    return lines


def keyframe_projection(robot: ks.Robot, results: list, out: Path) -> tuple[list[str], str]:
    """Kernel trained on the first 70 % of each session's touches; each held-out touch's prediction p is
    replaced by F ρ(λ) on the primitives of its keyframe (the session's final keyframes and the taught
    responses); error ‖M − Fρ‖² relative to ‖M − p‖², mean over touches, against λ / λ_max."""
    fractions = np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0])
    ratios = []
    for r in results:
        split = int(0.7 * r.touches)
        if r.touches - split < 5:
            continue
        interpreter = ks.TouchInterpreter(robot, "kernel").fit(
            r.readings[:split], r.postures[:split], r.responses[:split], r.gravity[:split]
        )
        errors = np.zeros(len(fractions))
        base = 0.0
        for i in range(split, r.touches):
            p = interpreter.predict(r.readings[i], r.postures[i], r.gravity[i])
            frame = int(np.argmin(np.abs(r.motion.postures - r.postures[i]).sum(axis=1)))
            F = motion_primitives(r.motion.postures, frame, r.responses[:split]).matrix
            lam_max = max(2.0 * float(np.abs(F.T @ p).max(initial=0.0)), 1e-12)
            path = ks.sparse_projection_path(p, F, lam_max * fractions[::-1])[::-1]
            errors += [float(np.sum((r.responses[i] - s.value) ** 2)) for s in path]
            base += float(np.sum((r.responses[i] - p) ** 2))
        ratios.append(errors / max(base, 1e-12))
    curve = np.mean(ratios, axis=0)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.semilogx(np.maximum(fractions, 3e-4), curve, "o-")
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set_xlabel("λ / λ_max (0 plotted at 3e-4)")
    ax.set_ylabel("error / error without projection")
    ax.set_title("sparse keyframe projection (slide 'Keyframes selection')")
    fig.tight_layout()
    fig.savefig(out / "keyframe_projection.png", dpi=120)
    plt.close(fig)
    best = int(np.argmin(curve))
    text = (
        "Held-out error after projection, relative to the kernel's own prediction, for λ/λ_max = "
        + ", ".join(f"{f:g}: {c:.3f}" for f, c in zip(fractions, curve, strict=True))
        + f". Best at λ/λ_max = {fractions[best]:g} ({curve[best]:.3f}). Slides: projecting on a subset of "
        "keyframes can further improve the performance."
    )
    return [text], "keyframe_projection.png"


def embed(distances: np.ndarray) -> np.ndarray:
    """Two-dimensional metric MDS (scikit-learn, SMACOF from seeded random starts) of a distance matrix."""
    mds = MDS(
        n_components=2,
        metric="precomputed",
        init="random",
        random_state=SEED,
        n_init=4,
        normalized_stress="auto",
    )
    return mds.fit_transform(distances)


def teacher_map(robot: ks.Robot, conventions: dict, units: np.ndarray, out: Path) -> tuple[list[str], str]:
    rng = np.random.default_rng(SEED + 2)
    touches = units * rng.uniform(0.3, 1.0, (len(units), 1))
    postures = robot.posture("standing") + rng.normal(0.0, 0.05, (len(units), robot.nq))
    gravity = np.tile([0.0, 0.0, -1.0], (len(units), 1))
    names = list(conventions)
    distance, rescaled = np.zeros((len(names), len(names))), np.zeros((len(names), len(names)))
    floored = 0
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            first, second = conventions[names[i]], conventions[names[j]]
            d, cosine = teacher_distance(first, second, touches, postures, gravity)
            distance[i, j] = distance[j, i] = d
            rescaled[i, j] = rescaled[j, i] = teacher_distance(
                first, second, touches, postures, gravity, rescaled=True
            )[0]
            floored += cosine <= 1e-2
    xy = embed(rescaled)
    axis = xy[:, 0]
    ends = {names[int(np.argmin(axis))], names[int(np.argmax(axis))]}
    literal_axis = embed(distance)[:, 0]
    literal_ends = {names[int(np.argmin(literal_axis))], names[int(np.argmax(literal_axis))]}
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.scatter(xy[:, 0], xy[:, 1])
    for (x, y), name in zip(xy, names, strict=True):
        ax.annotate(name, (x, y), fontsize=7)
    ax.set_title("teachers: MDS of −log((1 + mean cosine) / 2)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "teachers_mds.png", dpi=120)
    plt.close(fig)
    p, a = names.index("passive"), names.index("active")
    text = (
        f"dist(passive, passive 2) = {distance[p, names.index('passive 2')]:.3f}, dist(passive, symbolic) = "
        f"{distance[p, names.index('symbolic')]:.3f}, dist(passive, active) = {distance[p, a]:.3f} "
        f"({floored} of {len(names) * (len(names) - 1) // 2} pairs have a mean cosine ≤ 0.01: their distance, "
        f"−log 0.01 = 4.61, is a lower bound of an infinite one); on that matrix the first MDS axis ends "
        f"at {' and '.join(sorted(literal_ends))}. With the similarity rescaled to (1 + mean cosine) / 2 "
        f"(the plot), dist(passive, symbolic) = {rescaled[p, names.index('symbolic')]:.3f}, dist(passive, "
        f"active) = {rescaled[p, a]:.3f}, and the first MDS axis ends at {' and '.join(sorted(ends))} "
        "(slides: users spread from the passive to the active convention)."
    )
    return [text], "teachers_mds.png"


def accuracy(robot: ks.Robot, stream: list) -> tuple[float, float, int]:
    """Precision and recall of the user presses over ``stream``, and the number of user presses."""
    base_model = ks.TouchClassifier(robot)
    true_positive = false_positive = false_negative = 0
    for reading in stream:
        model = base_model.with_environment(
            reading.scene.floor_height if reading.kind == "resting" else None, reading.scene.boxes
        )
        causes = model.classify(reading.touch, reading.measured, reading.base_pose)
        pressed = reading.touch > model.threshold
        user = causes.user() & pressed
        truth = (reading.causes == USER) & pressed
        true_positive += int(np.sum(user & truth))
        false_positive += int(np.sum(user & ~truth))
        false_negative += int(np.sum(~user & truth))
    users = true_positive + false_negative
    return true_positive / max(true_positive + false_positive, 1), true_positive / max(users, 1), users


def latencies(robot: ks.Robot, stream: list, repeats: int) -> dict[str, float]:
    """Median CPU times (ms) over the readings × ``repeats``, interleaved: the classifier on a new posture
    (each repeat moves the measured posture by 1e-9 rad, as a new encoder reading would, so that no
    placement is reused), on the same posture again (the per-posture cache), with every sensor pressed
    (the worst case), and one all-pairs narrow phase of talos (``pin.computeDistances`` over every active
    pair) at the reading's posture."""
    model = ks.TouchClassifier(robot)
    geometry_data = pin.GeometryData(robot.collision_model)
    everything = np.ones(len(robot.skin))
    times: dict[str, list[float]] = {"new posture": [], "same posture": [], "every sensor": [], "narrow": []}
    step = 0
    for reading in stream:
        model = model.with_environment(
            reading.scene.floor_height if reading.kind == "resting" else None, reading.scene.boxes
        )
        configuration = robot.to_configuration(reading.posture, reading.base_pose)
        for _ in range(repeats):
            step += 1
            fresh = reading.measured + 1e-9 * step
            calls = {
                "new posture": partial(model.classify, reading.touch, fresh, reading.base_pose),
                "same posture": partial(model.classify, reading.touch, fresh, reading.base_pose),
                "every sensor": partial(model.classify, everything, fresh + 1e-9, reading.base_pose),
                "narrow": partial(
                    pin.computeDistances,
                    robot.model,
                    robot.data,
                    robot.collision_model,
                    geometry_data,
                    configuration,
                ),
            }
            for name, call in calls.items():
                start = time.process_time()
                call()
                times[name].append(time.process_time() - start)
    robot.invalidate_kinematics()
    return {name: 1e3 * statistics.median(values) for name, values in times.items()}


def classifier_figures(robot: ks.Robot, count: int, repeats: int) -> list[str]:
    stream = mixed_stream(robot, count, seed=SEED)
    precision, recall, users = accuracy(robot, stream)
    with threadpool_limits(1, user_api="blas"):
        ms = latencies(robot, stream, repeats)
    narrow = ms["narrow"]
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return [
        f"Mixed streams ({count} readings of talos standing, touching itself, lying or sitting on the floor, "
        f"leaning on a table; 1-3 user presses in 70 % of them; encoder noise 0.002 rad): precision "
        f"{precision:.3f}, recall {recall:.3f} on user presses ({users} user presses; target ≥ 0.95 each).",
        "",
        f"Latency per skin reading (all {len(robot.skin)} sensors read; evidence computed for the pressed "
        f"ones), median CPU time over {count} readings × {repeats} repeats, interleaved with one all-pairs "
        f"narrow phase of talos ({len(robot.collision_pairs)} pairs) at the reading's posture; load average "
        f"{load} on 2 cores:",
        "",
        "| classify | CPU time (ms) | / narrow phase |",
        "|---|---:|---:|",
        *(
            f"| {name} | {ms[name]:.3f} | {ms[name] / narrow:.3f} |"
            for name in ("new posture", "same posture", "every sensor")
        ),
        f"| one all-pairs narrow phase | {narrow:.3f} | 1 |",
        "",
        "Target: under 0.5 ms a reading.",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("results/touch_analysis"))
    args = parser.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    robot = ks.load_robot("talos")
    rng = np.random.default_rng(SEED)
    conventions = population(robot, rng)
    results, wall = sessions(robot, conventions, 200 if args.quick else 600)
    units = Teacher.create(robot, "probe", conventions["passive"], np.random.default_rng(SEED)).unit_touches(
        robot
    )
    curve_text, curve_png = learning_curve(results, out)
    projection_text, projection_png = keyframe_projection(robot, results, out)
    map_text, map_png = teacher_map(robot, conventions, units, out)
    report = [
        "# Teaching by touching, evaluated on simulated teachers (talos, greeting, feet held)",
        "",
        "## Effort (slide 'Results')",
        *effort_table(results, wall / 60.0),
        "",
        f"## Learning curve (slide 'Results') — ![]({curve_png})",
        *curve_text,
        "",
        "## Generalisation (slide 'Mapping linearity')",
        *generalisation(robot, conventions, units, 300 if args.quick else 900),
        "",
        "## Sparsity (slide 'Mapping sparsity')",
        *sparsity(results),
        "",
        f"## Sparse keyframe projection (slide 'Keyframes selection') — ![]({projection_png})",
        *projection_text,
        "",
        f"## Teachers (slides 'User dependency', 'Active - passive') — ![]({map_png})",
        *map_text,
        "",
        "## Touch-type discrimination (slide 'Research topic 1')",
        *classifier_figures(robot, 20 if args.quick else 80, 5 if args.quick else 20),
    ]
    text = "\n".join(report) + "\n"
    (out / "report.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
