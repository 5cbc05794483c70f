"""Benchmark: the QP layer's overhead, this checkout against an earlier one, interleaved in one run.

The workload is the one ``make bench`` times through the QP layer, with the same backend on both sides:

- posture projection (``benchmarks/posture.py``'s seeded request sets): talos and g1, near, wild and
  feet + balance, each with ``backend="osqp"``, ``backend="daqp"`` and with no ``backend=`` (each
  checkout's default: OSQP before the layer, DAQP since);
- trajectory projection (``benchmarks/timing.py``'s talos arm sweep) of 100, 200, 500 and 1,000 samples.

Each round runs the workload in a fresh process per checkout (``PYTHONPATH`` set to that checkout; the
workload code is this file and its neighbours in both), the checkouts alternating round by round and
the order flipping every round; with ``--together`` the two processes of a round run at the same time,
so that on a loaded machine both see the same load. A call's figure is its CPU time (``time.process_time``: less sensitive
to other processes on a shared machine than wall time; BLAS limited to one thread on both sides), after
untimed warm-up calls; a round's figure is the median over the set's requests, and the table gives the
median over rounds of each side, their ratio (after / before; < 1 is faster now) and the range of the
ratios round by round (the noise).

With ``--instructions`` each checkout's workload runs once under Valgrind's callgrind instead, and a
case's figure is the number of machine instructions its measured calls execute, divided by the number of
calls (the warm-up calls, the imports and the model loading are not counted). Instruction counts do not
depend on the machine's load: the same code on the same input executes the same instructions, to within
the few that hash seeds and memory addresses move (``PYTHONHASHSEED`` is fixed). They are not times (a
cache miss costs more than an add), but they settle whether one checkout does more work than the other
when the load makes the CPU times too noisy to decide. This mode needs ``valgrind``, its
``callgrind.h`` header and a C compiler: the marks between cases are callgrind's client requests, made
from a small shared library built for the run.

    python benchmarks/qp_layer.py [--quick] [--before PATH] [--rounds R] [--requests N] [--together]
                                  [--instructions]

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
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ROBOTS = ("talos", "g1")
SETS = ("near", "wild", "feet + balance")
#: "default": no ``backend=`` given, so each checkout uses its own default (what a user gets).
BACKENDS = ("osqp", "daqp", "default")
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


class CpuMeter:
    """A case's figure: the median CPU ms of its calls."""

    def measure(self, case: str, calls: list[Callable[[], object]]) -> float:
        return statistics.median(cpu_ms(call) for call in calls)


class CallgrindMeter:
    """A case's calls run with callgrind's instrumentation on, its counters zeroed before them and
    dumped after them under the case's name (:func:`instruction_counts` reads the dumps); the figure
    returned is the number of calls, which the driver divides the instructions by."""

    def __init__(self, library: str) -> None:
        import ctypes

        self.marks = ctypes.CDLL(library)

    def measure(self, case: str, calls: list[Callable[[], object]]) -> float:
        self.marks.mark_start()
        self.marks.mark_zero()
        for call in calls:
            with contextlib.suppress(Exception):
                call()
        self.marks.mark_dump(case.encode())
        self.marks.mark_stop()
        return float(len(calls))


def posture_cases(count: int, meter: CpuMeter | CallgrindMeter) -> dict[str, float]:
    """Each "robot / set / backend" case's figure, from ``meter``."""
    import kinesynth as ks

    sys.path.insert(0, str(HERE))
    from posture import requests  # benchmarks/posture.py: the same seeded request sets

    out = {}
    for name in ROBOTS:
        robot = ks.load_robot(name)
        sets, warmups = requests(robot, count, SEED), requests(robot, 2 * WARMUP, SEED + 1)
        for request_set, backend in itertools.product(SETS, BACKENDS):
            options = {"margin": MARGIN, "balance_margin": BALANCE_MARGIN}
            options |= {} if backend == "default" else {"backend": backend}
            if request_set == "feet + balance":
                options |= {"fixed_frames": "feet", "balance": True, "start": robot.posture("standing")}
            for q in warmups[request_set][:WARMUP]:
                cpu_ms(functools.partial(ks.project_posture, robot, q, **options))
            calls = [functools.partial(ks.project_posture, robot, q, **options) for q in sets[request_set]]
            case = f"{name} / {request_set} / {backend}"
            out[case] = meter.measure(case, calls)
    return out


