"""Benchmark: Hopf CPG networks and crawling tuned by klinokinesis, against CMA-ES on the same budget.

1. Oscillator simulation: integration steps per second of a 30-oscillator ``full`` network (RK4, dt 1 ms,
   10 s), and the same states from SciPy's ``solve_ivp`` (DOP853, rtol 1e-8) as the reference, its
   effective steps per second (output samples per second of wall time) beside it.
2. Physics: evaluations per second of the crawling objective on g1 (3 s horizon after 0.5 s settling,
   2 ms steps), without and with the cycle projection (``project_cycle``) before the physics, over
   distinct gaits (the objective's cycle cache never serves them), with the seconds of each part.
3. Tuning: the crawling speed of the untuned gait, after klinokinesis (η 0.5, step 0.08 in the unit box),
   and after CMA-ES (``cma``, σ0 0.1 in the unit box, bounds [0, 1], population of its default size) on the
   same evaluation budget from the same start, per seed; the objective with projection, as the slides'
   pipeline has it. Medians over seeds.

Writes ``cpg_states.png`` (oscillator outputs and phase differences of the best gait's network),
``cpg_tuning.png`` (best-so-far speed over evaluations, both tuners, every seed) and ``crawling.html``
(the best gait's simulated joint states and base poses on the animation page: the robot travels) into
``--out`` (default: a ``cpg`` folder beside this script's ``results``).

    python benchmarks/cpg.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import kinesynth as ks
from kinesynth.scenario.animation import animation_page, write_animation
from kinesynth.synthesis.cpg import project_cycle
from kinesynth.synthesis.crawling import CrawlingObjective, Tuning, tune_gait, tune_gait_cma

OSCILLATORS = 30


def oscillator_rates(repeats: int) -> tuple[float, float]:
    net = ks.HopfNetwork("full", OSCILLATORS, omega=np.linspace(4.0, 8.0, OSCILLATORS), coupling=0.05)
    rk4, reference = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        states = net.simulate(10.0, 1e-3)
        rk4.append((len(states.times) - 1) / (time.perf_counter() - start))
        start = time.perf_counter()
        net.simulate(10.0, 1e-3, method="solve_ivp", rtol=1e-8, atol=1e-10)
        reference.append((len(states.times) - 1) / (time.perf_counter() - start))
    return statistics.median(rk4), statistics.median(reference)


def distinct_parameters(objective: CrawlingObjective, count: int, seed: int) -> list[np.ndarray]:
    """``count`` gaits near the untuned one (a 0.03 step in the unit box each), all different, so that
    no evaluation is served by the objective's cycle cache."""
    rng = np.random.default_rng(seed)
    z0 = objective.gait.to_unit(objective.gait.initial_parameters())
    return [objective.gait.from_unit(z0 + 0.03 * rng.standard_normal(z0.shape)) for _ in range(count)]


def evaluation_rate(objective: CrawlingObjective, repeats: int) -> tuple[float, dict[str, float]]:
    """Evaluations per second (median over ``repeats`` distinct gaits) and the median seconds of each
    part: the CPG's limit cycle, its projection (``project_cycle``; 0 without), the physics."""
    parts: dict[str, list[float]] = {"cycle": [], "projection": [], "physics": [], "total": []}
    for p in distinct_parameters(objective, repeats, seed=len(objective.cycles)):
        start = time.perf_counter()
        cycle = objective.gait.cycle(p)
        parts["cycle"].append(time.perf_counter() - start)
        mark = time.perf_counter()
        if objective.project:
            cycle = project_cycle(objective.gait.robot, cycle, objective.gait.margin).trajectory
        parts["projection"].append(time.perf_counter() - mark)
        mark = time.perf_counter()
        targets, first = objective.targets(cycle)
        objective.simulation.run(targets, first, record_every=10**9)
        parts["physics"].append(time.perf_counter() - mark)
        parts["total"].append(time.perf_counter() - start)
    medians = {name: statistics.median(values) for name, values in parts.items()}
    return 1.0 / medians["total"], medians


