"""Benchmark: ``project_posture`` against PlaCo's ``KinematicsSolver`` on the same requests, in one run.

For talos and g1, seeded requests (``--requests N``, default 200, 20 with ``--quick``):

- near: half of them, the standing posture (talos: half sitting; g1: neutral) + N(0, 0.3 rad) on
  every joint, clipped to the limits;
- wild: the other half, uniform in [lower − 0.3, upper + 0.3] (outside the limits, often colliding);
- feet + balance: N requests, standing + N(0, 0.2 rad) on every joint (legs, torso, arms, grippers,
  head; not clipped), with both feet held at their standing placement and the centre of mass over
  the support polygon: ``project_posture(robot, q, fixed_frames="feet", balance=True, start=standing)``.

The request sets of the issue on interactive speed (their own seeded stream, so the sets above do not
change):

- near edit: standing with 3 random joints moved by N(0, 0.15 rad), clipped to the limits, projected
  from ``start=standing`` (an editor's touch or joint drag);
- near edit + feet: the same requests with both feet held and balance (``start=standing``);
- wild (normal): N(0, 0.35 × range) around neutral, no start.

Every set also reports the ratio of our median to one all-pairs narrow phase: ``pin.computeDistances``
over all the robot's active pairs (forward kinematics and geometry placements included, its
``GeometryData`` kept between calls), timed at each request's posture (clipped to the limits)
interleaved with the solvers, request by request, in the same run.

A last table gives, for ours (DAQP) in every set, the mean and median per request of the deterministic
work counts (``PostureResult.work``: evaluations, QPs, QPs solved without the buffer, elastic QPs,
rejected steps, evaluations of second-order corrections), which do not depend on the machine's load.

Methods: ours with the DAQP backend (the default) and the OSQP backend (every request), ours with the cvxpy backend (the first
``--cvxpy-requests`` of each set; 5 with ``--quick``) and PlaCo (every request; see
``placo_peer.py`` for its configuration). PlaCo starts where ours starts (the request clipped to
the limits, or standing for the feet set); when ours cannot get feasible from there it restarts from
the robot's reference posture, and PlaCo gets the same restart when its QP raises. Each call is
timed alone (garbage collection off), after three untimed warm-up requests per method and set.

Every result is verified here, independently of the solvers: joint limits (``robot.within_limits``),
every active pair's true distance at least ``robot.pair_margins(margin) − 1e-4`` m, and for the feet
set the soles within 1e-4 m and 1e-3 rad of their standing placement and the centre of mass inside
the support polygon shrunk by the balance margin (1e-4 m tolerance). An ``InfeasibleError`` (ours)
or an exception from PlaCo's QP counts as a failure, and not as feasible.

    python benchmarks/posture.py [--quick] [--requests N] [--cvxpy-requests K] [--seed S]
"""

from __future__ import annotations

import argparse
import gc
import itertools
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import pinocchio as pin

import kinesynth as ks
from kinesynth.errors import InfeasibleError
from kinesynth.robots.support import SupportPolygon, support_polygon
from kinesynth.solvers import linearisation, posture

try:
    from benchmarks.placo_peer import PeerResult, PlacoPeer
except ImportError:  # run as a script: python benchmarks/posture.py
    from placo_peer import PeerResult, PlacoPeer  # type: ignore[no-redef]

ROBOTS = ("talos", "g1")
MARGIN = 0.01
BALANCE_MARGIN = 0.01
SEED = 0
NEAR_SIGMA = 0.3
WILD_OVERSHOOT = 0.3
FEET_SIGMA = 0.2
WARMUP = 3
DISTANCE_TOLERANCE = 1e-4
FRAME_POSITION_TOLERANCE = 1e-4
FRAME_ROTATION_TOLERANCE = 1e-3
BALANCE_TOLERANCE = 1e-4
EDIT_JOINTS = 3
EDIT_SIGMA = 0.15
WILD_SPREAD = 0.35
#: The targets kept from the posture-projection issue, for the default backend (DAQP) on talos: speed-up
#: over PlaCo and feasibility. Its absolute medians (0.5 ms, 1.5 ms) were replaced by the ratios to one
#: all-pairs narrow phase below (the interactive-speed issue).
TARGET_SETS = ("no frames", "feet + balance")
TARGET_METHOD = "ours (daqp)"
TARGET_ROBOT = "talos"
TARGET_SPEEDUP = 3.0
#: The interactive-speed targets (talos and g1): median latency / one all-pairs narrow phase.
TARGET_UNITS = {"near edit": 1.0, "near edit + feet": 2.0, "wild (normal)": 3.0}
#: Request sets with both feet held and balance, and those that start at the standing posture.
FEET_SETS = ("feet + balance", "near edit + feet")
STANDING_START = ("feet + balance", "near edit", "near edit + feet")

