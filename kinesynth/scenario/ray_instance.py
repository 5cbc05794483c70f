"""The local Ray instance that ``--executor ray`` without ``--address`` starts once and then reuses.

Starting a Ray node takes seconds (its own processes, then workers that import kinesynth), often more
than a short sweep's work. So, as one does on a laptop with ``ray start --head`` before moving to a
cluster, the first run starts a local instance with the machine's cores (or ``--jobs`` CPUs) in a
background process of its own, which outlives the run; later runs join it and start nothing.

- The instance is kinesynth's own: its record (address, process id, CPUs, Python executable, kinesynth
  version and location, Ray version) is ``instance.json`` in a private folder of the user's temporary
  directory (:func:`record_folder`; the environment variable ``KINESYNTH_RAY_DIR`` names another).
  A run joins only an instance whose record matches it and whose process is alive; any other one is
  stopped and replaced (so a changed ``--jobs`` or an upgraded kinesynth never meets a stale instance).
  A Ray cluster the user started (``ray start --head``) is never touched: it is what ``--address auto``
  is for.
- It stops by itself after ``KINESYNTH_RAY_IDLE`` seconds (default :data:`IDLE_SECONDS`) in which no
  task ran and no run joined it, and at once with ``kinesynth ray stop`` (:func:`stop`).
- Ray's own output goes to ``instance.log`` beside the record; nothing is printed.

The background process is ``python -m kinesynth.scenario.ray_instance`` (:func:`serve`); a lock file
makes concurrent runs start one instance between them.
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.metadata
import json
import logging
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import kinesynth
from kinesynth.errors import KinesynthError

__all__ = [
    "FOLDER_VARIABLE",
    "IDLE_SECONDS",
    "IDLE_VARIABLE",
    "identity",
    "join_address",
    "prepare_environment",
    "read_record",
    "record_folder",
    "serve",
    "stop",
]

FOLDER_VARIABLE = "KINESYNTH_RAY_DIR"
IDLE_VARIABLE = "KINESYNTH_RAY_IDLE"
AUTH_VARIABLE = "RAY_AUTH_MODE"
#: seconds without a task or a run joining after which the instance stops by itself
IDLE_SECONDS = 900.0
#: seconds a run waits for a new instance to come up (a loaded machine takes tens of seconds)
START_TIMEOUT = 180.0
#: seconds ``stop`` waits for the instance's process to end
STOP_TIMEOUT = 60.0
MODULE = "kinesynth.scenario.ray_instance"  #: the instance's process runs this module
RECORD = "instance.json"
LOG = "instance.log"
LOCK = "instance.lock"
POLL = 0.1
#: how often the instance checks whether it is idle (s)
IDLE_POLL = 5.0


def record_folder() -> Path:
    """The folder of the instance's record, log and lock (created private to the user)."""
    default = Path(tempfile.gettempdir()) / f"kinesynth-ray-{os.getuid()}"
    folder = Path(os.environ.get(FOLDER_VARIABLE) or default)
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    return folder


def identity(cpus: int) -> dict[str, Any]:
    """What a run needs of an instance to join it: its CPUs and the same Python, kinesynth and Ray.

    Ray's version is read from its installed metadata: a run starts the instance without importing
    Ray first.
    """
    return {
        "cpus": int(cpus),
        "python": sys.executable,
        "kinesynth": kinesynth.__version__,
        "package": str(Path(kinesynth.__file__).resolve().parent),
        "ray": importlib.metadata.version("ray"),
        "auth": auth_mode(),
    }


def read_record(folder: Path | None = None) -> dict[str, Any] | None:
    """The record of the running instance (None when there is none or it is unreadable)."""
    path = (folder or record_folder()) / RECORD
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and "address" in record and "pid" in record else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _is_instance(pid: int) -> bool:
    """Whether process ``pid`` runs and is a kinesynth Ray instance (a record may outlive its process,
    and its process id be reused by another program, which must never be signalled)."""
    if not _alive(pid):
        return False
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        listing = subprocess.run(["ps", "-o", "command=", "-p", str(pid)], capture_output=True, text=True)
        command = listing.stdout
    return MODULE in command


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    with open(folder / LOCK, "a", encoding="utf-8") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def auth_mode() -> str:
    """Ray's authentication mode for the instance: the user's ``RAY_AUTH_MODE``, else "token"."""
    return os.environ.get(AUTH_VARIABLE) or "token"


def prepare_environment() -> bool:
    """Set ``RAY_AUTH_MODE`` (unless set) before Ray is imported; whether this process can join the instance.

    Ray >= 2.59 protects a local instance with a token (in ``~/.ray/``), and a process joins it only if
    the mode was set when Ray was loaded. When Ray was imported before without the variable, this
    process cannot join (False), and the environment is left alone.
    """
    if AUTH_VARIABLE not in os.environ and "ray" in sys.modules:
        return False
    os.environ.setdefault(AUTH_VARIABLE, auth_mode())
    return True


