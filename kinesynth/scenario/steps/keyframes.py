"""``keyframes``: a keyframe motion (postures at times, interpolated) and its sampled trajectory."""

from __future__ import annotations

from typing import Any

from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import Interpolation, Keyframes, Name, NamedSpec, PositiveFloat
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType

__all__ = ["STEP", "KeyframesSpec"]


class KeyframesSpec(NamedSpec):
    name: Name = "keyframes"
    interpolation: Interpolation = "minimum_jerk"
    rate_hz: PositiveFloat = 100.0
    keyframes: Keyframes


def check(c: CheckContext, loc: Location, index: int, spec: KeyframesSpec) -> None:
    c.keyframes((*loc, "keyframes"), spec.keyframes)
    c.define(loc, spec.name, Product("motion", index, keyframes=len(spec.keyframes)))


def run(state: RunState, spec: KeyframesSpec) -> dict[str, Any]:
    motion = state.keyframe_motion(spec.keyframes, spec.interpolation)
    state.add_motion(spec.name, motion, spec.rate_hz, made_by="keyframes")
    return {
        "keyframes": motion.n_keyframes,
        "duration_s": motion.duration,
        "interpolation": spec.interpolation,
    }


STEP = StepType("keyframes", KeyframesSpec, check, run)
