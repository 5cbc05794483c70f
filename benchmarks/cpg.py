"""Benchmark: Hopf CPG networks and crawling tuned by klinokinesis, against CMA-ES on the same budget.

1. Oscillator simulation: integration steps per second of a 30-oscillator ``full`` network (RK4, dt 1 ms,
   10 s), and the same states from SciPy's ``solve_ivp`` (DOP853, rtol 1e-8) as the reference, its
   effective steps per second (output samples per second of wall time) beside it.
2. Physics: evaluations per second of the crawling objective on g1 (3 s horizon after 0.5 s settling,
   2 ms steps), without and with the cycle projection (``project_cycle``) before the physics.
3. Tuning: the crawling speed of the untuned gait, after klinokinesis (η 0.5, step 0.08 in the unit box),
   and after CMA-ES (``cma``, σ0 0.1 in the unit box, bounds [0, 1], population of its default size) on the
   same evaluation budget from the same start, per seed; the objective with projection, as the slides'
   pipeline has it. Medians over seeds.

Writes ``cpg_states.png`` (oscillator outputs and phase differences of the best gait's network),
``cpg_tuning.png`` (best-so-far speed over evaluations, both tuners, every seed) and ``crawling.html``
(the best gait's simulated joint states on the animation page; the page holds the base at the robot's
standing pose, so it shows the limbs' motion, not the travel) into ``--out`` (default: a ``cpg`` folder
beside this script's ``results``).

    python benchmarks/cpg.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from pathlib import Path

import cma
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import kinesynth as ks
from kinesynth.scenario.animation import animation_page, write_animation
from kinesynth.synthesis.crawling import CrawlingObjective, Tuning, tune_gait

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


def evaluation_rate(objective: CrawlingObjective, repeats: int) -> float:
    p = objective.gait.initial_parameters()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        objective(p)
        times.append(time.perf_counter() - start)
    return 1.0 / statistics.median(times)


def cma_tune(objective: CrawlingObjective, budget: int, seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    """CMA-ES maximising the speed on the unit box: best speed, its parameters, every evaluation's speed."""
    z0 = objective.gait.to_unit(objective.gait.initial_parameters())
    history = [objective.unit(z0)]
    best, best_z = history[0], z0
    options = {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(z0, 0.1, options)
    while len(history) < budget:
        candidates = strategy.ask()[: budget - len(history)]
        values = [objective.unit(z) for z in candidates]
        history += values
        for z, value in zip(candidates, values, strict=True):
            if value > best:
                best, best_z = value, np.asarray(z)
        if len(candidates) == strategy.popsize:
            strategy.tell(candidates, [-v for v in values])
    return best, objective.gait.from_unit(best_z), np.array(history)


def plot_tuning(path: Path, klino: list[Tuning], peer: list[np.ndarray]) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (tuning, history) in enumerate(zip(klino, peer, strict=True)):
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
    raw_rate, projected_rate = evaluation_rate(raw, repeats), evaluation_rate(projected, repeats)
    print(f"## crawling objective, g1, {raw.horizon:g} s horizon (median of {repeats})\n")
    print("| objective | evaluations/s | simulated s per wall s |\n|---|---|---|")
    simulated = raw.horizon + raw.settle
    print(f"| physics only | {raw_rate:.2f} | {raw_rate * simulated:.2f} |")
    print(f"| projection + physics | {projected_rate:.2f} | {projected_rate * simulated:.2f} |\n")

    klino, peer, peer_best = [], [], []
    for seed in range(seeds):
        klino.append(tune_gait(projected, budget, seed=seed))
        best, parameters, history = cma_tune(projected, budget, seed)
        peer.append(history)
        peer_best.append((best, parameters))
    initial = klino[0].initial_speed
    print(f"## tuning the crawling speed, {budget} evaluations, {seeds} seeds (m/s)\n")
    print("| seed | untuned | klinokinesis | CMA-ES | klinokinesis − CMA-ES |\n|---|---|---|---|---|")
    for seed, (tuning, (best, _)) in enumerate(zip(klino, peer_best, strict=True)):
        print(f"| {seed} | {initial:.4f} | {tuning.speed:.4f} | {best:.4f} | {tuning.speed - best:+.4f} |")
    k_med = statistics.median(t.speed for t in klino)
    c_med = statistics.median(b for b, _ in peer_best)
    print(f"| median | {initial:.4f} | {k_med:.4f} | {c_med:.4f} | {k_med - c_med:+.4f} |\n")

    best = max(klino, key=lambda t: t.speed)
    plot_tuning(args.out / "cpg_tuning.png", klino, peer)
    plot_states(args.out / "cpg_states.png", projected, best.parameters)
    rollout = projected.rollout(best.parameters, record_every=10)
    traj = ks.Trajectory(rollout.times, rollout.joints, robot.joint_names)
    page = animation_page(robot, traj, geometry="collision", title="g1 crawling (klinokinesis-tuned CPG)",
                          caption=f"forward speed {best.speed:.3f} m/s; limbs only, base not moving on the page")  # fmt: skip
    write_animation(args.out / "crawling.html", page)
    print(f"plots and animation page written to {args.out}")


if __name__ == "__main__":
    main()