def join_address(cpus: int) -> str:
    """The address of kinesynth's local instance with ``cpus`` CPUs, started now if none matches.

    Call :func:`prepare_environment` before importing Ray.
    """
    folder = record_folder()
    wanted = identity(cpus)
    with _locked(folder):
        record = read_record(folder)
        if record is not None and _is_instance(int(record["pid"])):
            if all(record.get(key) == value for key, value in wanted.items()):
                os.utime(folder / RECORD)  # a run joined: the idle clock restarts
                return str(record["address"])
            _terminate(folder, int(record["pid"]))
        (folder / RECORD).unlink(missing_ok=True)
        return _start(folder, cpus)


def _start(folder: Path, cpus: int) -> str:
    command = [sys.executable, "-m", MODULE, "--cpus", str(cpus)]
    # Ray >= 2.59 protects a local instance with a token; the runs that join it must use it too
    environment = {**os.environ, FOLDER_VARIABLE: str(folder), AUTH_VARIABLE: auth_mode()}
    with open(folder / LOG, "ab") as log:
        process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            env=environment,
            start_new_session=True,  # not stopped by the run's Ctrl-C, nor when the run ends
        )
    deadline = time.monotonic() + START_TIMEOUT
    while time.monotonic() < deadline:
        record = read_record(folder)
        if record is not None and record["pid"] == process.pid:
            return str(record["address"])
        if process.poll() is not None:
            raise KinesynthError(
                f"the local Ray instance did not start (exit code {process.returncode}); "
                f"Ray's output is in {folder / LOG}"
            )
        time.sleep(POLL)
    process.terminate()
    raise KinesynthError(
        f"the local Ray instance did not start within {START_TIMEOUT:.0f} s; Ray's output is in {folder / LOG}"
    )


def _terminate(folder: Path, pid: int) -> bool:
    """Ask the instance ``pid`` to stop and wait for it; whether it has ended."""
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_TIMEOUT
    while _alive(pid) and time.monotonic() < deadline:
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)  # reap it when this process started it
        time.sleep(POLL)
    ended = not _alive(pid)
    if ended:
        (folder / RECORD).unlink(missing_ok=True)
    return ended


def stop() -> bool:
    """Stop kinesynth's local Ray instance (``kinesynth ray stop``); whether one was running.

    A KinesynthError when it does not end within :data:`STOP_TIMEOUT` seconds.
    """
    folder = record_folder()
    with _locked(folder):
        record = read_record(folder)
        if record is None or not _is_instance(int(record["pid"])):
            (folder / RECORD).unlink(missing_ok=True)
            return False
        if not _terminate(folder, int(record["pid"])):
            raise KinesynthError(
                f"kinesynth's local Ray instance (process {record['pid']}) did not stop within "
                f"{STOP_TIMEOUT:.0f} s"
            )
        return True


# ----------------------------------------------------------------------------------------------------
# The instance's own process
# ----------------------------------------------------------------------------------------------------
def _write_record(folder: Path, record: dict[str, Any]) -> None:
    tmp = folder / f".{RECORD}.{os.getpid()}"
    tmp.write_text(json.dumps(record), encoding="utf-8")
    os.replace(tmp, folder / RECORD)


def _idle_seconds() -> float:
    try:
        return max(float(os.environ.get(IDLE_VARIABLE, IDLE_SECONDS)), 1.0)
    except ValueError:
        return IDLE_SECONDS


def _stop_signal(signum: int, frame: object) -> None:
    raise SystemExit(0)


def serve(cpus: int) -> None:
    """Run the instance until SIGTERM, SIGINT or :func:`_idle_seconds` idle; then shut Ray down."""
    import ray

    folder = record_folder()
    signal.signal(signal.SIGTERM, _stop_signal)
    ray.init(
        address="local",
        num_cpus=cpus,
        include_dashboard=False,
        log_to_driver=False,
        logging_level=logging.ERROR,
    )
    try:
        address = ray.get_runtime_context().gcs_address
        record = {**identity(cpus), "address": address, "pid": os.getpid()}
        _write_record(folder, record)
        idle, busy = _idle_seconds(), time.monotonic()
        while True:
            time.sleep(IDLE_POLL)
            if ray.available_resources().get("CPU", 0.0) < cpus:
                busy = time.monotonic()
            with contextlib.suppress(OSError):
                joined = time.time() - (folder / RECORD).stat().st_mtime
                if min(time.monotonic() - busy, joined) > idle:
                    return
    finally:
        record = read_record(folder)
        if record is not None and record["pid"] == os.getpid():
            (folder / RECORD).unlink(missing_ok=True)
        ray.shutdown()


def main(argv: list[str] | None = None) -> None:
    import argparse

    parser = argparse.ArgumentParser(description="kinesynth's local Ray instance (started by kinesynth run)")
    parser.add_argument("--cpus", type=int, required=True)
    serve(parser.parse_args(argv).cpus)


if __name__ == "__main__":
    main()
