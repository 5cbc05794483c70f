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
- :mod:`~kinesynth.scenario.jobs`, :mod:`~kinesynth.scenario.executors`, :mod:`~kinesynth.scenario.batch`:
  many scenarios and sweep points as self-contained jobs, in this process, a process pool or on Ray
  (:func:`run_many`), and the ``run`` and ``check`` commands.

``kinesynth run`` and ``kinesynth check`` (:mod:`kinesynth.cli`) are the command-line front ends.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kinesynth.scenario.batch import JobOutcome, run_many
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

#: the public names and the module each is imported from on first use (``kinesynth --help`` and the
#: command line's parser import this package without the solvers)
_EXPORTS = {
    "JobOutcome": "batch",
    "run_many": "batch",
    "Comparison": "regression",
    "compare": "regression",
    "update_goldens": "regression",
    "RunResult": "runner",
    "ScenarioRunError": "runner",
    "run_variant": "runner",
    "STEP_KINDS": "schema",
    "Scenario": "schema",
    "ScenarioError": "schema",
    "ScenarioFile": "schema",
    "Units": "schema",
    "Variant": "schema",
    "load_scenario": "schema",
}

__all__ = [
    "STEP_KINDS",
    "Comparison",
    "JobOutcome",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "ScenarioFile",
    "ScenarioRunError",
    "Units",
    "Variant",
    "compare",
    "load_scenario",
    "run_many",
    "run_variant",
    "update_goldens",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
