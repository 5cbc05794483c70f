"""The scenario runner: runs a validated scenario's steps and writes its results folder.

:func:`run_variant` runs one variant (one sweep point) of a scenario, step by step, each through its
step type's ``run`` (:mod:`kinesynth.scenario.steps`). With an output folder it also writes, into that
(temporary) folder, the layout of :mod:`kinesynth.scenario.layout`: ``trajectories/<name>.csv`` for
every trajectory a step makes, the files of the ``export``, ``plot`` and ``animate`` steps,
``metrics.json`` and ``scenario.yaml`` (the file as run). Without one (``check``) only the trajectories
are made.

``metrics.json`` holds, per step, what it did and its wall-clock time, and per trajectory the figures
of :mod:`kinesynth.scenario.metrics`. Generated motions also carry their RMS against the example with
the same adverbs (the thesis' Tables 2-5) and against the teacher's noise-free motion at their adverbs.
Each step's warnings are recorded with it; a step's failure is a :class:`ScenarioRunError` naming the
scenario file and the step's line.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import kinesynth
from kinesynth.errors import KinesynthError
from kinesynth.io import atomic_write
from kinesynth.robots import load_robot
from kinesynth.scenario.figures import Figures
from kinesynth.scenario.layout import (
    METRICS_FILE,
    PREVIOUS_SUFFIX,
    SCENARIO_COPY,
    commit,
    discard,
    temporary_folder,
    trajectory_file,
)
from kinesynth.scenario.metrics import finite, json_bytes, path_report, trajectory_report
from kinesynth.scenario.schema import Scenario, ScenarioFile
from kinesynth.scenario.spec import Spec
from kinesynth.scenario.state import ExampleSet, RunState
from kinesynth.scenario.steps import STEPS
from kinesynth.scenario.sweep import Variant
from kinesynth.trajectory import Trajectory

__all__ = [
    "PREVIOUS_SUFFIX",
    "TRACEBACK_VARIABLE",
    "ExampleSet",
    "RunResult",
    "ScenarioRunError",
    "commit",
    "discard",
    "run_variant",
    "temporary_folder",
]

#: set this environment variable to see the traceback of an internal error in a step
TRACEBACK_VARIABLE = "KINESYNTH_TRACEBACK"
#: warnings of these categories (from libraries) are not a step's warnings
IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ResourceWarning)


class ScenarioRunError(KinesynthError):
    """A step failed; the message names the scenario file, the step's line and what went wrong."""


@dataclass
class RunResult:
    """What one run made: its trajectories (name -> Trajectory, in step order; paths included), the
    names ``check`` compares, its checked figures, metrics and files."""

    scenario: str
    variant: Variant
    trajectories: dict[str, Trajectory]
    golden: list[str]
    metrics: dict[str, Any]  #: the content of metrics.json (empty without an output folder)
    steps: list[dict[str, Any]]  #: what each step did (metrics.json's "steps")
    files: list[str]
    warnings: list[str]
    seconds: float
    figures: dict[str, Figures] = field(default_factory=dict)  #: the golden-checked figures


def _one_line(text: object) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


