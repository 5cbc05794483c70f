"""The scenario schema: a YAML file that describes a kinesynth pipeline, checked with pydantic.

A scenario names a robot, the units its numbers are written in, a seed, regression tolerances and a
list of steps; each step is a mapping with one key, the step type::

    robot: isac_arm
    units: {angle: deg, length: in, time: s}
    seed: 0
    tolerances: {position: 1.0e-4}        # deg here: max |deviation| from the golden trajectories
    steps:
      - demonstrations: {teacher: reach, adverbs: [[9, 30, 65], [4, 40, 69]]}
      - fit_verb: {num_points: 200}
      - generate: {name: reach, adverbs: [7, 35, 67]}
      - time: {name: reach_timed}
      - plot: {kind: examples, file: reach.png}
      - animate: {file: reach.html}

Step types and what they make (every product has a ``name``; inputs default to the latest product of
the right type): ``demonstrations`` (an example set), ``fit_verb`` (a verb), ``generate``,
``keyframes``, ``edit_posture``, ``project``, ``time`` (trajectories; ``keyframes`` and
``edit_posture`` also make a keyframe motion), and the outputs ``export``, ``plot``, ``animate``.

Loading (:func:`load_scenario`) reports every problem as ``file:line: field.path: message``, the
message naming the bad value and what is allowed: YAML syntax errors, duplicate keys, unknown keys,
wrong types, bad units, unknown robots, paths that leave the scenario's folder, references to names
no earlier step makes, unknown joints and postures. Numbers are converted to SI (rad, m, s) by the
runner, at the edge, with :class:`Units`.

A ``sweep`` block (``{variable: [values...]}``) makes one variant per point of the grid of its
values; ``${variable}`` in any string of the file is replaced by the point's value (the whole string
``"${variable}"`` by the value itself, keeping its type).
"""

from __future__ import annotations

import difflib
import itertools
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, ClassVar, Literal, Union

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from kinesynth.errors import InvalidInputError

__all__ = [
    "ANGLE_UNITS",
    "LENGTH_UNITS",
    "STEP_KINDS",
    "TIME_UNITS",
    "Scenario",
    "ScenarioError",
    "ScenarioFile",
    "Units",
    "Variant",
    "load_scenario",
]

ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
TIME_UNITS = {"s": 1.0, "ms": 0.001, "min": 60.0}
#: kinds of adverb a demonstration set can declare (``none``: a count or any unitless number)
ADVERB_KINDS = ("length", "angle", "time", "none")
#: the simulated teacher's verbs and the kind of each of their adverbs (thesis ch. IV)
TEACHER_ADVERBS = {
    "reach": ("length", "length", "angle"),
    "return": ("length", "length", "angle"),
    "handshake": ("angle",),
    "bicep_curl": ("none",),
}
MAX_SWEEP_POINTS = 1000
MAX_ERRORS = 8
SCENARIO_SUFFIXES = (".yaml", ".yml")
_VARIABLE = re.compile(r"\$\{([^}]*)\}")


class ScenarioError(InvalidInputError):
    """A scenario file is malformed; ``problems`` holds one ``file:line: path: message`` per problem."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


# ----------------------------------------------------------------------------------------------------
# Units
# ----------------------------------------------------------------------------------------------------
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.\-]*$", max_length=80)]


class Spec(BaseModel):
    """Base of every schema model: strict types, no unknown keys (named with the keys allowed)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = list(cls.model_fields)
            for key in data:
                if key not in allowed:
                    close = difflib.get_close_matches(str(key), allowed, n=1)
                    raise PydanticCustomError(
                        "unknown_key",
                        "unknown key {key}{hint}; allowed keys: {allowed}",
                        {
                            "key": repr(key),
                            "hint": f" (did you mean {close[0]!r}?)" if close else "",
                            "allowed": ", ".join(allowed),
                        },
                    )
        return data