def trajectory_cases(repeats: int, meter: CpuMeter | CallgrindMeter) -> dict[str, float]:
    """Each sample count's figure for ``project_trajectory`` on the talos arm sweep, from ``meter``."""
    import kinesynth as ks

    sys.path.insert(0, str(HERE))
    from workloads import arm_sweep  # the talos arm swept into the torso (benchmarks/timing.py's)

    robot = ks.load_robot("talos")
    out = {}
    for samples in TRAJECTORY_SAMPLES:
        call = functools.partial(ks.project_trajectory, robot, arm_sweep(robot, samples), margin=MARGIN)
        cpu_ms(call)
        case = f"talos / trajectory {samples} samples / osqp"
        out[case] = meter.measure(case, [call] * repeats)
    return out


def worker(count: int, repeats: int, marks: str | None) -> None:
    import warnings

    warnings.simplefilter("ignore")  # the workload's warnings are the same on both sides
    meter = CpuMeter() if marks is None else CallgrindMeter(marks)
    figures = posture_cases(count, meter) | trajectory_cases(repeats, meter)
    print(json.dumps(figures))


# ------------------------------------------------------------------------------------------ driver
def worker_command(count: int, repeats: int, marks: str | None = None) -> list[str]:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--requests", str(count)]
    return [*command, "--repeats", str(repeats), *(["--marks", marks] if marks else [])]


