"""``demonstrations``: an example set, from the simulated teacher, from trajectory files or from keyframes.

The simulated teacher (:class:`~kinesynth.synthesis.demonstrations.Demonstrator`) demonstrates the
thesis' verbs on ``isac_arm`` (ch. IV), with human-like variability or as the noise-free ground truth.
Files are trajectories (.csv, .json, .npz) beside the scenario; examples are keyframes, each labelled
by its adverbs. Adverbs are converted to SI by their kinds (the teacher's are fixed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from kinesynth.errors import KinesynthError
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import (
    FiniteFloat,
    InputFile,
    Interpolation,
    Keyframes,
    Name,
    NamedSpec,
    PositiveFloat,
    Spec,
)
from kinesynth.scenario.state import ExampleSet, RunState, example_number
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.demonstrations import Demonstrator
from kinesynth.trajectory import Trajectory

__all__ = ["STEP", "TEACHER_ADVERBS", "TEACHER_ROBOT", "DemonstrationsSpec", "ExampleSpec"]

#: the simulated teacher's verbs and the kind of each of their adverbs (thesis ch. IV)
TEACHER_ADVERBS = {
    "reach": ("length", "length", "angle"),
    "return": ("length", "length", "angle"),
    "handshake": ("angle",),
    "bicep_curl": ("none",),
}
TEACHER_ROBOT = "isac_arm"


class ExampleSpec(Spec):
    """One demonstration given as keyframes, labelled by its adverbs."""

    adverbs: list[FiniteFloat] = Field(min_length=1)
    keyframes: Keyframes


class DemonstrationsSpec(NamedSpec):
    """An example set: from the simulated teacher, from trajectory files, or from keyframes."""

    SOURCES: ClassVar[tuple[str, ...]] = ("teacher", "files", "examples")
    name: Name = "examples"
    teacher: Literal["reach", "return", "handshake", "bicep_curl"] | None = None
    files: list[InputFile] | None = None  #: trajectory files (.csv, .json, .npz) relative to the scenario
    examples: list[ExampleSpec] | None = None
    adverbs: list[list[FiniteFloat]] | None = None  #: one row per example (teacher, files)
    adverb_units: list[Literal["length", "angle", "time", "none"]] | None = None  #: files, examples
    variability: Literal["human", "none"] = "human"  #: teacher: human-like variability or the ground truth
    rate_hz: PositiveFloat = 100.0  #: teacher with variability none; examples (keyframes) sampling rate
    interpolation: Interpolation = "minimum_jerk"  #: examples

    @property
    def sources(self) -> list[str]:
        """The sources given (valid specs have exactly one)."""
        given = {"teacher": self.teacher, "files": self.files, "examples": self.examples}
        return [key for key in self.SOURCES if given[key] is not None]

    @model_validator(mode="after")
    def _one_source(self) -> DemonstrationsSpec:
        sources = self.sources
        if len(sources) != 1:
            raise PydanticCustomError(
                "one_source",
                "give exactly one source of examples: 'teacher' (the simulated teacher), 'files' "
                "(trajectory files) or 'examples' (keyframes); got {got}",
                {"got": ", ".join(map(repr, sources)) or "none"},
            )
        if self.examples is None and self.adverbs is None:
            raise PydanticCustomError(
                "missing_adverbs",
                "'adverbs' is required with {source!r}: one row per example",
                {"source": sources[0]},
            )
        if self.examples is not None and self.adverbs is not None:
            raise PydanticCustomError(
                "adverbs_twice",
                "with 'examples' each example gives its own 'adverbs'; remove the list 'adverbs'",
                {},
            )
        if self.teacher is not None and self.adverb_units is not None:
            raise PydanticCustomError(
                "teacher_units",
                "the teacher's adverbs have fixed kinds ({kinds}); remove 'adverb_units'",
                {"kinds": ", ".join(TEACHER_ADVERBS[self.teacher])},
            )
        return self


# ----------------------------------------------------------------------------------------------------
# Check
# ----------------------------------------------------------------------------------------------------
def _adverb_names(teacher: str) -> list[str]:
    if teacher in ("reach", "return"):
        return ["range (length)", "elevation (length)", "azimuth (angle)"]
    return ["azimuth (angle)"] if teacher == "handshake" else ["repetitions"]


def _width(
    c: CheckContext, loc: Location, rows: list[list[float]], where: tuple, leaf: str | None = None
) -> int:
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


def _check_teacher(c: CheckContext, loc: Location, teacher: str, rows: list[list[float]]) -> None:
    kinds = TEACHER_ADVERBS[teacher]
    if c.robot is not None and c.robot.name != TEACHER_ROBOT:
        c.add(
            (*loc, "teacher"),
            f"the simulated teacher demonstrates on {TEACHER_ROBOT!r}; this scenario's robot is {c.robot_name!r} "
            "(give 'examples' as keyframes or 'files' instead)",
        )
    for i, row in enumerate(rows):
        if len(row) != len(kinds):
            c.add(
                (*loc, "adverbs", i),
                f"{teacher} takes {len(kinds)} adverb(s) per example ({', '.join(_adverb_names(teacher))}), "
                f"got {len(row)}",
            )
        elif teacher == "bicep_curl" and not (row[0] >= 1 and float(row[0]).is_integer()):
            c.add((*loc, "adverbs", i), f"bicep_curl repetitions are whole numbers >= 1, got {row[0]!r}")


def check(c: CheckContext, loc: Location, index: int, spec: DemonstrationsSpec) -> None:
    rows = [list(r) for r in spec.adverbs or []]
    if spec.teacher is not None:
        _check_teacher(c, loc, spec.teacher, rows)
        kinds = TEACHER_ADVERBS[spec.teacher]
        count, width = len(rows), len(kinds)
    elif spec.files is not None:
        if len(rows) != len(spec.files):
            c.add(
                (*loc, "adverbs"), f"give one adverb row per file: {len(spec.files)} files, {len(rows)} rows"
            )
        count, width = len(spec.files), _width(c, loc, rows, ("adverbs",))
        kinds = tuple(spec.adverb_units or ("none",) * width)
    else:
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
    product = Product("examples", index, adverbs=width or len(kinds), source=spec.sources[0])
    c.define(loc, spec.name, product)


# ----------------------------------------------------------------------------------------------------
# Run
# ----------------------------------------------------------------------------------------------------
def _from_teacher(state: RunState, spec: DemonstrationsSpec, teacher_verb: str) -> ExampleSet:
    kinds = TEACHER_ADVERBS[teacher_verb]
    adverbs = state.adverbs_si(spec.adverbs or [], kinds)
    teacher = Demonstrator(state.robot)
    if spec.variability == "none":
        trajectories = teacher.ground_truth(teacher_verb, adverbs, rate_hz=spec.rate_hz)
    else:
        trajectories = teacher.demonstrate(teacher_verb, adverbs, seed=state.seed)
    return ExampleSet(trajectories, adverbs, kinds, "teacher", teacher=teacher_verb)


def _from_files(state: RunState, spec: DemonstrationsSpec, files: list[str]) -> ExampleSet:
    kinds = tuple(spec.adverb_units or ("none",) * len((spec.adverbs or [[]])[0]))
    adverbs = state.adverbs_si(spec.adverbs or [], kinds)
    trajectories = []
    for file in files:
        path = Path(file)
        traj = Trajectory.load(path)
        unknown = [n for n in traj.joint_names if n not in state.robot.joint_names]
        if unknown:
            raise KinesynthError(
                f"{path.name}: joints {unknown[:4]} are not joints of robot {state.robot.name!r}"
            )
        trajectories.append(traj)
    return ExampleSet(trajectories, adverbs, kinds, "files")


def _from_keyframes(state: RunState, spec: DemonstrationsSpec, items: list[ExampleSpec]) -> ExampleSet:
    kinds = tuple(spec.adverb_units or ("none",) * len(items[0].adverbs))
    adverbs = state.adverbs_si([list(e.adverbs) for e in items], kinds)
    motions = [state.keyframe_motion(e.keyframes, spec.interpolation) for e in items]
    trajectories = [m.sample(spec.rate_hz) for m in motions]
    keytimes = [np.asarray(m.times, dtype=float) for m in motions]
    return ExampleSet(trajectories, adverbs, kinds, "examples", keytimes=keytimes)


def run(state: RunState, spec: DemonstrationsSpec) -> dict[str, Any]:
    if spec.teacher is not None:
        examples = _from_teacher(state, spec, spec.teacher)
    elif spec.files is not None:
        examples = _from_files(state, spec, spec.files)
    else:
        examples = _from_keyframes(state, spec, spec.examples or [])
    examples.labels = [f"example {example_number(i)}" for i in range(len(examples.trajectories))]
    state.add_examples(spec.name, examples)
    return {
        "source": examples.source,
        "examples": len(examples.trajectories),
        "adverbs_si": examples.adverbs.tolist(),
        "adverb_kinds": list(examples.kinds),
        "samples": [t.n_samples for t in examples.trajectories],
        "durations_s": [t.duration for t in examples.trajectories],
    }


STEP = StepType("demonstrations", DemonstrationsSpec, check, run)
