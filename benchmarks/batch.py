"""Benchmark: a 64-point sweep run by ``kinesynth run`` on the local pool and on Ray, on the same cores.

The sweep (8 x 8 points) is a keyframe motion of ``isac_arm`` timed with TOPP-RA at each point, the
results folder written as ``kinesynth run`` writes it (trajectories, metrics.json, scenario.yaml). Every
figure is the wall time of one ``kinesynth run`` command in a new process, as a user types it, so it
includes Python's start, the imports and writing the results. Each repeat runs, interleaved:

- ``local``: ``--executor local --jobs 2`` (a pool of 2 spawned processes, started for the run);
- ``ray cold``: ``--executor ray`` (no address) with no kinesynth Ray instance running: the run starts
  one (:mod:`kinesynth.scenario.ray_instance`), which then stays up;
- ``ray warm``: ``--executor ray`` again, joining the instance the previous run started (what every
  run after the first one does).

The instance lives in a private folder of this benchmark (``KINESYNTH_RAY_DIR``) and is stopped
before each cold run and at the end. Reported: medians over the repeats, the ratio to the local pool
(target: at most 1.3), the overhead per task (``(wall x cores - sum of the points' own seconds) /
points``), the load average before and after, and, less sensitive to the machine's other load, the
first run's extra seconds over the warm run of the same repeat (what starting the instance costs) and
the CPU seconds each run used (the command and its processes, and the Ray instance's processes and
workers meanwhile, read from ``/proc`` every 100 ms): on a machine with nothing else to do, the cores'
time over 2 is the floor of the wall time.

    python benchmarks/batch.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from kinesynth.scenario.ray_instance import FOLDER_VARIABLE, read_record

CORES = 2
TARGET_RATIO = 1.3
SAMPLE = 0.1  #: seconds between two readings of the processes' CPU ticks
ELBOW = [10, 20, 30, 40, 50, 60, 70, 80]
SHOULDER = [5, 10, 15, 20, 25, 30, 35, 40]
SCENARIO = f"""robot: isac_arm
units: {{angle: deg}}
sweep: {{elbow: {ELBOW}, shoulder: {SHOULDER}}}
steps:
  - keyframes:
      name: lift
      rate_hz: 50
      keyframes:
        - {{time: 0, posture: rest}}
        - {{time: 1.0, posture: rest, set: {{right_elbow: "${{elbow}}", right_shoulder_pitch: "${{shoulder}}"}}}}
  - time: {{name: lift_timed, rate_hz: 50}}
"""
COMMANDS = {
    "local": ["--executor", "local", "--jobs", str(CORES)],
    "ray cold": ["--executor", "ray", "--jobs", str(CORES)],
    "ray warm": ["--executor", "ray", "--jobs", str(CORES)],
}


def kinesynth(env: dict[str, str], *args: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "kinesynth.cli", *args], env=env, capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(f"kinesynth {' '.join(args)} failed:\n{done.stderr[-2000:]}")


def processes() -> dict[int, tuple[int, int]]:
    """Every process's parent and own CPU ticks (user + system), from ``/proc`` (empty elsewhere)."""
    table = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2 :].split()  # from field 3 (state) on
        table[int(stat.parent.name)] = (int(fields[1]), int(fields[11]) + int(fields[12]))
    return table


def below(roots: set[int], table: dict[int, tuple[int, int]]) -> set[int]:
    """``roots`` and every process below them."""
    tree, grown = set(roots) & table.keys(), True
    while grown:
        more = {pid for pid, (parent, _) in table.items() if parent in tree} - tree
        tree, grown = tree | more, bool(more)
    return tree


