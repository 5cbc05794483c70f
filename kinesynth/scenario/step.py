"""A step type: its spec (the YAML mapping's schema), its cross-check and its run function.

Every module of :mod:`kinesynth.scenario.steps` defines one :class:`StepType` named ``STEP``; the
registry (``kinesynth.scenario.steps.STEPS``) lists them. The scenario schema builds its step union
from the registry, the cross-checks call ``check`` and the runner calls ``run``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from kinesynth.scenario.checking import CheckContext
from kinesynth.scenario.spec import NamedSpec, Spec
from kinesynth.scenario.state import RunState

__all__ = ["Location", "StepType"]

S = TypeVar("S", bound=Spec)
#: a step's location in the scenario data: ("steps", index, kind)
Location = tuple[Any, ...]


@dataclass(frozen=True)
class StepType(Generic[S]):
    """One kind of scenario step.

    - ``kind``: the step's key in the YAML list (``- time: {...}``);
    - ``spec``: the pydantic model of its mapping (a :class:`~kinesynth.scenario.spec.NamedSpec` when
      the step makes a product);
    - ``check(context, loc, index, spec)``: the checks that need the robot or earlier steps; it records
      problems with ``context.add`` and the step's products with ``context.define``;
    - ``run(state, spec)``: does the step, adds its products to ``state``, writes its files with
      ``state.write`` and returns what it did for ``metrics.json`` (SI; JSON-able values).
    """

    kind: str
    spec: type[S]
    check: Callable[[CheckContext, Location, int, S], None]
    run: Callable[[RunState, S], dict[str, Any]]

    def product_name(self, spec: Spec) -> str | None:
        """The name of the product ``spec`` makes (None for output steps)."""
        return spec.name if isinstance(spec, NamedSpec) else None
