"""Many runs at once: the ``run`` and ``check`` commands over scenario files, folders and sweeps.

Every scenario (and every point of a scenario's sweep) is one job. Jobs run in this process
(``jobs=1``) or in a pool of ``jobs`` processes (``concurrent.futures.ProcessPoolExecutor`` with the
spawn start method); one rich progress bar, on stderr, counts the steps done. Every scenario file is
validated before any job starts, so a malformed file stops everything before anything is written.
A run writes each scenario's results into a temporary folder beside its destination and moves it into
place only when all of that scenario's jobs succeeded.
"""

from __future__ import annotations

import multiprocessing
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from kinesynth.errors import KinesynthError
from kinesynth.scenario.layout import (
    METRICS_FILE,
    SCENARIO_SUFFIXES,
    commit,
    discard,
    golden_folder,
    point_folder,
    temporary_folder,
)
from kinesynth.scenario.regression import STATUS_UPDATED, Comparison, compare, update_goldens
from kinesynth.scenario.runner import RunResult, run_variant
from kinesynth.scenario.schema import ScenarioError, ScenarioFile, load_scenario
from kinesynth.trajectory import Trajectory

__all__ = ["JobOutcome", "check_command", "find_scenarios", "load_all", "run_command"]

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
@dataclass
class JobOutcome:
    """What a job sends back (picklable)."""

    scenario: str
    variant: str
    label: str
    steps: int
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    golden: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    seconds: float = 0.0
    error: str | None = None


def _outcome(scenario: ScenarioFile, index: int, result: RunResult | None, error: str | None) -> JobOutcome:
    variant, model = scenario.variants[index]
    outcome = JobOutcome(scenario.name, variant.id, variant.label, len(model.steps), error=error)
    if result is not None:
        outcome.trajectories = result.trajectories
        outcome.golden = result.golden
        outcome.summary = {
            name: result.metrics.get("trajectories", {}).get(name, {}) for name in result.trajectories
        }
        outcome.warnings = result.warnings
        outcome.files = result.files
        outcome.seconds = result.seconds
    return outcome


def _run_job(
    scenario: ScenarioFile, index: int, out: Path | None, progress: Callable[[str], None] | None = None
) -> JobOutcome:
    variant, model = scenario.variants[index]
    try:
        result = run_variant(scenario, variant, model, out, progress)
    except KinesynthError as err:
        return _outcome(scenario, index, None, " ".join(str(err).split("\n")))
    return _outcome(scenario, index, result, None)


def _pool_job(path: str, index: int, out: str | None) -> JobOutcome:
    """A job in a worker process: load the scenario again there and run one variant."""
    try:
        scenario = load_scenario(Path(path))
    except ScenarioError as err:
        return JobOutcome(Path(path).stem, "", "", 0, error="; ".join(err.problems))
    try:
        return _run_job(scenario, index, None if out is None else Path(out))
    except Exception as err:
        return JobOutcome(
            scenario.name, "", "", 0, error=f"internal error: {err!r}\n{traceback.format_exc()}"
        )


def _progress(console: Console) -> Progress:
    return Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )


def execute(
    jobs: list[tuple[ScenarioFile, int, Path | None]], workers: int, console: Console, extra_per_job: int = 0
) -> list[JobOutcome]:
    """Run ``jobs`` (scenario, variant index, output folder); outcomes in the order of ``jobs``."""
    sizes = [len(s.variants[i][1].steps) + extra_per_job for s, i, _ in jobs]
    outcomes: list[JobOutcome | None] = [None] * len(jobs)
    with _progress(console) as progress:
        task = progress.add_task("starting", total=sum(sizes))
        if workers <= 1 or len(jobs) == 1:
            for k, (scenario, index, out) in enumerate(jobs):
                counted = [0]

                def tick(label: str, counted: list[int] = counted) -> None:
                    if counted[0]:
                        progress.advance(task)
                    counted[0] += 1
                    progress.update(task, description=label)

                outcomes[k] = _run_job(scenario, index, out, tick)
                progress.advance(task, max(sizes[k] - counted[0] + 1, 0) if counted[0] else sizes[k])
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
                futures = {
                    pool.submit(_pool_job, str(s.path), i, None if out is None else str(out)): k
                    for k, (s, i, out) in enumerate(jobs)
                }
                progress.update(task, description=f"{len(jobs)} runs on {min(workers, len(jobs))} processes")
                for future in as_completed(futures):
                    k = futures[future]
                    outcomes[k] = future.result()
                    progress.advance(task, sizes[k])
                    progress.update(
                        task, description=f"done: {outcomes[k].scenario} {outcomes[k].label}".strip()
                    )
    return [o for o in outcomes if o is not None]


def _jobs_of(scenarios: list[ScenarioFile]) -> list[tuple[ScenarioFile, int]]:
    return [(s, i) for s in scenarios for i in range(len(s.variants))]


def _warn(console: Console, outcomes: list[JobOutcome]) -> None:
    for outcome in outcomes:
        for line in outcome.warnings:
            where = f"{outcome.scenario}{' [' + outcome.label + ']' if outcome.label else ''}"
            text = f"kinesynth: warning: {where}: {line}"
            if len(text) > WARNING_WIDTH:
                text = text[: WARNING_WIDTH - 30] + " ... (in full in metrics.json)"
            console.print(Text(text))


