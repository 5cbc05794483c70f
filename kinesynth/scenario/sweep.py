"""Sweeps: one variant of a scenario per point of the grid of its ``sweep`` block.

``sweep: {variable: [values...], ...}`` makes the Cartesian product of the value lists; each point is a
:class:`Variant` whose id (``range-5_azimuth-85``) names its results and golden folders. ``${variable}``
in any string of the file is replaced by the point's value (the whole string ``"${variable}"`` by the
value itself, keeping its type).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from typing import Any

from kinesynth.scenario.yamlfile import ScenarioError, Source, shown

__all__ = ["MAX_SWEEP_POINTS", "Variant", "substitute", "sweep_points"]

MAX_SWEEP_POINTS = 1000
_VARIABLE = re.compile(r"\$\{([^}]*)\}")


@dataclass(frozen=True)
class Variant:
    """One point of a scenario's sweep (``id`` is "" for a scenario without a sweep)."""

    id: str
    values: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items())


def _scalar(value: Any) -> bool:
    return isinstance(value, str | int | float | bool) and not (
        isinstance(value, float) and not math.isfinite(value)
    )


def _problems(source: Source, sweep: Any) -> list[str]:
    if not isinstance(sweep, dict) or not sweep:
        return [
            source.problem(("sweep",), f"a mapping of variable names to lists of values, got {shown(sweep)}")
        ]
    problems = []
    for name, values in sweep.items():
        loc = ("sweep", str(name))
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            message = f"variable names are identifiers (letters, digits, '_'), got {name!r}"
        elif not isinstance(values, list) or not values:
            message = f"a non-empty list of values, got {shown(values)}"
        elif not all(_scalar(v) for v in values):
            bad = next(v for v in values if not _scalar(v))
            message = f"values are numbers, strings or booleans, got {shown(bad)}"
        elif len({repr(v) for v in values}) != len(values):
            message = f"values must be distinct, got {shown(values)}"
        else:
            continue
        problems.append(source.problem(loc, message))
    return problems


def sweep_points(source: Source, sweep: Any) -> list[Variant]:
    """The variants of a scenario with the ``sweep`` block (None: one variant, id "")."""
    if sweep is None:
        return [Variant("")]
    problems = _problems(source, sweep)
    if problems:
        raise ScenarioError(problems)
    names = list(sweep)
    grid = list(itertools.product(*(sweep[n] for n in names)))
    if len(grid) > MAX_SWEEP_POINTS:
        raise ScenarioError([source.problem(("sweep",), f"{len(grid)} points, more than {MAX_SWEEP_POINTS}")])
    variants = []
    for point in grid:
        values = dict(zip(names, point, strict=True))
        ident = "_".join(f"{n}-{_slug(v)}" for n, v in values.items())
        variants.append(Variant(ident, values))
    return variants


def _slug(value: Any) -> str:
    text = str(value).replace("-", "m") if isinstance(value, int | float) else str(value)
    return re.sub(r"[^A-Za-z0-9.]+", "", text) or "x"


def substitute(value: Any, values: dict[str, Any], loc: tuple, unknown: list[tuple[tuple, str]]) -> Any:
    """``value`` with ``${variable}`` replaced by ``values``; unknown variables are added to ``unknown``
    as (location, name). The top-level ``sweep`` block is left out."""
    if isinstance(value, dict):
        return {k: substitute(v, values, (*loc, k), unknown) for k, v in value.items() if k != "sweep" or loc}
    if isinstance(value, list):
        return [substitute(v, values, (*loc, i), unknown) for i, v in enumerate(value)]
    if isinstance(value, str) and "${" in value:
        for name in _VARIABLE.findall(value):
            if name not in values:
                unknown.append((loc, name))
                return value
        whole = _VARIABLE.fullmatch(value)
        if whole:
            return values[whole.group(1)]
        return _VARIABLE.sub(lambda m: str(values[m.group(1)]), value)
    return value
