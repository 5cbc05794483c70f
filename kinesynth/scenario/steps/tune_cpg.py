"""``tune_cpg``: a CPG's parameters tuned on a physics objective (slides, part 2, "Applications —
humanoid robot": klinokinesis makes a humanoid crawl faster).

``objective: crawling``: the forward torso speed of the scenario's robot crawling on hands and knees in
MuJoCo over ``horizon`` after ``settle`` (:class:`kinesynth.synthesis.crawling.CrawlingObjective`; every
modelling choice is stated there), driven by the eight-oscillator crawling CPG, its cycle made
collision-free by the projection when ``project``. ``tuner``: ``klinokinesis`` (the one-bit rule, noise
``eta``, move length ``step`` in the unit box; :func:`~kinesynth.synthesis.crawling.tune_gait`) or
``cma`` (CMA-ES, initial step ``sigma``, the peer; :func:`~kinesynth.synthesis.crawling.tune_gait_cma`),
``budget`` evaluations from the untuned gait, randomness from ``seed`` (default: the scenario's).

The product is one period of the best gait's joint trajectory (as commanded, after the projection).
``plot`` (a .png): the speed of every evaluation and the best so far; ``animation`` (a .html): the best
gait's simulated motion, base included, on the offline 3-D page.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from pydantic import Field

from kinesynth.scenario import animation, plots
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import Name, NamedSpec, NonNegativeFloat, PositiveFloat, check_output
from kinesynth.scenario.state import RunState
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.crawling import PRESETS, CrawlingObjective, Tuning, tune_gait, tune_gait_cma
from kinesynth.trajectory import Trajectory

__all__ = ["STEP", "TuneCPGSpec", "tuning_figure"]

PLOT_SUFFIXES = (".png",)
PAGE_SUFFIXES = (".html",)
#: physics steps between the animation page's samples (2 ms steps: 50 samples per second)
PAGE_EVERY = 10


class TuneCPGSpec(NamedSpec):
    name: Name = "tuned_cpg"
    objective: Literal["crawling"] = "crawling"
    tuner: Literal["klinokinesis", "cma"] = "klinokinesis"
    budget: int = Field(default=20, ge=1, le=10_000)  #: objective evaluations, the first the untuned gait
    seed: int | None = Field(default=None, ge=0, le=2**31 - 2)  #: default: the scenario's seed
    eta: NonNegativeFloat = 0.5  #: klinokinesis: noise on a kept direction
    step: PositiveFloat = 0.05  #: klinokinesis: move length in the unit box
    sigma: PositiveFloat = 0.1  #: cma: initial step in the unit box
    horizon: PositiveFloat = 3.0  #: units.time of crawling measured
    settle: NonNegativeFloat = 0.5  #: units.time of settling before it
    project: bool = True  #: the gait's cycle through the collision-free projection
    plot: str | None = None  #: a .png: speed over evaluations
    animation: str | None = None  #: a .html: the best gait's simulated motion


def check(c: CheckContext, loc: Location, index: int, spec: TuneCPGSpec) -> None:
    if c.robot_name not in PRESETS:
        c.add(
            (*loc, "objective"),
            f"objective 'crawling' has a hands-and-knees preset for robots {sorted(PRESETS)}, "
            f"not for {c.robot_name!r}",
        )
    if spec.plot is not None:
        c.output((*loc, "plot"), spec.plot, PLOT_SUFFIXES)
    if spec.animation is not None:
        c.output((*loc, "animation"), spec.animation, PAGE_SUFFIXES)
    c.define(loc, spec.name, Product("trajectory", index))


def run(state: RunState, spec: TuneCPGSpec) -> dict[str, Any]:
    units = state.units
    objective = CrawlingObjective(
        state.robot,
        horizon=units.to_time(spec.horizon),
        settle=units.to_time(spec.settle),
        project=spec.project,
    )
    seed = state.seed if spec.seed is None else spec.seed
    if spec.tuner == "klinokinesis":
        tuning = tune_gait(objective, spec.budget, eta=spec.eta, step=spec.step, seed=seed)
    else:
        tuning = tune_gait_cma(objective, spec.budget, sigma=spec.sigma, seed=seed)
    cycle = objective.gait_cycle(tuning.parameters)
    state.add_trajectory(spec.name, cycle, {"made_by": f"tune_cpg ({spec.tuner})"})
    gait = objective.gait
    metrics: dict[str, Any] = {
        "objective": spec.objective,
        "tuner": spec.tuner,
        "seed": seed,
        "evaluations": tuning.evaluations,
        "initial_speed_m_s": tuning.initial_speed,
        "best_speed_m_s": tuning.speed,
        "improvement_m_s": tuning.speed - tuning.initial_speed,
        "history_m_s": [float(v) for v in tuning.history],
        "best_frequency_hz": float(tuning.parameters[0]),
        "best_amplitudes_rad": dict(
            zip(gait.preset.gait_joints, map(float, tuning.parameters[1 : 1 + gait.n]), strict=True)
        ),
        "best_phases_rad": [0.0, *map(float, tuning.parameters[1 + gait.n :])],
    }
    if state.out is not None:
        metrics |= write_outputs(state, spec, objective, tuning)
    return metrics


def write_outputs(
    state: RunState, spec: TuneCPGSpec, objective: CrawlingObjective, tuning: Tuning
) -> dict[str, str]:
    written: dict[str, str] = {}
    if spec.plot is not None:
        figure = tuning_figure(
            tuning, f"{state.title}: {spec.name} ({spec.tuner}, {spec.budget} evaluations)"
        )
        relative = check_output(spec.plot, PLOT_SUFFIXES)
        state.write(relative, lambda path: plots.save_png(figure, path))
        written["plot"] = relative
    if spec.animation is not None:
        robot = state.robot
        rollout = objective.rollout(tuning.parameters, record_every=PAGE_EVERY)
        traj = Trajectory(rollout.times, rollout.joints, robot.joint_names)
        caption = (
            f"kinesynth · {state.title} · {spec.name}: {tuning.speed:.3f} m/s forward "
            f"(untuned {tuning.initial_speed:.3f} m/s) · simulated in MuJoCo, convex hulls"
        )
        page = animation.animation_page(
            robot, traj, geometry="collision", base=rollout.base, title=f"{state.title}: {spec.name}",
            caption=caption,
        )  # fmt: skip
        relative = check_output(spec.animation, PAGE_SUFFIXES)
        state.write(relative, lambda path: animation.write_animation(path, page))
        written["animation"] = relative
    return written


def tuning_figure(tuning: Tuning, title: str) -> Figure:
    """The speed of every evaluation (dots) and the best so far (line), the untuned speed dashed."""
    figure = Figure(figsize=(6.5, 3.8), layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    evaluations = np.arange(1, tuning.evaluations + 1)
    ax.plot(evaluations, tuning.history, "o", markersize=3, color="0.45", label="evaluation")
    ax.plot(evaluations, np.maximum.accumulate(tuning.history), color="#1f4e9c", label="best so far")
    ax.axhline(tuning.initial_speed, color="#c00000", linestyle="--", linewidth=1.0, label="untuned")
    ax.set(xlabel="evaluation", ylabel="forward speed (m/s)", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return figure


STEP = StepType("tune_cpg", TuneCPGSpec, check, run)
