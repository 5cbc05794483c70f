"""Benchmark and report: the one-bit rule, its Markov chain, the slides' experiments and robots.

Writes ``report.md`` and one PNG per slide figure it reproduces (slides, part 2) into ``--out``
(default ``results/klinokinesis``), and prints the same tables:

- ask/tell steps per second: one run (``Klinokinesis(dim)``) and a batch over 1,000 runs advanced
  together (``batch=1000``), medians over repeats (target >= 100,000 steps/s);
- comparison with CMA-ES (``cma``) and nevergrad's (1+1)-ES ``OnePlusOne`` on the same evaluation budgets:
  klinokinesis gets one bit a step ("did f decrease?"), the other two get every function value;
- the chain (closed form vs eigenvector, second eigenvalue against ν, Nyström cross-check);
- travel efficiency against η, low-pass dynamics, dead time, dimension;
- the mobile robot under the four faults against the noise-to-signal ratio η, and arm reaching (panda).

    python benchmarks/klinokinesis.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import kinesynth as ks
from kinesynth.solvers.klinokinesis import (
    direction_angles,
    direction_distribution,
    fredholm_stationary,
    good_states,
    nu_for_eta,
    second_eigenvalue,
    stationary_distribution,
)
from kinesynth.synthesis.klinokinesis_arm import ArmReachResult, reach_targets
from kinesynth.synthesis.klinokinesis_experiments import gradient_travel
from kinesynth.synthesis.klinokinesis_mobile import FAULTS, faulty_robot, reach_hemisphere, render_panorama

N_STATES = 64


@dataclass
class Report:
    """Markdown sections and the folder the figures go to."""

    out: Path
    lines: list[str]

    def section(self, title: str, slide: str, figure: str | None, text: str) -> None:
        """A section naming the slide it reproduces, its figure and its text (a table or numbers)."""
        self.lines += [f"## {title}", "", f"Slide: *{slide}*.", ""]
        if figure:
            self.lines += [f"![{title}]({figure})", ""]
        self.lines += [text, ""]
        print(f"## {title} (slide: {slide})\n\n{text}\n", flush=True)

    def save(self, fig: plt.Figure, name: str) -> str:
        """Save ``fig`` as ``name`` in the output folder; return the name."""
        fig.tight_layout()
        fig.savefig(self.out / name, dpi=110)
        plt.close(fig)
        return name


def table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


# ---------------------------------------------------------------------------------------- speed
def steps_per_second(dim: int, batch: int | None, steps: int, repeats: int) -> float:
    """Median ask/tell steps per second (a batch of B runs counts B steps per call)."""
    rates = []
    for r in range(repeats):
        rule = ks.Klinokinesis(dim, 0.2, step=0.1, seed=r, batch=batch)
        bits = np.random.default_rng(r).random((steps, batch or 1)) < 0.5
        start = time.perf_counter()
        for t in range(steps):
            rule.ask()
            rule.tell(bits[t] if batch else bool(bits[t, 0]))
        rates.append(steps * (batch or 1) / (time.perf_counter() - start))
    return float(np.median(rates))


def speed_section(report: Report, quick: bool) -> None:
    repeats, steps = (3, 2000) if quick else (7, 10000)
    load_before = os.getloadavg()
    rows = []
    for dim in (2, 10, 50):
        single = steps_per_second(dim, None, steps, repeats)
        batched = steps_per_second(dim, 1000, steps // 20, repeats)
        rows.append([str(dim), f"{single:,.0f}", f"{batched:,.0f}", f"{batched / 100_000:.1f}"])
    text = table(["dim", "one run (steps/s)", "batch of 1000 runs (steps/s)", "batch / target 100,000"], rows)
    text += (
        f"\n\nMedians over {repeats} repeats; the machine is shared, so the figures are noisy (load average, "
        f"1/5/15 min: {' '.join(f'{v:.2f}' for v in load_before)} before, "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())} after). A tell draws one Gaussian row per run "
        "(blocks of about 2^16 numbers per Generator call) and updates the directions in place."
    )
    report.section("Ask/tell speed", "Features of MBR: extremely simple, minimal memory", None, text)


# ------------------------------------------------------------------------------------ comparison
class Log:
    """An objective that records every value it returns (so every method is cut at the same budget)."""

    def __init__(self, f: Callable[[np.ndarray], float]) -> None:
        self.f, self.values = f, []

    def __call__(self, x: np.ndarray) -> float:
        value = float(self.f(np.asarray(x, dtype=float)))
        self.values.append(value)
        return value

    def best(self, budget: int) -> float:
        return float(np.min(self.values[:budget]))

    def evaluations_to(self, level: float) -> float:
        hits = np.flatnonzero(np.array(self.values) <= level)
        return float(hits[0] + 1) if hits.size else math.inf


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


def run_klinokinesis(log: Log, x0: np.ndarray, budget: int, seed: int) -> None:
    ks.klinokinesis_minimize(log, x0, eta=0.3, step=0.05 * math.sqrt(x0.size / 10), budget=budget, seed=seed)


def run_cma(log: Log, x0: np.ndarray, budget: int, seed: int) -> None:
    import cma

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cma.fmin2(log, x0, 0.5, options={"maxfevals": budget, "verbose": -9, "seed": seed + 1})


def run_one_plus_one(log: Log, x0: np.ndarray, budget: int, seed: int) -> None:
    import nevergrad as ng

    parametrization = ng.p.Array(init=x0)
    parametrization.random_state = np.random.RandomState(seed)
    optimizer = ng.optimizers.OnePlusOne(parametrization=parametrization, budget=budget)
    optimizer.minimize(log)


METHODS = {
    "klinokinesis (1 bit/step)": run_klinokinesis,
    "CMA-ES, cma (f values)": run_cma,
    "(1+1)-ES, nevergrad OnePlusOne (f values)": run_one_plus_one,
}


def comparison_section(report: Report, quick: bool) -> None:
    seeds = range(3 if quick else 10)
    rows = []
    for dim, budget in ((2, 300), (10, 1000), (10, 3000), (50, 5000)):
        x0 = np.ones(dim)
        for name, method in METHODS.items():
            best, hits = [], []
            for seed in seeds:
                log = Log(sphere)
                method(log, x0, budget, seed)
                best.append(log.best(budget))
                hits.append(log.evaluations_to(0.01 * sphere(x0)))
            reached = sum(math.isfinite(h) for h in hits)
            median_hits = f"{np.median(hits):.0f}" if reached > len(hits) / 2 else "not reached"
            rows.append(
                [str(dim), str(budget), name, f"{np.median(best):.3g}", f"{reached}/{len(hits)}", median_hits]
            )
    text = table(
        ["dim", "budget", "method", "median best f", "reached f <= 1% f(x0)", "median evaluations to it"],
        rows,
    )
    text += (
        "\n\nf(x) = ‖x‖², x0 = (1, …, 1). Every method is cut at the same number of evaluations. Klinokinesis "
        "is told only whether f decreased (one bit a step), moves by a fixed step 0.05·√(dim/10) with η = 0.3 "
        "and never rejects a step, so it settles at a distance of about one step from the optimum; CMA-ES "
        "(σ0 = 0.5) and the (1+1)-ES see every value and adapt their step sizes."
    )
    report.section(
        "Comparison with CMA-ES and the (1+1)-ES", "Features of MBR: a single binary input", None, text
    )


# ----------------------------------------------------------------------------------------- chain
def chain_section(report: Report) -> None:
    rows = []
    for n in (8, 16, 64, 256):
        for nu in (1 / 64, 1 / 4, 1 / 2):
            gap = np.max(
                np.abs(stationary_distribution(n, nu) - stationary_distribution(n, nu, method="numeric"))
            )
            rows.append([str(n), f"{nu:.4g}", f"{gap:.1e}", f"{second_eigenvalue(n, nu):.6f}"])
    nus = np.linspace(0.01, 0.5, 50)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for n in (16, 64):
        lam = [second_eigenvalue(n, nu) for nu in nus]
        ax.plot(nus, [-1.0 / math.log(v) for v in lam], label=f"N = {n}")
    ax.set(xlabel="ν", ylabel="time constant -1/ln|λ₂| (steps)", yscale="log")
    ax.legend()
    name = report.save(fig, "eta_tradeoff_convergence.png")
    text = table(["N", "ν", "max |closed − eigenvector|", "|λ₂|"], rows)
    text += (
        "\n\nThe closed form is derived in `stationary_distribution`'s docstring; it equals the slide's "
        "legible parts. |λ₂| falls (convergence speeds up) as ν grows, until near ν = 1/2, where a good "
        "state always moves (1 − 2ν = 0), the good block becomes periodic and λ₂ → −1."
    )
    report.section("Convergence against ν (second eigenvalue)", "η tradeoff: short-term behavior", name, text)
    nystrom_section(report)


def nystrom_section(report: Report) -> None:
    rows, fig = [], plt.figure(figsize=(6, 3.5))
    for n in (16, 32, 64, 128):
        eta = 2 * math.pi / n * math.sqrt(2 * 0.25)
        theta, density = fredholm_stationary(eta, points=max(1600, int(12 * 2 * math.pi / eta)))
        h = theta[1] - theta[0]
        continuous = density[np.abs(theta) > math.pi / 2].sum() * h
        discrete = stationary_distribution(n, 0.25)[~good_states(n)].sum()
        rows.append(
            [
                str(n),
                f"{eta:.4f}",
                f"{discrete:.5f}",
                f"{continuous:.5f}",
                f"{abs(continuous / discrete - 1):.2%}",
            ]
        )
        if n in (16, 64):
            plt.plot(theta, density, label=f"Nyström, η = {eta:.3f}")
            plt.step(
                direction_angles(n),
                stationary_distribution(n, 0.25) * n / (2 * math.pi),
                where="mid",
                label=f"chain N = {n}, ν = 1/4",
            )
    plt.xlabel("θ (rad)")
    plt.ylabel("density (1/rad)")
    plt.legend(fontsize=7)
    name = report.save(fig, "fredholm_nystrom.png")
    text = table(
        ["N", "η = (2π/N)√(2ν)", "chain: P(|θ| > π/2)", "Nyström: P(|θ| > π/2)", "relative gap"], rows
    )
    text += "\n\nGaussian angle noise of the same variance as the chain's ±1-state drift; the gap shrinks like 1/N."
    report.section("Fredholm equation by Nyström's method", "Analysis of the effect of η", name, text)


def directions_section(report: Report, quick: bool) -> None:
    runs = 4000 if quick else 20000
    for t in (0, 1, 10, 100):
        fig, axes = plt.subplots(1, 2, figsize=(8, 3), sharey=True)
        for ax, nu, label in zip(axes, (1 / 64, 1 / 2), ("Low η", "High η"), strict=True):
            chain = direction_distribution(N_STATES, nu, t)
            ax.bar(direction_angles(N_STATES), chain, width=2 * math.pi / N_STATES, alpha=0.6, label="chain")
            simulated = simulated_angles(nu_for_eta_inverse(nu), t, runs)
            hist = np.histogram(simulated, bins=N_STATES, range=(-math.pi, math.pi))[0] / runs
            ax.step(direction_angles(N_STATES), hist, where="mid", color="k", lw=0.8, label="rule, 2-D")
            ax.set(title=f"{label}, ν = {nu:.4g}", xlabel="θ (rad)")
        axes[0].set_ylabel("probability")
        axes[0].legend(fontsize=7)
        report.save(fig, f"directions_probability_t{t}.png")
    report.section(
        "Directions probability, t = 0, 1, 10, 100",
        "Directions probability, t=0 / t=1 / t=10 / t=10²",
        "directions_probability_t100.png",
        "Figures `directions_probability_t{0,1,10,100}.png`: the chain (N = 64) and the 2-D rule with η "
        "matched to ν (η = (2π/N)√(2ν)), gradient along +x, every run started uniform.",
    )
    choosing_section(report)
    three_d_section(report, runs)


def nu_for_eta_inverse(nu: float) -> float:
    """The η whose angle noise matches the chain's drift ν at N_STATES (inverse of ``nu_for_eta``)."""
    eta = 2 * math.pi / N_STATES * math.sqrt(2 * nu)
    assert abs(nu_for_eta(eta, N_STATES) - nu) < 1e-12
    return eta


