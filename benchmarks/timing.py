"""Benchmark: ``time_parameterize`` against raw TOPP-RA on the same path and grid, in the same run; the
jerk-limited timing against TOPP-RA + box filter and Ruckig.

For 6 joints (ur5) and 32 joints (talos), a seeded random path through 6 waypoints within the joint
limits, and TOPP-RA grids of 100, 500 and 1000 points and the grid ``time_parameterize`` chooses from
the path's geometry (``grid_points=None``). Both sides start from the waypoints and end with positions
sampled at 100 Hz:

- ours: ``ks.time_parameterize(robot, waypoints, grid_points=N)``: path, grid, TOPP-RA (velocity and
  acceleration limits, also at collocation points between grid points), parametrisation, vectorised
  verification against the limits (refinement or the small uniform slowdown that removes any excess
  between grid points), sampling, the ``Trajectory``;
- raw TOPP-RA: the same ``JointPath`` and the same grid (``make_grid(path, N)``), toppra's
  ``JointVelocityConstraint`` and ``JointAccelerationConstraint``, ``TOPPRA(..., solver_wrapper="seidel",
  parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0)``, then the output trajectory
  evaluated at the 100 Hz sample times. No verification. ``raw 1 thread`` is the same with BLAS limited
  to one thread (threadpoolctl), as ours runs TOPP-RA: on a busy machine waking OpenBLAS's threads for
  toppra's small matrix products costs tens of milliseconds, a gain of ours that is not the method's.

The table gives the median time over repeats (the sides alternate), the ratio ours / raw with the
target (at most 1.2) and ours / raw 1 thread, and the motion durations; ``raw excess`` is the largest
velocity or acceleration ratio of raw TOPP-RA's output on a 1 ms grid (1 = at the limit), the excess
ours removes. The load average is printed with the table (the machine is shared). The counts table gives
what does not depend on the load: TOPP-RA solves (1 + refinement rounds), grid points, LP rows per stage
(raw: 2 + 4n, toppra's interpolation discretisation of the acceleration limits and the two rows of the
next controllable set; ours adds the packed collocation rows of :mod:`kinesynth.solvers.timing.collocation`,
mostly padding that Seidel's LP passes over at the cost of one test each), the collocation rows in all
and the check points of the verification.

The jerk table (robot.jerk_limit): durations and solve times on the same seeded paths. TOPP-RA (no jerk
limit) on the C² path of mode "jerk_limited" is a lower bound on the NLP's duration on that path;
Ruckig (phase-synchronised, rest to rest) moves on straight lines and stops at every waypoint, a
different path: only point to point are the paths the same. ``NLP, Ruckig's path`` is the NLP on
Ruckig's path (each straight segment rest to rest, durations summed), the like-for-like comparison.

The projection section times ``project_trajectory`` on talos (32 joints) over 100 to 2000 samples of
the left arm swept into the torso and back, grazing (about 8 mm deep) and deep (the hand about 3 cm
deep), against one all-pairs narrow phase (``pin.computeDistances`` at standing) timed between the
projections: CPU and wall ratios per sample (target 0.1, issue 19) and the growth with the length.

    python benchmarks/timing.py [--quick]
"""

from __future__ import annotations

import argparse
import functools
import itertools
import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin
import toppra
import toppra.algorithm
import toppra.constraint as tc
from threadpoolctl import threadpool_limits

import kinesynth as ks
from kinesynth.solvers.timing import JointPath, make_grid
from kinesynth.solvers.timing.collocation import collocation_rows
from kinesynth.solvers.timing.laws import ConstAccelLaw
from kinesynth.solvers.timing.problem import build_problem
from kinesynth.solvers.timing.verification import check_law

try:
    from benchmarks.timers import median_cpu_seconds, median_seconds
    from benchmarks.workloads import PROJECTION_SWEEPS, arm_sweep
except ImportError:  # run as a script: python benchmarks/timing.py
    from timers import median_cpu_seconds, median_seconds  # type: ignore[no-redef]
    from workloads import PROJECTION_SWEEPS, arm_sweep  # type: ignore[no-redef]

ROBOTS = {"ur5": 6, "talos": 32}
GRID_SIZES: tuple[int | None, ...] = (100, 500, 1000, None)
WAYPOINTS = 6
RATE_HZ = 100.0
SEED = 0
TARGET_RATIO = 1.2


PROJECTION_SAMPLES = (100, 250, 500, 1000, 2000)
#: One timed call of the peer is this many all-pairs narrow phases (a span comparable to a projection's).
PEER_CALLS = 100
#: project_trajectory's target per sample, as a fraction of one all-pairs narrow phase (issue 19).
PROJECTION_TARGET = 0.1