METHODS = ("ours (osqp)", "ours (daqp)", "ours (cvxpy)", "PlaCo")


# ---------------------------------------------------------------------------------------- requests
def requests(robot: ks.Robot, count: int, seed: int) -> dict[str, list[np.ndarray]]:
    """The seeded request sets: near and wild (no fixed frames), feet + balance."""
    rng = np.random.default_rng(seed)
    standing = robot.posture("standing")
    near_count = count // 2
    near = [
        np.clip(standing + rng.normal(0.0, NEAR_SIGMA, robot.nq), robot.lower, robot.upper)
        for _ in range(near_count)
    ]
    wild = [
        rng.uniform(robot.lower - WILD_OVERSHOOT, robot.upper + WILD_OVERSHOOT)
        for _ in range(count - near_count)
    ]
    feet = [standing + rng.normal(0.0, FEET_SIGMA, robot.nq) for _ in range(count)]
    return {"near": near, "wild": wild, "feet + balance": feet} | interactive_requests(robot, count, seed)


def interactive_requests(robot: ks.Robot, count: int, seed: int) -> dict[str, list[np.ndarray]]:
    """The interactive-speed sets: near edits (with and without feet) and wild normal requests."""
    rng = np.random.default_rng([seed, 19])
    standing, neutral = robot.posture("standing"), robot.posture("neutral")
    edits = []
    for _ in range(count):
        q = standing.copy()
        joints = rng.choice(robot.nq, EDIT_JOINTS, replace=False)
        q[joints] += rng.normal(0.0, EDIT_SIGMA, EDIT_JOINTS)
        edits.append(np.clip(q, robot.lower, robot.upper))
    spread = WILD_SPREAD * (robot.upper - robot.lower)
    wild = [neutral + rng.normal(0.0, 1.0, robot.nq) * spread for _ in range(count)]
    return {"near edit": edits, "near edit + feet": [q.copy() for q in edits], "wild (normal)": wild}


# ------------------------------------------------------------------------------------ verification
@dataclass(frozen=True)
class Checks:
    """What a result must satisfy, computed once per robot and request set."""

    margins: np.ndarray
    frames: tuple[str, ...] = ()
    targets: tuple[pin.SE3, ...] = ()
    support: SupportPolygon | None = None


def checks_for(robot: ks.Robot, request_set: str) -> Checks:
    margins = robot.pair_margins(MARGIN)
    if request_set not in FEET_SETS:
        return Checks(margins)
    standing = robot.posture("standing")
    frames = tuple(robot.feet)
    targets = tuple(robot.frame_placement(standing, frame) for frame in frames)
    data = robot.update_kinematics(standing)
    support = support_polygon(robot.model, robot.collision_model, data, [robot.frame_id(f) for f in frames])
    return Checks(margins, frames, targets, support)


def verify(
    robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray | None, checks: Checks
) -> tuple[tuple[str, ...], float]:
    """The checks ``q`` fails (empty: verified feasible) and its largest distance shortfall (m)."""
    failed = []
    if not robot.within_limits(q):
        failed.append("limits")
    distances = robot.collision_distances(q, base_pose=base_pose).distance
    shortfall = float(np.max(checks.margins - distances, initial=0.0))
    if np.any(distances < checks.margins - DISTANCE_TOLERANCE):
        failed.append("collision")
    for frame, target in zip(checks.frames, checks.targets, strict=True):
        placement = robot.frame_placement(q, frame, base_pose)
        position = np.linalg.norm(placement.translation - target.translation)
        rotation = np.linalg.norm(pin.log3(target.rotation.T @ placement.rotation))
        if position > FRAME_POSITION_TOLERANCE or rotation > FRAME_ROTATION_TOLERANCE:
            failed.append("feet")
            break
    if checks.support is not None:
        com = robot.center_of_mass(q, base_pose)[:2]
        if not checks.support.shrunk(BALANCE_MARGIN).contains(com, BALANCE_TOLERANCE):
            failed.append("balance")
    return tuple(failed), shortfall