class Units(Spec):
    """The units a scenario's numbers are written in; everything inside kinesynth is SI."""

    angle: Literal["rad", "deg"] = "rad"
    length: Literal["m", "cm", "mm", "in", "ft"] = "m"
    time: Literal["s", "ms", "min"] = "s"

    def to_angle(self, value: float) -> float:
        return float(value) * ANGLE_UNITS[self.angle]

    def to_length(self, value: float) -> float:
        return float(value) * LENGTH_UNITS[self.length]

    def to_time(self, value: float) -> float:
        return float(value) * TIME_UNITS[self.time]

    def convert(self, kind: str, value: float) -> float:
        """``value`` of kind ``length``/``angle``/``time``/``none`` in SI."""
        if kind == "length":
            return self.to_length(value)
        if kind == "angle":
            return self.to_angle(value)
        if kind == "time":
            return self.to_time(value)
        return float(value)

    def joint(self, prismatic: bool, value: float) -> float:
        """A joint coordinate in SI: a length for a prismatic joint, else an angle."""
        return self.to_length(value) if prismatic else self.to_angle(value)


class Tolerances(Spec):
    """How far a regenerated trajectory may be from its golden one (scenario units)."""

    #: max |deviation| over samples and joints (units.angle; default 1e-6 rad)
    position: PositiveFloat | None = None
    #: RMS deviation of each joint (units.angle; default: ``position``)
    rms: PositiveFloat | None = None
    #: max |deviation| of the sample times (units.time; default 1e-6 s)
    time: PositiveFloat | None = None

    DEFAULT_POSITION: ClassVar[float] = 1e-6
    DEFAULT_TIME: ClassVar[float] = 1e-6

    def si(self, units: Units) -> tuple[float, float, float]:
        """(position rad, rms rad, time s)."""
        position = self.DEFAULT_POSITION if self.position is None else units.to_angle(self.position)
        rms = position if self.rms is None else units.to_angle(self.rms)
        time = self.DEFAULT_TIME if self.time is None else units.to_time(self.time)
        return position, rms, time


# ----------------------------------------------------------------------------------------------------
# Steps
# ----------------------------------------------------------------------------------------------------
class KeyframeSpec(Spec):
    """A keyframe: a named posture with some joints set (absolute) or offset, at a time."""

    time: NonNegativeFloat  #: units.time
    posture: str | None = None  #: a named posture of the robot (default: its standing/rest/neutral posture)
    set: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> value (units.angle / units.length)
    add: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> offset from the posture


Keyframes = Annotated[list[KeyframeSpec], Field(min_length=2)]
Interpolation = Literal["linear", "cubic", "minimum_jerk"]


class ExampleSpec(Spec):
    """One demonstration given as keyframes, labelled by its adverbs."""

    adverbs: list[FiniteFloat] = Field(min_length=1)
    keyframes: Keyframes


def _input_file(value: str, info: ValidationInfo) -> str:
    base = (info.context or {}).get("base")
    return str(resolve_input(Path(base) if base else Path.cwd(), value))


#: a file the scenario reads: relative to its folder and inside it (resolved to an absolute path)
InputFile = Annotated[str, AfterValidator(_input_file)]


class DemonstrationsSpec(Spec):
    """An example set: from the simulated teacher, from trajectory files, or from keyframes."""

    STEP: ClassVar[str] = "demonstrations"
    name: Name = "examples"
    teacher: Literal["reach", "return", "handshake", "bicep_curl"] | None = None
    files: list[InputFile] | None = None  #: trajectory files (.csv, .json, .npz) relative to the scenario
    examples: list[ExampleSpec] | None = None
    adverbs: list[list[FiniteFloat]] | None = None  #: one row per example (teacher, files)
    adverb_units: list[Literal["length", "angle", "time", "none"]] | None = None  #: files, examples
    variability: Literal["human", "none"] = "human"  #: teacher: human-like variability or the ground truth
    rate_hz: PositiveFloat = 100.0  #: teacher with variability none; examples (keyframes) sampling rate
    interpolation: Interpolation = "minimum_jerk"  #: examples

    @model_validator(mode="after")
    def _one_source(self) -> DemonstrationsSpec:
        sources = [key for key in ("teacher", "files", "examples") if getattr(self, key) is not None]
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


class SegmentationSpec(Spec):
    min_separation: NonNegativeFloat | None = None  #: units.time
    prominence: NonNegativeFloat | None = None  #: fraction of the centroid signal's range
    min_prominence: NonNegativeFloat | None = None  #: units.length


