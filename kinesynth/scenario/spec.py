"""The building blocks of the scenario schema (pydantic): the strict base model, units, tolerances,
keyframes, names and file paths.

Every step's spec (:mod:`kinesynth.scenario.steps`) is a :class:`Spec`: strict types, no unknown keys
(an unknown key is named with the keys allowed and the closest one). A step that makes a product names
it with ``name`` (:class:`NamedSpec`). Numbers in a scenario are in the units of its ``units`` block;
:class:`Units` converts them to SI (rad, m, s) at the edge, in the steps' run functions.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, ClassVar, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationInfo, model_validator
from pydantic_core import PydanticCustomError

__all__ = [
    "ANGLE_UNITS",
    "LENGTH_UNITS",
    "TIME_UNITS",
    "FiniteFloat",
    "InputFile",
    "Interpolation",
    "KeyframeSpec",
    "Keyframes",
    "Name",
    "NamedSpec",
    "NonNegativeFloat",
    "PositiveFloat",
    "Spec",
    "Tolerances",
    "Units",
    "check_output",
    "resolve_input",
]

ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
TIME_UNITS = {"s": 1.0, "ms": 0.001, "min": 60.0}

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.\-]*$", max_length=80)]
Interpolation = Literal["linear", "cubic", "minimum_jerk"]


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


class NamedSpec(Spec):
    """A step that makes a product (an example set, a verb, a trajectory, a keyframe motion): its name."""

    name: Name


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

    def unit(self, kind: str) -> str:
        """The scenario's unit for a kind ``length``/``angle``/``time`` ("" for ``none``)."""
        return {"length": self.length, "angle": self.angle, "time": self.time}.get(kind, "")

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


class KeyframeSpec(Spec):
    """A keyframe: a named posture with some joints set (absolute) or offset, at a time."""

    time: NonNegativeFloat  #: units.time
    posture: str | None = None  #: a named posture of the robot (default: its standing/rest/neutral posture)
    set: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> value (units.angle / units.length)
    add: dict[str, FiniteFloat] = Field(default_factory=dict)  #: joint -> offset from the posture


Keyframes = Annotated[list[KeyframeSpec], Field(min_length=2)]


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


def base_folder(info: ValidationInfo) -> Path:
    """The scenario's folder, from the validation context (``{"base": folder}``; default: cwd)."""
    base = (info.context or {}).get("base")
    return Path(base) if base else Path.cwd()


def _input_file(value: str, info: ValidationInfo) -> str:
    return str(resolve_input(base_folder(info), value))


#: a file the scenario reads: relative to its folder and inside it (resolved to an absolute path)
InputFile = Annotated[str, AfterValidator(_input_file)]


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