def simulated_angles(eta: float, t: int, runs: int, dim: int = 2) -> np.ndarray:
    """Angle to the gradient (+x) of the rule's direction after ``t`` steps, over ``runs`` runs."""
    rule = ks.Klinokinesis(dim, eta, step=1.0, seed=t, batch=runs)
    for _ in range(t):
        rule.tell(rule.ask()[:, 0] > 0.0)  # on a linear gradient, improved iff the step has a +x component
    d = rule.ask()
    return np.arctan2(np.linalg.norm(d[:, 1:], axis=1) * np.sign(d[:, 1] if dim == 2 else 1.0), d[:, 0])


def choosing_section(report: Report) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    rows = []
    for nu, label in ((1 / 64, "low"), (1 / 4, "medium"), (1 / 2, "high")):
        p = stationary_distribution(N_STATES, nu)
        ax.plot(direction_angles(N_STATES), p, label=f"{label} η (ν = {nu:.4g})")
        good = good_states(N_STATES)
        rows.append([f"{nu:.4g}", f"{p[good].sum():.4f}", f"{p @ np.cos(direction_angles(N_STATES)):.4f}"])
    ax.set(xlabel="θ (rad)", ylabel="p_i,∞")
    ax.legend()
    name = report.save(fig, "choosing_eta_stationary.png")
    text = table(["ν", "P(good direction)", "E[cos θ] (stationary travel efficiency)"], rows)
    report.section("Choosing η: stationary distributions", "Choosing η", name, f"N = {N_STATES}.\n\n{text}")