class FitVerbSpec(Spec):
    STEP: ClassVar[str] = "fit_verb"
    name: Name = "verb"
    examples: Name | None = None  #: an example set (default: the latest)
    mode: Literal["thesis", "augmented"] = "thesis"
    kernel: Literal["gaussian", "bspline", "thin_plate"] = "gaussian"
    num_points: int = Field(200, ge=2, le=100_000)
    width: PositiveFloat | None = None
    smoothing: NonNegativeFloat = 0.0
    scale: Literal["range", "none"] = "range"
    keytimes: Literal["centroid", "keyframes"] = "centroid"  #: keyframes: the examples' keyframe times
    chain: list[str] | None = None  #: frames whose origins make the kinematic centroid
    segmentation: SegmentationSpec | None = None


class GenerateSpec(Spec):
    STEP: ClassVar[str] = "generate"
    name: Name = "generated"
    verb: Name | None = None  #: default: the latest verb
    adverbs: list[FiniteFloat] = Field(min_length=1)  #: in the example set's adverb units
    rate_hz: PositiveFloat = 100.0
    duration: PositiveFloat | None = None  #: units.time; default: the duration the adverbs give
    truth: bool = False  #: teacher examples: also make ``<name>_truth``, the teacher's noise-free motion


class KeyframesSpec(Spec):
    STEP: ClassVar[str] = "keyframes"
    name: Name = "keyframes"
    interpolation: Interpolation = "minimum_jerk"
    rate_hz: PositiveFloat = 100.0
    keyframes: Keyframes


