"""The scenario runner: runs a validated scenario's steps and writes its results folder.

:func:`run_variant` runs one variant (one sweep point) of a scenario. With an output folder it also
writes, into that (temporary) folder: ``trajectories/<name>.csv`` for every trajectory a step makes,
the files of the ``export``, ``plot`` and ``animate`` steps, ``metrics.json`` and ``scenario.yaml``
(the file as run). Without one (``check``) only the trajectories are made. Numbers from the scenario
are converted to SI here (:class:`~kinesynth.scenario.schema.Units`).

``metrics.json`` holds, per step, what it did and its wall-clock time, and per trajectory: samples,
duration, the worst ratio to each joint limit (position: distance from the middle of the range over
half the range; velocity and acceleration by finite differences) with its joint and time, and the
minimum collision distance over the samples with its pair. Generated motions also carry their RMS
against the example with the same adverbs (the thesis' Tables 2-5) and against the teacher's
noise-free motion at their adverbs (the shape, both brought to the same duration). All SI.

:func:`commit` moves a finished temporary folder into place: an existing results folder is first
renamed to ``<folder>.previous`` (replacing an older one), so the folder is never half overwritten.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
import uuid
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinesynth.errors import KinesynthError
from kinesynth.io import atomic_write
from kinesynth.robots import Robot, load_robot
from kinesynth.scenario.checks import TRAJECTORY_FOLDER, default_posture
from kinesynth.scenario.schema import (
    EXPORT_FORMATS,
    TEACHER_ADVERBS,
    AnimateSpec,
    DemonstrationsSpec,
    EditPostureSpec,
    ExportSpec,
    FitVerbSpec,
    GenerateSpec,
    KeyframeSpec,
    KeyframesSpec,
    PlotSpec,
    ProjectSpec,
    Scenario,
    ScenarioFile,
    Spec,
    TimeSpec,
    Variant,
    check_output,
)
from kinesynth.synthesis.keyframes import KeyframeMotion
from kinesynth.trajectory import Trajectory

__all__ = ["ExampleSet", "RunResult", "ScenarioRunError", "commit", "run_variant", "temporary_folder"]

#: collision distances are computed exactly below this (m); farther pairs only by bounding spheres
DISTANCE_HORIZON = 0.2
#: at most this many samples of a trajectory are checked for collision distances
DISTANCE_SAMPLES = 120
PREVIOUS_SUFFIX = ".previous"
#: set this environment variable to see the traceback of an internal error in a step
TRACEBACK_VARIABLE = "KINESYNTH_TRACEBACK"
MARKER = "metrics.json"


def is_prismatic(robot: Robot, name: str) -> bool:
    """Whether actuated joint ``name`` of ``robot`` is prismatic (its coordinate is a length)."""
    short = robot.model.joints[int(robot.joint_ids[robot.joint_index(name)])].shortname()
    return "Prismatic" in short or short.startswith("JointModelP")


class ScenarioRunError(KinesynthError):
    """A step failed; the message names the scenario file, the step's line and what went wrong."""


@dataclass
class ExampleSet:
    trajectories: list[Trajectory]
    adverbs: np.ndarray  #: SI, (E, A)
    kinds: tuple[str, ...]
    source: str
    teacher: str | None = None
    keytimes: list[np.ndarray] | None = None
    labels: list[str] = field(default_factory=list)


@dataclass
class RunResult:
    """What one run made: its trajectories (name -> Trajectory, in step order), metrics and files."""

    scenario: str
    variant: Variant
    trajectories: dict[str, Trajectory]
    golden: list[str]
    metrics: dict[str, Any]  #: the content of metrics.json (empty without an output folder)
    steps: list[dict[str, Any]]  #: what each step did (metrics.json's "steps")
    files: list[str]
    warnings: list[str]
    seconds: float


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


