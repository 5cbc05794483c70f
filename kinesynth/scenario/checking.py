"""What the steps' cross-checks share: the products made so far, the robot and the problems found.

The schema checks types and values one field at a time; a step's ``check`` function
(:mod:`kinesynth.scenario.steps`) checks what needs the robot or the steps before it, with a
:class:`CheckContext`: joint, posture and frame names (:meth:`~CheckContext.joint`,
:meth:`~CheckContext.posture`, :meth:`~CheckContext.frame`), references to the product of an earlier
step (:meth:`~CheckContext.ref`), new product names (:meth:`~CheckContext.define`) and output files
(:meth:`~CheckContext.output`). Each problem names the YAML line of the offending field.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from kinesynth.robots import Robot
from kinesynth.scenario.layout import RESERVED_FILES, TRAJECTORY_FOLDER
from kinesynth.scenario.spec import KeyframeSpec, check_output
from kinesynth.scenario.yamlfile import Source

__all__ = ["GOLDEN_KINDS", "TRAJECTORY_KINDS", "CheckContext", "Product", "ProductKind"]

#: "motion": a keyframe motion and its sampled trajectory; "path": a trajectory over named coordinates
#: that are not the robot's joints (with figures, :mod:`kinesynth.scenario.figures`)
ProductKind = Literal["examples", "verb", "trajectory", "motion", "path"]
#: the product kinds a step that reads a trajectory accepts
TRAJECTORY_KINDS: tuple[ProductKind, ...] = ("trajectory", "motion")
#: the product kinds ``check`` compares with goldens (the scenario's ``golden`` list names them)
GOLDEN_KINDS: tuple[ProductKind, ...] = (*TRAJECTORY_KINDS, "path")


@dataclass
class Product:
    """What a step makes, as far as the later steps' checks need to know."""

    kind: ProductKind
    step: int
    adverbs: int = 0  #: example sets and verbs: number of adverbs
    source: str = ""  #: example sets and verbs: teacher / files / examples
    keyframes: int = 0  #: motions: number of keyframes


@dataclass
class CheckContext:
    """The state of the cross-checks of one scenario variant, step by step."""

    source: Source
    robot_name: str
    robot: Robot | None
    problems: list[str] = field(default_factory=list)
    products: dict[str, Product] = field(default_factory=dict)
    latest: dict[str, str] = field(default_factory=dict)
    outputs: dict[str, int] = field(default_factory=dict)  #: output file -> step index

    def add(self, loc: Sequence[Any], message: str, key: bool = False) -> None:
        self.problems.append(self.source.problem(tuple(loc), message, key))

    # --------------------------------------------------------------------------- names
    def define(self, loc: tuple, name: str, product: Product) -> None:
        """Record ``name`` as the product of this step (a problem when an earlier step used it)."""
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

    def ref(self, loc: tuple, name: str | None, kinds: Sequence[ProductKind], what: str) -> str | None:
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

    def joint_values(self, loc: tuple, set_: dict[str, float], add: dict[str, float]) -> None:
        """The joint names of a ``set``/``add`` pair of a keyframe or an edit."""
        for part, values in (("set", set_), ("add", add)):
            for joint in values:
                self.joint((*loc, part, joint), joint)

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
            self.joint_values(here, key.set, key.add)
            both = set(key.set) & set(key.add)
            if both:
                self.add((*here, "add"), f"joint {sorted(both)[0]!r} is in both 'set' and 'add'; keep one")

    # --------------------------------------------------------------------------- files
    def output(self, loc: tuple, file: str, suffixes: Sequence[str]) -> str | None:
        """An output file of step ``loc[1]``: a valid name, not reserved, not written by another step."""
        try:
            normal = check_output(file, suffixes)
        except ValueError as err:
            self.add(loc, str(err))
            return None
        first = normal.split("/")[0]
        if normal in RESERVED_FILES or first == TRAJECTORY_FOLDER:
            reserved = ", ".join([*RESERVED_FILES, TRAJECTORY_FOLDER + "/"])
            self.add(loc, f"{file!r} is written by every run ({reserved}); use another name")
            return None
        if normal in self.outputs:
            self.add(
                loc, f"file {file!r} is already written by step {self.outputs[normal]}; use another name"
            )
            return None
        self.outputs[normal] = loc[1]
        return normal
