"""Many runs at once: the ``run`` and ``check`` commands over scenario files, folders and sweeps.

Every scenario (and every point of a scenario's sweep) is one job (:mod:`kinesynth.scenario.jobs`),
run by an executor (:mod:`kinesynth.scenario.executors`): in this process, in a local process pool or
as Ray tasks. Every scenario file is validated before any job starts, so a malformed file stops
everything before anything is written. Jobs send their files back as data and this process writes
them, into a temporary folder beside each scenario's destination, moved into place at the end
(:mod:`kinesynth.scenario.layout`): every executor writes the same folder. A scenario without a sweep is
moved into place when its job succeeded; a sweep when any of its points did, with the failing points
listed in its summary ``metrics.json``. An interrupted run leaves no results folder half written.
:func:`run_many` is the same from Python.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.table import Table
from rich.text import Text

from kinesynth.io import atomic_write
from kinesynth.scenario.executors import Executor, make_executor
from kinesynth.scenario.jobs import Job, JobOutcome, make_jobs
from kinesynth.scenario.layout import (
    METRICS_FILE,
    SCENARIO_SUFFIXES,
    commit,
    discard,
    golden_folder,
    point_folder,
    temporary_folder,
)
from kinesynth.scenario.metrics import json_bytes
from kinesynth.scenario.progress import JobProgress
from kinesynth.scenario.regression import (
    STATUS_UPDATED,
    Comparison,
    compare,
    compare_figures,
    update_goldens,
)
from kinesynth.scenario.schema import ScenarioError, ScenarioFile, load_scenario

__all__ = ["JobOutcome", "check_command", "find_scenarios", "load_all", "run_command", "run_many"]

#: warnings longer than this are shortened on the console (metrics.json has them in full)
WARNING_WIDTH = 300


def find_scenarios(target: Path) -> list[Path]:
    """The scenario files named by ``target``: the file itself, or the ``*.yaml`` files of a folder."""
    if target.is_dir():
        files = sorted(
            p
            for p in target.iterdir()
            if p.is_file() and p.suffix in SCENARIO_SUFFIXES and not p.name.startswith(".")
        )
        if not files:
            raise ScenarioError(
                [
                    f"{target}: no scenario files ({', '.join('*' + s for s in SCENARIO_SUFFIXES)}) in this folder"
                ]
            )
        return files
    if not target.exists():
        raise ScenarioError([f"{target}: no such scenario file or folder"])
    return [target]


def load_all(paths: Sequence[Path]) -> list[ScenarioFile]:
    """Load and check every scenario; one ScenarioError with every file's problems."""
    scenarios, problems = [], []
    for path in paths:
        try:
            scenarios.append(load_scenario(path))
        except ScenarioError as err:
            problems.extend(err.problems)
    names: dict[str, Path] = {}
    for scenario in scenarios:
        if scenario.name in names:
            problems.append(
                f"{scenario.path}: another scenario has the name {scenario.name!r} ({names[scenario.name]})"
            )
        names[scenario.name] = scenario.path
    if problems:
        raise ScenarioError(problems)
    return scenarios


# ----------------------------------------------------------------------------------------------------
# Jobs
# ----------------------------------------------------------------------------------------------------
class _Results:
    """The temporary results folders of a run and the files the finished jobs sent back."""

    def __init__(self, scenarios: Sequence[ScenarioFile], destinations: dict[str, Path]) -> None:
        self.scenarios = list(scenarios)
        self.destinations = destinations
        self.temporaries: dict[str, Path] = {}
        for scenario in self.scenarios:
            self.temporaries[scenario.name] = temporary_folder(destinations[scenario.name])

    def write(self, outcome: JobOutcome) -> None:
        """Write a finished job's files into its scenario's temporary folder, then drop them."""
        if outcome.error:
            return
        folder = point_folder(self.temporaries[outcome.scenario], outcome.variant)
        for relative, data in outcome.outputs.items():
            path = folder / relative
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, lambda fh, data=data: fh.write(data))
        outcome.outputs = {}

    def discard(self) -> None:
        for tmp in self.temporaries.values():
            discard(tmp)

    def commit(self, outcomes: Sequence[JobOutcome]) -> dict[str, Path | None]:
        """Move every scenario with results into place; the previous folders moved aside, by scenario."""
        moved: dict[str, Path | None] = {}
        for scenario in self.scenarios:
            tmp = self.temporaries[scenario.name]
            mine = [o for o in outcomes if o.scenario == scenario.name]
            good = [o for o in mine if not o.error]
            if not good or (not scenario.has_sweep and len(good) < len(mine)):
                discard(tmp)
                continue
            if scenario.has_sweep:
                _write_sweep_summary(tmp, mine)
            moved[scenario.name] = commit(tmp, self.destinations[scenario.name])
        return moved