class _Run:
    """The state of one run: named products, their metrics and the files written."""

    def __init__(
        self,
        scenario: ScenarioFile,
        variant: Variant,
        model: Scenario,
        out: Path | None,
        progress: Callable[[str], None] | None,
    ) -> None:
        self.scenario, self.variant, self.model, self.out = scenario, variant, model, out
        self.units = model.units
        self.robot: Robot = load_robot(model.robot)
        self.progress = progress
        self.examples: dict[str, ExampleSet] = {}
        self.verbs: dict[str, tuple[Any, str]] = {}
        self.motions: dict[str, tuple[KeyframeMotion, float]] = {}
        self.trajectories: dict[str, Trajectory] = {}
        self.latest: dict[str, str] = {}
        self.order: list[str] = []
        self.step_metrics: list[dict[str, Any]] = []
        self.trajectory_metrics: dict[str, dict[str, Any]] = {}
        self.files: list[str] = []
        self.warnings: list[str] = []
        self.timing: dict[str, Any] = {}

    # ------------------------------------------------------------------------------- plumbing
    def latest_of(self, kind: str) -> str:
        return self.latest[kind]

    def add_trajectory(self, name: str, traj: Trajectory, detail: dict[str, Any] | None = None) -> None:
        self.trajectories[name] = traj
        self.order.append(name)
        self.latest["trajectory"] = name
        if detail:
            self.trajectory_metrics.setdefault(name, {}).update(detail)

    def trajectory(self, name: str | None) -> tuple[str, Trajectory]:
        key = self.latest["trajectory"] if name is None else name
        return key, self.trajectories[key]

    def write(self, relative: str, writer: Callable[[Path], None]) -> None:
        if self.out is None:
            return
        path = self.out / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        writer(path)
        self.files.append(relative)

    def joint_scale(self, name: str) -> tuple[float, str]:
        """Factor from SI to the scenario's unit, and the unit, for joint ``name``."""
        from kinesynth.scenario.schema import ANGLE_UNITS, LENGTH_UNITS

        if is_prismatic(self.robot, name):
            return 1.0 / LENGTH_UNITS[self.units.length], self.units.length
        return 1.0 / ANGLE_UNITS[self.units.angle], self.units.angle

    def joint_value(self, name: str, value: float) -> float:
        return self.units.joint(is_prismatic(self.robot, name), value)

    def posture(self, key: KeyframeSpec) -> np.ndarray:
        q = self.robot.posture(key.posture or default_posture(self.robot))
        for name, value in key.set.items():
            q[self.robot.joint_index(name)] = self.joint_value(name, value)
        for name, value in key.add.items():
            q[self.robot.joint_index(name)] += self.joint_value(name, value)
        return q

    def keyframe_motion(self, keyframes: list[KeyframeSpec], interpolation: str) -> KeyframeMotion:
        times = np.array([self.units.to_time(k.time) for k in keyframes])
        postures = np.array([self.posture(k) for k in keyframes])
        return KeyframeMotion(times - times[0], postures, self.robot.joint_names, interpolation=interpolation)

    def full(self, traj: Trajectory, fill: np.ndarray | None = None) -> Trajectory:
        """``traj`` over every joint of the robot (missing joints at ``fill``, default posture)."""
        if traj.joint_names == self.robot.joint_names:
            return traj
        fill = self.robot.posture(default_posture(self.robot)) if fill is None else fill
        positions = np.tile(fill, (traj.n_samples, 1))
        positions[:, [self.robot.joint_index(n) for n in traj.joint_names]] = traj.positions
        return Trajectory(traj.times, positions, self.robot.joint_names)

    # ------------------------------------------------------------------------------- steps
    def run_step(self, index: int, kind: str, spec: Spec) -> None:
        started = time.perf_counter()
        entry: dict[str, Any] = {"index": index, "step": kind}
        if hasattr(spec, "name") and kind not in ("export", "plot", "animate"):
            entry["name"] = spec.name  # type: ignore[attr-defined]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                detail = STEPS[kind](self, spec)
            except KinesynthError as err:
                raise ScenarioRunError(
                    f"{self.scenario.problem(('steps', index, kind), f'step {kind!r} failed: {_one_line(err)}')}"
                    + (f" (sweep point {self.variant.label})" if self.variant.values else "")
                ) from err
            except OSError as err:
                raise ScenarioRunError(
                    f"{self.scenario.problem(('steps', index, kind), f'cannot write: {err.strerror or err}')}"
                ) from err
            except Exception as err:
                if os.environ.get(TRACEBACK_VARIABLE):
                    raise
                message = (
                    f"step {kind!r} failed with an internal error: {type(err).__name__}: {_one_line(err)} "
                    f"(set {TRACEBACK_VARIABLE}=1 for the traceback)"
                )
                raise ScenarioRunError(self.scenario.problem(("steps", index, kind), message)) from err
        messages = [
            _one_line(str(w.message))
            for w in caught
            if not issubclass(w.category, DeprecationWarning | PendingDeprecationWarning | ResourceWarning)
        ]
        unique = list(dict.fromkeys(messages))
        entry.update(detail or {})
        if unique:
            entry["warnings"] = unique
            label = f"step {index} ({kind}{' ' + entry['name'] if 'name' in entry else ''})"
            self.warnings.extend(f"{label}: {m}" for m in unique)
        entry["seconds"] = round(time.perf_counter() - started, 4)
        self.step_metrics.append(entry)

    # ------------------------------------------------------------------------------- metrics
    def trajectory_report(self, name: str, traj: Trajectory) -> dict[str, Any]:
        robot = self.robot
        out: dict[str, Any] = {
            "samples": traj.n_samples,
            "duration_s": traj.duration,
            "joints": traj.n_joints,
        }
        columns = [robot.joint_index(n) for n in traj.joint_names]
        lower, upper = robot.lower[columns], robot.upper[columns]
        middle, half = 0.5 * (lower + upper), np.maximum(0.5 * (upper - lower), 1e-12)
        ratios = {"position": np.abs(traj.positions - middle) / half}
        if traj.n_samples > 2:
            ratios["velocity"] = np.abs(traj.velocities()) / robot.velocity_limit[columns]
            ratios["acceleration"] = np.abs(traj.accelerations()) / robot.acceleration_limit[columns]
        limits: dict[str, Any] = {}
        for kind, ratio in ratios.items():
            k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            limits[kind] = {
                "ratio": float(ratio[k, j]),
                "joint": traj.joint_names[j],
                "time_s": float(traj.times[k]),
            }
        out["worst_limit_ratio"] = limits
        full = self.full(traj)
        picks = np.unique(
            np.linspace(0, traj.n_samples - 1, min(traj.n_samples, DISTANCE_SAMPLES)).astype(int)
        )
        best = (np.inf, None, 0.0)
        for k in picks:
            d = robot.collision_distances(full.positions[k], max_distance=DISTANCE_HORIZON)
            if d.min_distance < best[0]:
                best = (d.min_distance, d.closest_pair, float(traj.times[k]))
        out["min_distance"] = {
            "distance_m": None if not np.isfinite(best[0]) else float(best[0]),
            "pair": list(best[1]) if best[1] else None,
            "time_s": best[2],
            "samples_checked": len(picks),
        }
        return out