# ------------------------------------------------------------------------------------------ running
@dataclass
class Outcome:
    """One request solved by one method."""

    ms: float
    failed: tuple[str, ...]
    failure: str | None = None
    iterations: int = 0
    shortfall: float = 0.0
    limit_excess: float = 0.0
    gap: float = float("nan")  # ½‖q − q_des‖² (rad²): how close the result is to the request
    work: dict[str, int] = field(default_factory=dict)  # ours: PostureResult.work (deterministic counts)

    @property
    def verified(self) -> bool:
        return not self.failed


@dataclass
class Row:
    robot: str
    request_set: str
    method: str
    outcomes: list[Outcome] = field(default_factory=list)
    peer_ms: list[float] = field(default_factory=list)  # PlaCo's times on the same requests
    unit_ms: list[float] = field(default_factory=list)  # one all-pairs narrow phase at the same requests

    def times(self) -> np.ndarray:
        return np.array([o.ms for o in self.outcomes])


#: The clock of every timing: wall time (``--clock wall``, the default) or this thread's CPU time
#: (``--clock cpu``: on a machine shared with other processes, the time slices lost to them do not count).
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
clock = CLOCKS["wall"]


def timed(call: Callable[[], object]) -> tuple[float, object]:
    """Time (ms, on ``clock``) of ``call()`` with the garbage collector off, and its result or exception."""
    enabled = gc.isenabled()
    gc.disable()
    start = clock()
    try:
        result: object = call()
    except Exception as exception:
        result = exception
    elapsed = (clock() - start) * 1e3
    if enabled:
        gc.enable()
    return elapsed, result


def verified_outcome(
    robot: ks.Robot,
    ms: float,
    q: np.ndarray,
    base_pose: np.ndarray | None,
    iterations: int,
    checks: Checks,
    desired: np.ndarray,
) -> Outcome:
    failed, shortfall = verify(robot, q, base_pose, checks)
    excess = float(np.max(np.maximum(q - robot.upper, robot.lower - q), initial=0.0))
    gap = 0.5 * float(np.sum((q - desired) ** 2))
    return Outcome(ms, failed, None, iterations, shortfall, excess, gap)


def run_ours(robot: ks.Robot, q: np.ndarray, checks: Checks, backend: str, from_standing: bool) -> Outcome:
    feet = bool(checks.frames)
    options: dict[str, object] = {"fixed_frames": "feet", "balance": True} if feet else {}
    if from_standing:
        options["start"] = robot.posture("standing")

    def call() -> posture.PostureResult:
        return posture.project_posture(
            robot, q, MARGIN, backend=backend, balance_margin=BALANCE_MARGIN, **options
        )

    ms, result = timed(call)
    if isinstance(result, InfeasibleError):
        return Outcome(ms, ("failure",), "InfeasibleError")
    if isinstance(result, Exception):
        return Outcome(ms, ("failure",), f"{type(result).__name__}: {str(result)[:80]}")
    assert isinstance(result, posture.PostureResult)
    outcome = verified_outcome(robot, ms, result.q, result.base_pose, result.iterations, checks, q)
    outcome.work = dict(result.work)
    return outcome


@cache
def reference_start(robot: ks.Robot) -> np.ndarray:
    """Where ours restarts when the clipped request cannot be made feasible (its reference posture)."""
    return robot.posture(robot.clearest_posture)


def run_peer(robot: ks.Robot, peer: PlacoPeer, q: np.ndarray, checks: Checks, from_standing: bool) -> Outcome:
    feet = bool(checks.frames)
    start = robot.posture("standing") if from_standing else np.clip(q, robot.lower, robot.upper)
    fallback = reference_start(robot)

    def call():
        result = peer.solve(q, robot.to_configuration(start))
        if result.error is not None and not feet:  # the same restart ours makes
            retry = peer.solve(q, robot.to_configuration(fallback))
            return PeerResult(retry.q, retry.base_pose, result.iterations + retry.iterations, retry.error)
        return result

    ms, result = timed(call)
    if isinstance(result, Exception):
        return Outcome(ms, ("failure",), f"{type(result).__name__}: {str(result)[:80]}")
    if result.error is not None:
        return Outcome(ms, ("failure",), result.error.split(" (")[0], result.iterations)
    return verified_outcome(robot, ms, result.q, result.base_pose, result.iterations, checks, q)