def execute(
    jobs: Sequence[Job],
    executor: Executor,
    console: Console | None,
    extra_per_job: int = 0,
    results: _Results | None = None,
) -> list[JobOutcome]:
    """Run ``jobs``; outcomes in the order of ``jobs``. With ``console``, progress on it; with
    ``results``, each finished job's files are written there as it finishes."""
    outcomes: list[JobOutcome | None] = [None] * len(jobs)

    def finished(k: int, outcome: JobOutcome) -> None:
        outcomes[k] = outcome
        if results is not None:
            results.write(outcome)
        if progress is not None:
            progress.done(k, outcome)

    if console is None:
        progress = None
        executor.run(jobs, finished)
    else:
        with JobProgress(console, jobs, extra_per_job, executor.description) as progress:
            executor.run(jobs, finished, progress.step)
    return [o for o in outcomes if o is not None]


def _all_jobs(scenarios: Sequence[ScenarioFile], write: bool) -> list[Job]:
    return [job for scenario in scenarios for job in make_jobs(scenario, write)]


def _warn(console: Console, outcomes: list[JobOutcome]) -> None:
    for outcome in outcomes:
        for line in outcome.warnings:
            text = f"kinesynth: warning: {outcome.where}: {line}"
            if len(text) > WARNING_WIDTH:
                text = text[: WARNING_WIDTH - 30] + " ... (in full in metrics.json)"
            console.print(Text(text), soft_wrap=True)


def _errors(console: Console, outcomes: list[JobOutcome]) -> bool:
    failed = False
    for outcome in outcomes:
        if outcome.error:
            failed = True
            console.print(Text(f"kinesynth: error: {outcome.error}"), soft_wrap=True)
    return failed


# ----------------------------------------------------------------------------------------------------
# run
# ----------------------------------------------------------------------------------------------------
def run_scenarios(
    scenarios: Sequence[ScenarioFile],
    executor: Executor,
    destinations: dict[str, Path] | None,
    console: Console | None = None,
) -> tuple[list[JobOutcome], dict[str, Path | None]]:
    """Run every point of ``scenarios``; with ``destinations`` (scenario name -> results folder),
    write their results folders. Returns the outcomes and the previous folders moved aside."""
    jobs = _all_jobs(scenarios, write=destinations is not None)
    if destinations is None:
        return execute(jobs, executor, console), {}
    results = _Results(scenarios, destinations)
    try:
        outcomes = execute(jobs, executor, console, extra_per_job=1, results=results)
        return outcomes, results.commit(outcomes)
    except BaseException:
        results.discard()
        raise


def run_many(
    scenarios: Sequence[str | os.PathLike[str] | ScenarioFile],
    executor: str = "local",
    address: str | None = None,
    jobs: int = 1,
    out: str | os.PathLike[str] | None = None,
) -> list[JobOutcome]:
    """Run every scenario (every point of a sweep) with ``executor`` (``local`` or ``ray``).

    ``scenarios``: scenario files (paths) or loaded scenarios. ``address``: the Ray cluster
    (``auto``, ``ray://host:port``; None: a local Ray instance). ``jobs``: local processes (with
    ``ray`` and no address, the CPUs of the local instance). ``out``: also write one results folder
    per scenario into this folder, as ``kinesynth run`` does. Returns one outcome per job, in order:
    its trajectories, per-trajectory figures, metrics, warnings and ``error`` (None when it succeeded).
    Prints nothing.
    """
    loaded = [s if isinstance(s, ScenarioFile) else load_scenario(s) for s in scenarios]
    names = [s.name for s in loaded]
    if len(set(names)) != len(names):
        raise ScenarioError([f"two scenarios have the same name: {', '.join(names)}"])
    runner = make_executor(executor, jobs, address)  # after: a Ray executor connects as it is made
    destinations = None if out is None else {s.name: Path(out) / s.name for s in loaded}
    return run_scenarios(loaded, runner, destinations)[0]


