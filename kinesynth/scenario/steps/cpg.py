"""``cpg``: a rhythmic motion from a network of Hopf oscillators, made collision-free (slides, part 1,
"System setup", "Generality of generable movements", "Collision prevention: enclosing convex polyhedra").

One oscillator per joint of ``joints``, coupled in one of the five structures (``structure``, strength
``coupling``, wanted ``phases``), all at ``frequency``; after ``settle`` the locked rhythm's period is
sampled at ``rate`` (:meth:`kinesynth.synthesis.cpg.HopfNetwork.limit_cycle`) and mapped to joint angles
qᵢ = offsetᵢ + amplitudeᵢ · xᵢ (the other joints at ``start``). With ``project`` the period goes through
:func:`kinesynth.synthesis.cpg.project_cycle` (limits, velocity bounds, self-collision with ``margin``),
which keeps it a closed cycle. The product is ``cycles`` periods of it (every joint of the robot).

``plot`` (a .png): the oscillator outputs xᵢ and the phase differences θᵢ − θ₀ (in [−π/2, 3π/2)) from
the default start over the settling time; ``plot_joints`` (a .png): the CPG's joints over one period, before and after the
projection.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from pydantic import Field

from kinesynth.scenario import plots
from kinesynth.scenario.checking import CheckContext, Product
from kinesynth.scenario.spec import (
    FiniteFloat,
    Name,
    NamedSpec,
    NonNegativeFloat,
    PositiveFloat,
    check_output,
)
from kinesynth.scenario.state import RunState, default_posture
from kinesynth.scenario.step import Location, StepType
from kinesynth.synthesis.cpg import CPGStates, HopfNetwork, project_cycle
from kinesynth.trajectory import Trajectory

__all__ = ["STEP", "CPGSpec", "joint_scale", "repeat_cycle", "states_figure"]

SUFFIXES = (".png",)
#: integration steps per output sample of the plotted states
PLOT_SUBSTEPS = 4


class CPGSpec(NamedSpec):
    name: Name = "cpg"
    joints: Annotated[list[str], Field(min_length=1, max_length=200)]  #: one oscillator per joint
    structure: Literal["chain", "tree", "star", "full", "homologous"] = "chain"
    coupling: FiniteFloat = 1.0  #: wᵢⱼ of the structure's connections (1/s)
    limbs: int = Field(default=2, ge=2, le=100)  #: homologous: the number of equal limbs
    mode: Literal["x", "state"] = "x"  #: coupling into ẋ only (the slide's) or the whole state
    frequency: PositiveFloat = 1.0  #: cycles per units.time
    mu: PositiveFloat = 1.0  #: squared radius of the limit cycle (x peaks at √μ)
    gamma: PositiveFloat = 10.0  #: rate of convergence to the limit cycle, per units.time
    phases: list[FiniteFloat] | None = None  #: wanted phase per oscillator, units.angle
    amplitudes: FiniteFloat | list[FiniteFloat] = 0.3  #: units.angle per unit of x
    offsets: list[FiniteFloat] | None = None  #: units.angle (default: the joints at ``start``)
    start: str | None = None  #: named posture for the other joints (and the default offsets)
    rate: PositiveFloat = 50.0  #: samples per units.time
    settle: PositiveFloat = 5.0  #: units.time before the period is taken
    cycles: int = Field(default=1, ge=1, le=1000)  #: periods in the product
    project: bool = True
    margin: NonNegativeFloat = 0.01  #: units.length
    plot: str | None = None  #: a .png: oscillator outputs and phase differences
    plot_joints: str | None = None  #: a .png: joints before and after the projection


def check(c: CheckContext, loc: Location, index: int, spec: CPGSpec) -> None:
    for i, joint in enumerate(spec.joints):
        c.joint((*loc, "joints", i), joint)
    if len(set(spec.joints)) != len(spec.joints):
        c.add((*loc, "joints"), "each joint may carry one oscillator only; a joint is named twice")
    n = len(spec.joints)
    for key in ("phases", "offsets", "amplitudes"):
        values = getattr(spec, key)
        if isinstance(values, list) and len(values) != n:
            c.add((*loc, key), f"'{key}' needs one value per joint ({n}), got {len(values)}")
    if spec.structure == "homologous" and n % spec.limbs:
        c.add((*loc, "limbs"), f"'homologous' splits the {n} joints into {spec.limbs} equal limbs; it cannot")
    c.posture((*loc, "start"), spec.start)
    for key in ("plot", "plot_joints"):
        if getattr(spec, key) is not None:
            c.output((*loc, key), getattr(spec, key), SUFFIXES)
    c.define(loc, spec.name, Product("trajectory", index))


def network(state: RunState, spec: CPGSpec) -> HopfNetwork:
    units = state.units
    per_second = 1.0 / units.to_time(1.0)
    phases = None if spec.phases is None else [units.to_angle(v) for v in spec.phases]
    return HopfNetwork(spec.structure, len(spec.joints), spec.mu, 2 * np.pi * spec.frequency * per_second,
                       gamma=spec.gamma * per_second, coupling=spec.coupling * per_second, phases=phases,
                       limbs=spec.limbs, mode=spec.mode)  # fmt: skip


def repeat_cycle(cycle: Trajectory, count: int) -> Trajectory:
    """``count`` periods of a closed cycle (its last sample equal to its first), one shared sample at
    each seam."""
    period = cycle.positions[:-1]
    step = cycle.duration / (cycle.n_samples - 1)
    positions = np.vstack([np.tile(period, (count, 1)), period[:1]])
    return Trajectory(cycle.start_time + np.arange(len(positions)) * step, positions, cycle.joint_names)


def run(state: RunState, spec: CPGSpec) -> dict[str, Any]:
    robot, units = state.robot, state.units
    net = network(state, spec)
    rate = spec.rate / units.to_time(1.0)
    rest = robot.posture(spec.start or default_posture(robot))
    offsets = (
        [rest[robot.joint_index(j)] for j in spec.joints]
        if spec.offsets is None
        else [units.to_angle(v) for v in spec.offsets]
    )
    amplitudes = (
        [units.to_angle(v) for v in spec.amplitudes]
        if isinstance(spec.amplitudes, list)
        else units.to_angle(spec.amplitudes)
    )
    cycle_states = net.limit_cycle(rate, settle=units.to_time(spec.settle))
    raw = cycle_states.to_trajectory(robot, spec.joints, offsets, amplitudes, rate, rest)
    positions = raw.positions.copy()
    positions[-1] = positions[0]  # the last state repeats the first up to the locking error
    raw = Trajectory(raw.times, positions, raw.joint_names)
    metrics: dict[str, Any] = {
        "structure": spec.structure,
        "period_s": float(raw.duration),
        "locked_phase_differences_rad": [  # circular means over the period
            float(np.angle(np.mean(np.exp(1j * cycle_states.phase_difference(i, 0)))))
            for i in range(1, net.n)
        ],
    }
    cycle = raw
    if spec.project:
        result = project_cycle(robot, raw, units.to_length(spec.margin))
        cycle = result.trajectory
        metrics |= {
            "projection_passes": result.passes,
            "active_pairs": list(result.active_pairs),
            "max_change_rad": float(np.abs(cycle.positions - raw.positions).max()),
            "min_distance_m": float(result.min_distance.min()),
            "closure_error_rad": float(result.closure_error),
        }
    state.add_trajectory(spec.name, repeat_cycle(cycle, spec.cycles), {"made_by": "cpg"})
    if state.out is not None:
        metrics |= write_plots(state, spec, net, raw, cycle)
    return metrics


def write_plots(
    state: RunState, spec: CPGSpec, net: HopfNetwork, raw: Trajectory, cycle: Trajectory
) -> dict[str, str]:
    written: dict[str, str] = {}
    if spec.plot is not None:
        dt = raw.duration / ((raw.n_samples - 1) * PLOT_SUBSTEPS)
        states = net.simulate(state.units.to_time(spec.settle), dt)
        figure = states_figure(states, spec.joints, f"{state.title}: {spec.name} oscillators")
        relative = check_output(spec.plot, SUFFIXES)
        state.write(relative, lambda path: plots.save_png(figure, path))
        written["plot"] = relative
    if spec.plot_joints is not None:
        curves = [("projected", cycle), ("CPG output", raw)] if spec.project else [("CPG output", raw)]
        joints = plots.moving_joints([cycle, raw])
        figure = plots.joints_figure(curves, joints, f"{state.title}: {spec.name}, one period",
                                     joint_scale(state, joints))  # fmt: skip
        relative = check_output(spec.plot_joints, SUFFIXES)
        state.write(relative, lambda path: plots.save_png(figure, path))
        written["plot_joints"] = relative
    return written


def joint_scale(state: RunState, joints: list[str]) -> dict[str, tuple[float, str]]:
    """Per joint: the factor from rad to the scenario's angle unit, and its name."""
    factor = 1.0 / state.units.to_angle(1.0)
    return {joint: (factor, state.units.angle) for joint in joints}


def states_figure(states: CPGStates, labels: list[str], title: str) -> Figure:
    """Two panels over time: the outputs xᵢ, and the phase differences θᵢ − θ₀ (rad)."""
    figure = Figure(figsize=(7.5, 5.5), layout="constrained")
    FigureCanvasAgg(figure)
    top, bottom = figure.subplots(2, 1, sharex=True)
    for i, label in enumerate(labels):
        top.plot(states.times, states.x[:, i], linewidth=1.0, label=label.removesuffix("_joint"))
        if i:
            shown = np.mod(states.phase_difference(i, 0) + np.pi / 2, 2 * np.pi) - np.pi / 2  # π mid-axis
            bottom.plot(states.times, shown, linewidth=1.0, label=f"θ{i} − θ0")
    top.set_ylabel("output x")
    top.legend(fontsize=6, ncol=2)
    bottom.set_ylabel("phase difference (rad)")
    bottom.set_xlabel("time (s)")
    bottom.set_ylim(-np.pi / 2 - 0.2, 3 * np.pi / 2 + 0.2)
    if len(labels) > 1:
        bottom.legend(fontsize=6, ncol=2)
    for axis in (top, bottom):
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    return figure


STEP = StepType("cpg", CPGSpec, check, run)