def three_d_section(report: Report, runs: int) -> None:
    angles = simulated_angles(0.1, 100, runs, dim=3)
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist(np.cos(angles), bins=40, range=(-1, 1), density=True)
    ax.set(xlabel="cos θ to the gradient", ylabel="density")
    name = report.save(fig, "directions_3d.png")
    text = f"η = 0.1, t = 100, {runs} runs: P(cos θ > 0.9) = {np.mean(np.cos(angles) > 0.9):.3f} (uniform: 0.05)."
    report.section(
        "Direction distribution in 3-D", "Probability of the directions taken in a 3D space", name, text
    )


# ------------------------------------------------------------------------------------ experiments
def efficiency_section(report: Report, quick: bool) -> None:
    runs = 400 if quick else 2000
    etas = [0.0, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.5, 1.0]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    rows = []
    for steps in (100, 1000):
        eff = [gradient_travel(eta, steps=steps, runs=runs, seed=1).mean_efficiency for eta in etas]
        ax.plot(etas, eff, marker="o", label=f"{steps} steps")
        rows.append(
            [
                str(steps),
                f"{etas[int(np.argmax(eff))]:.2f}",
                f"{max(eff):.3f}",
                f"{eff[0]:.3f}",
                f"{eff[-1]:.3f}",
            ]
        )
    ax.set(xlabel="η", ylabel="travel efficiency")
    ax.legend()
    name = report.save(fig, "travel_efficiency.png")
    text = table(["steps", "best η", "efficiency at best η", "at η = 0", "at η = 1"], rows)
    text += f"\n\n2-D linear gradient, step 0.01, {runs} runs per point."
    report.section("Travel efficiency against η", "A minimalistic behavioral rule", name, text)


