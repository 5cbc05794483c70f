"""Where jobs run: in this process, in a local process pool, or as Ray tasks on a cluster.

Every executor takes the same self-contained :class:`~kinesynth.scenario.jobs.Job` list and calls
``done(k, outcome)`` as each job finishes, in the order they finish; a job's failure is its outcome's
``error`` and never stops the others. An interrupted run (Ctrl-C) cancels the jobs not finished and
raises ``KeyboardInterrupt`` to the caller, which has written nothing outside its temporary folders.

- ``local`` (:class:`LocalExecutor`): ``jobs=1`` runs them one after the other in this process (with
  per-step progress); more runs them in a pool of processes (``concurrent.futures`` with the spawn
  start method).
- ``ray`` (:class:`RayExecutor`): each job is one Ray task (``num_cpus=1``, not retried), on the cluster
  at ``address`` (``auto``: the one ``ray start --head`` started on this machine; ``ray://host:port``:
  a remote cluster through Ray Client) or, without an address, on kinesynth's local Ray instance with
  this machine's cores (or ``--jobs`` CPUs): the first such run starts it in a background process and
  later runs join it (:mod:`kinesynth.scenario.ray_instance`; ``kinesynth ray stop`` stops it, and it
  stops by itself when idle). When Ray is already initialised in this process, its instance is used
  as it is. Ray is joined in a thread started when the executor is made (``kinesynth run`` makes it
  before it imports the solvers), and a local instance gets one warm-up task per CPU that imports
  kinesynth's steps on its workers meanwhile (:func:`warm_worker`). The workers need kinesynth
  installed (the same version); the jobs carry their scenario's contents and input files, so no path
  of this machine is needed there.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal, Protocol

from kinesynth.errors import InvalidInputError, KinesynthError

if TYPE_CHECKING:  # the jobs pull in every solver: imported where a job runs (``--help`` stays light)
    from kinesynth.scenario.jobs import Job, JobOutcome

__all__ = [
    "EXECUTORS",
    "RAY_INSTALL",
    "ExecutorName",
    "LocalExecutor",
    "RayExecutor",
    "make_executor",
]

ExecutorName = Literal["local", "ray"]
EXECUTORS: tuple[ExecutorName, ...] = ("local", "ray")
RAY_INSTALL = "pip install 'kinesynth[ray]'"

#: ``done(k, outcome)``: job ``k`` of the list has finished
Done = Callable[[int, "JobOutcome"], None]
#: ``step(k, label)``: job ``k`` starts a step (only executors that run jobs in this process call it)
Step = Callable[[int, str], None]


class Executor(Protocol):
    #: what the progress display says the jobs run on
    description: str

    def run(self, jobs: Sequence[Job], done: Done, step: Step | None = None) -> None: ...


def _one_line(text: object) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


class LocalExecutor:
    """Jobs in this process (``workers=1``) or in a pool of ``workers`` processes."""

    def __init__(self, workers: int = 1) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidInputError(f"jobs must be a whole number >= 1, got {workers!r}")
        self.workers = workers

    @property
    def description(self) -> str:
        return "this process" if self.workers == 1 else f"{self.workers} processes"

    def run(self, jobs: Sequence[Job], done: Done, step: Step | None = None) -> None:
        from kinesynth.scenario.jobs import located_failure, run_job

        if self.workers == 1 or len(jobs) == 1:
            for k, job in enumerate(jobs):
                progress = None if step is None else (lambda label, k=k: step(k, label))
                done(k, run_job(job, progress))
            return
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(self.workers, len(jobs)), mp_context=context) as pool:
            futures: dict[Future[JobOutcome], int] = {
                pool.submit(run_job, job): k for k, job in enumerate(jobs)
            }
            try:
                for future in as_completed(futures):
                    k = futures[future]
                    try:
                        outcome = future.result()
                    except Exception as err:  # the worker process died
                        outcome = located_failure(jobs[k], f"the worker process failed: {_one_line(err)}")
                    done(k, outcome)
            except BaseException:
                for future in futures:
                    future.cancel()
                raise


def in_background(function: Callable[[], Any], name: str) -> Future[Any]:
    """``function()`` run in a thread of its own; its result (or exception) in the returned future.

    The thread is not a daemon: a process that ends before it finished (a scenario that does not
    load) waits for it, so that Ray is never left half connected when the interpreter exits.
    """
    future: Future[Any] = Future()

    def work() -> None:
        try:
            future.set_result(function())
        except BaseException as err:
            future.set_exception(err)

    threading.Thread(target=work, name=name).start()
    return future


def require_ray() -> None:
    """A KinesynthError saying how to install Ray when it is not there (without importing it)."""
    try:
        found = importlib.util.find_spec("ray") is not None
    except ValueError:  # in sys.modules without a spec: ``sys.modules["ray"] = None`` hides it
        found = sys.modules.get("ray") is not None
    if not found:
        raise KinesynthError(
            f"--executor ray needs Ray, which is not installed; install it with {RAY_INSTALL}"
        )


def import_ray() -> ModuleType:
    """The ``ray`` module; a KinesynthError saying how to install it when it is not there."""
    try:
        return importlib.import_module("ray")
    except ImportError:
        require_ray()
        raise


def warm_worker() -> int:
    """A Ray task that imports what a job needs (every step, the solvers); its worker's process id.

    Run once per CPU of a local instance while the submitting process still loads its scenarios, so
    that the jobs find workers with the imports done (a worker runs one job at a time and then the next).
    """
    importlib.import_module("kinesynth.scenario.jobs")
    return os.getpid()


class RayExecutor:
    """Each job one Ray task, on the cluster at ``address`` or on a local Ray instance.

    Joining Ray happens in a thread started here, while the caller imports the solvers and loads its
    scenarios: without an address it finds or starts kinesynth's local instance
    (:func:`~kinesynth.scenario.ray_instance.join_address`), connects to it and starts one
    :func:`warm_worker` task per CPU, so that the workers import kinesynth meanwhile. :meth:`run` waits
    for it.
    """

    def __init__(self, address: str | None = None, cpus: int | None = None) -> None:
        from kinesynth.scenario.ray_instance import prepare_environment

        require_ray()
        #: join kinesynth's local instance (else, without an address, start one for this run only)
        self.join_local = address is None and prepare_environment()
        self.address = address
        self.cpus = cpus
        self.description = f"Ray at {address}" if address else "a local Ray instance"
        self.ray: Any = None
        #: the warm-up tasks started on the workers (their results: the workers' process ids)
        self.warming: list[Any] = []
        self.connecting: Future[bool] = in_background(self._connect, "kinesynth-ray-connect")

    def local_cpus(self) -> int:
        return self.cpus or os.cpu_count() or 1

    def join_address(self) -> str:
        from kinesynth.scenario.ray_instance import join_address

        return join_address(self.local_cpus())

    def _connect(self) -> bool:
        """Join Ray unless this process already did; whether we did (and must disconnect at the end).

        Without an address, the cluster is kinesynth's local instance (started now if none runs), or,
        when this process imported Ray before it could prepare to join one, an instance of its own.
        """
        loaded = sys.modules.get("ray")
        if loaded is not None and loaded.is_initialized():  # nothing to start or join
            self.ray = loaded
            return False
        address = self.join_address() if self.join_local else None
        self.ray = ray = import_ray()
        if ray.is_initialized():
            return False
        # ray.init in this thread logs that it leaves SIGTERM alone (only the main thread may set it)
        logging.getLogger("ray").setLevel(logging.ERROR)
        try:
            options: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.ERROR}
            if self.join_local:
                ray.init(address=address, **options)
            elif self.address is None:
                ray.init(address="local", num_cpus=self.local_cpus(), include_dashboard=False, **options)
            else:
                ray.init(address=self.address, **options)
        except KinesynthError:
            raise
        except Exception as err:  # Ray raises bare Exception when a node does not come up in time
            where = f"the Ray cluster at {self.address!r}" if self.address else "a local Ray instance"
            raise KinesynthError(f"cannot start or reach {where}: {_one_line(err)}") from None
        if self.address is None:
            warm = ray.remote(num_cpus=1, max_retries=0)(warm_worker)
            self.warming = [warm.remote() for _ in range(self.local_cpus())]
        return True

    def run(self, jobs: Sequence[Job], done: Done, step: Step | None = None) -> None:
        from kinesynth.scenario.jobs import located_failure, run_job

        started = self.connecting.result()
        ray = self.ray
        pending: list[Any] = []
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(run_job)
            refs = {task.remote(job): k for k, job in enumerate(jobs)}
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    k = refs[ref]
                    try:
                        outcome = ray.get(ref)
                    except ray.exceptions.RayError as err:
                        outcome = located_failure(jobs[k], f"the Ray task failed: {_one_line(err)}")
                    done(k, outcome)
        except BaseException:
            for ref in pending + self.warming:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started:
                ray.shutdown()


def make_executor(name: str | Executor, workers: int = 1, address: str | None = None) -> Executor:
    """The executor ``name`` (``local`` or ``ray``); ``workers``: local processes (or Ray's local CPUs).

    An executor made before (``kinesynth run`` makes it before importing the solvers, so that Ray
    starts meanwhile) is returned as it is.
    """
    if not isinstance(name, str):
        return name
    if name == "local":
        if address is not None:
            raise InvalidInputError(
                "--address is for --executor ray; the local executor runs on this machine"
            )
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(address, cpus=workers if workers > 1 else None)
    raise InvalidInputError(f"unknown executor {name!r}; executors: {', '.join(EXECUTORS)}")
