"""``fit_verb``: a verb fitted to an example set (thesis ch. III: segmentation, time warping, eq. 8-12).

The examples are segmented at their kinematic-centroid keytimes (or their keyframe times), warped onto
the common keytimes and fitted per time index (:meth:`kinesynth.synthesis.verbs.Verb.fit`); the report
says which examples were kept and why the others were dropped.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import Name, NamedSpec, NonNegativeFloat, PositiveFloat, Spec
from kinesynth.scenario.state import FittedVerb, RunState, example_number
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.segmentation import SegmentationSettings
from kinesynth.synthesis.verbs import Verb

__all__ = ["STEP", "FitVerbSpec", "SegmentationSpec"]


class SegmentationSpec(Spec):
    min_separation: NonNegativeFloat | None = None  #: units.time
    prominence: NonNegativeFloat | None = None  #: fraction of the centroid signal's range
    min_prominence: NonNegativeFloat | None = None  #: units.length


class FitVerbSpec(NamedSpec):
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


def check(c: CheckContext, loc: Location, index: int, spec: FitVerbSpec) -> None:
    name = c.ref((*loc, "examples"), spec.examples, ("examples",), "example set")
    adverbs, source = 0, ""
    if name is not None:
        product = c.products[name]
        adverbs, source = product.adverbs, product.source
        if spec.keytimes == "keyframes" and product.source != "examples":
            c.add(
                (*loc, "keytimes"),
                f"keytimes 'keyframes' needs examples given as keyframes; example set {name!r} comes from "
                f"{product.source}; use 'centroid'",
            )
    for i, frame in enumerate(spec.chain or []):
        c.frame((*loc, "chain", i), frame)
    c.define(loc, spec.name, Product("verb", index, adverbs=adverbs, source=source))


def _settings(state: RunState, spec: SegmentationSpec | None) -> SegmentationSettings | None:
    if spec is None:
        return None
    units = state.units
    given = {
        "min_separation": None if spec.min_separation is None else units.to_time(spec.min_separation),
        "prominence": spec.prominence,
        "min_prominence": None if spec.min_prominence is None else units.to_length(spec.min_prominence),
    }
    return SegmentationSettings(**{k: v for k, v in given.items() if v is not None})


def run(state: RunState, spec: FitVerbSpec) -> dict[str, Any]:
    name, examples = state.example_set(spec.examples)
    keytimes = None
    if spec.keytimes == "keyframes" and examples.keytimes is not None:
        keytimes = [list(k) for k in examples.keytimes]
    verb = Verb.fit(
        examples.trajectories,
        examples.adverbs,
        robot=state.robot,
        chain=spec.chain,
        mode=spec.mode,
        kernel=spec.kernel,
        num_points=spec.num_points,
        width=spec.width,
        smoothing=spec.smoothing,
        scale=spec.scale,
        segmentation=_settings(state, spec.segmentation),
        keytimes=keytimes,
        name=spec.name,
    )
    state.add_verb(spec.name, FittedVerb(verb, name))
    report = verb.report
    return {
        "examples": name,
        "kept": [example_number(i) for i in report.kept],
        "dropped": [{"example": example_number(i), "reason": reason} for i, reason in report.dropped],
        "keytime_counts": list(report.keytime_counts),
        "num_keytimes": report.num_keytimes,
    }


STEP = StepType("fit_verb", FitVerbSpec, check, run)
