"""Benchmark: ``Robot.collision_distances`` against Pinocchio's ``computeDistances`` in the same run.

For talos and g1, at the standing posture (the forward-kinematics cache cleared before every call, so
kinematics is counted) and at 100 seeded random postures within the joint limits, for
``max_distance`` in (0.02, 0.05, None), the median time per call (the median over repeats of the
per-repeat median). The peer is ``pinocchio.computeDistances`` over the same active pairs, without
broad phase (forward kinematics, geometry placements, every pair's narrow phase), timed alone and
with the distances read out into a NumPy array (what a caller needs). Both sides build the full
configuration with ``robot.to_configuration(q)`` inside the timed call.

The peer's GeometryData keeps each pair's last GJK guess (Pinocchio's default), so at a repeated
posture (the neutral and standing sets) its GJK starts from the previous call's answer. Ours starts
every pair from the guess of fresh data, so that results depend on the posture only. ``cold peer``
is the peer with its guesses reset to fresh data's before each call (the reset untimed): the same
narrow phase as ours, over all pairs.

    python benchmarks/collision.py [--quick]
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

import kinesynth as ks

ROBOTS = ("talos", "g1")
MAX_DISTANCES: tuple[float | None, ...] = (0.02, 0.05, None)
RANDOM_POSTURES = 100
SEED = 0
#: Target time per call (µs); only talos has one.
TARGETS_US = {"talos": 250.0}
#: The interactive-speed target: at ``max_distance`` 0.02, at most this fraction of the peer, every set.
TARGET_RATIO = 0.25
TARGET_MAX_DISTANCE = 0.02
#: The clock of every timing: wall time (the default) or this thread's CPU time (``--clock cpu``: on a
#: machine shared with other processes, the time slices lost to them do not count).
CLOCKS = {"wall": time.perf_counter_ns, "cpu": time.thread_time_ns}
clock = CLOCKS["wall"]


@dataclass(frozen=True)
class Row:
    robot: str
    postures: str
    max_distance: float | None
    ours_us: float
    peer_us: float
    peer_read_us: float
    peer_cold_us: float
    narrow_pairs: float
    active_pairs: int


def time_calls(call: Callable[[np.ndarray], object], postures: Sequence[np.ndarray], before=None) -> float:
    """Median time (µs) of ``call(q)`` over ``postures``; ``before()`` runs untimed before each call."""
    times = np.empty(len(postures))
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for k, q in enumerate(postures):
            if before is not None:
                before()
            start = clock()
            call(q)
            times[k] = clock() - start
    finally:
        if gc_was_enabled:
            gc.enable()
    return float(np.median(times)) / 1000.0


def median_of_medians(
    call: Callable[[np.ndarray], object], postures: Sequence[np.ndarray], repeats: int, before=None
) -> float:
    time_calls(call, postures[: min(len(postures), 10)], before)  # warm up
    return statistics.median(time_calls(call, postures, before) for _ in range(repeats))


def posture_sets(robot: ks.Robot, standing_calls: int) -> dict[str, list[np.ndarray]]:
    rng = np.random.default_rng(SEED)
    return {
        "neutral": [robot.posture("neutral")] * standing_calls,
        "standing": [robot.posture("standing")] * standing_calls,
        f"random ({RANDOM_POSTURES})": [
            rng.uniform(robot.lower, robot.upper) for _ in range(RANDOM_POSTURES)
        ],
    }


def bench_robot(name: str, repeats: int, standing_calls: int) -> list[Row]:
    robot = ks.load_robot(name)
    model, geometry_model = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    active = len(robot.collision_pairs)
    assert len(geometry_model.collisionPairs) == active, "peer and ours must see the same pairs"

    def peer(q: np.ndarray) -> None:
        pin.computeDistances(model, data, geometry_model, geometry_data, robot.to_configuration(q))

    def peer_read(q: np.ndarray) -> np.ndarray:
        pin.computeDistances(model, data, geometry_model, geometry_data, robot.to_configuration(q))
        return np.array([result.min_distance for result in geometry_data.distanceResults])

    def clear_fk() -> None:
        robot.invalidate_kinematics()

    fresh = pin.GeometryData(geometry_model).distanceRequests
    cold = coal.DistanceResult()  # a result that holds fresh data's guess, copied with ``updateGuess``
    if len(fresh):
        cold.cached_gjk_guess = fresh[0].cached_gjk_guess.copy()
        cold.cached_support_func_guess = fresh[0].cached_support_func_guess.copy()
    requests = list(geometry_data.distanceRequests)

    def reset_guesses() -> None:
        for request in requests:
            request.updateGuess(cold)

    rows = []
    for label, postures in posture_sets(robot, standing_calls).items():
        before = clear_fk if label in ("neutral", "standing") else None
        peer_us = median_of_medians(peer, postures, repeats, before)
        peer_read_us = median_of_medians(peer_read, postures, repeats, before)

        def cold_before(before: Callable[[], None] | None = before) -> None:
            reset_guesses()
            if before is not None:
                before()

        peer_cold_us = median_of_medians(peer, postures, repeats, cold_before)
        # Sanity: ours without broad phase gives the peer's distances (GJK warm starts differ by ~1e-6 m).
        check = postures[: min(len(postures), 5)]
        for q in check:
            ours = robot.collision_distances(q).distance
            np.testing.assert_allclose(ours, peer_read(q), rtol=0, atol=1e-5)
        for max_distance in MAX_DISTANCES:

            def ours(q: np.ndarray, max_distance: float | None = max_distance) -> object:
                return robot.collision_distances(q, max_distance=max_distance)

            ours_us = median_of_medians(ours, postures, repeats, before)
            narrow = [
                int(robot.collision_distances(q, max_distance=max_distance).exact.sum()) for q in postures
            ]
            rows.append(
                Row(
                    name,
                    label,
                    max_distance,
                    ours_us,
                    peer_us,
                    peer_read_us,
                    peer_cold_us,
                    float(np.median(narrow)),
                    active,
                )
            )
    return rows


def markdown(rows: Sequence[Row]) -> str:
    header = (
        "| robot | posture set | max_distance (m) | median µs | peer µs | peer + read-out µs | "
        "cold peer µs | ratio (ours / peer) | ratio (ours / peer + read-out) | ratio (ours / cold peer) | "
        "narrow-phase pairs | target | "
        f"ratio target (≤ {TARGET_RATIO:g} at {TARGET_MAX_DISTANCE:g} m) |"
    )
    lines = [header, "|" + "---|" * header.count(" | ") + "---|"]
    for r in rows:
        target = TARGETS_US.get(r.robot)
        verdict = (
            "—" if target is None else f"≤ {target:.0f} µs: {'met' if r.ours_us <= target else 'missed'}"
        )
        limit = "None" if r.max_distance is None else f"{r.max_distance:g}"
        ratio = r.ours_us / r.peer_us
        ratio_verdict = (
            ("met" if ratio <= TARGET_RATIO else "MISSED") if r.max_distance == TARGET_MAX_DISTANCE else "—"
        )
        lines.append(
            f"| {r.robot} | {r.postures} | {limit} | {r.ours_us:.1f} | {r.peer_us:.1f} | "
            f"{r.peer_read_us:.1f} | {r.peer_cold_us:.1f} | "
            f"{r.ours_us / r.peer_us:.2f} | {r.ours_us / r.peer_read_us:.2f} | {r.ours_us / r.peer_cold_us:.2f} | "
            f"{r.narrow_pairs:g} / {r.active_pairs} | {verdict} | {ratio_verdict} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="collision_distances vs pinocchio.computeDistances")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and standing calls")
    parser.add_argument(
        "--clock", choices=sorted(CLOCKS), default="wall", help="wall time or thread CPU time"
    )
    args = parser.parse_args(argv)
    global clock
    clock = CLOCKS[args.clock]
    repeats, standing_calls = (3, 50) if args.quick else (5, 200)
    rows = [row for name in ROBOTS for row in bench_robot(name, repeats, standing_calls)]
    print(
        f"## collision distances (median of {repeats} per-repeat medians; standing: {standing_calls} calls, "
        f"FK cache cleared before each; random: {RANDOM_POSTURES} postures, seed {SEED}; {args.clock} clock; "
        f"load average {os.getloadavg()[0]:.1f})\n"
    )
    print(markdown(rows))
    print(
        "\nnarrow-phase pairs: median over the posture set of the pairs our broad phase passes on "
        "(the peer always computes all active pairs)."
    )


if __name__ == "__main__":
    main()