def placo_margin(robot: ks.Robot) -> tuple[float, str | None]:
    """PlaCo's one margin for every pair: ours, unless that makes its QP infeasible at the robot's own
    standing posture (pairs closer than the margin by design, whose margins ours caps at their
    clearance); then the smallest of our capped pair margins, and a note saying so."""
    standing = robot.posture("standing")
    probe = PlacoPeer(robot, MARGIN, MARGIN + linearisation.ACTIVATION).solve(
        standing, robot.to_configuration(standing)
    )
    if probe.error is None:
        return MARGIN, None
    smallest = float(robot.pair_margins(MARGIN).min())
    close = int(np.sum(robot.pair_margins(MARGIN) < MARGIN))
    ours = f"{MARGIN * 1e3:g} mm"
    return smallest, (
        f"{robot.name}: PlaCo's margin is {smallest * 1e3:.2f} mm, not {ours}: with {ours} its hard "
        f"self-collision QP is infeasible at the standing posture ({probe.error.split(':')[0]}), where "
        f"{close} pairs sit closer than {ours} by design (ours caps those pairs' margins at their "
        "standing clearance; PlaCo has one margin for all pairs)"
    )


def make_peer(robot: ks.Robot, checks: Checks, margin: float) -> PlacoPeer:
    trigger = MARGIN + linearisation.ACTIVATION
    return PlacoPeer(robot, margin, trigger, checks.frames, checks.targets, checks.support, BALANCE_MARGIN)


def bench_robot(name: str, count: int, cvxpy_count: int, seed: int) -> tuple[list[Row], list[str]]:
    robot = ks.load_robot(name)
    unit = narrow_phase_unit(robot)
    sets = requests(robot, count, seed)
    warmups = requests(robot, 2 * WARMUP, seed + 1)
    margin, note = placo_margin(robot)
    rows, notes = [], [note] if note else []
    for request_set, qs in sets.items():
        checks = checks_for(robot, request_set)
        peer = make_peer(robot, checks, margin)
        if request_set == "near":
            notes.append(f"{name}: PlaCo geometry {peer.setup.geometry}; pairs {peer.setup.pairs}")
        standing = request_set in STANDING_START
        solvers: dict[str, Callable[[np.ndarray], Outcome]] = {
            "ours (osqp)": lambda q, c=checks, s=standing: run_ours(robot, q, c, "osqp", s),
            "ours (daqp)": lambda q, c=checks, s=standing: run_ours(robot, q, c, "daqp", s),
            "ours (cvxpy)": lambda q, c=checks, s=standing: run_ours(robot, q, c, "cvxpy", s),
            "PlaCo": lambda q, c=checks, p=peer, s=standing: run_peer(robot, p, q, c, s),
        }
        for solve in solvers.values():
            for q in warmups[request_set][:WARMUP]:
                solve(q)
        by_method = {method: Row(name, request_set, method) for method in METHODS}
        unit_ms = []
        for k, q in enumerate(qs):  # the methods alternate request by request
            unit_ms.append(unit(q))
            for method, solve in solvers.items():
                if method == "ours (cvxpy)" and k >= cvxpy_count:
                    continue
                by_method[method].outcomes.append(solve(q))
        peer_ms = by_method["PlaCo"].times()
        for row in by_method.values():
            row.peer_ms = list(peer_ms[: len(row.outcomes)])
            row.unit_ms = unit_ms[: len(row.outcomes)]
        rows += by_method.values()
    for method in METHODS:  # near and wild together: the "no fixed frames" requests of the targets
        near, wild = (
            next(r for r in rows if r.request_set == s and r.method == method) for s in ("near", "wild")
        )
        rows.append(
            Row(
                name,
                "no frames",
                method,
                near.outcomes + wild.outcomes,
                near.peer_ms + wild.peer_ms,
                near.unit_ms + wild.unit_ms,
            )
        )
    return rows, notes


def narrow_phase_unit(robot: ks.Robot) -> Callable[[np.ndarray], float]:
    """A timer (ms) of one all-pairs narrow phase at a posture clipped to the limits: the latency unit."""
    model, geometry_model = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)

    def unit(q: np.ndarray) -> float:
        configuration = robot.to_configuration(np.clip(q, robot.lower, robot.upper))
        ms, _ = timed(lambda: pin.computeDistances(model, data, geometry_model, geometry_data, configuration))
        return ms

    return unit


