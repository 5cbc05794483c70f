"""One job: a scenario's sweep point, as data that runs on any machine, and what it sends back.

A :class:`Job` carries the scenario file's contents (not its path), the files the scenario reads
(trajectory files, a URDF and its meshes, each relative to the scenario's folder), the sweep point and
its seed. :func:`run_job` runs it anywhere: it lays the input files out in a temporary folder, loads the
scenario from its contents, runs the point and returns a :class:`JobOutcome` with the trajectories,
the figures and, when asked, every file of the point's results folder as bytes. The process that
submitted the job writes those files (:mod:`kinesynth.scenario.batch`), so that every executor writes
the same results folder, byte for byte.
"""

from __future__ import annotations

import os
import tempfile
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from kinesynth.errors import KinesynthError
from kinesynth.scenario.figures import Figures
from kinesynth.scenario.runner import TRACEBACK_VARIABLE, RunResult, ScenarioRunError, run_variant
from kinesynth.scenario.schema import ScenarioError, ScenarioFile, load_scenario
from kinesynth.trajectory import Trajectory

__all__ = ["Job", "JobOutcome", "failed", "input_files", "located_failure", "make_jobs", "run_job"]

#: the results folder inside a job's temporary folder
RESULTS = "results"
#: the scenario's input files inside a job's temporary folder
INPUTS = "inputs"


@dataclass(frozen=True)
class Job:
    """One sweep point of one scenario, self-contained (picklable, no paths of the submitting machine)."""

    scenario: str  #: the scenario's name
    path: str  #: the scenario file as the submitter names it (for messages only)
    raw: bytes  #: the scenario file's contents
    inputs: dict[str, bytes]  #: the files it reads, by their path relative to its folder
    index: int  #: the sweep point's index
    point: str  #: the sweep point's id ("" without a sweep)
    label: str  #: the sweep point's values, ``name=value, ...``
    seed: int  #: the point's seed (checked against the scenario read on the worker)
    steps: int
    write: bool  #: whether to make the results folder's files (``run``) or only trajectories (``check``)

    @property
    def where(self) -> str:
        """The scenario file and sweep point, for messages."""
        return self.path + (f" (sweep point {self.label})" if self.label else "")


@dataclass
class JobOutcome:
    """What a job sends back (picklable): its trajectories, figures, warnings and, for ``run``, files."""

    scenario: str
    variant: str
    label: str
    steps: int
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    golden: list[str] = field(default_factory=list)
    figures: dict[str, Figures] = field(default_factory=dict)  #: golden-checked figures
    summary: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    outputs: dict[str, bytes] = field(default_factory=dict)  #: results-folder path -> contents
    metrics: dict[str, Any] = field(default_factory=dict)  #: the point's metrics.json
    seconds: float = 0.0
    error: str | None = None

    @property
    def where(self) -> str:
        """The scenario and sweep point, for messages."""
        return self.scenario + (f" [{self.label}]" if self.label else "")


# ----------------------------------------------------------------------------------------------------
# Making jobs
# ----------------------------------------------------------------------------------------------------
def _strings(value: Any) -> Iterator[str]:
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for item in value.values():
            yield from _strings(item)
    elif isinstance(value, list | tuple):
        for item in value:
            yield from _strings(item)


def _urdf_files(urdf: Path, folder: Path) -> Iterator[Path]:
    """The mesh files a URDF names that lie in ``folder`` (relative or ``package://`` paths resolved
    the way the robot loader resolves them: from the URDF's folder and its parent)."""
    try:
        tree = ET.parse(urdf)
    except (ET.ParseError, OSError):
        return
    for element in tree.iter():
        name = element.get("filename")
        if not name or name.startswith("file://"):
            continue
        rest = name.removeprefix("package://")
        roots = (urdf.parent, urdf.parent.parent) if rest != name else (urdf.parent,)
        for root in roots:
            candidate = (root / rest).resolve()
            if candidate.is_file() and candidate.is_relative_to(folder):
                yield candidate
                break


