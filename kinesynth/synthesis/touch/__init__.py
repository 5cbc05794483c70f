"""Teaching by touching (slides, part 1): touch data, interpreters, sparse keyframe projection, the editor,
simulated teachers and the touch-type classifier."""

from kinesynth.synthesis.touch.classifier import CAUSES, TouchCauses, TouchClassifier
from kinesynth.synthesis.touch.data import TouchDataset, TouchExample, gravity_direction
from kinesynth.synthesis.touch.editor import SparseSettings, TouchEdit, TouchEditor
from kinesynth.synthesis.touch.interpreters import TouchInterpreter
from kinesynth.synthesis.touch.kernel import KernelWeights
from kinesynth.synthesis.touch.primitives import MotionPrimitives, motion_primitives
from kinesynth.synthesis.touch.teachers import (
    ActiveConvention,
    ContextSwitch,
    MixedConvention,
    PassiveConvention,
    SessionResult,
    SymbolicConvention,
    Teacher,
    gini_index,
    run_session,
    target_motion,
    teacher_distance,
)

__all__ = [
    "CAUSES",
    "ActiveConvention",
    "ContextSwitch",
    "KernelWeights",
    "MixedConvention",
    "MotionPrimitives",
    "PassiveConvention",
    "SessionResult",
    "SparseSettings",
    "SymbolicConvention",
    "Teacher",
    "TouchCauses",
    "TouchClassifier",
    "TouchDataset",
    "TouchEdit",
    "TouchEditor",
    "TouchExample",
    "TouchInterpreter",
    "gini_index",
    "gravity_direction",
    "motion_primitives",
    "run_session",
    "target_motion",
    "teacher_distance",
]