class _Runner:
    """One run: its state, the steps' metrics and warnings."""

    def __init__(self, scenario: ScenarioFile, variant: Variant, model: Scenario, out: Path | None) -> None:
        self.scenario, self.variant, self.model = scenario, variant, model
        robot = load_robot(model.robot)
        self.state = RunState(scenario.name, variant, model.units, model.seed, robot, out)
        self.step_metrics: list[dict[str, Any]] = []
        self.warnings: list[str] = []

    def _failure(self, index: int, kind: str, message: str) -> ScenarioRunError:
        where = f" (sweep point {self.variant.label})" if self.variant.values else ""
        return ScenarioRunError(self.scenario.problem(("steps", index, kind), message) + where)

    def _call(self, index: int, kind: str, spec: Spec) -> dict[str, Any]:
        try:
            return STEPS[kind].run(self.state, spec)
        except KinesynthError as err:
            raise self._failure(index, kind, f"step {kind!r} failed: {_one_line(err)}") from err
        except OSError as err:
            raise self._failure(index, kind, f"cannot write: {err.strerror or err}") from err
        except Exception as err:
            if os.environ.get(TRACEBACK_VARIABLE):
                raise
            message = (
                f"step {kind!r} failed with an internal error: {type(err).__name__}: {_one_line(err)} "
                f"(set {TRACEBACK_VARIABLE}=1 for the traceback)"
            )
            raise self._failure(index, kind, message) from err

    def run_step(self, index: int, kind: str, spec: Spec) -> None:
        started = time.perf_counter()
        entry: dict[str, Any] = {"index": index, "step": kind}
        name = STEPS[kind].product_name(spec)
        if name is not None:
            entry["name"] = name
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            detail = self._call(index, kind, spec)
        messages = [_one_line(w.message) for w in caught if not issubclass(w.category, IGNORED_WARNINGS)]
        unique = list(dict.fromkeys(messages))
        entry.update(detail)
        if unique:
            entry["warnings"] = unique
            label = f"step {index} ({kind}{' ' + name if name is not None else ''})"
            self.warnings.extend(f"{label}: {m}" for m in unique)
        entry["seconds"] = round(time.perf_counter() - started, 4)
        self.step_metrics.append(entry)

    def write_results(self, golden: list[str], seconds: float) -> dict[str, Any]:
        """Write the trajectories, scenario.yaml and metrics.json; return the metrics."""
        state = self.state
        for name in state.order:
            traj = state.trajectories[name]
            if name in state.paths:
                report = path_report(traj)
            else:
                report = trajectory_report(state.robot, traj, state.full(traj).positions)
            state.trajectory_metrics.setdefault(name, {}).update(report)
        for name in state.order:
            state.write(trajectory_file(name), state.trajectories[name].save)
        raw = self.scenario.raw
        state.write(SCENARIO_COPY, lambda path: atomic_write(path, lambda fh: fh.write(raw)))
        metrics = self.metrics(golden, seconds)
        data = json_bytes(metrics)
        state.write(METRICS_FILE, lambda path: atomic_write(path, lambda fh: fh.write(data)))
        return metrics

    def metrics(self, golden: list[str], seconds: float) -> dict[str, Any]:
        state, model = self.state, self.model
        return finite(
            {
                "scenario": self.scenario.name,
                "file": self.scenario.path.name,
                "description": model.description,
                "sweep_point": self.variant.values or None,
                "robot": state.robot.name,
                "seed": model.seed,
                "units_in_file": model.units.model_dump(),
                "units": {"angle": "rad", "length": "m", "time": "s"},
                "kinesynth_version": kinesynth.__version__,
                "steps": self.step_metrics,
                "trajectories": {name: state.trajectory_metrics.get(name, {}) for name in state.order},
                "golden": golden,
                "warnings": self.warnings,
                "files": sorted([*state.files, METRICS_FILE]),
                "seconds": round(seconds, 3),
            }
        )


def run_variant(
    scenario: ScenarioFile,
    variant: Variant,
    model: Scenario,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> RunResult:
    """Run every step of ``model``; with ``out``, write the results folder's files into ``out``.

    ``progress(label)`` is called before each step and before the final metrics.
    """
    started = time.perf_counter()
    runner = _Runner(scenario, variant, model, out)
    point = f" [{variant.label}]" if variant.values else ""
    for index, (kind, spec) in enumerate(model.step_specs):
        if progress is not None:
            progress(f"{scenario.name}{point}: step {index} {kind}")
        runner.run_step(index, kind, spec)
    state = runner.state
    golden = list(model.golden) if model.golden is not None else list(state.order)
    figures = {n: f for n, f in state.figures.items() if model.golden is None or n in model.golden}
    metrics: dict[str, Any] = {}
    if out is not None:
        if progress is not None:
            progress(f"{scenario.name}: metrics")
        metrics = runner.write_results(golden, time.perf_counter() - started)
    return RunResult(
        scenario=scenario.name,
        variant=variant,
        trajectories={name: state.trajectories[name] for name in state.order},
        golden=golden,
        metrics=metrics,
        steps=runner.step_metrics,
        files=list(state.files),
        warnings=list(runner.warnings),
        seconds=time.perf_counter() - started,
        figures=figures,
    )
