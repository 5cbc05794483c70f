"""kinesynth's local Ray instance: started by the first ``--executor ray`` run without ``--address``,
joined by the later ones, replaced when it does not match, stopped by ``kinesynth ray stop`` or when idle.

The runs are separate processes (as a user's commands are), each with its own instance folder
(``KINESYNTH_RAY_DIR``), so that the tests never meet an instance of the user's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kinesynth.scenario.ray_instance import FOLDER_VARIABLE, IDLE_VARIABLE, read_record

SWEEP = (
    "robot: isac_arm\nunits: {angle: deg}\nsweep: {elbow: [20, 40]}\nsteps:\n"
    "  - keyframes: {name: lift, rate_hz: 20, keyframes: [{time: 0, posture: rest}, "
    '{time: 1.0, posture: rest, set: {right_elbow: "${elbow}"}}]}\n'
)


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def kinesynth(folder: Path, *args: str, idle: str = "600") -> subprocess.CompletedProcess[str]:
    env = {**os.environ, FOLDER_VARIABLE: str(folder / "instance"), IDLE_VARIABLE: idle}
    env.pop("RAY_ADDRESS", None)
    return subprocess.run(
        [sys.executable, "-m", "kinesynth.cli", *args], env=env, capture_output=True, text=True, timeout=600
    )


@pytest.fixture
def instance_folder(tmp_path: Path):
    yield tmp_path
    record = read_record_in(tmp_path)
    if record is not None and alive(record["pid"]):  # a failed test leaves nothing running
        kinesynth(tmp_path, "ray", "stop")


def read_record_in(folder: Path) -> dict | None:
    path = folder / "instance" / "instance.json"
    return json.loads(path.read_text()) if path.is_file() else None


def test_first_run_starts_an_instance_later_runs_join_it_and_stop_ends_it(instance_folder: Path) -> None:
    folder = instance_folder
    (folder / "sweep.yaml").write_text(SWEEP, encoding="utf-8")
    scenario = str(folder / "sweep.yaml")
    first = kinesynth(folder, "run", scenario, "--out", str(folder / "a"), "--executor", "ray")
    assert first.returncode == 0, first.stderr
    record = read_record_in(folder)
    assert record is not None and alive(record["pid"]), "the instance outlives the run that started it"
    assert record["cpus"] == (os.cpu_count() or 1)

    second = kinesynth(folder, "run", scenario, "--out", str(folder / "b"), "--executor", "ray")
    assert second.returncode == 0, second.stderr
    assert read_record_in(folder) == record, "the second run joined the same instance"
    for name in ("lift.csv",):
        for point in ("elbow-20", "elbow-40"):
            a = (folder / "a" / point / "trajectories" / name).read_bytes()
            assert a == (folder / "b" / point / "trajectories" / name).read_bytes()

    other = kinesynth(folder, "run", scenario, "--out", str(folder / "c"), "--executor", "ray", "--jobs", "3")
    assert other.returncode == 0, other.stderr
    replaced = read_record_in(folder)
    assert replaced is not None and replaced["cpus"] == 3 and replaced["pid"] != record["pid"]
    assert not alive(record["pid"]), "an instance that does not match is stopped, not left running"

    stop = kinesynth(folder, "ray", "stop")
    assert stop.returncode == 0 and "stopped" in stop.stdout
    assert not alive(replaced["pid"]) and read_record_in(folder) is None
    again = kinesynth(folder, "ray", "stop")
    assert again.returncode == 0 and "no local Ray instance" in again.stdout


def test_an_idle_instance_stops_by_itself(tmp_path: Path) -> None:
    env = {**os.environ, FOLDER_VARIABLE: str(tmp_path), IDLE_VARIABLE: "1", "RAY_AUTH_MODE": "token"}
    process = subprocess.Popen(
        [sys.executable, "-m", "kinesynth.scenario.ray_instance", "--cpus", "1"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 300
        while read_record(tmp_path) is None and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert read_record(tmp_path) is not None, "the instance writes its record once it is up"
        assert process.wait(timeout=120) == 0
        assert read_record(tmp_path) is None, "an instance that stopped removes its record"
    finally:
        if process.poll() is None:
            process.terminate()
            process.wait(timeout=60)


def test_a_stale_record_never_signals_another_process(tmp_path: Path) -> None:
    """A record left behind whose process id now belongs to another program: stop leaves that alone."""
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / "instance.json").write_text(json.dumps({"address": "127.0.0.1:1", "pid": other.pid}))
        env = {**os.environ, FOLDER_VARIABLE: str(tmp_path)}
        stop = subprocess.run(
            [sys.executable, "-m", "kinesynth.cli", "ray", "stop"], env=env, capture_output=True, text=True
        )
        assert stop.returncode == 0 and "no local Ray instance" in stop.stdout
        assert other.poll() is None, "the other program still runs"
        assert read_record(tmp_path) is None, "the stale record is removed"
    finally:
        other.kill()
        other.wait()


ORDER_PROBE = """
import sys
from kinesynth import cli

