"""Checked figures: named numbers a step declares for ``kinesynth check``, each with its tolerance.

Most steps golden-check a joint trajectory of the scenario's robot. A step whose result is something
else declares it as one of two outputs:

- a *path*: a :class:`~kinesynth.trajectory.Trajectory` whose columns are named coordinates rather than
  the robot's joints (e.g. ``trial1_x``, ``trial1_y``, ``trial1_heading`` of a simulated mobile robot),
  added with ``RunState.add_path`` and compared with its golden CSV like a joint trajectory;
- :class:`Figures`: named numbers (a success rate, a median time), each with the absolute tolerance the
  comparison allows, added with ``RunState.add_figures``. ``kinesynth check --update`` writes their
  values to ``golden/<scenario>/<name>.figures.json``; ``kinesynth check`` passes a regenerated value v
  against the golden g when |v - g| <= its tolerance. A figure without a value (None, e.g. a median time
  when no trial succeeded) matches only None.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from kinesynth.errors import KinesynthError
from kinesynth.io import atomic_write

__all__ = ["Figures", "load_figures"]

Value = float | None


def _number(value: object, what: str) -> Value:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise KinesynthError(f"{what} must be a finite number or None, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Figures:
    """Named figures (SI, or dimensionless) and the absolute tolerance of each (the same names)."""

    values: dict[str, Value]
    tolerances: dict[str, float]

    def __post_init__(self) -> None:
        if set(self.values) != set(self.tolerances):
            raise KinesynthError(
                f"figures {sorted(self.values)} and tolerances {sorted(self.tolerances)} must name the same figures"
            )
        for name, value in self.values.items():
            _number(value, f"figure {name!r}")
            tolerance = _number(self.tolerances[name], f"the tolerance of figure {name!r}")
            if tolerance is None or tolerance < 0.0:
                raise KinesynthError(f"the tolerance of figure {name!r} must be >= 0, got {tolerance!r}")

    def save(self, path: Path) -> None:
        """Write the values (not the tolerances: those belong to the step that checks them) as JSON."""
        text = json.dumps({"values": self.values}, indent=2, sort_keys=True) + "\n"
        atomic_write(path, text.encode("utf-8"), KinesynthError)

    def deviation(self, name: str, golden: Value) -> float | None:
        """|value - golden| (0 when both are None, inf when only one is)."""
        value = self.values[name]
        if value is None or golden is None:
            return 0.0 if value is None and golden is None else math.inf
        return abs(value - golden)


def load_figures(path: Path) -> dict[str, Value]:
    """The golden values stored by :meth:`Figures.save`; a KinesynthError naming the file otherwise."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        values = data["values"]
        if not isinstance(values, dict):
            raise TypeError("'values' is not a mapping")
        return {str(k): _number(v, f"figure {k!r}") for k, v in values.items()}
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise KinesynthError(f"{path}: not a golden figures file ({err})") from None