# ----------------------------------------------------------------------------------------------------
# Step implementations: each returns the step's metrics (SI)
# ----------------------------------------------------------------------------------------------------
def _adverbs_si(run: _Run, rows: list[list[float]], kinds: tuple[str, ...]) -> np.ndarray:
    return np.array(
        [[run.units.convert(kind, v) for kind, v in zip(kinds, row, strict=True)] for row in rows]
    )


def _demonstrations(run: _Run, spec: DemonstrationsSpec) -> dict[str, Any]:
    if spec.teacher is not None:
        from kinesynth.synthesis.demonstrations import Demonstrator

        kinds = TEACHER_ADVERBS[spec.teacher]
        adverbs = _adverbs_si(run, spec.adverbs or [], kinds)
        teacher = Demonstrator(run.robot)
        if spec.variability == "none":
            trajectories = teacher.ground_truth(spec.teacher, adverbs, rate_hz=spec.rate_hz)
        else:
            trajectories = teacher.demonstrate(spec.teacher, adverbs, seed=run.model.seed)
        examples = ExampleSet(trajectories, adverbs, kinds, "teacher", teacher=spec.teacher)
    elif spec.files is not None:
        kinds = tuple(spec.adverb_units or ("none",) * len((spec.adverbs or [[]])[0]))
        adverbs = _adverbs_si(run, spec.adverbs or [], kinds)
        trajectories = []
        for file in spec.files:
            path = Path(file)
            traj = Trajectory.load(path)
            unknown = [n for n in traj.joint_names if n not in run.robot.joint_names]
            if unknown:
                raise KinesynthError(
                    f"{path.name}: joints {unknown[:4]} are not joints of robot {run.robot.name!r}"
                )
            trajectories.append(traj)
        examples = ExampleSet(trajectories, adverbs, kinds, "files")
    else:
        items = spec.examples or []
        kinds = tuple(spec.adverb_units or ("none",) * len(items[0].adverbs))
        adverbs = _adverbs_si(run, [list(e.adverbs) for e in items], kinds)
        motions = [run.keyframe_motion(e.keyframes, spec.interpolation) for e in items]
        trajectories = [m.sample(spec.rate_hz) for m in motions]
        keytimes = [np.asarray(m.times, dtype=float) for m in motions]
        examples = ExampleSet(trajectories, adverbs, kinds, "examples", keytimes=keytimes)
    examples.labels = [f"example {i}" for i in range(len(trajectories))]
    run.examples[spec.name] = examples
    run.latest["examples"] = spec.name
    return {
        "source": examples.source,
        "examples": len(trajectories),
        "adverbs_si": examples.adverbs.tolist(),
        "adverb_kinds": list(kinds),
        "samples": [t.n_samples for t in trajectories],
        "durations_s": [t.duration for t in trajectories],
    }


