"""Teaching by touching (slides, part 1): touch data, interpreters, sparse keyframe projection, the editor."""

from kinesynth.synthesis.touch.data import TouchDataset, TouchExample, gravity_direction
from kinesynth.synthesis.touch.editor import SparseSettings, TouchEdit, TouchEditor
from kinesynth.synthesis.touch.interpreters import TouchInterpreter
from kinesynth.synthesis.touch.kernel import KernelWeights
from kinesynth.synthesis.touch.primitives import MotionPrimitives, motion_primitives

__all__ = [
    "KernelWeights",
    "MotionPrimitives",
    "SparseSettings",
    "TouchDataset",
    "TouchEdit",
    "TouchEditor",
    "TouchExample",
    "TouchInterpreter",
    "gravity_direction",
    "motion_primitives",
]
