"""Scenarios: a kinesynth pipeline described in a YAML file, run, plotted, animated and regression-tested.

- :mod:`~kinesynth.scenario.schema`: the YAML schema (pydantic), units, sweeps, loading with ``file:line``
  error messages and the path rules;
- :mod:`~kinesynth.scenario.checks`: checks against the robot and across steps, before anything runs;
- :mod:`~kinesynth.scenario.runner`: the steps, ``metrics.json`` and the results folder;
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