def _errors(console: Console, outcomes: list[JobOutcome]) -> bool:
    failed = False
    for outcome in outcomes:
        if outcome.error:
            failed = True
            console.print(Text(f"kinesynth: error: {outcome.error}"))
    return failed


# ----------------------------------------------------------------------------------------------------
# run
# ----------------------------------------------------------------------------------------------------
def run_command(
    target: Path, out: Path | None, workers: int, console: Console, errors: Console, quiet: bool = False
) -> int:
    """``kinesynth run``: exit code 0, or 2 when a scenario is malformed or a step fails."""
    paths = find_scenarios(target)
    scenarios = load_all(paths)
    batch = target.is_dir()
    root = out if out is not None else Path("results")
    destinations = {s.name: (root / s.name if batch or out is None else root) for s in scenarios}
    temporaries: dict[str, Path] = {}
    try:
        for scenario in scenarios:
            temporaries[scenario.name] = temporary_folder(destinations[scenario.name])
        jobs = []
        for scenario, index in _jobs_of(scenarios):
            tmp = temporaries[scenario.name]
            variant = scenario.variants[index][0]
            jobs.append((scenario, index, point_folder(tmp, variant.id)))
        outcomes = execute(jobs, workers, errors, extra_per_job=1)
    except BaseException:
        for tmp in temporaries.values():
            discard(tmp)
        raise
    failed = {o.scenario for o in outcomes if o.error}
    moved: dict[str, Path | None] = {}
    for scenario in scenarios:
        tmp = temporaries[scenario.name]
        if scenario.name in failed:
            discard(tmp)
            continue
        if scenario.has_sweep:
            _write_sweep_summary(tmp, [o for o in outcomes if o.scenario == scenario.name])
        moved[scenario.name] = commit(tmp, destinations[scenario.name])
    if not quiet:
        _warn(errors, outcomes)
    _errors(errors, outcomes)
    if len(outcomes) == 1 and not batch:
        if not outcomes[0].error:
            _print_single(
                console, outcomes[0], destinations[outcomes[0].scenario], moved.get(outcomes[0].scenario)
            )
    else:
        _print_batch(console, outcomes, destinations, moved)
    return 2 if failed else 0


def _write_sweep_summary(folder: Path, outcomes: list[JobOutcome]) -> None:
    import json

    from kinesynth.io import atomic_write

    rows = [
        {
            "sweep_point": o.label,
            "folder": o.variant,
            "seconds": round(o.seconds, 3),
            "trajectories": o.summary,
        }
        for o in outcomes
    ]
    data = (
        json.dumps({"scenario": outcomes[0].scenario, "runs": rows}, indent=2, default=str) + "\n"
    ).encode()
    atomic_write(folder / METRICS_FILE, lambda fh: fh.write(data))


def _ratio(metrics: dict, kind: str) -> str:
    value = metrics.get("worst_limit_ratio", {}).get(kind)
    return "" if not value else f"{value['ratio']:.2f} ({value['joint']})"


def trajectory_table(outcome: JobOutcome, title: str) -> Table:
    table = Table(title=title)
    table.add_column("trajectory", no_wrap=True, style="bold")
    table.add_column("samples", justify="right")
    table.add_column("duration (s)", justify="right")
    table.add_column("velocity / limit", justify="right")
    table.add_column("acceleration / limit", justify="right")
    table.add_column("min distance (mm)", justify="right")
    table.add_column("RMS vs truth (rad)", justify="right")
    for name, metrics in outcome.summary.items():
        distance = (metrics.get("min_distance") or {}).get("distance_m")
        truth = (metrics.get("rms_vs_ground_truth") or {}).get("max_rad")
        table.add_row(
            Text(name),
            Text(str(metrics.get("samples", ""))),
            Text(f"{metrics.get('duration_s', 0.0):.2f}"),
            Text(_ratio(metrics, "velocity")),
            Text(_ratio(metrics, "acceleration")),
            Text("" if distance is None else f"{1000 * distance:.1f}"),
            Text("" if truth is None else f"{truth:.3g}"),
        )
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
def check_command(target: Path, update: bool, workers: int, console: Console, errors: Console) -> int:
    """``kinesynth check``: exit code 0, 1 on a regression, 2 when a scenario is malformed or fails."""
    scenarios = load_all(find_scenarios(target))
    jobs = [(s, i, None) for s, i in _jobs_of(scenarios)]
    outcomes = execute(jobs, workers, errors)
    failed = _errors(errors, outcomes)
    rows: list[Comparison] = []
    for scenario in scenarios:
        mine = [o for o in outcomes if o.scenario == scenario.name]
        if any(o.error for o in mine):
            continue
        if update:
            update_goldens(scenario.golden_dir, [(o.variant, o.trajectories, o.golden) for o in mine])
            for o in mine:
                rows += [
                    Comparison(scenario.name, o.label, n, STATUS_UPDATED, samples=o.trajectories[n].n_samples)
                    for n in o.golden
                ]
            continue
        for variant, model in scenario.variants:
            outcome = next(o for o in mine if o.variant == variant.id)
            rows += compare(
                scenario.name,
                variant.label,
                outcome.trajectories,
                outcome.golden,
                golden_folder(scenario.golden_dir, variant.id),
                model.tolerances.si(model.units),
            )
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
    table.caption = "deviations in rad (m for prismatic joints), largest over samples and joints"
    return table