def waypoints(robot: ks.Robot) -> np.ndarray:
    rng = np.random.default_rng(SEED)
    lower = np.maximum(robot.lower, -3.0)
    upper = np.minimum(robot.upper, 3.0)
    return rng.uniform(lower, upper, size=(WAYPOINTS, robot.nq))


def raw_toppra(robot: ks.Robot, points: np.ndarray, grid_points: int | None) -> tuple[np.ndarray, object]:
    """Raw TOPP-RA on our path and grid; positions at the output sample times, and the trajectory."""
    path = JointPath(points)
    grid = make_grid(path, grid_points)
    velocity = np.column_stack([-robot.velocity_limit, robot.velocity_limit])
    acceleration = np.column_stack([-robot.acceleration_limit, robot.acceleration_limit])
    constraints = [tc.JointVelocityConstraint(velocity), tc.JointAccelerationConstraint(acceleration)]
    instance = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel"
    )
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise RuntimeError("raw TOPP-RA failed")
    duration = float(trajectory.duration)
    times = np.append(np.arange(int(duration * RATE_HZ) + 1) / RATE_HZ, duration)
    return trajectory(times), trajectory


def raw_toppra_one_thread(robot: ks.Robot, points: np.ndarray, grid_points: int | None) -> object:
    """``raw_toppra`` with BLAS limited to one thread."""
    with threadpool_limits(limits=1, user_api="blas"):
        return raw_toppra(robot, points, grid_points)


def load_average() -> str:
    return ", ".join(f"{value:.1f}" for value in os.getloadavg())