def run_command(
    target: Path,
    out: Path | None,
    workers: int,
    console: Console,
    errors: Console,
    quiet: bool = False,
    executor: str | Executor = "local",
    address: str | None = None,
) -> int:
    """``kinesynth run``: exit code 0, or 2 when a scenario is malformed or a step fails."""
    runner = make_executor(executor, workers, address)
    scenarios = load_all(find_scenarios(target))
    batch = target.is_dir()
    root = out if out is not None else Path("results")
    destinations = {s.name: (root / s.name if batch or out is None else root) for s in scenarios}
    outcomes, moved = run_scenarios(scenarios, runner, destinations, errors)
    if not quiet:
        _warn(errors, outcomes)
    failed = _errors(errors, outcomes)
    if len(outcomes) == 1 and not batch:
        if not outcomes[0].error:
            _print_single(
                console, outcomes[0], destinations[outcomes[0].scenario], moved.get(outcomes[0].scenario)
            )
    else:
        _print_batch(console, outcomes, destinations, moved)
    return 2 if failed else 0


def _write_sweep_summary(folder: Path, outcomes: list[JobOutcome]) -> None:
    rows = []
    for o in outcomes:
        row = {
            "sweep_point": o.label,
            "folder": None if o.error else o.variant,
            "seconds": round(o.seconds, 3),
            "trajectories": o.summary,
        }
        if o.error:
            row["error"] = o.error
        rows.append(row)
    data = json_bytes({"scenario": outcomes[0].scenario, "runs": rows})
    atomic_write(folder / METRICS_FILE, lambda fh: fh.write(data))


def _ratio(metrics: dict, kind: str) -> Text:
    """The worst ratio to a limit with its joint; above 1 marked ``!`` (in red)."""
    value = metrics.get("worst_limit_ratio", {}).get(kind)
    if not value:
        return Text("")
    if value["ratio"] > 1.0:
        return Text(f"{value['ratio']:.2f}! ({value['joint']})", style="bold red")
    return Text(f"{value['ratio']:.2f} ({value['joint']})")


def _figure(metrics: dict, key: str, digits: str = ".3g") -> Text:
    value = (metrics.get(key) or {}).get("max_rad")
    return Text("" if value is None else f"{value:{digits}}")


def trajectory_table(outcome: JobOutcome, title: str) -> Table:
    """One row per trajectory: timed or not, samples, duration, worst limit ratios (velocity and
    acceleration from the samples; > 1 marked), closest distance, RMS at the example with the same
    adverbs and against the teacher's noise-free motion."""
    table = Table(title=title)
    table.add_column("trajectory", no_wrap=True, style="bold")
    table.add_column("timed")
    table.add_column("samples", justify="right")
    table.add_column("duration (s)", justify="right")
    table.add_column("velocity / limit", justify="right")
    table.add_column("acceleration / limit", justify="right")
    table.add_column("min distance (mm)", justify="right")
    table.add_column("RMS at example (rad)", justify="right")
    table.add_column("RMS vs truth (rad)", justify="right")
    untimed = over = False
    for name, metrics in outcome.summary.items():
        if metrics.get("kind") == "path":  # named coordinates, not a motion of the robot
            continue
        distance = (metrics.get("min_distance") or {}).get("distance_m")
        timed = bool(metrics.get("timed"))
        untimed = untimed or not timed
        ratios = metrics.get("worst_limit_ratio", {})
        over = over or any(
            (ratios.get(k) or {}).get("ratio", 0.0) > 1.0 for k in ("velocity", "acceleration")
        )
        table.add_row(
            Text(name),
            Text("yes") if timed else Text("untimed", style="yellow"),
            Text(str(metrics.get("samples", ""))),
            Text(f"{metrics.get('duration_s', 0.0):.2f}"),
            _ratio(metrics, "velocity"),
            _ratio(metrics, "acceleration"),
            Text("" if distance is None else f"{1000 * distance:.1f}"),
            _figure(metrics, "rms_vs_example"),
            _figure(metrics, "rms_vs_ground_truth"),
        )
    notes = [
        "RMS at example: against the example with the same adverbs; vs truth: the shape against the teacher's noise-free motion"
    ]
    if untimed:
        notes.append(
            "untimed: the motion's own sample times, not timed under the robot's limits (a time step does that)"
        )
    if over:
        notes.append("!: above the limit")
    table.caption = "; ".join(notes)
    return table


def _print_single(console: Console, outcome: JobOutcome, out: Path, moved: Path | None) -> None:
    console.print(trajectory_table(outcome, f"scenario {outcome.scenario}: {outcome.seconds:.1f} s"))
    console.print(Text(f"results: {out}/"))
    for name in sorted([*outcome.files]):
        console.print(Text(f"  {out / name}"))
    if moved is not None:
        console.print(Text(f"the previous results were moved to {moved}/"))


