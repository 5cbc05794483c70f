"""The slides' gradient experiments for the one-bit rule (slides "A minimalistic behavioral rule",
"Non-linear system / Delays", "Dead time", "High dimensional spaces").

A point x moves by the rule's commands, batched over independent runs::

    x_{t+1} = x_t + y_t,   y_t = u_{t-d}                           (dead time d, slide "Dead time")
    y_t = (1 - 10^-β) y_{t-1} + 10^-β u_t                           (low-pass dynamics, slide "Delays")

with ``u_t`` the rule's command (length ``step``) and the bit "E(x_{t+1}) > E(x_t)". The objective is a
linear gradient E(x) = x₁ (``goal="gradient"``) or the approach to the origin E(x) = -‖x‖ from
x₀ = [-1, 0, …, 0] (``goal="origin"``, slide "High dimensional spaces"). The travelled distance is the
gain in E; the travel efficiency is that gain over the path length ``steps · step`` (1 would be a
straight line up the gradient).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InvalidInputError
from kinesynth.solvers.klinokinesis import Klinokinesis
from kinesynth.validation import check_count, check_real

__all__ = ["GOALS", "GradientTravel", "gradient_travel"]

FloatArray = NDArray[np.float64]
GOALS = ("gradient", "origin")


@dataclass(frozen=True)
class GradientTravel:
    """Per run (runs,): ``distance`` travelled (gain in E, m) and ``efficiency`` (gain / path length)."""

    distance: FloatArray
    efficiency: FloatArray

    @property
    def mean_efficiency(self) -> float:
        """Mean travel efficiency over the runs."""
        return float(self.efficiency.mean())


def objective(x: FloatArray, goal: str) -> FloatArray:
    """E(x) of every run, (runs,)."""
    return x[:, 0] if goal == "gradient" else -np.linalg.norm(x, axis=1)


def gradient_travel(
    eta: float,
    *,
    steps: int = 100,
    runs: int = 200,
    dim: int = 2,
    step: float = 0.01,
    beta: float | None = None,
    delay: int = 0,
    goal: str = "gradient",
    seed: int = 0,
) -> GradientTravel:
    """Run ``runs`` independent walkers for ``steps`` steps (module docstring) and measure their travel."""
    steps = check_count(steps, "steps", maximum=10_000_000)
    runs = check_count(runs, "runs", maximum=10_000_000)
    delay = check_count(delay, "delay", minimum=0, maximum=steps)
    if goal not in GOALS:
        raise InvalidInputError(f"goal must be one of {', '.join(map(repr, GOALS))}; got {goal!r}")
    gain = None if beta is None else 10.0 ** -check_real(beta, "beta", minimum=0.0)
    rule = Klinokinesis(dim, eta, step=step, seed=seed, batch=runs)
    x = np.zeros((runs, rule.dim))
    if goal == "origin":
        x[:, 0] = -1.0
    start = objective(x, goal)
    value, y = start, np.zeros_like(x)
    pending = [np.zeros_like(x)] * delay
    for _ in range(steps):
        pending.append(rule.ask())
        u = pending.pop(0)
        y = u if gain is None else (1.0 - gain) * y + gain * u
        x = x + y
        new = objective(x, goal)
        rule.tell(new > value)
        value = new
    distance = value - start
    return GradientTravel(distance, distance / (steps * rule.step))
