"""Benchmark: the QP layer's overhead, this checkout against an earlier one, interleaved in one run.

The workload is the one ``make bench`` times through the QP layer, with the same backend on both sides:

- posture projection (``benchmarks/posture.py``'s seeded request sets): talos and g1, near, wild and
  feet + balance, each with ``backend="osqp"`` and ``backend="daqp"``;
- trajectory projection (``benchmarks/timing.py``'s talos arm sweep) of 100, 200, 500 and 1,000 samples.

Each round runs the workload in a fresh process per checkout (``PYTHONPATH`` set to that checkout; the
workload code is this file and its neighbours in both), the checkouts alternating round by round and
the order flipping every round; with ``--together`` the two processes of a round run at the same time,
so that on a loaded machine both see the same load. A call's figure is its CPU time (``time.process_time``: less sensitive
to other processes on a shared machine than wall time; BLAS limited to one thread on both sides), after
untimed warm-up calls; a round's figure is the median over the set's requests, and the table gives the
median over rounds of each side, their ratio (after / before; < 1 is faster now) and the range of the
ratios round by round (the noise).

    python benchmarks/qp_layer.py [--quick] [--before PATH] [--rounds R] [--requests N] [--together]

Without ``--before`` only this checkout is measured. ``PATH``: the root of the earlier checkout (for
example one made with ``git worktree add``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ROBOTS = ("talos", "g1")
SETS = ("near", "wild", "feet + balance")
BACKENDS = ("osqp", "daqp")
TRAJECTORY_SAMPLES = (100, 200, 500, 1000)
MARGIN = 0.01
BALANCE_MARGIN = 0.01
SEED = 0
WARMUP = 3
#: The environment of each worker: one BLAS thread, so that CPU time is one thread's on both sides.
THREADS = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


# ------------------------------------------------------------------------------------------ worker
def cpu_ms(call) -> float:
    """CPU time (ms) of ``call()`` (exceptions count: a failing call is timed like any other)."""
    start = time.process_time()
    with contextlib.suppress(Exception):
        call()
    return (time.process_time() - start) * 1e3


def posture_cases(count: int) -> dict[str, float]:
    """Median CPU ms per projection, by "robot / set / backend"."""
    import kinesynth as ks

    sys.path.insert(0, str(HERE))
    from posture import requests  # benchmarks/posture.py: the same seeded request sets

    out = {}
    for name in ROBOTS:
        robot = ks.load_robot(name)
        sets, warmups = requests(robot, count, SEED), requests(robot, 2 * WARMUP, SEED + 1)
        for request_set, backend in itertools.product(SETS, BACKENDS):
            options = {"margin": MARGIN, "backend": backend, "balance_margin": BALANCE_MARGIN}
            if request_set == "feet + balance":
                options |= {"fixed_frames": "feet", "balance": True, "start": robot.posture("standing")}
            for q in warmups[request_set][:WARMUP]:
                cpu_ms(functools.partial(ks.project_posture, robot, q, **options))
            times = [
                cpu_ms(functools.partial(ks.project_posture, robot, q, **options)) for q in sets[request_set]
            ]
            out[f"{name} / {request_set} / {backend}"] = statistics.median(times)
    return out


def trajectory_cases(repeats: int) -> dict[str, float]:
    """Median CPU ms of ``project_trajectory`` on the talos arm sweep, by sample count."""
    import kinesynth as ks

    sys.path.insert(0, str(HERE))
    from timing import arm_sweep  # benchmarks/timing.py: the arm swept into the torso

    robot = ks.load_robot("talos")
    out = {}
    for samples in TRAJECTORY_SAMPLES:
        traj = arm_sweep(robot, samples)
        call = functools.partial(ks.project_trajectory, robot, traj, margin=MARGIN)
        cpu_ms(call)
        times = [cpu_ms(call) for _ in range(repeats)]
        out[f"talos / trajectory {samples} samples / osqp"] = statistics.median(times)
    return out


def worker(count: int, repeats: int) -> None:
    import warnings

    warnings.simplefilter("ignore")  # the workload's warnings are the same on both sides
    figures = posture_cases(count) | trajectory_cases(repeats)
    print(json.dumps(figures))


# ------------------------------------------------------------------------------------------ driver
def worker_command(count: int, repeats: int) -> list[str]:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--requests", str(count)]
    return [*command, "--repeats", str(repeats)]


def start_round(tree: Path, count: int, repeats: int) -> subprocess.Popen:
    """One worker process with ``tree`` first on the path."""
    environment = os.environ | THREADS | {"PYTHONPATH": str(tree)}
    return subprocess.Popen(
        worker_command(count, repeats),
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def figures(tree: Path, process: subprocess.Popen) -> dict[str, float]:
    """A worker's figures, once it has finished."""
    out, err = process.communicate()
    if process.returncode != 0:
        raise SystemExit(f"the workload failed in {tree}:\n{err[-2000:]}")
    return json.loads(out.strip().splitlines()[-1])


