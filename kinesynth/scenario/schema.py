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

The step types are the modules of :mod:`kinesynth.scenario.steps` (each its spec, cross-check and run
function; :data:`STEP_KINDS` lists them). Every product has a ``name``; inputs default to the latest
product of the right type.

Loading (:func:`load_scenario`) reports every problem as ``file:line: field.path: message``
(:mod:`kinesynth.scenario.yamlfile`), the message naming the bad value and what is allowed: YAML syntax
errors, duplicate keys, unknown keys, wrong types, bad units, unknown robots, paths that leave the
scenario's folder, references to names no earlier step makes, unknown joints and postures. Numbers are
converted to SI (rad, m, s) by the steps, at the edge, with :class:`~kinesynth.scenario.spec.Units`.
A ``sweep`` block makes one variant per point (:mod:`kinesynth.scenario.sweep`).
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Union

import yaml
from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
)
from pydantic_core import PydanticCustomError

from kinesynth.errors import KinesynthError
from kinesynth.robots import list_robots, load_robot
from kinesynth.scenario.checking import GOLDEN_KINDS, CheckContext
from kinesynth.scenario.layout import SCENARIO_SUFFIXES, golden_dir
from kinesynth.scenario.spec import (
    ANGLE_UNITS,
    LENGTH_UNITS,
    TIME_UNITS,
    Name,
    Spec,
    Tolerances,
    Units,
    base_folder,
    resolve_input,
)
from kinesynth.scenario.steps import STEP_KINDS, STEPS
from kinesynth.scenario.sweep import Variant, substitute, sweep_points
from kinesynth.scenario.yamlfile import (
    MAX_ERRORS,
    ScenarioError,
    Source,
    format_errors,
    read_bytes,
    read_yaml,
)

__all__ = [
    "ANGLE_UNITS",
    "LENGTH_UNITS",
    "SCENARIO_SUFFIXES",
    "STEP_KINDS",
    "TIME_UNITS",
    "Scenario",
    "ScenarioError",
    "ScenarioFile",
    "Units",
    "Variant",
    "cross_check",
    "load_scenario",
]


def _wrapper(kind: str, spec: type[Spec]) -> type[Spec]:
    """The one-key mapping ``{kind: spec}`` of a step in the YAML list (an empty mapping: defaults)."""

    def empty_is_defaults(cls: type, value: Any) -> Any:
        return {} if value is None else value

    namespace = {
        "__annotations__": {kind: spec},
        "_empty": field_validator(kind, mode="before")(classmethod(empty_is_defaults)),
        "__module__": __name__,
    }
    return type(f"{spec.__name__.removesuffix('Spec')}Step", (Spec,), namespace)


STEP_MODELS = {kind: _wrapper(kind, step.spec) for kind, step in STEPS.items()}


def _step_kind(value: Any) -> str | None:
    if isinstance(value, dict) and len(value) == 1:
        key = next(iter(value))
        if key in STEPS:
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
        if value in list_robots():
            return value
        if value.lower().endswith(".urdf"):
            return str(resolve_input(base_folder(info), value))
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
# Loading
# ----------------------------------------------------------------------------------------------------
@dataclass
class ScenarioFile:
    """A loaded scenario: its path, name (the file's stem), YAML tree and one model per sweep variant.

    ``raw``: the file's contents as read; ``base``: the folder its relative input paths start from
    (the file's folder, unless the file was loaded from its contents elsewhere).
    """

    path: Path
    name: str
    root: yaml.Node
    data: dict
    variants: list[tuple[Variant, Scenario]]
    raw: bytes = b""
    base: Path | None = None

    @property
    def input_folder(self) -> Path:
        return self.path.parent if self.base is None else self.base

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def golden_dir(self) -> Path:
        return golden_dir(self.path)

    @property
    def has_sweep(self) -> bool:
        return len(self.variants) > 1 or bool(self.variants[0][0].id)

    @property
    def source(self) -> Source:
        return Source(self.path, self.root)

    def problem(self, loc: Sequence[Any], message: str, key: bool = False) -> str:
        return self.source.problem(loc, message, key)


def cross_check(source: Source, model: Scenario) -> list[str]:
    """Every problem of ``model`` (a variant of the file ``source``) that needs the robot or the step list."""
    try:
        robot = load_robot(model.robot)
    except KinesynthError as err:
        context = CheckContext(source, model.robot, None)
        context.add(("robot",), f"cannot load robot {model.robot!r}: {err}")
        return context.problems
    context = CheckContext(source, model.robot, robot)
    for index, (kind, spec) in enumerate(model.step_specs):
        STEPS[kind].check(context, ("steps", index, kind), index, spec)
    for i, name in enumerate(model.golden or []):
        product = context.products.get(name)
        if product is None or product.kind not in GOLDEN_KINDS:
            known = [n for n, p in context.products.items() if p.kind in GOLDEN_KINDS]
            context.add(
                ("golden", i),
                f"no trajectory named {name!r} (nor a path); trajectories and paths: {', '.join(known) or 'none'}",
            )
    return context.problems


def _variant_model(source: Source, data: dict, variant: Variant, points: int, base: Path) -> Scenario:
    unknown: list[tuple[tuple, str]] = []
    resolved = substitute(data, variant.values, (), unknown) if variant.values or "${" in str(data) else data
    if variant.values:
        resolved["sweep"] = data.get("sweep")
    if unknown:
        names = ", ".join(variant.values) or "none (this scenario has no sweep)"
        raise ScenarioError(
            [
                source.problem(loc, f"unknown sweep variable {name!r}; sweep variables: {names}")
                for loc, name in unknown[:MAX_ERRORS]
            ]
        )
    try:
        return Scenario.model_validate(resolved, context={"base": base})
    except ValidationError as err:
        where = f"(sweep point {variant.label}) " if variant.values and points > 1 else ""
        lines = format_errors(source, err.errors(include_url=False), STEP_KINDS, where)
        extra = len(lines) - MAX_ERRORS
        raise ScenarioError(
            lines[:MAX_ERRORS] + ([f"{source.path}: ... and {extra} more"] if extra > 0 else [])
        ) from None


def load_scenario(
    path: str | os.PathLike[str],
    check_robot: bool = True,
    raw: bytes | None = None,
    base: str | os.PathLike[str] | None = None,
) -> ScenarioFile:
    """Read, validate and cross-check a scenario file; raise ScenarioError listing its problems.

    ``check_robot``: also load the robot and check joint and posture names, references between steps,
    adverb counts and output files (the checks the steps' run functions rely on).
    ``raw``: the file's contents, when they come from elsewhere (``path`` then names the file in
    messages); ``base``: the folder the file's relative input paths start from (default: its folder).
    """
    file = Path(path)
    raw = read_bytes(file) if raw is None else raw
    folder = file.parent if base is None else Path(base)
    data, root = read_yaml(file, raw)
    source = Source(file, root)
    variants = sweep_points(source, data.get("sweep"))
    models = [(v, _variant_model(source, data, v, len(variants), folder)) for v in variants]
    scenario = ScenarioFile(file, file.stem, root, data, models, raw, None if base is None else folder)
    if check_robot:
        for variant, model in models:
            problems = cross_check(source, model)
            if problems:
                if len(models) > 1:
                    problems = [f"{p} (sweep point {variant.label})" for p in problems]
                raise ScenarioError(problems[:MAX_ERRORS])
    return scenario
