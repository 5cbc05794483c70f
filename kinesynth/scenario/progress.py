"""Progress of a batch of jobs on the console (stderr): a bar on a terminal, lines in a pipe.

On a terminal, one rich progress bar counts the steps done (a job that runs in another process or on a
Ray worker counts all its steps when it finishes) and shows the step or job at hand. Off a terminal (a
pipe, a log file, CI) a line is printed per step of a job that runs in this process and per finished
job: ``kinesynth: [3/64] reach_sweep [range=5, azimuth=85]: done in 1.2 s``.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import TracebackType

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.text import Text

from kinesynth.scenario.jobs import Job, JobOutcome

__all__ = ["JobProgress"]


class JobProgress:
    """``step(k, label)`` before each step of job ``k``, ``done(k, outcome)`` when it finishes."""

    def __init__(self, console: Console, jobs: Sequence[Job], extra_per_job: int, where: str) -> None:
        self.console = console
        self.sizes = [job.steps + extra_per_job for job in jobs]
        self.started = [0] * len(jobs)
        self.finished = 0
        self.where = where
        self.bar: Progress | None = None
        self.task: TaskID | None = None

    def __enter__(self) -> JobProgress:
        if self.console.is_terminal:
            self.bar = Progress(
                TextColumn("[progress.description]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=self.console,
                transient=True,
            )
            self.bar.__enter__()
            self.task = self.bar.add_task(f"{len(self.sizes)} runs on {self.where}", total=sum(self.sizes))
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        if self.bar is not None:
            self.bar.__exit__(kind, error, trace)

    def _line(self, text: str) -> None:
        self.console.print(Text(f"kinesynth: {text}"), soft_wrap=True)

    def step(self, k: int, label: str) -> None:
        if self.bar is None or self.task is None:
            self._line(label)
            return
        if self.started[k]:
            self.bar.advance(self.task)
        self.started[k] += 1
        self.bar.update(self.task, description=label)

    def done(self, k: int, outcome: JobOutcome) -> None:
        self.finished += 1
        state = "failed" if outcome.error else f"done in {outcome.seconds:.1f} s"
        text = f"[{self.finished}/{len(self.sizes)}] {outcome.where}: {state}"
        if self.bar is None or self.task is None:
            self._line(text)
            return
        counted = self.started[k] - 1 if self.started[k] else 0
        self.bar.advance(self.task, max(self.sizes[k] - counted, 0))
        self.bar.update(self.task, description=text)