def rounds_of(trees: list[Path], rounds: int, together: bool, count: int, repeats: int) -> list[list[dict]]:
    """Each tree's figures, round by round: the trees take turns (the order flipping every round), or
    with ``together`` run at the same time, so that both see the same load."""
    results: list[list[dict]] = [[] for _ in trees]
    for k in range(rounds):
        order = list(range(len(trees)))[:: 1 if k % 2 else -1]
        if together:
            started = [(i, start_round(trees[i], count, repeats)) for i in order]
            for i, process in started:
                results[i].append(figures(trees[i], process))
        else:
            for i in order:
                results[i].append(figures(trees[i], start_round(trees[i], count, repeats)))
    return results


def table(after: list[dict[str, float]], before: list[dict[str, float]] | None) -> str:
    """Per case: the medians over rounds and their ratio, and the range of the round-by-round ratios."""
    if before is None:
        lines = ["| case | median CPU ms |", "|---|---:|"]
        return "\n".join(
            lines + [f"| {case} | {statistics.median(r[case] for r in after):.2f} |" for case in after[0]]
        )
    lines = [
        "| case | before ms | after ms | after / before | round ratios (min–max) |",
        "|---|---:|---:|---:|---:|",
    ]
    worst = 0.0
    for case in after[0]:
        old = statistics.median(r[case] for r in before)
        new = statistics.median(r[case] for r in after)
        paired = [a[case] / b[case] for a, b in zip(after, before, strict=True)]
        worst = max(worst, new / old)
        lines.append(
            f"| {case} | {old:.2f} | {new:.2f} | {new / old:.2f} | {min(paired):.2f}–{max(paired):.2f} |"
        )
    return "\n".join([*lines, "", f"worst ratio: {worst:.2f} (target ≤ 1.05)"])


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="QP layer overhead: this checkout against an earlier one")
    parser.add_argument("--quick", action="store_true", help="1 round, 6 requests a set, 1 repeat")
    parser.add_argument("--before", type=Path, default=None, help="root of the earlier checkout")
    parser.add_argument("--rounds", type=int, default=None, help="rounds per checkout (default 5)")
    parser.add_argument("--requests", type=int, default=None, help="requests per set (default 20)")
    parser.add_argument("--repeats", type=int, default=None, help="trajectory repeats (default 3)")
    parser.add_argument(
        "--together",
        action="store_true",
        help="run the two checkouts' rounds at the same time (a loaded machine)",
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    count = args.requests or (6 if args.quick else 20)
    repeats = args.repeats or (1 if args.quick else 3)
    if args.worker:
        worker(count, repeats)
        return
    rounds = args.rounds or (1 if args.quick else 5)
    if args.before is not None and not (args.before / "kinesynth" / "__init__.py").is_file():
        parser.error(f"--before {args.before}: no kinesynth package there (give a checkout's root)")
    start = time.perf_counter()
    trees = [ROOT] if args.before is None else [ROOT, args.before.resolve()]
    results = rounds_of(trees, rounds, args.together, count, repeats)
    after, before = results[0], (results[1] if len(results) > 1 else None)
    load = os.getloadavg()
    print(
        f"## QP layer: CPU ms per call, medians over {rounds} rounds ({count} requests a posture set, "
        f"{repeats} trajectory repeats; {'rounds side by side' if args.together else 'alternating rounds'}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})\n"
    )
    print(table(after, before))
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