def input_files(scenario: ScenarioFile) -> dict[str, bytes]:
    """Every file ``scenario`` reads (the schema resolves them to absolute paths inside its folder),
    by its path relative to the folder."""
    folder = scenario.input_folder.resolve()
    paths: set[Path] = set()
    for _, model in scenario.variants:
        for value in _strings(model.model_dump()):
            path = Path(value)
            if path.is_absolute() and path.is_file() and path.resolve().is_relative_to(folder):
                paths.add(path.resolve())
                if path.suffix.lower() == ".urdf":
                    paths.update(_urdf_files(path.resolve(), folder))
    return {path.relative_to(folder).as_posix(): path.read_bytes() for path in sorted(paths)}


def make_jobs(scenario: ScenarioFile, write: bool) -> list[Job]:
    """One job per sweep point of ``scenario``."""
    inputs = input_files(scenario)
    return [
        Job(
            scenario.name,
            str(scenario.path),
            scenario.raw,
            inputs,
            index,
            variant.id,
            variant.label,
            model.seed,
            len(model.steps),
            write,
        )
        for index, (variant, model) in enumerate(scenario.variants)
    ]


# ----------------------------------------------------------------------------------------------------
# Running one
# ----------------------------------------------------------------------------------------------------
def failed(job: Job, error: str) -> JobOutcome:
    """The outcome of a job that did not run to its end (``error`` names the scenario and point)."""
    return JobOutcome(job.scenario, job.point, job.label, job.steps, error=error)


def located_failure(job: Job, what: str) -> JobOutcome:
    """The outcome of a job whose process or task died: ``what`` happened to it."""
    return failed(job, f"{job.where}: {what}")


def _lay_out(job: Job, folder: Path) -> None:
    for relative, data in job.inputs.items():
        parts = PurePosixPath(relative).parts
        if PurePosixPath(relative).is_absolute() or ".." in parts:
            raise KinesynthError(f"job input {relative!r} is not a path inside the scenario's folder")
        path = folder.joinpath(*parts)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def _collect(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder``, by its path relative to it."""
    return {
        path.relative_to(folder).as_posix(): path.read_bytes()
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


def _outcome(job: Job, result: RunResult) -> JobOutcome:
    metrics = result.metrics.get("trajectories", {})
    return JobOutcome(
        job.scenario,
        job.point,
        job.label,
        job.steps,
        trajectories=result.trajectories,
        golden=result.golden,
        figures=result.figures,
        summary={name: metrics.get(name, {}) for name in result.trajectories},
        warnings=result.warnings,
        files=result.files,
        metrics=result.metrics,
        seconds=result.seconds,
    )


def _run_in(job: Job, folder: Path, progress: Callable[[str], None] | None) -> JobOutcome:
    inputs = folder / INPUTS
    inputs.mkdir()
    _lay_out(job, inputs)
    scenario = load_scenario(job.path, raw=job.raw, base=inputs)
    variant, model = scenario.variants[job.index]
    if (variant.id, model.seed) != (job.point, job.seed):
        return failed(
            job,
            f"{job.path}: the scenario read for this job has sweep point {variant.id!r} and seed {model.seed}, "
            f"the job asked for {job.point!r} and seed {job.seed}",
        )
    out = folder / RESULTS if job.write else None
    result = run_variant(scenario, variant, model, out, progress)
    outcome = _outcome(job, result)
    if out is not None:
        outcome.outputs = _collect(out)
    return outcome


def run_job(job: Job, progress: Callable[[str], None] | None = None) -> JobOutcome:
    """Run ``job`` in a temporary folder of this machine; failures come back as the outcome's ``error``.

    ``progress(label)`` is called before each step (see :func:`~kinesynth.scenario.runner.run_variant`).
    """
    try:
        with tempfile.TemporaryDirectory(prefix="kinesynth-job-") as tmp:
            return _run_in(job, Path(tmp), progress)
    except ScenarioError as err:
        return failed(job, "; ".join(err.problems))
    except ScenarioRunError as err:
        return failed(job, " ".join(str(err).split("\n")))
    except KinesynthError as err:
        return located_failure(job, " ".join(str(err).split("\n")))
    except Exception as err:
        if os.environ.get(TRACEBACK_VARIABLE):
            raise
        return located_failure(job, f"internal error: {err!r}\n{traceback.format_exc()}")