def _fit_verb(run: _Run, spec: FitVerbSpec) -> dict[str, Any]:
    from kinesynth.synthesis.segmentation import SegmentationSettings
    from kinesynth.synthesis.verbs import Verb

    name = spec.examples or run.latest_of("examples")
    examples = run.examples[name]
    settings = None
    if spec.segmentation is not None:
        given = {
            "min_separation": None
            if spec.segmentation.min_separation is None
            else run.units.to_time(spec.segmentation.min_separation),
            "prominence": spec.segmentation.prominence,
            "min_prominence": None
            if spec.segmentation.min_prominence is None
            else run.units.to_length(spec.segmentation.min_prominence),
        }
        settings = SegmentationSettings(**{k: v for k, v in given.items() if v is not None})
    keytimes = None
    if spec.keytimes == "keyframes" and examples.keytimes is not None:
        keytimes = [list(k) for k in examples.keytimes]
    verb = Verb.fit(
        examples.trajectories,
        examples.adverbs,
        robot=run.robot,
        chain=spec.chain,
        mode=spec.mode,
        kernel=spec.kernel,
        num_points=spec.num_points,
        width=spec.width,
        smoothing=spec.smoothing,
        scale=spec.scale,
        segmentation=settings,
        keytimes=keytimes,
        name=spec.name,
    )
    run.verbs[spec.name] = (verb, name)
    run.latest["verb"] = spec.name
    report = verb.report
    return {
        "examples": name,
        "kept": list(report.kept),
        "dropped": [{"example": i, "reason": reason} for i, reason in report.dropped],
        "keytime_counts": list(report.keytime_counts),
        "num_keytimes": report.num_keytimes,
    }


def _shape_rms(motion: Trajectory, truth: Trajectory) -> np.ndarray:
    """Per-joint RMS after bringing both motions to the same duration (the shape)."""
    phase = np.linspace(0.0, 1.0, 400)
    a = motion.at(motion.start_time + phase * motion.duration)
    b = truth.select(motion.joint_names).at(truth.start_time + phase * truth.duration)
    return np.sqrt(np.mean((a - b) ** 2, axis=0))


