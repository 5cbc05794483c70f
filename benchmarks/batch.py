"""Benchmark: a 64-point sweep on the local process pool and on Ray, on the same cores, in the same run.

The sweep (8 x 8 points) is a keyframe motion of ``isac_arm`` timed with TOPP-RA at each point, the
results folder written as ``kinesynth run`` writes it (trajectories, metrics.json, scenario.yaml). Each
repeat runs it

- ``local``: ``--executor local --jobs 2`` (a pool of 2 spawned processes, started for the run, as the
  command does);
- ``ray``: ``--executor ray`` on a local Ray instance with 2 CPUs that is already running (as on a
  cluster), each point one task;
- ``ray cold``: the same, starting and stopping the instance within the run (what ``kinesynth run
  --executor ray`` without ``--address`` does on a laptop).

Reported: median wall time over repeats (local and ray alternate), the ratio ray / local with the target
(at most 1.3 for the running instance), and the overhead per task: the core-seconds of the run not
spent inside the tasks' own runs, ``(wall x cores - sum of task seconds) / tasks``.

    python benchmarks/batch.py [--quick]
"""

from __future__ import annotations

import argparse
import logging
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from kinesynth.scenario import load_scenario
from kinesynth.scenario.batch import run_scenarios
from kinesynth.scenario.executors import Executor, LocalExecutor, RayExecutor
from kinesynth.scenario.jobs import JobOutcome

CORES = 2
TARGET_RATIO = 1.3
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


def timed_run(folder: Path, executor: Callable[[], Executor], repeat: int) -> tuple[float, list[JobOutcome]]:
    scenario = load_scenario(folder / "sweep.yaml")
    started = time.perf_counter()
    outcomes, _ = run_scenarios([scenario], executor(), {scenario.name: folder / f"out-{repeat}"})
    wall = time.perf_counter() - started
    failed = [o.where for o in outcomes if o.error]
    if failed:
        raise SystemExit(f"benchmark run failed at {failed[:3]}: {outcomes[0].error}")
    return wall, outcomes


def overhead(wall: float, outcomes: Sequence[JobOutcome]) -> float:
    return (wall * CORES - sum(o.seconds for o in outcomes)) / len(outcomes)


def cold_ray() -> Executor:
    import ray

    ray.shutdown()
    return RayExecutor(cpus=CORES)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one repeat (default 3)")
    args = parser.parse_args(argv)
    import ray  # here, not at the top: the local pool's spawned workers import this module again

    repeats = 1 if args.quick else 3
    rows: dict[str, list[tuple[float, float]]] = {"local": [], "ray": [], "ray cold": []}
    with tempfile.TemporaryDirectory(prefix="kinesynth-bench-") as tmp:
        folder = Path(tmp)
        (folder / "sweep.yaml").write_text(SCENARIO, encoding="utf-8")
        points = len(load_scenario(folder / "sweep.yaml").variants)
        started = time.perf_counter()
        ray.init(
            address="local",
            num_cpus=CORES,
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.ERROR,
        )
        startup = time.perf_counter() - started
        timed_run(folder, lambda: RayExecutor(cpus=CORES), -1)  # the workers import kinesynth once
        for k in range(repeats):
            for name, make in (
                ("local", lambda: LocalExecutor(CORES)),
                ("ray", lambda: RayExecutor(cpus=CORES)),
            ):
                wall, outcomes = timed_run(folder, make, 2 * k + (name == "ray"))
                rows[name].append((wall, overhead(wall, outcomes)))
                print(f"  repeat {k + 1}/{repeats} {name}: {wall:.1f} s", flush=True)
        wall, outcomes = timed_run(folder, cold_ray, 100)
        rows["ray cold"].append((wall, overhead(wall, outcomes)))
        ray.shutdown()
    local = statistics.median(w for w, _ in rows["local"])
    print(
        f"\n{points}-point sweep on {CORES} cores (isac_arm keyframes + TOPP-RA per point, results written)"
    )
    print(f"Ray instance start (once): {startup:.1f} s\n")
    print(f"{'executor':<10} {'wall (s)':>9} {'/ local':>8} {'overhead per task (ms)':>23}")
    for name, values in rows.items():
        wall = statistics.median(w for w, _ in values)
        per_task = statistics.median(o for _, o in values)
        print(f"{name:<10} {wall:>9.2f} {wall / local:>8.2f} {1000 * per_task:>23.0f}")
    ratio = statistics.median(w for w, _ in rows["ray"]) / local
    verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
    print(f"\nray / local = {ratio:.2f} (target <= {TARGET_RATIO}, running instance): {verdict} the target")
    print("ray cold includes starting and stopping the local Ray instance (one repeat).")


if __name__ == "__main__":
    main()