class EditSpec(Spec):
    keyframe: int = Field(ge=0)  #: index of the keyframe to edit
    set: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> value of the edited posture
    add: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> change (the edit's delta)


class EditPostureSpec(Spec):
    """Posture edits of a keyframe motion through ``apply_edit`` (projection onto the feasible set)."""

    STEP: ClassVar[str] = "edit_posture"
    name: Name = "edited"
    motion: Name | None = None  #: a keyframe motion (default: the latest)
    edits: list[EditSpec] = Field(min_length=1)
    margin: NonNegativeFloat = 0.01  #: units.length
    fixed_frames: list[str] = Field(default_factory=list)  #: frame names; "feet" for the robot's soles
    balance: bool = False


class ProjectSpec(Spec):
    STEP: ClassVar[str] = "project"
    name: Name = "projected"
    input: Name | None = None
    margin: NonNegativeFloat = 0.01  #: units.length
    smoothness: NonNegativeFloat | None = None


class TimeSpec(Spec):
    STEP: ClassVar[str] = "time"
    name: Name = "timed"
    input: Name | None = None
    mode: Literal["time_optimal", "keep_timing"] = "time_optimal"
    velocity_scale: Annotated[float, Field(gt=0, le=1)] = 1.0
    acceleration_scale: Annotated[float, Field(gt=0, le=1)] = 1.0
    torque: bool = False
    effort_scale: Annotated[float, Field(gt=0, le=1)] = 1.0
    rate_hz: PositiveFloat = 100.0
    fallback: Literal["none", "scale"] = "none"
    grid_points: int | None = Field(None, ge=2, le=50_000)
    max_jerk: PositiveFloat | None = None  #: units.angle / units.time³


EXPORT_FORMATS = {"csv": ".csv", "json": ".json", "npz": ".npz", "joint_trajectory": ".json"}


class ExportSpec(Spec):
    STEP: ClassVar[str] = "export"
    trajectory: Name | None = None
    file: str  #: relative to the results folder
    format: Literal["csv", "json", "npz", "joint_trajectory"] | None = None  #: default: from the suffix


class PlotSpec(Spec):
    STEP: ClassVar[str] = "plot"
    file: str  #: a .png, relative to the results folder
    kind: Literal["joints", "examples", "centroid"] = "joints"
    trajectories: list[Name] | None = None  #: default: the latest trajectory
    examples: Name | None = None  #: kinds examples and centroid (default: the latest example set)
    joints: list[str] | None = None  #: default: the joints that move
    title: str | None = None


class AnimateSpec(Spec):
    STEP: ClassVar[str] = "animate"
    file: str  #: a .html, relative to the results folder
    trajectory: Name | None = None
    fps: Annotated[float, Field(gt=0, le=120)] = 30.0
    geometry: Literal["visual", "collision"] = "visual"
    posture: str | None = None  #: named posture for joints the trajectory lacks
    repeat: bool = True
    title: str | None = None


SPECS: dict[str, type[Spec]] = {
    cls.STEP: cls  # type: ignore[attr-defined]
    for cls in (
        DemonstrationsSpec,
        FitVerbSpec,
        GenerateSpec,
        KeyframesSpec,
        EditPostureSpec,
        ProjectSpec,
        TimeSpec,
        ExportSpec,
        PlotSpec,
        AnimateSpec,
    )
}
STEP_KINDS = tuple(SPECS)


def _wrapper(kind: str, spec: type[Spec]) -> type[Spec]:
    """The one-key mapping ``{kind: spec}`` of a step in the YAML list."""

    def empty_is_defaults(cls: type, value: Any) -> Any:
        return {} if value is None else value

    namespace = {
        "__annotations__": {kind: spec},
        "_empty": field_validator(kind, mode="before")(classmethod(empty_is_defaults)),
        "__module__": __name__,
    }
    return type(f"{spec.__name__[:-4]}Step", (Spec,), namespace)


STEP_MODELS = {kind: _wrapper(kind, spec) for kind, spec in SPECS.items()}


def _step_kind(value: Any) -> str | None:
    if isinstance(value, dict) and len(value) == 1:
        key = next(iter(value))
        if key in SPECS:
            return key
    if isinstance(value, BaseModel):
        return next(iter(type(value).model_fields))
    return None


Step = Annotated[
    Union[tuple(Annotated[model, Tag(kind)] for kind, model in STEP_MODELS.items())],  # noqa: UP007
    Discriminator(_step_kind, custom_error_type="unknown_step", custom_error_message="not a step"),
]


class Scenario(Spec):
    """A whole scenario file."""

    description: str | None = None
    robot: str
    units: Units = Field(default_factory=Units)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    tolerances: Tolerances = Field(default_factory=Tolerances)
    golden: list[Name] | None = None  #: trajectories compared by ``check`` (default: every product)
    sweep: dict[str, list[Any]] | None = None
    steps: list[Step] = Field(min_length=1)

    @field_validator("robot")
    @classmethod
    def _robot(cls, value: str, info: ValidationInfo) -> str:
        from kinesynth.robots import list_robots

        if value in list_robots():
            return value
        if value.lower().endswith(".urdf"):
            base = (info.context or {}).get("base")
            return str(resolve_input(Path(base) if base else Path.cwd(), value))
        close = difflib.get_close_matches(value, list_robots(), n=1)
        raise PydanticCustomError(
            "unknown_robot",
            "unknown robot {robot}{hint}; built-in robots: {names}, or the path of a .urdf file",
            {
                "robot": repr(value),
                "hint": f" (did you mean {close[0]!r}?)" if close else "",
                "names": ", ".join(list_robots()),
            },
        )

    @property
    def step_specs(self) -> list[tuple[str, Spec]]:
        """(kind, spec) of every step."""
        out = []
        for step in self.steps:
            kind = next(iter(type(step).model_fields))
            out.append((kind, getattr(step, kind)))
        return out


# ----------------------------------------------------------------------------------------------------
# Paths
# ----------------------------------------------------------------------------------------------------
def resolve_input(base: Path, value: str) -> Path:
    """An input file named in a scenario: relative to its folder ``base`` and inside it."""
    if not value.strip():
        raise PydanticCustomError("bad_path", "empty path; give a file relative to the scenario's folder", {})
    path = Path(value)
    if path.is_absolute():
        raise PydanticCustomError(
            "path_outside",
            "absolute path {path}: paths in a scenario are relative to its folder and stay inside it",
            {"path": repr(value)},
        )
    folder = base.resolve()
    full = (folder / path).resolve()
    if not full.is_relative_to(folder):
        raise PydanticCustomError(
            "path_outside",
            "path {path} leaves the scenario's folder {folder}; paths must stay inside it",
            {"path": repr(value), "folder": str(base)},
        )
    if not full.is_file():
        raise PydanticCustomError(
            "path_missing",
            "no file {path} in the scenario's folder {folder}",
            {"path": repr(value), "folder": str(base)},
        )
    return full


def check_output(value: str, suffixes: Sequence[str]) -> str:
    """An output file name: relative to the results folder, inside it, with one of ``suffixes``."""
    text = value.replace("\\", "/")
    path = PurePosixPath(text)
    if not text.strip() or text.endswith("/"):
        raise ValueError(f"{value!r} is not a file name; give a file relative to the results folder")
    if path.is_absolute() or re.match(r"^[A-Za-z]:", text):
        raise ValueError(f"absolute path {value!r}: output files are relative to the results folder")
    normal = os.path.normpath(text)
    if normal == ".." or normal.startswith("../"):
        raise ValueError(f"path {value!r} leaves the results folder; output files must stay inside it")
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"file {value!r} must end in {' or '.join(suffixes)}")
    return normal


