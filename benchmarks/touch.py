"""Benchmark: teaching by touching, in one run.

- ``predict`` latency of the kernel interpreter on talos with 100, 1,000 and 10,000 stored examples, all
  pressing the same sensors (so that every example passes the same-sensor gate and is weighed: the worst
  case), target ≤ 1 ms at 10,000; the ridge, tree and elastic-net interpreters at 1,000 examples beside it.
- ``teach`` latency (one example added online) at 10,000 examples.
- ``sparse_projection`` latency with K = 10, 50 and 200 unit-norm random primitives on 32 joints (bounds
  ±0.5 rad on every value), DAQP and OSQP against the cvxpy reference (Clarabel) in the same run, with the
  largest objective difference to cvxpy.
- one full ``TouchEditor.touch`` on talos with both feet fixed and balance (interpretation, feasibility
  projection and its verification), against one all-pairs narrow phase of talos (``pin.computeDistances``
  over every active pair, no broad phase) on the same machine.

Medians over repeated calls (garbage collection off), of the wall time (``time.perf_counter``) and of
the process's CPU time (``time.process_time``, all its threads): on a shared, loaded machine the wall time
includes the time the process waits for a core, the CPU time does not. Ratios are printed beside absolute
times. ``--blas-threads N`` limits the BLAS thread pool (threadpoolctl) for the whole run: on two busy
cores OpenBLAS's worker threads, which spin while they wait for work, take CPU time from the main thread
in every small matrix product.

    python benchmarks/touch.py [--quick] [--blas-threads N]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import cvxpy as cp
import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_info, threadpool_limits

import kinesynth as ks

SEED = 0
PREDICT_TARGET_MS = 1.0
EXAMPLE_COUNTS = (100, 1_000, 10_000)
PRIMITIVE_COUNTS = (10, 50, 200)
JOINTS = 32
LAMBDA = 0.3
BOUND = 0.5


@dataclass(frozen=True)
class Timing:
    """Median wall and CPU time of one call, ms."""

    wall: float
    cpu: float

    def __str__(self) -> str:
        digits = 3 if self.wall < 10 else 1
        return f"{self.wall:.{digits}f} / {self.cpu:.{digits}f}"


def median_ms(call: Callable[[], object], repeats: int) -> Timing:
    """Median wall and CPU time of ``call`` in ms over ``repeats`` calls, after one untimed call."""
    call()
    walls, cpus = [], []
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            call()
            cpus.append(time.process_time() - start_cpu)
            walls.append(time.perf_counter() - start)
    finally:
        if enabled:
            gc.enable()
    return Timing(1e3 * statistics.median(walls), 1e3 * statistics.median(cpus))


def examples(robot: ks.Robot, count: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """``count`` examples that all press sensors 64 and 65 with varying strength, around standing."""
    touches = np.zeros((count, len(robot.skin)))
    touches[:, [64, 65]] = rng.uniform(0.2, 1.0, (count, 2))
    postures = robot.posture("standing") + rng.normal(0.0, 0.2, (count, robot.nq))
    return touches, postures, rng.normal(0.0, 0.1, (count, robot.nq))


def kernel_latency(
    robot: ks.Robot, count: int, rng: np.random.Generator, repeats: int
) -> tuple[Timing, Timing]:
    """Median predict and teach times (ms) of the kernel interpreter holding ``count`` examples."""
    touches, postures, responses = examples(robot, count, rng)
    interp = ks.TouchInterpreter(robot, "kernel").fit(touches, postures, responses)
    probe_touch, probe_posture = touches[0] * 0.9, postures[0] + 0.01
    predict = median_ms(partial(interp.predict, probe_touch, probe_posture), repeats)
    order = iter(range(10**9))

    def teach() -> None:
        i = next(order) % count
        interp.teach(touches[i], postures[i], responses[i])

    return predict, median_ms(teach, repeats)


def narrow_phase_ms(robot: ks.Robot, repeats: int) -> Timing:
    """One all-pairs narrow phase of ``robot`` (``pin.computeDistances`` over every active pair) at standing."""
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    configuration = robot.to_configuration(robot.posture("standing"))
    return median_ms(
        partial(pin.computeDistances, model, data, geometry, geometry_data, configuration), repeats
    )


def bench_interpreters(robot: ks.Robot, repeats: int, narrow: Timing) -> None:
    rng = np.random.default_rng(SEED)
    print("## predict and teach latency (talos, kernel regression; examples share the pressed sensors)\n")
    print(f"One all-pairs narrow phase of talos, measured in this run (wall / CPU): {narrow} ms.\n")
    print(
        "| stored examples | predict, wall / CPU (ms) | predict CPU / narrow phase CPU | target (CPU) "
        "| teach, wall / CPU (ms) |"
    )
    print("|---:|---:|---:|---|---:|")
    for count in EXAMPLE_COUNTS:
        predict, teach = kernel_latency(robot, count, rng, repeats)
        verdict = (
            "" if count != 10_000 else ("met" if predict.cpu <= PREDICT_TARGET_MS else "MISSED") + " (≤ 1 ms)"
        )
        print(f"| {count:,} | {predict} | {predict.cpu / narrow.cpu:.2f} | {verdict} | {teach} |")
    print("\n| method (1,000 examples) | predict, wall / CPU (ms) |")
    print("|---|---:|")
    touches, postures, responses = examples(robot, 1_000, rng)
    for method in ("passive", "ridge", "tree", "elastic_net"):
        interp = ks.TouchInterpreter(robot, method).fit(touches, postures, responses)
        print(f"| {method} | {median_ms(partial(interp.predict, touches[0], postures[0]), repeats)} |")
    print()


def cvxpy_solve(p: np.ndarray, F: np.ndarray) -> float:
    rho = cp.Variable(F.shape[1])
    value = F @ rho
    problem = cp.Problem(
        cp.Minimize(cp.sum_squares(p - value) + LAMBDA * cp.norm1(rho)), [value >= -BOUND, value <= BOUND]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem.solve(solver=cp.CLARABEL)
    return float(problem.value)


def bench_sparse(repeats: int) -> None:
    rng = np.random.default_rng(SEED)
    print(f"## sparse_projection latency ({JOINTS} joints, λ = {LAMBDA}, |Fρ| ≤ {BOUND}), wall / CPU (ms)\n")
    print("| K | DAQP | OSQP | cvxpy formulation | cvxpy / DAQP (wall, CPU) | max objective gap to cvxpy |")
    print("|---:|---:|---:|---:|---:|---:|")
    for k in PRIMITIVE_COUNTS:
        F = rng.normal(size=(JOINTS, k))
        F /= np.linalg.norm(F, axis=0)
        p = rng.normal(size=JOINTS)
        few = max(3, repeats // (1 + k // 25))
        reference = cvxpy_solve(p, F)
        times = {
            b: median_ms(partial(ks.sparse_projection, p, F, LAMBDA, -BOUND, BOUND, b), few)
            for b in ("daqp", "osqp")
        }
        gaps = [
            abs(ks.sparse_projection(p, F, LAMBDA, -BOUND, BOUND, b).objective - reference) for b in times
        ]
        peer = median_ms(partial(cvxpy_solve, p, F), few)
        daqp = times["daqp"]
        print(
            f"| {k} | {daqp} | {times['osqp']} | {peer} | {peer.wall / daqp.wall:.1f}, "
            f"{peer.cpu / daqp.cpu:.1f} | {max(gaps):.1e} |"
        )
    print()


def bench_editor(robot: ks.Robot, repeats: int, narrow: Timing) -> None:
    standing = robot.posture("standing")
    raised = standing.copy()
    raised[robot.joint_index("arm_left_4_joint")] = -1.0
    motion = ks.KeyframeMotion(
        [0.0, 1.0, 2.0], [standing, raised, standing], robot.joint_names, "minimum_jerk"
    )
    sensors = [i for i, link in enumerate(robot.skin.links) if link.startswith("arm_left")]
    interp = ks.TouchInterpreter(robot, "kernel")
    editor = ks.TouchEditor(robot, motion, interp, fixed_frames="feet", balance=True)
    touches = []
    for sensor in sensors:
        touch = np.zeros(len(robot.skin))
        touch[sensor] = 1.0
        touches.append(touch)
    at = [0]

    def touch_once() -> None:
        editor.touch(1.0, touches[at[0] % len(touches)])
        at[0] += 1

    edit_ms = median_ms(touch_once, repeats)
    print("## a full TouchEditor.touch on talos (feet fixed, balance) against one all-pairs narrow phase\n")
    print(
        f"| TouchEditor.touch, wall / CPU (ms) | all-pairs narrow phase, {len(robot.collision_pairs)} pairs, "
        "wall / CPU (ms) | ratio (CPU) |"
    )
    print("|---:|---:|---:|")
    print(f"| {edit_ms} | {narrow} | {edit_ms.cpu / narrow.cpu:.1f} |\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--blas-threads", type=int, default=None, help="limit the BLAS thread pool")
    args = parser.parse_args()
    repeats = 15 if args.quick else 100
    if args.blas_threads is not None:
        threadpool_limits(args.blas_threads, user_api="blas")
    pools = ", ".join(f"{pool['internal_api']} {pool['num_threads']}" for pool in threadpool_info())
    print(f"BLAS threads: {pools or 'no BLAS pool found'}\n")
    robot = ks.load_robot("talos")
    narrow = narrow_phase_ms(robot, repeats)
    bench_interpreters(robot, repeats, narrow)
    bench_sparse(max(5, repeats // 5))
    bench_editor(robot, max(5, repeats // 5), narrow)


if __name__ == "__main__":
    main()