def plot_tuning(path: Path, klino: list[Tuning], peer: list[Tuning]) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (tuning, other) in enumerate(zip(klino, peer, strict=True)):
        history = other.history
        ax.plot(np.maximum.accumulate(tuning.history), color="C0", label="klinokinesis" if k == 0 else None)
        ax.plot(np.maximum.accumulate(history), color="C1", ls="--", label="CMA-ES" if k == 0 else None)
    ax.set_xlabel("evaluation")
    ax.set_ylabel("best forward speed so far (m/s)")
    ax.set_title("g1 crawling speed: klinokinesis vs CMA-ES, same budget")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_states(path: Path, objective: CrawlingObjective, parameters: np.ndarray) -> None:
    net = objective.gait.network(parameters)
    states = net.simulate(4.0 / parameters[0], 2e-3)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for i, joint in enumerate(objective.gait.preset.gait_joints):
        top.plot(states.times, states.x[:, i], label=joint.replace("_joint", ""))
        if i:
            bottom.plot(states.times, states.phase_difference(i, 0), label=f"θ{i} − θ0")
    top.set_ylabel("x (oscillator output)")
    top.legend(fontsize=6, ncol=2)
    bottom.set_ylabel("phase difference (rad)")
    bottom.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Hopf CPGs and crawling tuned by klinokinesis vs CMA-ES")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, seeds and evaluations")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "cpg")
    args = parser.parse_args(argv)
    repeats, seeds, budget = (2, 2, 8) if args.quick else (5, 3, 30)
    args.out.mkdir(parents=True, exist_ok=True)

    rk4, reference = oscillator_rates(repeats)
    print(f"## Hopf network of {OSCILLATORS} oscillators (median of {repeats})\n")
    print("| integrator | steps/s | ratio to solve_ivp |\n|---|---|---|")
    print(f"| RK4 (dt 1 ms) | {rk4:,.0f} | {rk4 / reference:.2f} |")
    print(f"| solve_ivp DOP853 (output samples/s) | {reference:,.0f} | 1.00 |\n")

    robot = ks.load_robot("g1")
    raw = CrawlingObjective(robot, project=False)
    projected = CrawlingObjective(robot, project=True)
    (raw_rate, raw_parts), (projected_rate, parts) = (
        evaluation_rate(raw, repeats),
        evaluation_rate(projected, repeats),
    )
    steps = round((raw.horizon + raw.settle) / raw.simulation.timestep)
    print(f"## crawling objective, g1, {raw.horizon:g} s horizon after {raw.settle:g} s settling, "
          f"{steps} MuJoCo steps of {raw.simulation.timestep * 1e3:g} ms (median of {repeats} distinct gaits)\n")  # fmt: skip
    print("| objective | evaluations/s | simulated s per wall s | cycle (s) | projection (s) | physics (s) |")
    print("|---|---|---|---|---|---|")
    simulated = raw.horizon + raw.settle
    for name, rate, times in (
        ("physics only", raw_rate, raw_parts),
        ("projection + physics", projected_rate, parts),
    ):
        print(f"| {name} | {rate:.2f} | {rate * simulated:.2f} | {times['cycle']:.3f} | "
              f"{times['projection']:.3f} | {times['physics']:.3f} |")  # fmt: skip
    print(f"\nMuJoCo steps per second of wall time: {steps / parts['physics']:,.0f}\n")
    untuned = projected.gait.initial_parameters()
    change = projected.gait.projected_cycle(untuned)
    moved = np.abs(change.trajectory.positions - projected.gait.cycle(untuned).positions).max()
    print(f"untuned gait: raw {raw(untuned):.4f} m/s, projected {projected(untuned):.4f} m/s; projection passes "
          f"{change.passes}, largest joint change {moved:.4f} rad, active pairs {list(change.active_pairs)}\n")  # fmt: skip

    klino: list[Tuning] = []
    peer: list[Tuning] = []
    for seed in range(seeds):
        klino.append(tune_gait(projected, budget, seed=seed))
        peer.append(tune_gait_cma(projected, budget, seed=seed))
    initial = klino[0].initial_speed
    print(f"## tuning the crawling speed, {budget} evaluations, {seeds} seeds (m/s)\n")
    print("| seed | untuned | klinokinesis | CMA-ES | klinokinesis − CMA-ES |\n|---|---|---|---|---|")
    for seed, (tuning, other) in enumerate(zip(klino, peer, strict=True)):
        gap = tuning.speed - other.speed
        print(f"| {seed} | {initial:.4f} | {tuning.speed:.4f} | {other.speed:.4f} | {gap:+.4f} |")
    k_med = statistics.median(t.speed for t in klino)
    c_med = statistics.median(t.speed for t in peer)
    print(f"| median | {initial:.4f} | {k_med:.4f} | {c_med:.4f} | {k_med - c_med:+.4f} |\n")
    improved = sum(t.speed > t.initial_speed for t in klino), sum(t.speed > t.initial_speed for t in peer)
    print(
        f"seeds improved over the untuned gait: klinokinesis {improved[0]}/{seeds}, CMA-ES {improved[1]}/{seeds}\n"
    )

    best = max(klino, key=lambda t: t.speed)
    chosen = projected.gait.projected_cycle(best.parameters)
    moved = np.abs(chosen.trajectory.positions - projected.gait.cycle(best.parameters).positions).max()
    print(f"best klinokinesis gait: projection passes {chosen.passes}, largest joint change {moved:.4f} rad, "
          f"active pairs {list(chosen.active_pairs)}\n")  # fmt: skip
    plot_tuning(args.out / "cpg_tuning.png", klino, peer)
    plot_states(args.out / "cpg_states.png", projected, best.parameters)
    rollout = projected.rollout(best.parameters, record_every=10)
    traj = ks.Trajectory(rollout.times, rollout.joints, robot.joint_names)
    travel = float((rollout.base[-1, :3] - rollout.base[rollout.start, :3]) @ projected.simulation.forward)
    page = animation_page(robot, traj, geometry="collision", base=rollout.base,
                          title="g1 crawling (klinokinesis-tuned CPG)",
                          caption=f"forward speed {best.speed:.3f} m/s; {travel:.2f} m over the {projected.horizon:g} s horizon")  # fmt: skip
    write_animation(args.out / "crawling.html", page)
    print(f"plots and animation page written to {args.out}")


if __name__ == "__main__":
    main()