# ----------------------------------------------------------------------------------------------------
# YAML with line numbers
# ----------------------------------------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-6`` (no dot) as a float, as YAML 1.2 does."""


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+][0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _line(node: yaml.Node | None) -> int:
    return 1 if node is None else node.start_mark.line + 1


def _duplicates(node: yaml.Node, path: tuple) -> Iterable[tuple[yaml.Node, tuple, str]]:
    """Keys that appear twice in a mapping (YAML would silently keep the last)."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else None
            if name is not None and name in seen:
                yield key, (*path, name), f"duplicate key {name!r} (first on line {seen[name]})"
            elif name is not None:
                seen[name] = _line(key)
            yield from _duplicates(value, (*path, name))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            yield from _duplicates(item, (*path, i))


def read_yaml(path: Path) -> tuple[Any, yaml.Node]:
    """The data and the node tree (with line marks) of one YAML document; ScenarioError on bad input."""
    shown = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError([f"{shown}: no such scenario file"]) from None
    except IsADirectoryError:
        raise ScenarioError([f"{shown}: is a folder, not a scenario file"]) from None
    except UnicodeDecodeError as err:
        line = err.object[: err.start].count(b"\n") + 1
        raise ScenarioError([f"{shown}:{line}: not UTF-8 text ({err.reason} at byte {err.start})"]) from None
    except OSError as err:
        raise ScenarioError([f"{shown}: cannot read: {err.strerror or err}"]) from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise ScenarioError(
                [f"{shown}:1: empty scenario; expected a mapping with at least 'robot' and 'steps'"]
            )
        problems = [f"{shown}:{_line(k)}: {_dotted(p)}: {m}" for k, p, m in _duplicates(node, ())]
        if problems:
            raise ScenarioError(problems[:MAX_ERRORS])
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"{mark.line + 1}:{mark.column + 1}" if mark else "1"
        problem = err.problem or str(err)
        context = f" ({err.context})" if err.context else ""
        raise ScenarioError([f"{shown}:{where}: YAML syntax error: {problem}{context}"]) from None
    except yaml.YAMLError as err:
        raise ScenarioError([f"{shown}: YAML error: {err}"]) from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise ScenarioError(
            [
                f"{shown}:{_line(node)}: a scenario is a mapping with keys such as 'robot' and 'steps', "
                f"got a {_type_name(data)}"
            ]
        )
    return data, node


def _type_name(value: Any) -> str:
    return {list: "list", str: "string", int: "integer", float: "number", bool: "boolean"}.get(
        type(value), type(value).__name__
    )


def _dotted(loc: Sequence[Any]) -> str:
    """``steps[2].generate.rate_hz`` for the location ('steps', 2, 'generate', 'rate_hz')."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def normalise_loc(loc: Sequence[Any]) -> tuple:
    """A pydantic error location without the tags of the step union (('steps', 2, 'time', 'time', x)
    becomes ('steps', 2, 'time', x))."""
    out: list[Any] = []
    i = 0
    loc = list(loc)
    while i < len(loc):
        part = loc[i]
        if (
            isinstance(part, str)
            and part in SPECS
            and i + 1 < len(loc)
            and loc[i + 1] == part
            and out
            and isinstance(out[-1], int)
        ):
            i += 1
            continue
        out.append(part)
        i += 1
    return tuple(out)


def node_at(root: yaml.Node, loc: Sequence[Any], key: bool = False) -> yaml.Node:
    """The deepest YAML node along ``loc`` (the key node of the last part when ``key``)."""
    node = root
    for depth, part in enumerate(loc):
        last = depth == len(loc) - 1
        if isinstance(node, yaml.MappingNode):
            match = next(
                ((k, v) for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == str(part)),
                None,
            )
            if match is None:
                return node
            node = match[0] if (key and last) else match[1]
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
            node = node.value[part]
        else:
            return node
    return node


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _message(error: dict) -> tuple[tuple, str, bool]:
    """(location, message, whether the location names a key) of one pydantic error."""
    loc = normalise_loc(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "unknown_key":
        return (*loc, ctx["key"][1:-1] if isinstance(ctx["key"], str) else ctx["key"]), error["msg"], True
    if kind == "missing":
        return loc, f"missing required key {loc[-1]!r}", False
    if kind == "unknown_step":
        steps = ", ".join(STEP_KINDS)
        if isinstance(value, dict) and len(value) == 1:
            name = next(iter(value))
            close = difflib.get_close_matches(str(name), STEP_KINDS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            return loc, f"unknown step type {name!r}{hint}; step types: {steps}", False
        if isinstance(value, dict):
            return (
                loc,
                (
                    f"a step is a mapping with one key, the step type, got keys {list(value)}; step types: {steps} "
                    "(check the indentation of the step's fields)"
                ),
                False,
            )
        return loc, f"a step is a mapping with one key, the step type ({steps}); got {_shown(value)}", False
    message = re.sub(r" or instance of \w+", " (a mapping)", error["msg"])
    message = message[0].lower() + message[1:] if message else message
    if (
        kind.endswith("_type")
        or kind in ("literal_error", "string_pattern_mismatch")
        or kind.startswith(("greater", "less", "too_", "finite", "int_", "float_"))
    ):
        message = f"{message}, got {_shown(value)}"
    if kind == "string_pattern_mismatch":
        message = (
            f"names use letters, digits, '_', '-' and '.', starting with a letter or '_', got {_shown(value)}"
        )
    return loc, message, False


def format_errors(path: Path, root: yaml.Node, errors: Iterable[dict], prefix: str = "") -> list[str]:
    lines = []
    for error in errors:
        loc, message, is_key = _message(error)
        node = node_at(root, loc, key=is_key)
        lines.append(f"{path}:{_line(node)}: {_dotted(loc)}: {prefix}{message}")
    return lines


# ----------------------------------------------------------------------------------------------------
# Sweeps
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One point of a scenario's sweep (``id`` is "" for a scenario without a sweep)."""

    id: str
    values: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items())


def _scalar(value: Any) -> bool:
    return isinstance(value, str | int | float | bool) and not (
        isinstance(value, float) and not math.isfinite(value)
    )


def _sweep_points(path: Path, root: yaml.Node, sweep: Any) -> list[Variant]:
    if sweep is None:
        return [Variant("")]
    problems = []
    if not isinstance(sweep, dict) or not sweep:
        problems.append(
            f"{path}:{_line(node_at(root, ('sweep',)))}: sweep: a mapping of variable names to lists of values, "
            f"got {_shown(sweep)}"
        )
    else:
        for name, values in sweep.items():
            where = f"{path}:{_line(node_at(root, ('sweep', name)))}: sweep.{name}"
            if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
                problems.append(
                    f"{where}: variable names are identifiers (letters, digits, '_'), got {name!r}"
                )
            elif not isinstance(values, list) or not values:
                problems.append(f"{where}: a non-empty list of values, got {_shown(values)}")
            elif not all(_scalar(v) for v in values):
                bad = next(v for v in values if not _scalar(v))
                problems.append(f"{where}: values are numbers, strings or booleans, got {_shown(bad)}")
            elif len({repr(v) for v in values}) != len(values):
                problems.append(f"{where}: values must be distinct, got {_shown(values)}")
    if problems:
        raise ScenarioError(problems)
    names = list(sweep)
    grid = list(itertools.product(*(sweep[n] for n in names)))
    if len(grid) > MAX_SWEEP_POINTS:
        raise ScenarioError(
            [
                f"{path}:{_line(node_at(root, ('sweep',)))}: sweep: {len(grid)} points, more than {MAX_SWEEP_POINTS}"
            ]
        )
    variants = []
    for point in grid:
        values = dict(zip(names, point, strict=True))
        ident = "_".join(f"{n}-{_slug(v)}" for n, v in values.items())
        variants.append(Variant(ident, values))
    return variants


def _slug(value: Any) -> str:
    text = str(value).replace("-", "m") if isinstance(value, int | float) else str(value)
    return re.sub(r"[^A-Za-z0-9.]+", "", text) or "x"


def _substitute(value: Any, values: dict[str, Any], loc: tuple, unknown: list[tuple[tuple, str]]) -> Any:
    if isinstance(value, dict):
        return {
            k: _substitute(v, values, (*loc, k), unknown) for k, v in value.items() if k != "sweep" or loc
        }
    if isinstance(value, list):
        return [_substitute(v, values, (*loc, i), unknown) for i, v in enumerate(value)]
    if isinstance(value, str) and "${" in value:
        for name in _VARIABLE.findall(value):
            if name not in values:
                unknown.append((loc, name))
                return value
        whole = _VARIABLE.fullmatch(value)
        if whole:
            return values[whole.group(1)]
        return _VARIABLE.sub(lambda m: str(values[m.group(1)]), value)
    return value


# ----------------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------------
@dataclass
class ScenarioFile:
    """A loaded scenario: its path, name (the file's stem), YAML tree and one model per sweep variant."""

    path: Path
    name: str
    root: yaml.Node
    data: dict
    variants: list[tuple[Variant, Scenario]]

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def golden_dir(self) -> Path:
        return self.folder / "golden" / self.name

    @property
    def has_sweep(self) -> bool:
        return len(self.variants) > 1 or bool(self.variants[0][0].id)

    def problem(self, loc: Sequence[Any], message: str, key: bool = False) -> str:
        return f"{self.path}:{_line(node_at(self.root, loc, key))}: {_dotted(loc)}: {message}"


def load_scenario(path: str | os.PathLike[str], check_robot: bool = True) -> ScenarioFile:
    """Read, validate and cross-check a scenario file; raise ScenarioError listing its problems.

    ``check_robot``: also load the robot and check joint and posture names, references between steps,
    adverb counts and output files (the checks :mod:`kinesynth.scenario.runner` relies on).
    """
    file = Path(path)
    data, root = read_yaml(file)
    variants = _sweep_points(file, root, data.get("sweep"))
    models: list[tuple[Variant, Scenario]] = []
    for variant in variants:
        unknown: list[tuple[tuple, str]] = []
        resolved = (
            _substitute(data, variant.values, (), unknown) if variant.values or "${" in str(data) else data
        )
        if variant.values:
            resolved["sweep"] = data.get("sweep")
        if unknown:
            names = ", ".join(variant.values) or "none (this scenario has no sweep)"
            raise ScenarioError(
                [
                    f"{file}:{_line(node_at(root, loc))}: {_dotted(loc)}: unknown sweep variable {name!r}; "
                    f"sweep variables: {names}"
                    for loc, name in unknown[:MAX_ERRORS]
                ]
            )
        try:
            model = Scenario.model_validate(resolved, context={"base": file.parent})
        except ValidationError as err:
            where = f"(sweep point {variant.label}) " if variant.values and len(variants) > 1 else ""
            lines = format_errors(file, root, err.errors(include_url=False), where)
            extra = len(lines) - MAX_ERRORS
            raise ScenarioError(
                lines[:MAX_ERRORS] + ([f"{file}: ... and {extra} more"] if extra > 0 else [])
            ) from None
        models.append((variant, model))
    scenario = ScenarioFile(file, file.stem, root, data, models)
    if check_robot:
        from kinesynth.scenario.checks import cross_check

        for variant, model in models:
            problems = cross_check(scenario, model)
            if problems:
                if len(models) > 1:
                    problems = [f"{p} (sweep point {variant.label})" for p in problems]
                raise ScenarioError(problems[:MAX_ERRORS])
    return scenario
