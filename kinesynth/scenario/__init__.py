"""Scenarios: a kinesynth pipeline described in a YAML file, run, plotted, animated and regression-tested.

- :mod:`~kinesynth.scenario.schema`: the scenario model and :func:`load_scenario` (validation and the
  cross-checks against the robot and between steps, before anything runs);
- :mod:`~kinesynth.scenario.steps`: the step types, one module each (spec, cross-check, run), and their
  registry; :mod:`~kinesynth.scenario.step` is what a step type is;
- :mod:`~kinesynth.scenario.spec`: the schema's building blocks (strict base model, units, keyframes);
- :mod:`~kinesynth.scenario.yamlfile`: YAML with line numbers and ``file:line: field.path: message`` errors;
- :mod:`~kinesynth.scenario.sweep`: sweep points and ``${variable}`` substitution;
- :mod:`~kinesynth.scenario.checking` and :mod:`~kinesynth.scenario.state`: what the steps' checks and
  run functions share;
- :mod:`~kinesynth.scenario.runner`: one run, ``metrics.json`` (:mod:`~kinesynth.scenario.metrics`);
- :mod:`~kinesynth.scenario.layout`: the results folder's and the goldens' layout, atomic commits;
- :mod:`~kinesynth.scenario.regression`: golden trajectories (``kinesynth check``);
- :mod:`~kinesynth.scenario.plots` and :mod:`~kinesynth.scenario.animation`: PNG plots and 3-D pages;
- :mod:`~kinesynth.scenario.batch`: many scenarios and sweep points in a process pool.

``kinesynth run`` and ``kinesynth check`` (:mod:`kinesynth.cli`) are the command-line front ends.
"""

from kinesynth.scenario.regression import Comparison, compare, update_goldens
from kinesynth.scenario.runner import RunResult, ScenarioRunError, run_variant
from kinesynth.scenario.schema import (
    STEP_KINDS,
    Scenario,
    ScenarioError,
    ScenarioFile,
    Units,
    Variant,
    load_scenario,
)

__all__ = [
    "STEP_KINDS",
    "Comparison",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "ScenarioFile",
    "ScenarioRunError",
    "Units",
    "Variant",
    "compare",
    "load_scenario",
    "run_variant",
    "update_goldens",
]