events = []


class Recorder:  # notes when the solvers (every scenario step) are first imported
    def find_spec(self, name, path=None, target=None):
        if name == "kinesynth.scenario.jobs":
            events.append("solvers")
        return None


sys.meta_path.insert(0, Recorder())
make = cli.make_executor
cli.make_executor = lambda *args: events.append("executor") or make(*args)
code = cli.main(sys.argv[1:])
print(events)
sys.exit(code)
"""

WARM_PROBE = """
import json, os, sys
from kinesynth.scenario.executors import make_executor

executor = make_executor("ray", 2)
assert executor.connecting.result() is True
assert "kinesynth.scenario.jobs" not in sys.modules, "Ray is joined without importing the solvers"
ray = executor.ray
warmed = set(ray.get(executor.warming))
probe = ray.remote(num_cpus=1)(lambda: (os.getpid(), "kinesynth.scenario.jobs" in sys.modules))
print(json.dumps([sorted(warmed), ray.get([probe.remote() for _ in range(8)])]))
ray.shutdown()
"""


def python(folder: Path, code: str, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, FOLDER_VARIABLE: str(folder / "instance"), IDLE_VARIABLE: "600"}
    env.pop("RAY_ADDRESS", None)
    return subprocess.run(
        [sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, timeout=600
    )


def test_ray_starts_before_the_solvers_load_and_warms_a_worker_per_cpu(instance_folder: Path) -> None:
    """``kinesynth run --executor ray`` starts the instance before it imports the solvers; joining it
    starts one warm-up task per CPU on distinct workers, which import kinesynth's steps meanwhile; and
    a scenario that does not load ends the run with its one error line, Ray's start notwithstanding."""
    folder = instance_folder
    (folder / "sweep.yaml").write_text(SWEEP, encoding="utf-8")
    run = python(
        folder,
        ORDER_PROBE,
        "run",
        str(folder / "sweep.yaml"),
        "--out",
        str(folder / "a"),
        "--executor",
        "ray",
        "-q",
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "['executor', 'solvers']"
    assert (folder / "a" / "elbow-40" / "trajectories" / "lift.csv").is_file()

    warm = python(folder, WARM_PROBE)
    assert warm.returncode == 0, warm.stderr
    warmed, probes = json.loads(warm.stdout.strip().splitlines()[-1])
    assert len(warmed) == 2, "one warm-up per CPU, each on a worker of its own"
    on_warmed = [imported for pid, imported in probes if pid in warmed]
    assert on_warmed and all(on_warmed), "the tasks after the warm-ups find kinesynth's steps imported"

    (folder / "bad.yaml").write_text("robot: isac_arm\nsteps: [{nonsense: {}}]\n", encoding="utf-8")
    bad = kinesynth(folder, "run", str(folder / "bad.yaml"), "--out", str(folder / "b"), "--executor", "ray")
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert lines and all(line.startswith("kinesynth: error: ") for line in lines), bad.stderr
    assert bad.stdout == "" and not (folder / "b").exists()
