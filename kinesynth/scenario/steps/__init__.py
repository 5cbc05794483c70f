"""The scenario step types, one module each, and their registry :data:`STEPS`.

Each module ``steps/<kind>.py`` holds everything about one step:

- its spec: the pydantic model of the step's YAML mapping (a :class:`~kinesynth.scenario.spec.Spec`,
  or a :class:`~kinesynth.scenario.spec.NamedSpec` when the step makes a product with a ``name``);
- ``check(context, loc, index, spec)``: the checks that need the robot or the earlier steps, run by
  ``load_scenario`` before anything runs (a :class:`~kinesynth.scenario.checking.CheckContext`);
- ``run(state, spec) -> dict``: the step itself, given the run's products so far
  (a :class:`~kinesynth.scenario.state.RunState`); it returns what it did for ``metrics.json`` (SI);
- ``STEP = StepType(kind, Spec, check, run)``.

How to add a step (say ``touch``):

1. Write ``kinesynth/scenario/steps/touch.py`` with ``TouchSpec``, ``check``, ``run`` and
   ``STEP = StepType("touch", TouchSpec, check, run)``. In ``check``, resolve the inputs with
   ``context.ref(...)`` (a problem when no earlier step makes them), check names against the robot
   (``context.joint``, ``context.posture``, ``context.frame``), declare output files with
   ``context.output`` and the step's products with ``context.define(loc, spec.name, Product(...))``.
   In ``run``, read products with ``state.trajectory(name)``, ``state.motion(name)``, ... (None: the
   latest), convert numbers with ``state.units``, add products with ``state.add_trajectory`` /
   ``state.add_motion`` and write files with ``state.write``. Warnings go through ``warnings.warn``
   (``KinesynthWarning``); the runner records them for the step. A failure raises a ``KinesynthError``;
   the runner reports it with the step's ``file:line``.
2. Register it: import the module below and add it to ``_MODULES``.
3. Add a scenario that uses it to ``scenarios/`` and its goldens with ``kinesynth check --update``,
   and malformed examples to ``tests/data/scenarios_bad/``.

Nothing else changes: the schema's step union, the ``unknown step type`` message, the cross-checks and
the runner all read :data:`STEPS`.
"""

from __future__ import annotations

from typing import Any

from kinesynth.scenario.step import StepType
from kinesynth.scenario.steps import (
    animate,
    cpg,
    demonstrations,
    edit_posture,
    export,
    fit_verb,
    generate,
    keyframes,
    klinokinesis,
    plot,
    project,
    time,
    touch_edit,
    tune_cpg,
)

__all__ = ["STEPS", "STEP_KINDS"]

_MODULES = (
    demonstrations,
    fit_verb,
    generate,
    keyframes,
    edit_posture,
    touch_edit,
    project,
    time,
    export,
    plot,
    animate,
    klinokinesis,
    cpg,
    tune_cpg,
)

#: every step type by its kind, in the order the documentation lists them
STEPS: dict[str, StepType[Any]] = {module.STEP.kind: module.STEP for module in _MODULES}
STEP_KINDS = tuple(STEPS)