# ------------------------------------------------------------------------------------------ report
def cell(values: np.ndarray, q: float) -> str:
    return f"{np.percentile(values, q):.2f}" if len(values) else "—"


def markdown(rows: Sequence[Row]) -> str:
    header = (
        "| robot | request set | method | requests | median ms | p95 ms | verified-feasible % | failures | "
        "median iterations | ratio (PlaCo median / median) | narrow phases (median / unit median) | "
        "median ½‖q − q_des‖² of verified (rad²) | not verified because |"
    )
    lines = [header, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    order = ("near", "wild", "no frames", "feet + balance", *TARGET_UNITS)
    for row in sorted(
        rows, key=lambda r: (ROBOTS.index(r.robot), order.index(r.request_set), METHODS.index(r.method))
    ):
        times, n = row.times(), len(row.outcomes)
        verified = 100.0 * sum(o.verified for o in row.outcomes) / max(n, 1)
        failures = sum(o.failure is not None for o in row.outcomes)
        iterations = np.median([o.iterations for o in row.outcomes]) if n else float("nan")
        ratio = "—" if row.method == "PlaCo" or not n else f"{np.median(row.peer_ms) / np.median(times):.2f}"
        units = f"{np.median(times) / np.median(row.unit_ms):.2f}" if n else "—"
        reasons = Counter(reason for o in row.outcomes for reason in o.failed)
        kinds = Counter(o.failure for o in row.outcomes if o.failure is not None)
        why = ", ".join(f"{reason} {count}" for reason, count in sorted(reasons.items())) or "—"
        if reasons["limits"]:
            over = [o for o in row.outcomes if "limits" in o.failed]
            worst = max(o.limit_excess for o in over)
            alone = sum(o.failed == ("limits",) for o in over)
            why = why.replace(
                f"limits {reasons['limits']}",
                f"limits {reasons['limits']} (worst {worst:.1e} over; {alone} fail nothing else)",
            )
        if reasons["collision"]:
            worst = max(o.shortfall for o in row.outcomes if "collision" in o.failed)
            why = why.replace(
                f"collision {reasons['collision']}",
                f"collision {reasons['collision']} (worst {worst * 1e3:.1f} mm short)",
            )
        if kinds:
            why += " (" + ", ".join(f"{kind} ×{count}" for kind, count in kinds.most_common()) + ")"
        gaps = np.array([o.gap for o in row.outcomes if o.verified])
        closeness = f"{np.median(gaps):.4f}" if len(gaps) else "—"
        lines.append(
            f"| {row.robot} | {row.request_set} | {row.method} | {n} | {cell(times, 50)} | "
            f"{cell(times, 95)} | {verified:.1f} | {failures} | {iterations:g} | {ratio} | {units} | {closeness} | "
            f"{why} |"
        )
    return "\n".join(lines)


def work_table(rows: Sequence[Row], method: str = TARGET_METHOD) -> str:
    """Where the work of ``method`` goes, per robot and request set: the mean (and median) per request of
    each ``PostureResult.work`` count (``linearisation.WORK_KINDS``, read here rather than at import, so
    that ``qp_layer.py`` can import this module's request sets against an earlier checkout).
    Deterministic: it does not depend on the machine's load."""
    columns = linearisation.WORK_KINDS
    header = "| robot | request set | " + " | ".join(f"{k} mean (median)" for k in columns) + " |"
    lines = [header, "|---|---|" + "---:|" * len(columns)]
    for row in rows:
        done = [o.work for o in row.outcomes if o.work]
        if row.method != method or not done or row.request_set == "no frames":
            continue
        cells = [
            f"{np.mean([w[k] for w in done]):.2f} ({np.median([w[k] for w in done]):g})" for k in columns
        ]
        lines.append(f"| {row.robot} | {row.request_set} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def targets(rows: Sequence[Row]) -> list[str]:
    """The issue's targets on talos, each with its measured value and verdict."""
    lines: list[str] = []
    if not any(r.robot == TARGET_ROBOT for r in rows):
        return unit_targets(rows)
    method = TARGET_METHOD
    for request_set in TARGET_SETS:
        ours = next(
            r for r in rows if (r.robot, r.request_set, r.method) == (TARGET_ROBOT, request_set, method)
        )
        median = float(np.median(ours.times()))
        speedup = float(np.median(ours.peer_ms)) / median
        verified = 100.0 * sum(o.verified for o in ours.outcomes) / len(ours.outcomes)
        lines += [
            f"- {method}, {TARGET_ROBOT}, {request_set}: ≥ {TARGET_SPEEDUP:g}× faster than PlaCo: {speedup:.2f}× — "
            f"{'met' if speedup >= TARGET_SPEEDUP else 'MISSED'}",
            f"- {method}, {TARGET_ROBOT}, {request_set}: 100 % verified-feasible: {verified:.1f} % — "
            f"{'met' if verified == 100.0 else 'MISSED'}",
        ]
    return lines + unit_targets(rows)


def unit_targets(rows: Sequence[Row]) -> list[str]:
    """The interactive-speed targets: ours (daqp) median over one all-pairs narrow phase, per robot."""
    lines = []
    for (request_set, limit), name in itertools.product(TARGET_UNITS.items(), ROBOTS):
        ours = [r for r in rows if (r.robot, r.request_set, r.method) == (name, request_set, "ours (daqp)")]
        if not ours:
            continue
        ratio = float(np.median(ours[0].times()) / np.median(ours[0].unit_ms))
        verified = 100.0 * sum(o.verified for o in ours[0].outcomes) / len(ours[0].outcomes)
        lines.append(
            f"- ours (daqp), {name}, {request_set}: ≤ {limit:g} all-pairs narrow phases: {ratio:.2f} "
            f"({verified:.1f} % verified) — {'met' if ratio <= limit and verified == 100.0 else 'MISSED'}"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="project_posture against PlaCo's KinematicsSolver")
    parser.add_argument("--quick", action="store_true", help="20 requests and 5 for the cvxpy backend")
    parser.add_argument(
        "--requests", type=int, default=None, help="requests per set (default 200, 20 with --quick)"
    )
    parser.add_argument(
        "--cvxpy-requests", type=int, default=None, help="requests per set for the cvxpy backend"
    )
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument(
        "--clock", choices=sorted(CLOCKS), default="wall", help="wall time or thread CPU time"
    )
    parser.add_argument(
        "--robots", default=",".join(ROBOTS), help=f"comma-separated robots (default {','.join(ROBOTS)})"
    )
    args = parser.parse_args(argv)
    global clock
    clock = CLOCKS[args.clock]
    robots = tuple(name.strip() for name in args.robots.split(",") if name.strip())
    if not robots or any(name not in ROBOTS for name in robots):
        parser.error(f"--robots must name some of {', '.join(ROBOTS)}")
    count = args.requests if args.requests is not None else (20 if args.quick else 200)
    cvxpy_count = args.cvxpy_requests if args.cvxpy_requests is not None else (5 if args.quick else count)
    if count < 2 or cvxpy_count < 0:
        parser.error("--requests must be at least 2 and --cvxpy-requests at least 0")
    start = time.perf_counter()
    rows, notes = [], []
    for name in robots:
        robot_rows, robot_notes = bench_robot(name, count, cvxpy_count, args.seed)
        rows += robot_rows
        notes += robot_notes
    print(
        f"## posture projection vs PlaCo (seed {args.seed}; near {count // 2} + wild {count - count // 2} "
        f"requests without fixed frames, {count} with feet fixed + balance; cvxpy on the first "
        f"{min(cvxpy_count, count)} of each set; margin {MARGIN} m; {count} requests in each interactive set: "
        f"{', '.join(TARGET_UNITS)}; {args.clock} clock; load average {os.getloadavg()[0]:.1f} at the end)\n"
    )
    print(markdown(rows))
    print(
        "\nratio: PlaCo's median over the same requests divided by the method's median "
        "(> 1: faster than PlaCo)."
    )
    print(
        "½‖q − q_des‖²: the objective, over the actuated joints, of the results that verify (smaller is "
        "closer to the request; PlaCo's verified results are a different, easier subset)."
    )
    print(
        "failures: calls that raised (ours: InfeasibleError, or another exception named in the last column; "
        "PlaCo: its QPError); they count as not verified.\n"
    )
    for note in notes:
        print(f"- {note}")
    print(f"\n### where the work goes ({TARGET_METHOD}, per request; deterministic counts)\n")
    print(work_table(rows))
    print("\n### targets (from the issue)\n")
    print("\n".join(targets(rows)))
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
