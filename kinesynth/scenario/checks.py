"""Checks of a validated scenario against its robot and its own steps, before anything runs.

The schema (:mod:`kinesynth.scenario.schema`) checks types and values one field at a time; these
checks need the robot or the whole step list: joint, posture and frame names, references from a step
to the product of an earlier one, adverb counts, keyframe times, output file names and the
availability of optional solvers. Each problem names the YAML line of the offending field.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from kinesynth.errors import KinesynthError
from kinesynth.robots import Robot, load_robot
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
    TimeSpec,
    check_output,
)

#: files every run writes itself
RESERVED_FILES = ("metrics.json", "scenario.yaml")
TRAJECTORY_FOLDER = "trajectories"
#: named postures tried, in order, when a keyframe names none
DEFAULT_POSTURES = ("standing", "rest", "neutral")
TEACHER_ROBOT = "isac_arm"


def default_posture(robot: Robot) -> str:
    """The posture a keyframe without ``posture`` starts from."""
    return next(name for name in DEFAULT_POSTURES if name in robot.posture_names)


def project_available() -> bool:
    """Whether ``kinesynth.solvers.trajectory_projection.project_trajectory`` can be imported."""
    try:
        module = importlib.import_module("kinesynth.solvers.trajectory_projection")
    except ImportError:
        return False
    return hasattr(module, "project_trajectory")


@dataclass
class Product:
    kind: str  #: "examples", "verb", "trajectory" or "motion" (a keyframe motion and its sampled trajectory)
    step: int
    adverbs: int = 0  #: example sets and verbs: number of adverbs
    source: str = ""  #: example sets: teacher / files / examples
    keyframes: int = 0  #: motions: number of keyframes


@dataclass
class _Context:
    scenario: ScenarioFile
    model: Scenario
    robot: Robot | None
    problems: list[str] = field(default_factory=list)
    products: dict[str, Product] = field(default_factory=dict)
    latest: dict[str, str] = field(default_factory=dict)
    outputs: dict[str, tuple] = field(default_factory=dict)

    def add(self, loc: Sequence[Any], message: str, key: bool = False) -> None:
        self.problems.append(self.scenario.problem(tuple(loc), message, key))

    # --------------------------------------------------------------------------- names
    def define(self, loc: tuple, name: str, product: Product) -> None:
        if name in self.products:
            first = self.products[name]
            self.add(
                (*loc, "name"),
                f"name {name!r} is already used by step {first.step} ({first.kind}); give this step another 'name'",
            )
            return
        self.products[name] = product
        self.latest[product.kind] = name
        if product.kind == "motion":
            self.latest["trajectory"] = name

    def ref(self, loc: tuple, name: str | None, kinds: Sequence[str], what: str) -> str | None:
        """The product ``name`` (or the latest of ``kinds``), checked to exist and be of a kind."""
        if name is None:
            latest = [self.latest[k] for k in kinds if k in self.latest]
            if not latest:
                self.add(loc, f"no earlier step makes {what}; add one before this step")
                return None
            return max(latest, key=lambda n: self.products[n].step)
        product = self.products.get(name)
        if product is None or product.kind not in kinds:
            known = [n for n, p in self.products.items() if p.kind in kinds]
            listing = ", ".join(map(repr, known)) if known else "none yet"
            self.add(loc, f"no {what} named {name!r} before this step; {what} names so far: {listing}")
            return None
        return name

    # --------------------------------------------------------------------------- robot
    def joint(self, loc: tuple, name: str) -> None:
        if self.robot is None or name in self.robot.joint_names:
            return
        close = difflib.get_close_matches(name, self.robot.joint_names, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        shown = ", ".join(self.robot.joint_names[:8]) + (", ..." if self.robot.nq > 8 else "")
        self.add(
            loc,
            f"robot {self.robot.name!r} has no joint {name!r}; {hint}its {self.robot.nq} joints: {shown} "
            "(kinesynth robots show NAME lists them)",
            key=True,
        )

    def posture(self, loc: tuple, name: str | None) -> None:
        if self.robot is None or name is None or name in self.robot.posture_names:
            return
        self.add(
            loc,
            f"robot {self.robot.name!r} has no posture {name!r}; its postures: {', '.join(self.robot.posture_names)}",
        )

    def frame(self, loc: tuple, name: str) -> None:
        if self.robot is None:
            return
        if name == "feet":
            if not self.robot.feet:
                self.add(loc, f"robot {self.robot.name!r} has no feet; give frame names")
            return
        if not self.robot.model.existFrame(name):
            frames = [f.name for f in self.robot.model.frames]
            close = difflib.get_close_matches(name, frames, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.add(loc, f"robot {self.robot.name!r} has no frame {name!r}{hint}")

    def keyframes(self, loc: tuple, keyframes: Sequence[KeyframeSpec]) -> None:
        previous = None
        for k, key in enumerate(keyframes):
            here = (*loc, k)
            if previous is not None and key.time <= previous:
                self.add((*here, "time"), f"keyframe times must increase: {key.time!r} follows {previous!r}")
            previous = key.time
            self.posture((*here, "posture"), key.posture)
            for part in ("set", "add"):
                for joint in getattr(key, part):
                    self.joint((*here, part, joint), joint)
            both = set(key.set) & set(key.add)
            if both:
                self.add((*here, "add"), f"joint {sorted(both)[0]!r} is in both 'set' and 'add'; keep one")

    def output(self, loc: tuple, file: str, suffixes: Sequence[str]) -> str | None:
        try:
            normal = check_output(file, suffixes)
        except ValueError as err:
            self.add(loc, str(err))
            return None
        first = normal.split("/")[0]
        if normal in RESERVED_FILES or first == TRAJECTORY_FOLDER:
            self.add(
                loc,
                f"{file!r} is written by every run (metrics.json, scenario.yaml, trajectories/); use another name",
            )
            return None
        if normal in self.outputs:
            self.add(
                loc, f"file {file!r} is already written by step {self.outputs[normal][1]}; use another name"
            )
            return None
        self.outputs[normal] = (loc, loc[1])
        return normal


def cross_check(scenario: ScenarioFile, model: Scenario) -> list[str]:
    """Every problem of ``model`` (a variant of ``scenario``) that needs the robot or the step list."""
    robot = None
    try:
        robot = load_robot(model.robot)
    except KinesynthError as err:
        context = _Context(scenario, model, None)
        context.add(("robot",), f"cannot load robot {model.robot!r}: {err}")
        return context.problems
    context = _Context(scenario, model, robot)
    for index, (kind, spec) in enumerate(model.step_specs):
        loc = ("steps", index, kind)
        CHECKS[kind](context, loc, index, spec)
    if model.golden is not None:
        for i, name in enumerate(model.golden):
            product = context.products.get(name)
            if product is None or product.kind not in ("trajectory", "motion"):
                known = [n for n, p in context.products.items() if p.kind in ("trajectory", "motion")]
                context.add(
                    ("golden", i), f"no trajectory named {name!r}; trajectories: {', '.join(known) or 'none'}"
                )
    return context.problems


# ----------------------------------------------------------------------------------------------------
# One check per step type
# ----------------------------------------------------------------------------------------------------
def _demonstrations(c: _Context, loc: tuple, index: int, spec: DemonstrationsSpec) -> None:
    if spec.teacher is not None:
        source, kinds = "teacher", TEACHER_ADVERBS[spec.teacher]
        if c.robot is not None and c.robot.name != TEACHER_ROBOT:
            c.add(
                (*loc, "teacher"),
                f"the simulated teacher demonstrates on {TEACHER_ROBOT!r}; this scenario's robot is {c.model.robot!r} "
                "(give 'examples' as keyframes or 'files' instead)",
            )
        rows = spec.adverbs or []
        for i, row in enumerate(rows):
            if len(row) != len(kinds):
                c.add(
                    (*loc, "adverbs", i),
                    f"{spec.teacher} takes {len(kinds)} adverb(s) per example ({', '.join(_adverb_names(spec.teacher))}), "
                    f"got {len(row)}",
                )
            elif spec.teacher == "bicep_curl" and not (row[0] >= 1 and float(row[0]).is_integer()):
                c.add((*loc, "adverbs", i), f"bicep_curl repetitions are whole numbers >= 1, got {row[0]!r}")
        count, width = len(rows), len(kinds)
    elif spec.files is not None:
        source = "files"
        rows = spec.adverbs or []
        if len(rows) != len(spec.files):
            c.add(
                (*loc, "adverbs"), f"give one adverb row per file: {len(spec.files)} files, {len(rows)} rows"
            )
        count, width = len(spec.files), _width(c, loc, [list(r) for r in rows], ("adverbs",))
        kinds = tuple(spec.adverb_units or ("none",) * width)
    else:
        source = "examples"
        examples = spec.examples or []
        for i, example in enumerate(examples):
            c.keyframes((*loc, "examples", i, "keyframes"), example.keyframes)
        count = len(examples)
        width = _width(c, loc, [list(e.adverbs) for e in examples], ("examples",), "adverbs")
        kinds = tuple(spec.adverb_units or ("none",) * width)
    if count == 0:
        c.add(loc, "an example set needs at least one example")
    if spec.adverb_units is not None and width and len(spec.adverb_units) != width:
        c.add(
            (*loc, "adverb_units"),
            f"give one unit kind per adverb: {width} adverbs, {len(spec.adverb_units)} kinds",
        )
    c.define(loc, spec.name, Product("examples", index, adverbs=width or len(kinds), source=source))


def _adverb_names(teacher: str) -> list[str]:
    if teacher in ("reach", "return"):
        return ["range (length)", "elevation (length)", "azimuth (angle)"]
    return ["azimuth (angle)"] if teacher == "handshake" else ["repetitions"]


def _width(c: _Context, loc: tuple, rows: list[list[float]], where: tuple, leaf: str | None = None) -> int:
    if not rows:
        return 0
    width = len(rows[0])
    for i, row in enumerate(rows):
        if len(row) != width:
            here = (*loc, *where, i) + ((leaf,) if leaf else ())
            c.add(
                here, f"every example needs the same number of adverbs: {len(row)} here, {width} in the first"
            )
    return width


def _fit_verb(c: _Context, loc: tuple, index: int, spec: FitVerbSpec) -> None:
    name = c.ref((*loc, "examples"), spec.examples, ("examples",), "example set")
    adverbs = 0
    if name is not None:
        product = c.products[name]
        adverbs = product.adverbs
        if spec.keytimes == "keyframes" and product.source != "examples":
            c.add(
                (*loc, "keytimes"),
                f"keytimes 'keyframes' needs examples given as keyframes; example set {name!r} comes from "
                f"{product.source}; use 'centroid'",
            )
    for i, frame in enumerate(spec.chain or []):
        c.frame((*loc, "chain", i), frame)
    c.define(
        loc,
        spec.name,
        Product("verb", index, adverbs=adverbs, source=c.products[name].source if name else ""),
    )


def _generate(c: _Context, loc: tuple, index: int, spec: GenerateSpec) -> None:
    name = c.ref((*loc, "verb"), spec.verb, ("verb",), "verb")
    if name is not None:
        expected = c.products[name].adverbs
        if expected and len(spec.adverbs) != expected:
            c.add((*loc, "adverbs"), f"verb {name!r} takes {expected} adverb(s), got {len(spec.adverbs)}")
    c.define(loc, spec.name, Product("trajectory", index))
    if spec.truth:
        source = c.products[name].source if name is not None else ""
        if source and source != "teacher":
            c.add(
                (*loc, "truth"),
                "'truth' needs examples from the simulated teacher (demonstrations with 'teacher')",
            )
        c.define(loc, f"{spec.name}_truth", Product("trajectory", index))


def _keyframes(c: _Context, loc: tuple, index: int, spec: KeyframesSpec) -> None:
    c.keyframes((*loc, "keyframes"), spec.keyframes)
    c.define(loc, spec.name, Product("motion", index, keyframes=len(spec.keyframes)))


def _edit_posture(c: _Context, loc: tuple, index: int, spec: EditPostureSpec) -> None:
    name = c.ref((*loc, "motion"), spec.motion, ("motion",), "keyframe motion")
    count = c.products[name].keyframes if name is not None else 0
    for i, edit in enumerate(spec.edits):
        if name is not None and edit.keyframe >= count:
            c.add(
                (*loc, "edits", i, "keyframe"),
                f"motion {name!r} has keyframes 0 to {count - 1}, got {edit.keyframe}",
            )
        for part in ("set", "add"):
            for joint in getattr(edit, part):
                c.joint((*loc, "edits", i, part, joint), joint)
        if not edit.set and not edit.add:
            c.add((*loc, "edits", i), "an edit needs 'set' or 'add' (joint -> value)")
    for i, frame in enumerate(spec.fixed_frames):
        c.frame((*loc, "fixed_frames", i), frame)
    c.define(loc, spec.name, Product("motion", index, keyframes=count))


def _project(c: _Context, loc: tuple, index: int, spec: ProjectSpec) -> None:
    c.ref((*loc, "input"), spec.input, ("trajectory", "motion"), "trajectory")
    if not project_available():
        c.add(
            loc,
            "step 'project' needs kinesynth.solvers.trajectory_projection.project_trajectory, which this installation "
            "does not have",
        )
    c.define(loc, spec.name, Product("trajectory", index))


def _time(c: _Context, loc: tuple, index: int, spec: TimeSpec) -> None:
    c.ref((*loc, "input"), spec.input, ("trajectory", "motion"), "trajectory")
    if spec.torque and c.robot is not None and c.robot.has_floating_base:
        c.add(
            (*loc, "torque"), f"torque limits need a fixed-base robot; {c.robot.name!r} has a floating base"
        )
    c.define(loc, spec.name, Product("trajectory", index))


def _export(c: _Context, loc: tuple, index: int, spec: ExportSpec) -> None:
    c.ref((*loc, "trajectory"), spec.trajectory, ("trajectory", "motion"), "trajectory")
    suffixes = [EXPORT_FORMATS[spec.format]] if spec.format else [".csv", ".json", ".npz"]
    c.output((*loc, "file"), spec.file, suffixes)


def _plot(c: _Context, loc: tuple, index: int, spec: PlotSpec) -> None:
    c.output((*loc, "file"), spec.file, [".png"])
    if spec.kind == "centroid":
        if spec.trajectories is not None:
            c.add((*loc, "trajectories"), "a centroid plot shows an example set; remove 'trajectories'")
    elif spec.trajectories is None:
        c.ref((*loc, "trajectories"), None, ("trajectory", "motion"), "trajectory")
    else:
        for i, name in enumerate(spec.trajectories):
            c.ref((*loc, "trajectories", i), name, ("trajectory", "motion"), "trajectory")
    if spec.kind in ("examples", "centroid"):
        c.ref((*loc, "examples"), spec.examples, ("examples",), "example set")
    elif spec.examples is not None:
        c.add((*loc, "examples"), "'examples' is for kinds 'examples' and 'centroid'")
    for i, joint in enumerate(spec.joints or []):
        c.joint((*loc, "joints", i), joint)


def _animate(c: _Context, loc: tuple, index: int, spec: AnimateSpec) -> None:
    c.output((*loc, "file"), spec.file, [".html"])
    c.ref((*loc, "trajectory"), spec.trajectory, ("trajectory", "motion"), "trajectory")
    c.posture((*loc, "posture"), spec.posture)


CHECKS = {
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