def _generate(run: _Run, spec: GenerateSpec) -> dict[str, Any]:
    verb_name = spec.verb or run.latest_of("verb")
    verb, examples_name = run.verbs[verb_name]
    examples = run.examples[examples_name]
    adverbs = np.array([run.units.convert(k, v) for k, v in zip(examples.kinds, spec.adverbs, strict=True)])
    duration = None if spec.duration is None else run.units.to_time(spec.duration)
    motion = verb.generate(adverbs, rate_hz=spec.rate_hz, duration=duration, project=False)
    detail: dict[str, Any] = {
        "verb": verb_name,
        "adverbs_si": adverbs.tolist(),
        "hull_distance": float(verb.hull_distance(adverbs[None])[0]),
        "duration_s": motion.duration,
    }
    truth = None
    matches = [i for i, row in enumerate(examples.adverbs) if np.allclose(row, adverbs, rtol=0, atol=1e-12)]
    if matches:
        example = examples.trajectories[matches[0]]
        rms = motion.rms(example) if np.isclose(example.duration, motion.duration, atol=1e-9) else None
        if rms is not None:
            detail["rms_vs_example"] = {
                "example": matches[0],
                "per_joint_rad": rms.tolist(),
                "max_rad": float(rms.max()),
            }
    if examples.teacher is not None and not (
        examples.teacher == "bicep_curl" and not (adverbs[0] >= 1 and float(adverbs[0]).is_integer())
    ):
        from kinesynth.synthesis.demonstrations import Demonstrator

        truth = Demonstrator(run.robot).ground_truth(examples.teacher, adverbs[None], rate_hz=spec.rate_hz)[0]
        rms = _shape_rms(motion, truth)
        detail["rms_vs_ground_truth"] = {
            "per_joint_rad": rms.tolist(),
            "max_rad": float(rms.max()),
            "ground_truth_duration_s": truth.duration,
        }
    if spec.truth and truth is not None:
        run.add_trajectory(
            f"{spec.name}_truth", truth, {"made_by": "generate (the teacher's noise-free motion)"}
        )
    run.add_trajectory(
        spec.name, motion, {"made_by": "generate", **{k: detail[k] for k in detail if k.startswith("rms")}}
    )
    return detail


def _keyframes(run: _Run, spec: KeyframesSpec) -> dict[str, Any]:
    motion = run.keyframe_motion(spec.keyframes, spec.interpolation)
    run.motions[spec.name] = (motion, spec.rate_hz)
    run.latest["motion"] = spec.name
    traj = motion.sample(spec.rate_hz)
    run.add_trajectory(spec.name, traj, {"made_by": "keyframes"})
    return {
        "keyframes": motion.n_keyframes,
        "duration_s": motion.duration,
        "interpolation": spec.interpolation,
    }


def _edit_posture(run: _Run, spec: EditPostureSpec) -> dict[str, Any]:
    from kinesynth.solvers.posture import apply_edit

    source = spec.motion or run.latest_of("motion")
    motion, rate = run.motions[source]
    postures = np.array(motion.postures, dtype=float)
    robot = run.robot
    frames: list[str] = []
    for frame in spec.fixed_frames:
        frames.extend(robot.feet if frame == "feet" else [frame])
    edits = []
    for i, edit in enumerate(spec.edits):
        q = postures[edit.keyframe].copy()
        delta = np.zeros(robot.nq)
        for name, value in edit.set.items():
            j = robot.joint_index(name)
            delta[j] = run.joint_value(name, value) - q[j]
        for name, value in edit.add.items():
            delta[robot.joint_index(name)] += run.joint_value(name, value)
        result = apply_edit(
            robot,
            q,
            delta,
            margin=run.units.to_length(spec.margin),
            fixed_frames=tuple(frames),
            balance=spec.balance,
        )
        postures[edit.keyframe] = result.q
        achieved = result.q - q
        record: dict[str, Any] = {
            "edit": i,
            "keyframe": edit.keyframe,
            "status": result.status,
            "iterations": result.iterations,
            "min_distance_m": float(result.min_distance),
            "closest_pair": list(result.closest_pair) if result.closest_pair else None,
            "active_constraints": list(result.active_constraints),
            "requested_violations": list(result.violations),
            "conflicts": list(result.conflicts),
            "requested_change_rad": float(np.linalg.norm(delta)),
            "shortfall_rad": float(np.linalg.norm(achieved - delta)),
        }
        if result.base_pose is not None and robot.base_pose is not None:
            record["base_shift_m"] = float(np.linalg.norm(result.base_pose[:3] - robot.base_pose[:3]))
        if result.status != "solved":
            warnings.warn(
                f"edit {i} (keyframe {edit.keyframe}): apply_edit returned status {result.status!r}"
                + (f"; conflicts: {', '.join(result.conflicts)}" if result.conflicts else ""),
                stacklevel=2,
            )
        edits.append(record)
    edited = KeyframeMotion(motion.times, postures, motion.joint_names, interpolation=motion.interpolation)
    run.motions[spec.name] = (edited, rate)
    run.latest["motion"] = spec.name
    run.add_trajectory(spec.name, edited.sample(rate), {"made_by": "edit_posture"})
    return {"motion": source, "edits": edits}