def _print_batch(
    console: Console, outcomes: list[JobOutcome], destinations: dict[str, Path], moved: dict[str, Path | None]
) -> None:
    table = Table(title=f"{len(outcomes)} runs")
    table.add_column("scenario", no_wrap=True, style="bold")
    table.add_column("sweep point")
    table.add_column("status")
    table.add_column("trajectories", justify="right")
    table.add_column("longest (s)", justify="right")
    table.add_column("seconds", justify="right")
    table.add_column("results")
    for outcome in outcomes:
        durations = [m.get("duration_s", 0.0) for m in outcome.summary.values()]
        folder = point_folder(destinations[outcome.scenario], outcome.variant)
        table.add_row(
            Text(outcome.scenario),
            Text(outcome.label),
            Text("error" if outcome.error else "ok", style="red" if outcome.error else "green"),
            Text(str(len(outcome.trajectories))),
            Text(f"{max(durations):.2f}" if durations else ""),
            Text(f"{outcome.seconds:.1f}"),
            Text("" if outcome.error else f"{folder}/"),
        )
    console.print(table)
    for name, previous in moved.items():
        if previous is not None:
            console.print(Text(f"{name}: the previous results were moved to {previous}/"))


# ----------------------------------------------------------------------------------------------------
# check
# ----------------------------------------------------------------------------------------------------
def check_command(
    target: Path,
    update: bool,
    workers: int,
    console: Console,
    errors: Console,
    executor: str | Executor = "local",
    address: str | None = None,
) -> int:
    """``kinesynth check``: exit code 0, 1 on a regression, 2 when a scenario is malformed or fails."""
    runner = make_executor(executor, workers, address)
    scenarios = load_all(find_scenarios(target))
    outcomes = execute(_all_jobs(scenarios, write=False), runner, errors)
    failed = _errors(errors, outcomes)
    rows: list[Comparison] = []
    for scenario in scenarios:
        mine = [o for o in outcomes if o.scenario == scenario.name]
        if any(o.error for o in mine):
            continue
        if update:
            runs = [(o.variant, o.trajectories, o.golden) for o in mine]
            update_goldens(scenario.golden_dir, runs, {o.variant: o.figures for o in mine})
            for o in mine:
                rows += [
                    Comparison(scenario.name, o.label, n, STATUS_UPDATED, samples=o.trajectories[n].n_samples)
                    for n in o.golden
                ]
                rows += [
                    Comparison(
                        scenario.name, o.label, f"{n} (figures)", STATUS_UPDATED, samples=len(f.values)
                    )
                    for n, f in o.figures.items()
                ]
            continue
        for variant, model in scenario.variants:
            outcome = next(o for o in mine if o.variant == variant.id)
            folder = golden_folder(scenario.golden_dir, variant.id)
            rows += compare(
                scenario.name,
                variant.label,
                outcome.trajectories,
                outcome.golden,
                folder,
                model.tolerances.si(model.units),
            )
            rows += compare_figures(scenario.name, variant.label, outcome.figures, folder)
    console.print(check_table(rows, update))
    regressions = [r for r in rows if r.failed]
    if update:
        console.print(Text(f"wrote {len(rows)} golden trajectories of {len(scenarios)} scenario(s)"))
    else:
        console.print(
            Text(
                f"{len(rows)} trajectories of {len(scenarios)} scenario(s): {len(rows) - len(regressions)} ok, "
                f"{len(regressions)} regression(s)"
            )
        )
    if failed:
        return 2
    return 1 if regressions else 0


def _number(value: float | None) -> str:
    return "" if value is None else f"{value:.3e}"


def check_table(rows: list[Comparison], update: bool) -> Table:
    table = Table(title="golden trajectories" + (" (updated)" if update else ""))
    table.add_column("scenario", no_wrap=True, style="bold")
    table.add_column("sweep point")
    table.add_column("trajectory", no_wrap=True)
    table.add_column("samples", justify="right")
    table.add_column("max deviation", justify="right")
    table.add_column("RMS deviation", justify="right")
    table.add_column("tolerance", justify="right")
    table.add_column("status")
    table.add_column("detail")
    for row in rows:
        style = "red bold" if row.failed else "green"
        table.add_row(
            Text(row.scenario),
            Text(row.variant),
            Text(row.trajectory),
            Text("" if row.samples is None else str(row.samples)),
            Text(_number(row.max_deviation)),
            Text(_number(row.rms_deviation)),
            Text(_number(row.tolerance)),
            Text(row.status, style=style),
            Text(row.detail),
        )
    table.caption = (
        "deviations in rad (m for prismatic joints; a path's in its coordinates' units), largest over samples "
        "and joints; figures: the deviation of the one nearest its tolerance, 'samples' the number of figures"
    )
    return table