def dynamics_section(report: Report, quick: bool) -> None:
    runs = 400 if quick else 2000
    sweeps = {
        "low_pass_dynamics.png": (
            "β (low-pass y_t = (1−10^−β) y_{t−1} + 10^−β u_t)",
            [0, 0.5, 1, 1.5, 2, 2.5],
            "beta",
        ),
        "dead_time.png": ("dead time d (steps), x_{t+1} = x_t + u_{t−d}", [0, 2, 5, 10, 20, 50], "delay"),
        "high_dimensional_spaces.png": (
            "space dimension p, x0 = [−1, 0, …, 0]",
            [2, 5, 10, 20, 30, 40, 50],
            "dim",
        ),
    }
    for name, (label, values, key) in sweeps.items():
        distances = []
        for v in values:
            extra = {"goal": "origin", "dim": int(v)} if key == "dim" else {key: v}
            distances.append(
                float(gradient_travel(0.1, steps=200, runs=runs, seed=2, **extra).distance.mean())
            )
        fig, ax = plt.subplots(figsize=(5, 3))
        ax.plot(values, distances, marker="o")
        ax.set(xlabel=label, ylabel="travelled distance")
        report.save(fig, name)
        text = table(
            [key, "mean travelled distance (200 steps of 0.01)"],
            [[str(v), f"{d:.3f}"] for v, d in zip(values, distances, strict=True)],
        )
        slide = {
            "beta": "Non-linear system / Delays (low-pass)",
            "delay": "Dead time",
            "dim": "High dimensional spaces",
        }[key]
        report.section(
            f"Travelled distance against {key}", slide, name, text + f"\n\nη = 0.1, {runs} runs per point."
        )