def _project(run: _Run, spec: ProjectSpec) -> dict[str, Any]:
    from kinesynth.solvers.trajectory_projection import project_trajectory  # lazy: an optional solver

    source, traj = run.trajectory(spec.input)
    options: dict[str, Any] = {}
    if spec.smoothness is not None:
        options["smoothness"] = spec.smoothness
    result = project_trajectory(run.robot, run.full(traj), margin=run.units.to_length(spec.margin), **options)
    projected = result.trajectory.select(traj.joint_names)
    distances = np.asarray(getattr(result, "min_distance", np.array([np.inf])), dtype=float)
    run.add_trajectory(spec.name, projected, {"made_by": "project"})
    detail: dict[str, Any] = {
        "input": source,
        "status": result.status,
        "iterations": int(result.iterations),
        "min_distance_m": float(distances.min()) if distances.size else None,
        "max_change_rad": float(np.abs(projected.positions - traj.positions).max())
        if projected.n_samples == traj.n_samples
        else None,
    }
    for key in ("changed_samples", "active_constraints"):
        if hasattr(result, key):
            value = getattr(result, key)
            detail[key] = list(value) if isinstance(value, tuple) else value
    return detail


def _limit(check: Any) -> dict[str, Any] | None:
    if check is None:
        return None
    return {"ratio": check.ratio, "joint": check.joint, "time_s": check.time, "limit": check.limit}


def _time(run: _Run, spec: TimeSpec) -> dict[str, Any]:
    from kinesynth.solvers.timing import time_parameterize_detailed

    source, traj = run.trajectory(spec.input)
    units = run.units
    max_jerk = None if spec.max_jerk is None else units.to_angle(spec.max_jerk) / units.to_time(1.0) ** 3
    result = time_parameterize_detailed(
        run.robot,
        traj,
        velocity_scale=spec.velocity_scale,
        acceleration_scale=spec.acceleration_scale,
        torque=spec.torque,
        effort_scale=spec.effort_scale,
        rate_hz=spec.rate_hz,
        mode=spec.mode,
        fallback=None if spec.fallback == "none" else spec.fallback,
        grid_points=spec.grid_points,
        max_jerk=max_jerk,
    )
    run.add_trajectory(spec.name, result.trajectory, {"made_by": "time"})
    return {
        "input": source,
        "method": result.method,
        "duration_s": result.duration,
        "input_duration_s": traj.duration,
        "toppra_duration_s": result.toppra_duration,
        "stretch": result.stretch,
        "velocity": _limit(result.velocity),
        "acceleration": _limit(result.acceleration),
        "torque": _limit(result.torque),
        "jerk_before": result.jerk_before,
        "jerk_after": result.jerk_after,
        "fallback_reason": result.fallback_reason,
    }


def _export(run: _Run, spec: ExportSpec) -> dict[str, Any]:
    source, traj = run.trajectory(spec.trajectory)
    relative = check_output(
        spec.file, [EXPORT_FORMATS[spec.format]] if spec.format else [".csv", ".json", ".npz"]
    )
    if run.out is not None:
        run.write(relative, lambda path: traj.save(path, format=spec.format))
    return {"trajectory": source, "file": relative, "format": spec.format or Path(relative).suffix[1:]}


def _plot(run: _Run, spec: PlotSpec) -> dict[str, Any]:
    if run.out is None:
        return {"skipped": "check"}
    from kinesynth.scenario import plots

    relative = check_output(spec.file, [".png"])
    if spec.kind == "centroid":
        name = spec.examples or run.latest_of("examples")
        figure = _centroid_figure(run, name, spec)
        run.write(relative, lambda path: plots.save_png(figure, path))
        return {"file": relative, "kind": spec.kind, "examples": name}
    names = spec.trajectories or [run.latest["trajectory"]]
    curves = [(n, run.trajectories[n]) for n in names]
    examples: list[tuple[str, Trajectory]] = []
    example_name = None
    if spec.kind == "examples":
        example_name = spec.examples or run.latest_of("examples")
        example_set = run.examples[example_name]
        examples = [
            (f"example {i}: {_adverb_label(run, example_set, row)}", t)
            for i, (t, row) in enumerate(zip(example_set.trajectories, example_set.adverbs, strict=True))
        ]
    joints = spec.joints or plots.moving_joints([t for _, t in curves] + [t for _, t in examples])
    title = spec.title or _default_title(run, spec.kind, names, example_name)
    scale = {j: run.joint_scale(j) for j in joints}
    figure = plots.joints_figure(curves, joints, title, scale, examples)
    run.write(relative, lambda path: plots.save_png(figure, path))
    return {"file": relative, "kind": spec.kind, "trajectories": names, "joints": joints}