def raw_excess(robot: ks.Robot, trajectory: object) -> float:
    """Largest |q̇| / v_max or |q̈| / a_max of raw TOPP-RA's output on a fine time grid (1 ms)."""
    duration = float(trajectory.duration)  # type: ignore[attr-defined]
    times = np.linspace(0.0, duration, int(duration * 1000) + 1)
    qd, qdd = trajectory(times, 1), trajectory(times, 2)  # type: ignore[operator]
    return float(
        max(np.max(np.abs(qd) / robot.velocity_limit), np.max(np.abs(qdd) / robot.acceleration_limit))
    )


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="time_parameterize against raw TOPP-RA")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, grids and jerk paths")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 15
    grids = (100, None) if args.quick else GRID_SIZES
    print(
        f"time_parameterize vs raw TOPP-RA (seidel, ParametrizeConstAccel), {WAYPOINTS} random waypoints, "
        f"output at {RATE_HZ:g} Hz, median of {repeats} runs, load average {load_average()}\n"
    )
    print(
        "| robot | joints | grid | ours (ms) | raw TOPP-RA (ms) | ratio | target | raw 1 thread (ms) | ratio "
        "| duration ours / raw (s) | raw excess |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst = 0.0
    for name, joints in ROBOTS.items():
        robot = ks.load_robot(name)
        assert robot.nq == joints
        points = waypoints(robot)
        for grid_points in grids:
            result = ks.solvers.timing.time_parameterize_detailed(
                robot, points, grid_points=grid_points, rate_hz=RATE_HZ
            )
            _, trajectory = raw_toppra(robot, points, grid_points)
            ours, raw, single = median_seconds(
                [
                    lambda r=robot, p=points, g=grid_points: ks.time_parameterize(
                        r, p, grid_points=g, rate_hz=RATE_HZ
                    ),
                    lambda r=robot, p=points, g=grid_points: raw_toppra(r, p, g),
                    lambda r=robot, p=points, g=grid_points: raw_toppra_one_thread(r, p, g),
                ],
                repeats,
            )
            ratio = ours / raw
            worst = max(worst, ratio)
            status = "ok" if ratio <= TARGET_RATIO else "MISSED"
            grid = f"{result.grid_size} (auto)" if grid_points is None else str(grid_points)
            print(
                f"| {name} | {joints} | {grid} | {ours * 1e3:.1f} | {raw * 1e3:.1f} | {ratio:.2f} | "
                f"<= {TARGET_RATIO:g} ({status}) | {single * 1e3:.1f} | {ours / single:.2f} | "
                f"{result.duration:.3f} / {float(trajectory.duration):.3f} | "  # type: ignore[attr-defined]
                f"{raw_excess(robot, trajectory):.3f} |",
                flush=True,
            )
    print(f"\nworst ratio {worst:.2f} (target <= {TARGET_RATIO:g}); load average {load_average()}")
    print_counts(grids)
    projection_benchmark(args.quick)


def print_counts(grids: Sequence[int | None]) -> None:
    """The deterministic counts of ``time_parameterize`` on the benchmark's paths (see the docstring)."""
    print(
        "\n| robot | grid | solves | final grid | LP rows / stage raw | ours (packed width) | collocation rows "
        "| of joints × intervals × 5 | check points |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in ROBOTS:
        robot = ks.load_robot(name)
        for grid_points in grids:
            result = ks.solvers.timing.time_parameterize_detailed(
                robot, waypoints(robot), grid_points=grid_points, rate_hz=RATE_HZ
            )
            problem, _ = build_problem(robot, waypoints(robot), 1.0, 1.0, False, 1.0, RATE_HZ, "time_optimal")
            rows = collocation_rows(problem.path, result.grid, problem.velocity, problem.acceleration)
            checks = check_law(problem, ConstAccelLaw(result.grid, result.path_speed, problem.path.knots))
            plain = 2 + 4 * robot.nq
            everywhere = 5 * robot.nq * (result.grid.size - 1)
            print(
                f"| {name} | {grid_points or 'auto'} | {result.refinement_rounds + 1} | {result.grid_size} | "
                f"{plain} | {plain + rows.a.shape[1]} | {result.inner_rows} | {result.inner_rows / everywhere:.3f} "
                f"| {checks.times.size} |",
                flush=True,
            )


def narrow_phase(robot: ks.Robot) -> Callable[[], object]:
    """One all-pairs narrow phase of ``robot`` at standing: ``pin.computeDistances`` over every active pair
    (forward kinematics and geometry placements included), the unit of the latency targets."""
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    configuration = robot.to_configuration(robot.posture("standing"))
    return functools.partial(pin.computeDistances, model, data, geometry, geometry_data, configuration)


def projection_benchmark(quick: bool) -> None:
    """project_trajectory on talos (32 joints) for 100 to 2000 samples, grazing and deep sweeps: the time
    per sample against one all-pairs narrow phase measured in the same run (interleaved, medians; the
    narrow phase repeated so that both sides are timed over similar spans), and the growth with length."""
    robot = ks.load_robot("talos")
    repeats = 1 if quick else 5
    peer = narrow_phase(robot)

    def many_peers() -> None:
        for _ in range(PEER_CALLS):
            peer()

    print(
        f"\nproject_trajectory, talos ({robot.nq} joints, {len(robot.collision_pairs)} active pairs), "
        f"left arm swept into the torso and back, median of {repeats}; the unit is one all-pairs narrow "
        "phase at standing (pin.computeDistances), timed between the projections; CPU time of this process "
        "(wall time in brackets)\n"
    )
    print(
        "| case | samples | deepest (mm) | samples below margin | ms | narrow phase (ms) | "
        "per sample / narrow phase | target | SQP iterations | changed samples |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|---:|---:|")
    for case in PROJECTION_SWEEPS:
        per_sample = {}
        for samples in PROJECTION_SAMPLES[:3] if quick else PROJECTION_SAMPLES:
            traj = arm_sweep(robot, samples, case)
            depth = [robot.collision_distances(q, max_distance=0.02).min_distance for q in traj.positions]
            result = ks.project_trajectory(robot, traj, margin=0.01)
            (ours_wall, ours), (unit_wall, unit) = median_cpu_seconds(
                [lambda t=traj: ks.project_trajectory(robot, t, margin=0.01), many_peers], repeats
            )
            unit, unit_wall = unit / PEER_CALLS, unit_wall / PEER_CALLS
            ratio, ratio_wall = ours / samples / unit, ours_wall / samples / unit_wall
            per_sample[samples] = ours / samples
            status = "ok" if ratio <= PROJECTION_TARGET else "MISSED"
            print(
                f"| {case} | {samples} | {-1e3 * min(depth):.1f} | {sum(d < 0.01 for d in depth)} | "
                f"{ours * 1e3:.0f} ({ours_wall * 1e3:.0f}) | {unit * 1e3:.2f} ({unit_wall * 1e3:.2f}) | "
                f"{ratio:.3f} ({ratio_wall:.3f}) | <= {PROJECTION_TARGET:g} ({status}) | "
                f"{result.iterations} | {result.changed_samples} |",
                flush=True,
            )
        lengths = sorted(per_sample)
        print(
            f"\n{case}: CPU time per sample at {lengths[-1]} samples / at {lengths[0]}: "
            f"{per_sample[lengths[-1]] / per_sample[lengths[0]]:.2f} (1 = linear in samples)\n"
        )


JERK_ROBOTS = ("isac_arm", "ur5", "panda")
JERK_PATHS = {"point-to-point": 2, "5 waypoints": 5}


def ruckig_duration(robot: ks.Robot, points: np.ndarray, columns: list[int]) -> float:
    """Ruckig (phase-synchronised: straight lines in joint space), rest to rest through each waypoint in
    turn: the community version plans between two states, so it stops at every waypoint."""
    from ruckig import InputParameter, Result, Ruckig, Synchronization
    from ruckig import Trajectory as RuckigTrajectory

    n = len(columns)
    otg, total = Ruckig(n), 0.0
    for a, b in itertools.pairwise(points):
        inp = InputParameter(n)
        inp.current_position, inp.target_position = a.tolist(), b.tolist()
        inp.current_velocity = inp.current_acceleration = [0.0] * n
        inp.target_velocity = inp.target_acceleration = [0.0] * n
        inp.max_velocity = robot.velocity_limit[columns].tolist()
        inp.max_acceleration = robot.acceleration_limit[columns].tolist()
        inp.max_jerk = robot.jerk_limit[columns].tolist()
        inp.synchronization = Synchronization.Phase
        trajectory = RuckigTrajectory(n)
        if otg.calculate(inp, trajectory) not in (Result.Working, Result.Finished):
            return float("nan")
        total += trajectory.duration
    return total


def nlp_on_ruckig_path(robot: ks.Robot, points: np.ndarray, joints: list[str]) -> float:
    """The jerk-limited NLP on Ruckig's path: each straight segment rest to rest, durations summed."""
    return sum(
        ks.time_parameterize(
            robot, ks.Trajectory([0.0, 1.0], np.array([a, b]), joints), mode="jerk_limited"
        ).duration
        for a, b in itertools.pairwise(points)
    )


def timed_median(call: Callable[[], object], repeats: int) -> tuple[object, float]:
    """The value of ``call`` (or a failure label) and its median wall time over ``repeats``."""
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        try:
            value = call()
        except ks.KinesynthError as err:
            value = f"failed: {type(err).__name__}"
        times.append(time.perf_counter() - start)
    return value, statistics.median(times)


def jerk_benchmark(quick: bool) -> None:
    """Durations and solve times on the same paths: TOPP-RA (lower bound), TOPP-RA + box filter
    (max_jerk), the jerk-limited NLP, Ruckig, and the NLP on Ruckig's path."""
    repeats = 1 if quick else 3
    robots = ("panda",) if quick else JERK_ROBOTS  # quick: panda point to point only
    print(
        f"\njerk-limited timing (robot.jerk_limit), seeded random paths, median of {repeats}, "
        f"load average {load_average()}\n"
    )
    print(
        "| robot | path | TOPP-RA (s) | TOPP-RA + box (s, ms) | jerk NLP (s, ms) | NLP / TOPP-RA "
        "| Ruckig (s, ms) | NLP, Ruckig's path (s) | that / Ruckig |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in robots:
        robot = ks.load_robot(name)
        joints = [joint for joint in robot.joint_names if "finger" not in joint]
        columns = [robot.joint_index(joint) for joint in joints]
        rng = np.random.default_rng(SEED)
        lower, upper = np.maximum(robot.lower[columns], -2.5), np.minimum(robot.upper[columns], 2.5)
        for label, count in list(JERK_PATHS.items())[: 1 if quick else None]:
            points = rng.uniform(lower, upper, size=(count, len(columns)))
            motion = ks.Trajectory(np.arange(float(count)), points, joints)
            jerk = robot.jerk_limit[columns]
            durations, cells, lower_bound = [], [], float("nan")
            for call in (
                functools.partial(ks.time_parameterize, robot, motion, max_jerk=jerk),
                functools.partial(
                    ks.solvers.timing.time_parameterize_detailed, robot, motion, mode="jerk_limited"
                ),
                functools.partial(ruckig_duration, robot, points, columns),
            ):
                value, seconds = timed_median(call, repeats)
                if isinstance(value, ks.solvers.timing.TimingResult):
                    lower_bound = float(value.toppra_duration or "nan")  # the warm start: TOPP-RA, C² path
                duration = value.duration if hasattr(value, "duration") else value
                durations.append(duration)
                shown = duration if isinstance(duration, str) else f"{duration:.3f}"
                cells.append(f"{shown}, {seconds * 1e3:.0f}")
            same = nlp_on_ruckig_path(robot, points, joints)
            nlp, ruckig = durations[1], durations[2]
            versus = f"{nlp / lower_bound:.3f}" if isinstance(nlp, float) else "-"
            print(
                f"| {name} | {label} | {lower_bound:.3f} | {cells[0]} | {cells[1]} | {versus} | "
                f"{cells[2]} | {same:.3f} | {same / ruckig:.3f} |",
                flush=True,
            )
    print(
        "\nTOPP-RA ignores the jerk limit: a lower bound on the NLP's duration on the same (C²) path. Ruckig "
        "moves on straight lines and stops at every waypoint; the NLP on that path is the last two columns."
    )


if __name__ == "__main__":
    main()
    jerk_benchmark("--quick" in sys.argv)
