"""Soak: many seeded random requests; every result marked solved is verified independently (issue 12).

Requests cycle over four kinds and four robots (talos, g1, panda, isac_arm):

- ``posture``: ``project_posture`` of a posture drawn uniformly in the limits widened by 20 % of each
  range (many requests exceed the limits or collide);
- ``edit_feet``: ``apply_edit`` on a humanoid (talos, g1) from standing, a few joints moved by up to
  0.5 rad, both feet held and (every other request) balance;
- ``trajectory``: ``project_trajectory`` of a minimum-jerk motion through 3 random postures (20 Hz, 1.5 s);
- ``timing``: ``time_parameterize`` (TOPP-RA, verified) of a 2-6 waypoint path, random velocity and
  acceleration scales in [0.2, 1].

Each result is verified by the independent checks of ``tests/test_verified_results.py`` (Pinocchio and
coal directly: limits, every pair's distance, held feet, centre of mass, finite-difference velocities and
accelerations, the result's figures). The script counts, per kind, the results marked solved, the
violations among them (target 0), ``InfeasibleError``s, other errors, and the median wall and CPU time
per request (CPU time of this process: the steadier figure on a shared machine). Request
``i`` is drawn from ``numpy.random.default_rng([seed, i])``, so any one can be replayed with ``--only i``.

    python benchmarks/soak.py [--quick] [--requests N] [--seed S] [--only I] [--progress K]

``benchmarks/run_all.py`` runs it with ``--quick``; the full soak is ``--requests 10000``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
import warnings
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import numpy as np

import kinesynth as ks
from kinesynth.errors import InfeasibleError, KinesynthWarning
from kinesynth.solvers.timing import time_parameterize_detailed

DEFAULT_REQUESTS = 40
QUICK_REQUESTS = 12
ROBOTS = ("talos", "g1", "panda", "isac_arm")
HUMANOIDS = ("talos", "g1")
KINDS = ("posture", "edit_feet", "trajectory", "timing")
MARGINS = (0.0, 0.01, 0.02)
SHOWN = 10


def load_verifiers() -> ModuleType:
    """The independent checks of tests/test_verified_results.py, loaded from its file."""
    path = Path(__file__).resolve().parent.parent / "tests" / "test_verified_results.py"
    spec = importlib.util.spec_from_file_location("verified_results", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load the verifiers from {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@dataclass
class Tally:
    """Counts and times of one kind of request."""

    requests: int = 0
    solved: int = 0
    other_status: Counter = field(default_factory=Counter)
    violations: int = 0
    infeasible: int = 0
    errors: Counter = field(default_factory=Counter)
    seconds: list[float] = field(default_factory=list)
    cpu_seconds: list[float] = field(default_factory=list)


@dataclass
class Soak:
    verify: ModuleType
    seed: int
    tallies: dict[str, Tally] = field(default_factory=lambda: defaultdict(Tally))
    examples: list[str] = field(default_factory=list)

    def request(self, index: int) -> None:
        """Draw, run and verify request ``index``."""
        rng = np.random.default_rng([self.seed, index])
        kind = KINDS[index % len(KINDS)]
        robots = HUMANOIDS if kind == "edit_feet" else ROBOTS
        robot = ks.load_robot(robots[(index // len(KINDS)) % len(robots)])
        run: Callable[[ks.Robot, np.random.Generator], tuple[str, list[str]]] = getattr(self, kind)
        tally = self.tallies[f"{kind}:{robot.name}"]
        tally.requests += 1
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", KinesynthWarning)
                status, problems = run(robot, rng)
        except InfeasibleError:
            tally.infeasible += 1
            status, problems = "infeasible_error", []
        except Exception as error:  # a soak counts every failure, whatever it is
            tally.errors[type(error).__name__] += 1
            status, problems = "error", []
            self.note(index, kind, robot, f"{type(error).__name__}: {error}")
        tally.seconds.append(time.perf_counter() - start)
        tally.cpu_seconds.append(time.process_time() - start_cpu)
        if status == "solved":
            tally.solved += 1
        elif status not in ("infeasible_error", "error"):
            tally.other_status[status] += 1
        if problems:
            tally.violations += 1
            self.note(index, kind, robot, f"status {status}: {'; '.join(problems[:3])}")

    def note(self, index: int, kind: str, robot: ks.Robot, text: str) -> None:
        if len(self.examples) < SHOWN:
            self.examples.append(f"request {index} ({kind}, {robot.name}): {text[:300]}")

    # ------------------------------------------------------------------------------ the four kinds
    def posture(self, robot: ks.Robot, rng: np.random.Generator) -> tuple[str, list[str]]:
        q = self.verify.random_posture(robot, rng)
        margin = float(rng.choice(MARGINS))
        result = ks.project_posture(robot, q, margin=margin)
        problems = self.verify.verify_posture(
            robot, result, margin=margin, start=q, fixed_feet=False, balance=False
        )
        return result.status, problems

    def edit_feet(self, robot: ks.Robot, rng: np.random.Generator) -> tuple[str, list[str]]:
        start, delta = self.verify.humanoid_request(robot, rng)
        balance = bool(rng.integers(2))
        result = ks.apply_edit(robot, start, delta, fixed_frames="feet", balance=balance)
        problems = self.verify.verify_posture(
            robot, result, margin=0.01, start=start, fixed_feet=True, balance=balance
        )
        return result.status, problems

    def trajectory(self, robot: ks.Robot, rng: np.random.Generator) -> tuple[str, list[str]]:
        traj = self.verify.random_path(robot, rng, 3, 1.5, 20.0)
        margin = float(rng.choice(MARGINS[1:]))
        result = ks.project_trajectory(robot, traj, margin=margin)
        return result.status, self.verify.verify_trajectory(robot, traj, result, margin=margin)

    def timing(self, robot: ks.Robot, rng: np.random.Generator) -> tuple[str, list[str]]:
        path = self.verify.random_path(robot, rng, int(rng.integers(2, 7)), 2.0, 10.0)
        velocity_scale, acceleration_scale = rng.uniform(0.2, 1.0, size=2)
        result = time_parameterize_detailed(
            robot, path, velocity_scale=velocity_scale, acceleration_scale=acceleration_scale
        )
        problems = self.verify.verify_timing(
            robot, path, result, velocity_scale=velocity_scale, acceleration_scale=acceleration_scale
        )
        return "solved", problems


def report(soak: Soak, elapsed: float, total: int) -> None:
    header = (
        f"{'kind:robot':24s} {'requests':>8s} {'solved':>7s} {'violations':>10s} {'infeasible':>10s} "
        f"{'other status':>12s} {'errors':>7s} {'median ms':>10s} {'CPU ms':>8s}"
    )
    print(header)
    print("-" * len(header))
    for key in sorted(soak.tallies):
        t = soak.tallies[key]
        print(
            f"{key:24s} {t.requests:8d} {t.solved:7d} {t.violations:10d} {t.infeasible:10d} "
            f"{sum(t.other_status.values()):12d} {sum(t.errors.values()):7d} "
            f"{1e3 * float(np.median(t.seconds)):10.1f} {1e3 * float(np.median(t.cpu_seconds)):8.1f}"
        )
    tallies = list(soak.tallies.values())
    solved = sum(t.solved for t in tallies)
    violations = sum(t.violations for t in tallies)
    errors: Counter = sum((t.errors for t in tallies), Counter())
    statuses: Counter = sum((t.other_status for t in tallies), Counter())
    print(
        f"\n{total} requests in {elapsed:.0f} s ({total / elapsed:.2f} per s): {solved} solved, "
        f"{violations} with a violation (target 0), {sum(t.infeasible for t in tallies)} InfeasibleError, "
        f"other statuses {dict(statuses)}, other errors {dict(errors)}"
    )
    for line in soak.examples:
        print("  " + line)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_REQUESTS} requests")
    parser.add_argument(
        "--requests", type=int, default=None, help=f"number of requests (default {DEFAULT_REQUESTS})"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", type=int, default=None, help="run request I alone (to replay it)")
    parser.add_argument("--progress", type=int, default=0, help="print the interim counts every K requests")
    args = parser.parse_args(argv)
    total = args.requests if args.requests is not None else QUICK_REQUESTS if args.quick else DEFAULT_REQUESTS
    soak = Soak(load_verifiers(), args.seed)
    for name in ROBOTS:  # loading and cached set-up are not part of any request's time
        robot = ks.load_robot(name)
        _ = robot.clearest_posture, robot.pair_sweep
        soak.verify.reference_clearance(name)
    indices = [args.only] if args.only is not None else range(total)
    start = time.perf_counter()
    for done, index in enumerate(indices, 1):
        soak.request(index)
        if args.progress and done % args.progress == 0 and done < len(indices):
            print(f"\n# interim, after {done} of {len(indices)} requests", flush=True)
            report(soak, time.perf_counter() - start, done)
            sys.stdout.flush()
    report(soak, time.perf_counter() - start, len(indices))


if __name__ == "__main__":
    main()