def _adverb_label(run: _Run, examples: ExampleSet, row: np.ndarray) -> str:
    units = run.units
    out = []
    for kind, value in zip(examples.kinds, row, strict=True):
        if kind == "none":
            out.append(f"{value:g}")
        else:
            unit = getattr(units, kind)
            out.append(f"{value / units.convert(kind, 1.0):.3g} {unit}")
    return ", ".join(out)


def _default_title(run: _Run, kind: str, names: list[str], examples: str | None) -> str:
    scenario = run.scenario.name + (f" [{run.variant.label}]" if run.variant.values else "")
    if kind == "examples":
        return f"{scenario} ({run.robot.name}): {', '.join(names)} against the examples of {examples!r}"
    return f"{scenario} ({run.robot.name}): {', '.join(names)}"


def _centroid_figure(run: _Run, name: str, spec: PlotSpec) -> Any:
    from kinesynth.scenario import plots
    from kinesynth.synthesis.segmentation import (
        ChainKinematics,
        SegmentationSettings,
        segment,
        select_examples,
    )

    examples = run.examples[name]
    fitted = [verb for verb, source in run.verbs.values() if source == name]
    joints = examples.trajectories[0].joint_names
    chain = fitted[-1].chain if fitted else None
    kinematics = ChainKinematics(run.robot, joints, chain)
    if fitted:
        report = fitted[-1].report
        keytimes = [list(k) for k in report.keytimes]
        kept = set(report.kept)
    else:
        indices = segment(
            kinematics, [(t.times, t.positions) for t in examples.trajectories], SegmentationSettings()
        )
        keytimes = [
            list(t.times[i] - t.start_time) for t, i in zip(examples.trajectories, indices, strict=True)
        ]
        kept = set(select_examples([len(k) for k in keytimes]).kept)
    panels = []
    for i, traj in enumerate(examples.trajectories):
        distance = kinematics.centroid_distance(traj.positions)
        label = f"example {i}: {_adverb_label(run, examples, examples.adverbs[i])}"
        panels.append((label, traj.times - traj.start_time, distance, keytimes[i], i in kept))
    from kinesynth.scenario.schema import LENGTH_UNITS

    title = (
        spec.title
        or f"{run.scenario.name} ({run.robot.name}): kinematic centroid of {name!r} and its keytimes"
    )
    return plots.centroid_figure(panels, title, (1.0 / LENGTH_UNITS[run.units.length], run.units.length))


def _animate(run: _Run, spec: AnimateSpec) -> dict[str, Any]:
    if run.out is None:
        return {"skipped": "check"}
    from kinesynth.scenario import animation

    source, traj = run.trajectory(spec.trajectory)
    relative = check_output(spec.file, [".html"])
    fill = run.robot.posture(spec.posture or default_posture(run.robot))
    title = spec.title or f"{run.scenario.name}: {source} on {run.robot.name}"
    caption = (
        f"kinesynth · {run.scenario.name}{' [' + run.variant.label + ']' if run.variant.values else ''} · "
        f"{source} on {run.robot.name} · {traj.duration:.2f} s · drag to orbit, Open Controls › Animations to pause"
    )
    page = animation.animation_page(
        run.robot,
        traj,
        fps=spec.fps,
        geometry=spec.geometry,
        fill=fill,
        repeat=spec.repeat,
        title=title,
        caption=caption,
    )
    run.write(relative, lambda path: animation.write_animation(path, page))
    return {
        "file": relative,
        "trajectory": source,
        "bytes": len(page.encode("utf-8")),
        "geometry": spec.geometry,
    }


STEPS: dict[str, Callable[[_Run, Any], dict[str, Any]]] = {
    "demonstrations": _demonstrations,
    "fit_verb": _fit_verb,
    "generate": _generate,
    "keyframes": _keyframes,
    "edit_posture": _edit_posture,
    "project": _project,
    "time": _time,
    "export": _export,
    "plot": _plot,
    "animate": _animate,
}