def start_worker(tree: Path, command: list[str], **variables: str) -> subprocess.Popen:
    """``command`` (a worker) with ``tree`` first on the path, one BLAS thread, its output captured."""
    environment = os.environ | THREADS | {"PYTHONPATH": str(tree)} | variables
    return subprocess.Popen(
        command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def start_round(tree: Path, count: int, repeats: int) -> subprocess.Popen:
    """One worker process with ``tree`` first on the path."""
    return start_worker(tree, worker_command(count, repeats))


def figures(tree: Path, process: subprocess.Popen) -> dict[str, float]:
    """A worker's figures, once it has finished."""
    out, err = process.communicate()
    if process.returncode != 0:
        raise SystemExit(f"the workload failed in {tree}:\n{err[-2000:]}")
    return json.loads(out.strip().splitlines()[-1])


MARKS_SOURCE = """#include <valgrind/callgrind.h>
void mark_start(void) { CALLGRIND_START_INSTRUMENTATION; }
void mark_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; }
void mark_zero(void) { CALLGRIND_ZERO_STATS; }
void mark_dump(const char *name) { CALLGRIND_DUMP_STATS_AT(name); }
"""


def build_marks(folder: Path) -> Path:
    """The shared library of callgrind client requests the worker calls between cases."""
    missing = [tool for tool in ("valgrind", "cc") if shutil.which(tool) is None]
    if missing:
        raise SystemExit(f"--instructions needs {' and '.join(missing)} on the PATH")
    source, library = folder / "marks.c", folder / "libmarks.so"
    source.write_text(MARKS_SOURCE)
    build = subprocess.run(
        ["cc", "-O2", "-shared", "-fPIC", "-o", str(library), str(source)], capture_output=True, text=True
    )
    if build.returncode != 0:
        raise SystemExit(
            f"--instructions: building the callgrind marks failed (is callgrind.h installed?)\n"
            f"{build.stderr[-1000:]}"
        )
    return library


def start_callgrind(tree: Path, folder: Path, marks: Path, count: int, repeats: int) -> subprocess.Popen:
    """``tree``'s workload under callgrind, its dumps written to ``folder``."""
    valgrind = ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={folder}/out"]
    return start_worker(tree, [*valgrind, *worker_command(count, repeats, str(marks))], PYTHONHASHSEED="0")


def instruction_counts(folder: Path) -> dict[str, float]:
    """Instructions executed per case, from callgrind's dumps: "Trigger: Client Request: <case>" and
    the dump's "summary: <instructions>"."""
    counts = {}
    for dump in folder.glob("out.*"):
        header = dict(
            line.split(": ", 1)
            for line in dump.read_text(errors="replace").splitlines()
            if line.startswith(("desc: Trigger", "summary"))
        )
        trigger = header.get("desc", "")
        if trigger.startswith("Trigger: Client Request: "):
            counts[trigger.removeprefix("Trigger: Client Request: ")] = float(header["summary"])
    return counts


def instructions_of(trees: list[Path], count: int, repeats: int) -> list[list[dict]]:
    """Each tree's instructions per call, case by case (one run each, the trees side by side)."""
    with tempfile.TemporaryDirectory() as scratch:
        marks = build_marks(Path(scratch))
        folders = [Path(scratch) / f"tree{i}" for i in range(len(trees))]
        for folder in folders:
            folder.mkdir()
        started = [start_callgrind(t, f, marks, count, repeats) for t, f in zip(trees, folders, strict=True)]
        results = []
        for tree, folder, process in zip(trees, folders, started, strict=True):
            calls = figures(tree, process)
            total = instruction_counts(folder)
            results.append([{case: total[case] / calls[case] for case in calls}])
    return results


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


def table(after: list[dict[str, float]], before: list[dict[str, float]] | None, unit: str = "ms") -> str:
    """Per case: the medians over rounds and their ratio, and the range of the round-by-round ratios.
    ``unit``: "ms" (CPU time) or "M instr." (millions of instructions)."""
    scale = 1e-6 if unit.startswith("M") else 1.0
    if before is None:
        lines = [f"| case | median {unit} |", "|---|---:|"]
        return "\n".join(
            lines
            + [f"| {case} | {scale * statistics.median(r[case] for r in after):.2f} |" for case in after[0]]
        )
    lines = [
        f"| case | before {unit} | after {unit} | after / before | round ratios (min–max) |",
        "|---|---:|---:|---:|---:|",
    ]
    worst = 0.0
    for case in after[0]:
        old = statistics.median(r[case] for r in before)
        new = statistics.median(r[case] for r in after)
        paired = [a[case] / b[case] for a, b in zip(after, before, strict=True)]
        worst = max(worst, new / old)
        lines.append(
            f"| {case} | {scale * old:.2f} | {scale * new:.2f} | {new / old:.2f} "
            f"| {min(paired):.2f}–{max(paired):.2f} |"
        )
    return "\n".join([*lines, "", f"worst ratio: {worst:.2f} (target ≤ 1.05)"])


def arguments(argv: Sequence[str] | None) -> argparse.Namespace:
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
    parser.add_argument(
        "--instructions",
        action="store_true",
        help="count instructions per call under callgrind (one run per checkout) instead of CPU time",
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--marks", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.before is not None and not (args.before / "kinesynth" / "__init__.py").is_file():
        parser.error(f"--before {args.before}: no kinesynth package there (give a checkout's root)")
    return args


def main(argv: Sequence[str] | None = None) -> None:
    args = arguments(argv)
    count = args.requests or (6 if args.quick else 20)
    repeats = args.repeats or (1 if args.quick else 3)
    if args.worker:
        worker(count, repeats, args.marks)
        return
    rounds = 1 if args.instructions else args.rounds or (1 if args.quick else 5)
    start = time.perf_counter()
    trees = [ROOT] if args.before is None else [ROOT, args.before.resolve()]
    if args.instructions:
        results = instructions_of(trees, count, repeats)
        title, how = "instructions per call (callgrind, one run each)", "load does not change the counts"
    else:
        results = rounds_of(trees, rounds, args.together, count, repeats)
        title = f"CPU ms per call, medians over {rounds} rounds"
        how = "rounds side by side" if args.together else "alternating rounds"
    after, before = results[0], (results[1] if len(results) > 1 else None)
    load = os.getloadavg()
    print(
        f"## QP layer: {title} ({count} requests a posture set, {repeats} trajectory repeats; {how}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})\n"
    )
    print(table(after, before, "M instr." if args.instructions else "ms"))
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
