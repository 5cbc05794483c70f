"""Teaching by touching (slides, part 1): touch data, interpreters, sparse keyframe projection, the editor."""

from kinesynth.synthesis.touch.data import TouchDataset, TouchExample, gravity_direction
from kinesynth.synthesis.touch.interpreters import TouchInterpreter
from kinesynth.synthesis.touch.kernel import KernelWeights

__all__ = ["KernelWeights", "TouchDataset", "TouchExample", "TouchInterpreter", "gravity_direction"]