# ----------------------------------------------------------------------------------------------------
# A whole run
# ----------------------------------------------------------------------------------------------------
def run_variant(
    scenario: ScenarioFile,
    variant: Variant,
    model: Scenario,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> RunResult:
    """Run every step of ``model``; with ``out``, write the results folder's files into ``out``.

    ``progress(label)`` is called before each step and before the final metrics.
    """
    started = time.perf_counter()
    run = _Run(scenario, variant, model, out, progress)
    for index, (kind, spec) in enumerate(model.step_specs):
        if progress is not None:
            progress(
                f"{scenario.name}{' [' + variant.label + ']' if variant.values else ''}: step {index} {kind}"
            )
        run.run_step(index, kind, spec)
    golden = list(model.golden) if model.golden is not None else list(run.order)
    metrics: dict[str, Any] = {}
    if out is not None:
        if progress is not None:
            progress(f"{scenario.name}: metrics")
        for name in run.order:
            run.trajectory_metrics.setdefault(name, {}).update(
                run.trajectory_report(name, run.trajectories[name])
            )
        for name in run.order:
            traj = run.trajectories[name]
            run.write(f"{TRAJECTORY_FOLDER}/{name}.csv", traj.save)
        text = scenario.path.read_bytes()
        run.write("scenario.yaml", lambda path: atomic_write(path, lambda fh: fh.write(text)))
        metrics = _metrics(run, golden, time.perf_counter() - started)
        data = (json.dumps(metrics, indent=2, allow_nan=False, default=_json_default) + "\n").encode("utf-8")
        run.write("metrics.json", lambda path: atomic_write(path, lambda fh: fh.write(data)))
    return RunResult(
        scenario=scenario.name,
        variant=variant,
        trajectories={name: run.trajectories[name] for name in run.order},
        golden=golden,
        metrics=metrics,
        steps=run.step_metrics,
        files=list(run.files),
        warnings=list(run.warnings),
        seconds=time.perf_counter() - started,
    )


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _finite(value: Any) -> Any:
    """``value`` with non-finite floats as None (JSON has no inf or NaN)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


def _metrics(run: _Run, golden: list[str], seconds: float) -> dict[str, Any]:
    import kinesynth

    return _finite(
        {
            "scenario": run.scenario.name,
            "file": run.scenario.path.name,
            "description": run.model.description,
            "sweep_point": run.variant.values or None,
            "robot": run.robot.name,
            "seed": run.model.seed,
            "units_in_file": run.model.units.model_dump(),
            "units": {"angle": "rad", "length": "m", "time": "s"},
            "kinesynth_version": kinesynth.__version__,
            "steps": run.step_metrics,
            "trajectories": {name: run.trajectory_metrics.get(name, {}) for name in run.order},
            "golden": golden,
            "warnings": run.warnings,
            "files": sorted([*run.files, "metrics.json"]),
            "seconds": round(seconds, 3),
        }
    )


# ----------------------------------------------------------------------------------------------------
# Results folders
# ----------------------------------------------------------------------------------------------------
def temporary_folder(out: Path) -> Path:
    """A new empty folder beside ``out`` for a run to write into (moved to ``out`` by :func:`commit`)."""
    check_destination(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp-{uuid.uuid4().hex[:10]}"
    tmp.mkdir()
    return tmp


def check_destination(out: Path) -> None:
    """Refuse to replace a folder that is not a kinesynth results folder (nor empty)."""
    if out.exists() and not out.is_dir():
        raise KinesynthError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise KinesynthError(
            f"--out {out} exists and is not a kinesynth results folder (it has no {MARKER}); "
            "choose a new or empty folder"
        )


def commit(tmp: Path, out: Path) -> Path | None:
    """Move the finished folder ``tmp`` to ``out``; an existing ``out`` becomes ``out.previous``.

    Returns the path of the folder moved aside (None when ``out`` did not exist or was empty).
    """
    check_destination(out)
    previous = None
    if out.is_dir() and any(out.iterdir()):
        previous = out.with_name(out.name + PREVIOUS_SUFFIX)
        if previous.exists():
            shutil.rmtree(previous)
        os.replace(out, previous)
    elif out.is_dir():
        out.rmdir()
    os.replace(tmp, out)
    return previous


def discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        shutil.rmtree(tmp)