class CpuMeter:
    """CPU seconds used by a command's processes and the Ray instance's (node processes, workers)
    while it runs: each process's ticks are read every :data:`SAMPLE` s and its last reading kept
    (a process that ends between two readings loses at most that interval's share)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.roots: set[int] = set()
        table = processes()
        self.before = {pid: table[pid][1] for pid in below(self.instance(), table)}
        self.seen: dict[int, int] = {}
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self.sample, daemon=True)

    def instance(self) -> set[int]:
        record = read_record(self.folder)
        return set() if record is None else {int(record["pid"])}

    def sample(self) -> None:
        while not self.stopped.is_set():
            table = processes()
            for pid in below(self.roots | self.instance(), table):
                self.seen[pid] = max(self.seen.get(pid, 0), table[pid][1])
            self.stopped.wait(SAMPLE)

    def run(self, command: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
        process = subprocess.Popen(
            command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        self.roots = {process.pid}
        self.thread.start()
        out, err = process.communicate()
        self.stopped.set()
        self.thread.join()
        return subprocess.CompletedProcess(command, process.returncode, out, err)

    def seconds(self) -> float:
        ticks = sum(t - self.before.get(pid, 0) for pid, t in self.seen.items())
        return ticks / os.sysconf("SC_CLK_TCK")


def timed_run(
    env: dict[str, str], scenario: Path, out: Path, options: list[str]
) -> tuple[float, float, float]:
    """Wall time of one ``kinesynth run``, the sum of its points' own seconds and the CPU seconds it
    used (the command, its processes and what the Ray instance used meanwhile)."""
    meter = CpuMeter(Path(env[FOLDER_VARIABLE]))
    args = ["run", str(scenario), "--out", str(out), "--quiet", *options]
    started = time.perf_counter()
    done = meter.run([sys.executable, "-m", "kinesynth.cli", *args], env)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"kinesynth {' '.join(args)} failed:\n{done.stderr[-2000:]}")
    points = [json.loads(p.read_text())["seconds"] for p in out.glob("*/metrics.json")]
    return wall, sum(points), meter.seconds()


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else max(args.repeats, 1)
    rows: dict[str, list[tuple[float, float]]] = {name: [] for name in COMMANDS}
    cpus: dict[str, list[float]] = {name: [] for name in COMMANDS}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="kinesynth-bench-") as tmp:
        folder = Path(tmp)
        scenario = folder / "sweep.yaml"
        scenario.write_text(SCENARIO, encoding="utf-8")
        env = {**os.environ, FOLDER_VARIABLE: str(folder / "ray")}
        env.pop("RAY_ADDRESS", None)
        points = len(ELBOW) * len(SHOULDER)
        try:
            for k in range(repeats):
                for name, options in COMMANDS.items():
                    if name == "ray cold":
                        kinesynth(env, "ray", "stop")
                    out = folder / f"out-{k}-{name}"
                    wall, task_seconds, cpu = timed_run(env, scenario, out, options)
                    rows[name].append((wall, (wall * CORES - task_seconds) / points))
                    cpus[name].append(cpu)
                    load = os.getloadavg()[0]
                    print(
                        f"  repeat {k + 1}/{repeats} {name}: {wall:.1f} s, {cpu:.1f} CPU s (load {load:.1f})",
                        flush=True,
                    )
        finally:
            kinesynth(env, "ray", "stop")
    load_after = os.getloadavg()
    local = statistics.median(w for w, _ in rows["local"])
    print(
        f"\n{points}-point sweep on {CORES} cores (isac_arm keyframes + TOPP-RA per point, results written),"
    )
    print(f"each a `kinesynth run` command in a new process; medians of {repeats} interleaved repeats")
    print(f"load average (1, 5, 15 min): before {load_before}, after {load_after}\n")
    local_cpu = statistics.median(cpus["local"])
    print(
        f"{'executor':<10} {'wall (s)':>9} {'/ local':>8} {'overhead per task (ms)':>23} {'CPU (s)':>8} {'/ local':>8}"
    )
    for name, values in rows.items():
        wall = statistics.median(w for w, _ in values)
        per_task = statistics.median(o for _, o in values)
        cpu = statistics.median(cpus[name])
        print(
            f"{name:<10} {wall:>9.2f} {wall / local:>8.2f} {1000 * per_task:>23.0f}"
            f" {cpu:>8.1f} {cpu / local_cpu:>8.2f}"
        )
    extra = [cold - warm for (cold, _), (warm, _) in zip(rows["ray cold"], rows["ray warm"], strict=True)]
    print(
        f"first run's extra seconds over the warm run of the same repeat: median {statistics.median(extra):.1f}"
        f" ({', '.join(f'{e:.1f}' for e in extra)})"
    )
    for name in ("ray warm", "ray cold"):
        ratio = statistics.median(w for w, _ in rows[name]) / local
        verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
        print(f"{name} / local = {ratio:.2f} (target <= {TARGET_RATIO}): {verdict} the target")


if __name__ == "__main__":
    main()
