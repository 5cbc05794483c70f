"""Runs on Ray: the same results folder as the local executor, failures isolated, no half-written
folders, and a one-line hint when Ray is not installed.

One local Ray instance with 2 CPUs is started for the module (no dashboard, workers' output not sent
to the driver); ``--executor ray`` uses the instance this process already has.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import numpy as np
import pytest
import ray

from kinesynth.cli import main
from kinesynth.scenario import run_many
from kinesynth.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "scenarios" / "reach_sweep.yaml"
TIMING_FIELDS = {"seconds"}

FAILING_SWEEP = """robot: isac_arm
sweep: {take: [good.csv, bad.csv, good2.csv]}
steps:
  - keyframes: {name: lift, rate_hz: 10, keyframes: [{time: 0}, {time: 1, set: {right_elbow: 0.5}}]}
  - demonstrations: {files: ["${take}"], adverbs: [[1]]}
"""


@pytest.fixture(scope="module")
def ray_instance():
    ray.init(
        address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR
    )
    yield ray
    ray.shutdown()


def without_timing(value: object) -> object:
    if isinstance(value, dict):
        return {k: without_timing(v) for k, v in value.items() if k not in TIMING_FIELDS}
    if isinstance(value, list):
        return [without_timing(v) for v in value]
    return value


def files_below(folder: Path) -> dict[str, Path]:
    return {p.relative_to(folder).as_posix(): p for p in sorted(folder.rglob("*")) if p.is_file()}


def failing_sweep(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    Trajectory([0.0, 1.0], [[0.0], [0.4]], ["right_elbow"]).save(folder / "good.csv")
    Trajectory([0.0, 1.0], [[0.0], [0.3]], ["right_elbow"]).save(folder / "good2.csv")
    Trajectory([0.0, 1.0], [[0.0], [1.0]], ["wheel"]).save(folder / "bad.csv")
    path = folder / "takes.yaml"
    path.write_text(FAILING_SWEEP, encoding="utf-8")
    return path


def test_without_ray_the_executor_is_a_one_line_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    out = tmp_path / "out"
    assert main(["run", str(SWEEP), "--out", str(out), "--executor", "ray"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("kinesynth: error: ") and "pip install 'kinesynth[ray]'" in lines[0]
    assert captured.out == "" and not out.exists()


def test_address_needs_the_ray_executor(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(SWEEP), "--out", str(tmp_path / "o"), "--address", "auto"]) == 2
    assert "--address is for --executor ray" in capsys.readouterr().err


def test_ray_gives_the_local_executors_results(
    tmp_path: Path, ray_instance, capsys: pytest.CaptureFixture[str]
) -> None:
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert main(["run", str(SWEEP), "--out", str(local), "--executor", "local", "--jobs", "1", "-q"]) == 0
    capsys.readouterr()
    assert main(["run", str(SWEEP), "--out", str(remote), "--executor", "ray", "-q"]) == 0
    err = capsys.readouterr().err
    assert sum(f"[{k}/4] reach_sweep [" in err for k in range(1, 5)) == 4, err  # a progress line per task
    mine, theirs = files_below(local), files_below(remote)
    assert mine.keys() == theirs.keys()
    trajectories = [name for name in mine if "/trajectories/" in name]
    assert len(trajectories) == 4 * 3
    for name, path in mine.items():
        if name.endswith(".csv") or name.endswith("scenario.yaml"):
            assert path.read_bytes() == theirs[name].read_bytes(), name
        if name.endswith("metrics.json"):
            a, b = json.loads(path.read_text()), json.loads(theirs[name].read_text())
            assert without_timing(a) == without_timing(b), name
            assert a != {} and "seconds" in json.dumps(a)


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_a_failing_sweep_point_is_reported_and_the_others_written(
    tmp_path: Path, executor: str, request: pytest.FixtureRequest, capsys: pytest.CaptureFixture[str]
) -> None:
    if executor == "ray":
        request.getfixturevalue("ray_instance")
    path = failing_sweep(tmp_path / "scenario")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--executor", executor, "-q"]) == 2
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if line.startswith("kinesynth: error: ")]
    assert len(errors) == 1, captured.err
    assert "takes.yaml:5: steps[1].demonstrations" in errors[0] and "(sweep point take=bad.csv)" in errors[0]
    assert "'wheel'" in errors[0]
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "take-good.csv", "take-good2.csv"]
    for good in ("take-good.csv", "take-good2.csv"):
        assert (out / good / "trajectories" / "lift.csv").is_file()
    summary = json.loads((out / "metrics.json").read_text())
    runs = {run["sweep_point"]: run for run in summary["runs"]}
    assert runs["take=bad.csv"]["folder"] is None and "'wheel'" in runs["take=bad.csv"]["error"]
    assert runs["take=good.csv"]["folder"] == "take-good.csv" and "error" not in runs["take=good.csv"]
    assert "error" in captured.out and "take=bad.csv" in captured.out  # the summary table
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_an_interrupted_run_leaves_no_folder(
    tmp_path: Path,
    executor: str,
    request: pytest.FixtureRequest,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Ctrl-C after the first point's files were written: no results folder, no temporary folder."""
    if executor == "ray":
        request.getfixturevalue("ray_instance")
    from kinesynth.scenario import batch

    path = failing_sweep(tmp_path / "scenario")
    write = batch._Results.write
    calls = []

    def interrupted(self, outcome):
        write(self, outcome)
        calls.append(outcome)
        raise KeyboardInterrupt

    monkeypatch.setattr(batch._Results, "write", interrupted)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--executor", executor, "-q"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert len(calls) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario"]


def test_run_many_from_python(tmp_path: Path, ray_instance) -> None:
    path = failing_sweep(tmp_path / "scenario")
    outcomes = run_many([path], executor="ray")
    assert [o.label for o in outcomes] == ["take=good.csv", "take=bad.csv", "take=good2.csv"]
    assert [o.error is None for o in outcomes] == [True, False, True]
    local = run_many([path], executor="local", jobs=1, out=tmp_path / "results")
    for a, b in zip(outcomes, local, strict=True):
        assert a.trajectories.keys() == b.trajectories.keys()
        for name, traj in a.trajectories.items():
            np.testing.assert_array_equal(traj.times, b.trajectories[name].times)
            np.testing.assert_array_equal(traj.positions, b.trajectories[name].positions)
    assert (tmp_path / "results" / "takes" / "take-good.csv" / "trajectories" / "lift.csv").is_file()


def test_ray_initialised_here_is_used_without_starting_an_instance(
    tmp_path: Path, ray_instance, monkeypatch: pytest.MonkeyPatch
) -> None:
    """This process's Ray is used as it is: kinesynth's local instance is neither started nor joined."""
    from kinesynth.scenario.executors import make_executor
    from kinesynth.scenario.ray_instance import FOLDER_VARIABLE

    monkeypatch.setenv(FOLDER_VARIABLE, str(tmp_path / "instance"))
    monkeypatch.setenv("RAY_AUTH_MODE", "token")  # as Ray leaves it: the executor could join an instance
    executor = make_executor("ray")
    assert executor.connecting.result() is False and executor.warming == []
    assert not (tmp_path / "instance").exists()