# ---------------------------------------------------------------------------------------- robots
def mobile_section(report: Report, quick: bool) -> None:
    trials = 40 if quick else 100
    etas = [0.0, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    rows = []
    for fault in FAULTS:
        robot = faulty_robot(fault)
        results = [reach_hemisphere(robot, eta=eta, trials=trials, seed=7) for eta in etas]
        performance = [float(r.efficiency.mean()) for r in results]
        ax.plot(etas, performance, marker="o", label=fault)
        best = int(np.argmax(performance))
        r = results[best]
        rows.append(
            [
                fault,
                f"{etas[best]:.2f}",
                f"{r.success_rate:.0%}",
                f"{np.median(r.time[r.success]):.1f}",
                f"{min(x.success_rate for x in results):.0%}",
                f"{performance[best]:.3f}",
            ]
        )
    ax.set(
        xlabel="noise-to-signal ratio η", ylabel="performance (mean efficiency)", xscale="symlog", xlim=(0, 2)
    )
    ax.legend(fontsize=7)
    name = report.save(fig, "results_performance.png")
    text = table(
        [
            "fault",
            "best η",
            "success at best η",
            "median time to target (s)",
            "worst success over η",
            "performance",
        ],
        rows,
    )
    text += (
        f"\n\n{trials} seeded trials per point, start 1.5–2.5 m from a hemisphere of radius 0.2 m, 60 s budget, "
        "camera 720×180 pixels over elevations −60°…30°. Performance = (start gap / top speed) / time taken, "
        "0 for a failure; η is the noise relative to the unit command."
    )
    report.section("Mobile robot under hardware faults", "Results", name, text)
    mobile_figures(report)


def mobile_figures(report: Report) -> None:
    robot = faulty_robot("camera_obscured")
    image = render_panorama(robot.camera, np.array([1.2, 0.4, 2.0]), np.zeros(2), 0.2)
    fig, axes = plt.subplots(2, 1, figsize=(8, 4))
    view = np.where(image, 1.0, 0.2)
    view[:, ~robot.camera.visible_columns] = 0.0
    axes[0].imshow(view, cmap="Reds", aspect="auto", vmin=0, vmax=1)
    axes[0].set(title=f"panorama, 20 % obscured: {image.sum()} red pixels", xticks=[], yticks=[])
    for fault in FAULTS[1:]:
        path = reach_hemisphere(faulty_robot(fault), eta=0.1, trials=1, seed=3).path[:, 0]
        axes[1].plot(path[:, 0], path[:, 1], label=fault)
    axes[1].add_patch(plt.Circle((0, 0), 0.2, color="r"))
    axes[1].set_aspect("equal")
    axes[1].legend(fontsize=6)
    name = report.save(fig, "robustness_to_hardware_damage.png")
    report.section(
        "Panorama and paths", "Robustness to hardware damage", name, "Paths of one seeded trial per fault."
    )


def arm_section(report: Report, quick: bool) -> None:
    robot = ks.load_robot("panda")
    start = robot.posture("default")
    hand = robot.frame_position(start, "panda_hand_tcp")
    targets = hand + np.array([[0.12, 0.12, -0.08], [0.0, -0.15, 0.05], [-0.1, 0.1, 0.12]])
    rows, cosines = [], []
    for seed in range(2 if quick else 5):
        result = reach_targets(
            robot, targets, "panda_hand_tcp", joints=robot.joint_names[:7], start=start, seed=seed
        )
        for k, t in enumerate(result.targets):
            rows.append(
                [str(seed), str(k + 1), "yes" if t.reached else "no", str(t.steps), f"{t.efficiency:.3f}"]
            )
        cosines.append(step_cosines(result))
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist(np.concatenate(cosines), bins=40, range=(-1, 1))
    ax.set(xlabel="cos θ (hand step vs direction to target)", ylabel="frequency")
    name = report.save(fig, "pneumatic_robot_arm.png")
    text = table(["seed", "target", "reached (2 cm)", "commands", "path efficiency"], rows)
    text += (
        "\n\npanda, 7 arm joints, joint-velocity commands of norm 0.5 rad/s clipped to the velocity limits, "
        "dt = 0.05 s, every posture through `project_posture` (limits, self-collision >= 1 cm); feedback: "
        "the hand's distance to the target decreased. Efficiency = straight distance / hand path length."
    )
    report.section("Arm reaching three virtual targets", "Applications — pneumatic robot arm", name, text)


def step_cosines(result: ArmReachResult) -> np.ndarray:
    """cos of the angle between each hand step and the direction to the target it was heading for."""
    effector = result.effector
    goals = np.concatenate([np.repeat(t.target[None], t.steps, axis=0) for t in result.targets])
    steps = np.diff(effector, axis=0)
    to_goal = goals - effector[:-1]
    norm = np.linalg.norm(steps, axis=1) * np.linalg.norm(to_goal, axis=1)
    keep = norm > 0
    return np.sum(steps * to_goal, axis=1)[keep] / norm[keep]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs and repeats")
    parser.add_argument("--out", type=Path, default=Path("results/klinokinesis"))
    parser.add_argument("--speed", action="store_true", help="only the ask/tell speed section")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    report = Report(args.out, ["# Klinokinesis: the one-bit rule, its chain, the slides' experiments", ""])
    speed_section(report, args.quick)
    if args.speed:
        return
    comparison_section(report, args.quick)
    chain_section(report)
    directions_section(report, args.quick)
    efficiency_section(report, args.quick)
    dynamics_section(report, args.quick)
    mobile_section(report, args.quick)
    arm_section(report, args.quick)
    (args.out / "report.md").write_text("\n".join(report.lines), encoding="utf-8")
    print(f"report: {args.out / 'report.md'}")


if __name__ == "__main__":
    main()
