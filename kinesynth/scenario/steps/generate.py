"""``generate``: a new motion from a verb at given adverbs (thesis eq. 15, timing restored).

Besides the motion, the step reports how far the adverbs are from the examples' convex hull, the RMS
against the example with the same adverbs when there is one (the thesis' Tables 2-5: the fit should
reproduce its examples) and, for teacher examples, the RMS of the shape against the teacher's
noise-free motion at these adverbs (both brought to the same duration); ``truth`` also keeps that
noise-free motion as ``<name>_truth``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field

from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import FiniteFloat, Name, NamedSpec, PositiveFloat
from kinesynth.scenario.state import ExampleSet, RunState, example_number
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.demonstrations import Demonstrator
from kinesynth.trajectory import Trajectory

__all__ = ["SHAPE_SAMPLES", "STEP", "GenerateSpec", "shape_rms"]

#: samples of the common phase the shape RMS is computed on
SHAPE_SAMPLES = 400


class GenerateSpec(NamedSpec):
    name: Name = "generated"
    verb: Name | None = None  #: default: the latest verb
    adverbs: list[FiniteFloat] = Field(min_length=1)  #: in the example set's adverb units
    rate_hz: PositiveFloat = 100.0
    duration: PositiveFloat | None = None  #: units.time; default: the duration the adverbs give
    truth: bool = False  #: teacher examples: also make ``<name>_truth``, the teacher's noise-free motion


def check(c: CheckContext, loc: Location, index: int, spec: GenerateSpec) -> None:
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


def shape_rms(motion: Trajectory, truth: Trajectory) -> np.ndarray:
    """Per-joint RMS after bringing both motions to the same duration (the shape)."""
    phase = np.linspace(0.0, 1.0, SHAPE_SAMPLES)
    a = motion.at(motion.start_time + phase * motion.duration)
    b = truth.select(motion.joint_names).at(truth.start_time + phase * truth.duration)
    return np.sqrt(np.mean((a - b) ** 2, axis=0))


def _vs_example(motion: Trajectory, examples: ExampleSet, adverbs: np.ndarray) -> dict[str, Any] | None:
    matches = [i for i, row in enumerate(examples.adverbs) if np.allclose(row, adverbs, rtol=0, atol=1e-12)]
    if not matches:
        return None
    example = examples.trajectories[matches[0]]
    if not np.isclose(example.duration, motion.duration, atol=1e-9):
        return None
    rms = motion.rms(example)
    return {"example": example_number(matches[0]), "per_joint_rad": rms.tolist(), "max_rad": float(rms.max())}


def _truth_teacher(examples: ExampleSet, adverbs: np.ndarray) -> str | None:
    """The teacher's verb when it has a noise-free motion at ``adverbs`` (bicep curls: whole repetitions)."""
    if examples.teacher == "bicep_curl" and not (adverbs[0] >= 1 and float(adverbs[0]).is_integer()):
        return None
    return examples.teacher


def run(state: RunState, spec: GenerateSpec) -> dict[str, Any]:
    verb_name, fitted = state.verb(spec.verb)
    examples = state.examples[fitted.examples]
    adverbs = np.array([state.units.convert(k, v) for k, v in zip(examples.kinds, spec.adverbs, strict=True)])
    duration = None if spec.duration is None else state.units.to_time(spec.duration)
    motion = fitted.verb.generate(adverbs, rate_hz=spec.rate_hz, duration=duration, project=False)
    detail: dict[str, Any] = {
        "verb": verb_name,
        "adverbs_si": adverbs.tolist(),
        "hull_distance": float(fitted.verb.hull_distance(adverbs[None])[0]),
        "duration_s": motion.duration,
    }
    vs_example = _vs_example(motion, examples, adverbs)
    if vs_example is not None:
        detail["rms_vs_example"] = vs_example
    truth = None
    teacher = _truth_teacher(examples, adverbs)
    if teacher is not None:
        truth = Demonstrator(state.robot).ground_truth(teacher, adverbs[None], rate_hz=spec.rate_hz)[0]
        rms = shape_rms(motion, truth)
        detail["rms_vs_ground_truth"] = {
            "per_joint_rad": rms.tolist(),
            "max_rad": float(rms.max()),
            "ground_truth_duration_s": truth.duration,
        }
    if spec.truth and truth is not None:
        state.add_trajectory(
            f"{spec.name}_truth", truth, {"made_by": "generate (the teacher's noise-free motion)"}
        )
    rms_figures = {k: detail[k] for k in detail if k.startswith("rms")}
    state.add_trajectory(spec.name, motion, {"made_by": "generate", **rms_figures})
    return detail


STEP = StepType("generate", GenerateSpec, check, run)
