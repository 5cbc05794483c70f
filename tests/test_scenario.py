"""Scenarios: the shipped library against its goldens, the runner's results folder, regressions, sweeps.

The shipped scenarios (``scenarios/*.yaml``) and their golden trajectories (``scenarios/golden/``) are
part of the repository; ``kinesynth check scenarios/`` must pass on them. Other scenarios are written
into temporary folders.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from kinesynth.cli import main
from kinesynth.scenario import load_scenario, run_variant
from kinesynth.scenario.schema import ScenarioError
from kinesynth.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.yaml"))
THESIS_VERBS = ("reach", "return", "handshake", "bicep_curl")


def run_once(path: Path) -> object:
    scenario = load_scenario(path)
    variant, model = scenario.variants[0]
    return run_variant(scenario, variant, model)


def write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


SMALL = """robot: isac_arm
units: {angle: deg}
steps:
  - keyframes:
      name: lift
      rate_hz: 20
      keyframes:
        - {time: 0, posture: rest}
        - {time: 1.0, posture: rest, set: {right_shoulder_pitch: 40, right_elbow: 60}}
  - time: {name: lift_timed, rate_hz: 20}
"""


# ------------------------------------------------------------------------------------- the library
def test_the_library_has_the_promised_scenarios() -> None:
    names = {p.stem for p in SHIPPED}
    assert set(THESIS_VERBS) <= names
    robots = {p.stem: load_scenario(p, check_robot=False).variants[0][1].robot for p in SHIPPED}
    assert all(robots[v] == "isac_arm" for v in THESIS_VERBS)
    assert "talos" in robots.values() and "g1" in robots.values()
    for path in SHIPPED:
        assert (SCENARIOS / "golden" / path.stem).is_dir(), f"no goldens for {path.name}"


def test_every_shipped_scenario_passes_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(SCENARIOS)]) == 0
    out = capsys.readouterr().out
    for path in SHIPPED:
        assert path.stem in out
    assert "0 regression(s)" in out and "REGRESSION" not in out


def test_check_in_a_process_pool(capsys: pytest.CaptureFixture[str]) -> None:
    """A sweep (four grid points) checked by two spawned processes gives the same verdict."""
    assert main(["check", str(SCENARIOS / "reach_sweep.yaml"), "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert "8 trajectories of 1 scenario(s): 8 ok" in out
    assert "range=10, azimuth=110" in out


@pytest.fixture()
def reach_copy(tmp_path: Path) -> Path:
    """scenarios/reach.yaml and its goldens in a temporary folder."""
    shutil.copy(SCENARIOS / "reach.yaml", tmp_path / "reach.yaml")
    shutil.copytree(SCENARIOS / "golden" / "reach", tmp_path / "golden" / "reach")
    return tmp_path / "reach.yaml"


def test_a_perturbed_golden_is_a_regression(reach_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    golden = reach_copy.parent / "golden" / "reach" / "reach_new_timed.csv"
    traj = Trajectory.load(golden)
    positions = traj.positions.copy()
    positions[40, 3] += 1e-3
    Trajectory(traj.times, positions, traj.joint_names).save(golden)
    perturbed = golden.read_bytes()

    assert main(["check", str(reach_copy)]) == 1
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if "reach_new_timed" in line)
    assert "REGRESSION" in row and "1.000e-03" in row and traj.joint_names[3] in row
    other = next(line for line in out.splitlines() if "reach_example_2" in line)
    assert " ok " in other
    assert "1 regression(s)" in out
    assert golden.read_bytes() == perturbed, "check must not rewrite goldens without --update"

    assert main(["check", str(reach_copy), "--update"]) == 0
    assert main(["check", str(reach_copy)]) == 0
    np.testing.assert_allclose(Trajectory.load(golden).positions[40, 3], traj.positions[40, 3], atol=1e-12)


def test_missing_and_stale_goldens_fail(reach_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = reach_copy.parent / "golden" / "reach"
    (folder / "reach_new.csv").rename(folder / "reach_old_name.csv")
    assert main(["check", str(reach_copy)]) == 1
    out = capsys.readouterr().out
    assert "no golden trajectory" in out and "no longer made" in out
    assert main(["check", str(reach_copy), "--update"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == [
        "reach_example_2.csv",
        "reach_new.csv",
        "reach_new_timed.csv",
    ]


def test_sample_count_change_is_reported(reach_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    golden = reach_copy.parent / "golden" / "reach" / "reach_new.csv"
    traj = Trajectory.load(golden)
    Trajectory(traj.times[:-3], traj.positions[:-3], traj.joint_names).save(golden)
    assert main(["check", str(reach_copy)]) == 1
    assert f"{traj.n_samples} samples, golden has {traj.n_samples - 3}" in capsys.readouterr().out


# ------------------------------------------------------------------------------------ one full run
@pytest.fixture(scope="module")
def reach_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "reach"
    assert main(["run", str(SCENARIOS / "reach.yaml"), "--out", str(out), "--quiet"]) == 0
    return out


def test_run_writes_the_results_folder(reach_results: Path) -> None:
    out = reach_results
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {
        "metrics.json",
        "scenario.yaml",
        "trajectories/reach_new_timed.csv",
        "reach_vs_examples.png",
        "reach_centroids.png",
        "reach_timed.png",
        "reach.html",
        "reach_new_timed.json",
    } <= names
    assert not [n for n in names if ".tmp" in n]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    exported = Trajectory.load(out / "reach_new_timed.json", format="joint_trajectory")
    timed = Trajectory.load(out / "trajectories" / "reach_new_timed.csv")
    np.testing.assert_allclose(exported.positions, timed.positions)
    page = (out / "reach.html").read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in page and "http://" not in page.split("<script>")[0]


def test_metrics(reach_results: Path) -> None:
    metrics = json.loads((reach_results / "metrics.json").read_text())
    assert metrics["scenario"] == "reach" and metrics["robot"] == "isac_arm" and metrics["seed"] == 0
    assert metrics["units"] == {"angle": "rad", "length": "m", "time": "s"}
    assert [s["step"] for s in metrics["steps"]][:5] == [
        "demonstrations",
        "fit_verb",
        "generate",
        "generate",
        "time",
    ]
    assert all(s["seconds"] >= 0 for s in metrics["steps"])
    timed = metrics["trajectories"]["reach_new_timed"]
    for kind in ("position", "velocity", "acceleration"):
        assert timed["worst_limit_ratio"][kind]["ratio"] <= 1.0 + 2e-2, kind  # finite differences
    assert timed["min_distance"]["distance_m"] > 0
    time_step = metrics["steps"][4]
    assert time_step["velocity"]["ratio"] <= 1.001 and time_step["acceleration"]["ratio"] <= 1.001
    assert time_step["duration_s"] == pytest.approx(timed["duration_s"])
    # Table 2: the motion generated at an example's adverbs is that example, up to the resampling
    # (examples are numbered from 1, as in the README and the trajectory's name reach_example_2)
    example = metrics["steps"][2]["rms_vs_example"]
    assert example["example"] == 2 and example["max_rad"] < 2e-3
    assert metrics["trajectories"]["reach_example_2"]["rms_vs_example"]["example"] == 2
    assert sorted(metrics["steps"][1]["kept"] + [d["example"] for d in metrics["steps"][1]["dropped"]]) == [
        1,
        2,
        3,
        4,
        5,
        6,
    ]
    # untimed products say so; the time step's product is timed
    assert [
        metrics["trajectories"][n]["timed"] for n in ("reach_example_2", "reach_new", "reach_new_timed")
    ] == [
        False,
        False,
        True,
    ]
    assert metrics["steps"][3]["rms_vs_ground_truth"]["max_rad"] < 0.1


def test_running_again_moves_the_previous_results_aside(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "lift.yaml", SMALL)
    out = tmp_path / "results" / "lift"
    assert main(["run", str(path), "--out", str(out)]) == 0
    first = json.loads((out / "metrics.json").read_text())
    (out / "marker.txt").write_text("first run")
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert "moved to" in capsys.readouterr().out
    previous = out.with_name("lift.previous")
    assert (previous / "marker.txt").read_text() == "first run"
    assert not (out / "marker.txt").exists()
    assert (
        json.loads((out / "metrics.json").read_text())["trajectories"].keys() == first["trajectories"].keys()
    )
    assert sorted(p.name for p in out.parent.iterdir()) == ["lift", "lift.previous"]


def test_run_refuses_to_replace_another_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "lift.yaml", SMALL)
    out = tmp_path / "notes"
    write(out, "thesis.txt", "keep me")
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert "not a kinesynth results folder" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["thesis.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lift.yaml", "notes"]


def test_a_failing_step_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    Trajectory([0.0, 1.0], [[0.0], [1.0]], ["wheel"]).save(tmp_path / "take.csv")
    path = write(
        tmp_path,
        "takes.yaml",
        "robot: isac_arm\nsteps:\n  - keyframes: {keyframes: [{time: 0}, {time: 1}]}\n"
        "  - demonstrations: {files: [take.csv], adverbs: [[1]]}\n",
    )
    out = tmp_path / "results"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "takes.yaml:4: steps[1].demonstrations" in err and "'wheel'" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.csv", "takes.yaml"]


def test_demonstrations_from_files(tmp_path: Path) -> None:
    """Recorded takes (trajectory files beside the scenario) labelled by adverbs make a verb."""
    from kinesynth.synthesis.demonstrations import Demonstrator

    takes = Demonstrator().ground_truth(
        "reach", [[0.1, 1.0, 1.2], [0.3, 1.0, 1.6], [0.2, 1.1, 2.0]], rate_hz=50
    )
    (tmp_path / "takes").mkdir()
    for i, take in enumerate(takes):
        take.save(tmp_path / "takes" / f"take_{i}.csv")
    path = write(
        tmp_path,
        "recorded.yaml",
        "robot: isac_arm\nunits: {angle: rad, length: m}\nsteps:\n"
        "  - demonstrations:\n      files: [takes/take_0.csv, takes/take_1.csv, takes/take_2.csv]\n"
        "      adverbs: [[0.1, 1.0, 1.2], [0.3, 1.0, 1.6], [0.2, 1.1, 2.0]]\n"
        "      adverb_units: [length, length, angle]\n"
        "  - fit_verb: {num_points: 100}\n  - generate: {name: again, adverbs: [0.3, 1.0, 1.6], rate_hz: 50}\n",
    )
    result = run_once(path)
    np.testing.assert_allclose(result.trajectories["again"].positions, takes[1].positions, atol=5e-3)


# --------------------------------------------------------------------------- the shipped scenarios
def test_bicep_curl_shows_the_thesis_failure() -> None:
    result = run_once(SCENARIOS / "bicep_curl.yaml")
    fit = result.steps[1]
    assert fit["kept"] == [5] and len(fit["dropped"]) == 4  # one structure per repetition count
    generate = result.steps[2]
    assert generate["rms_vs_ground_truth"]["max_rad"] > 0.2  # asked for 2 curls, it curls 5 times
    assert any("cannot generalise" in w for w in result.warnings)
    assert result.trajectories["curl_2"].duration > 1.3 * result.trajectories["curl_2_truth"].duration


def test_talos_edits_go_through_apply_edit() -> None:
    result = run_once(SCENARIOS / "talos_wave.yaml")
    edits = result.steps[1]["edits"]
    assert [e["status"] for e in edits] == ["solved", "solved"]
    assert edits[0]["shortfall_rad"] < 1e-6  # feasible as asked
    assert edits[1]["shortfall_rad"] > 0.1 and any(
        c.startswith("collision:torso") for c in edits[1]["active_constraints"]
    )
    assert edits[1]["min_distance_m"] >= 0.01 - 1e-4
    timed = result.steps[2]
    assert timed["velocity"]["ratio"] <= 0.8 * 1.001 + 1e-9 or timed["velocity"]["ratio"] <= 1.001


def test_units_are_converted_at_the_edge(tmp_path: Path) -> None:
    degrees = run_once(write(tmp_path, "deg.yaml", SMALL))
    radians = SMALL.replace("units: {angle: deg}", "units: {angle: rad, time: ms}")
    radians = radians.replace(
        "right_shoulder_pitch: 40, right_elbow: 60",
        "right_shoulder_pitch: 0.6981317007977318, right_elbow: 1.0471975511965976",
    )
    radians = radians.replace("{time: 1.0, posture", "{time: 1000, posture")
    other = run_once(write(tmp_path, "rad.yaml", radians))
    for name in ("lift", "lift_timed"):
        np.testing.assert_allclose(
            degrees.trajectories[name].positions, other.trajectories[name].positions, atol=1e-12
        )
        np.testing.assert_allclose(
            degrees.trajectories[name].times, other.trajectories[name].times, atol=1e-12
        )


def test_same_seed_same_trajectories_and_seed_matters(tmp_path: Path) -> None:
    text = (SCENARIOS / "bicep_curl.yaml").read_text()
    a = run_once(write(tmp_path, "a.yaml", text))
    b = run_once(write(tmp_path, "b.yaml", text))
    c = run_once(write(tmp_path, "c.yaml", text.replace("seed: 0", "seed: 7")))
    np.testing.assert_array_equal(a.trajectories["curl_2"].positions, b.trajectories["curl_2"].positions)
    assert a.trajectories["curl_2"].n_samples != c.trajectories["curl_2"].n_samples or not np.array_equal(
        a.trajectories["curl_2"].positions, c.trajectories["curl_2"].positions
    )


# ---------------------------------------------------------------------------------- sweeps, batches
def test_sweep_makes_one_variant_per_grid_point() -> None:
    scenario = load_scenario(SCENARIOS / "reach_sweep.yaml")
    ids = [v.id for v, _ in scenario.variants]
    assert ids == ["range-5_azimuth-85", "range-5_azimuth-110", "range-10_azimuth-85", "range-10_azimuth-110"]
    kind, spec = scenario.variants[3][1].step_specs[2]
    assert kind == "generate" and spec.adverbs == [10.0, 40.0, 110.0]


def test_batch_run_in_a_pool(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "library"
    write(folder, "lift.yaml", SMALL)
    write(
        folder,
        "lift_sweep.yaml",
        SMALL.replace("steps:", "sweep: {elbow: [30, 90]}\nsteps:").replace(
            "right_elbow: 60", 'right_elbow: "${elbow}"'
        ),
    )
    out = tmp_path / "results"
    assert main(["run", str(folder), "--out", str(out), "--jobs", "2"]) == 0
    text = capsys.readouterr().out
    assert "3 runs" in text and "elbow=90" in text
    assert (out / "lift" / "metrics.json").is_file()
    assert (out / "lift_sweep" / "elbow-30" / "trajectories" / "lift_timed.csv").is_file()
    summary = json.loads((out / "lift_sweep" / "metrics.json").read_text())
    assert [r["sweep_point"] for r in summary["runs"]] == ["elbow=30", "elbow=90"]
    elbow = [
        Trajectory.load(out / "lift_sweep" / f"elbow-{e}" / "trajectories" / "lift.csv").positions[-1, 3]
        for e in (30, 90)
    ]
    np.testing.assert_allclose(np.degrees(elbow), [30, 90])


def test_yaml_details(tmp_path: Path) -> None:
    """1e-4 (no dot) is a number, as in YAML 1.2; an unknown key names the keys allowed."""
    path = write(
        tmp_path,
        "t.yaml",
        SMALL.replace("units: {angle: deg}", "units: {angle: deg}\ntolerances: {position: 1e-4}"),
    )
    model = load_scenario(path).variants[0][1]
    assert model.tolerances.position == 1e-4
    bad = write(
        tmp_path, "u.yaml", SMALL.replace("rate_hz: 20\n      keyframes", "rate: 20\n      keyframes")
    )
    with pytest.raises(ScenarioError) as error:
        load_scenario(bad)
    assert "u.yaml:6: steps[0].keyframes.rate: unknown key 'rate' (did you mean 'rate_hz'?)" in str(
        error.value
    )


def test_help_lists_run_and_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "run" in out and "check" in out and "robots" in out
    assert main(["run", "--help"]) == 0
    assert "--jobs" in capsys.readouterr().out


PROJECT = (
    "robot: isac_arm\nunits: {angle: deg, length: cm}\nsteps:\n"
    "  - keyframes:\n      name: fold\n      rate_hz: 20\n      keyframes:\n"
    "        - {time: 0, posture: rest}\n"
    "        - {time: 1.5, posture: rest, set: {right_shoulder_roll: 20, right_elbow: 100}}\n"
    "  - project: {name: safe, margin: 2}\n"
)


def test_project_step(tmp_path: Path) -> None:
    """The step hands project_trajectory the robot's trajectory with the margin in metres (2 cm here)
    and reports the solver's own figures; the result keeps the input's joints and its clearance."""
    from kinesynth import load_robot
    from kinesynth.solvers.trajectory_projection import project_trajectory

    result = run_once(write(tmp_path, "p.yaml", PROJECT))
    project = result.steps[1]
    robot = load_robot("isac_arm")
    fold, safe = result.trajectories["fold"], result.trajectories["safe"]
    direct = project_trajectory(robot, fold, margin=0.02)
    assert project["status"] == direct.status == "solved"
    assert safe.joint_names == fold.joint_names
    # the same QP (a second solve may warm-start from the first: equal to round-off)
    np.testing.assert_allclose(safe.positions, direct.trajectory.positions, rtol=0, atol=1e-12)
    assert project["min_distance_m"] == pytest.approx(float(np.min(direct.min_distance)), abs=1e-12)
    assert project["changed_samples"] == direct.changed_samples > 0
    assert project["max_change_rad"] == pytest.approx(float(np.abs(safe.positions - fold.positions).max()))
    worst = min(robot.collision_distances(q).min_distance for q in safe.positions)
    assert worst >= min(0.02, float(robot.reference_clearance.min())) - 1e-3


def test_the_readme_scenario_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("## Scenarios", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    path = write(tmp_path, "readme.yaml", block)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "reach_new_timed" in out and str(tmp_path / "out" / "reach.html") in out


def test_a_urdf_robot_beside_the_scenario(tmp_path: Path) -> None:
    """``robot`` may name a URDF file in the scenario's folder; its animation page embeds its geometry."""
    shutil.copy(ROOT / "kinesynth" / "robots" / "data" / "isac_arm.urdf", tmp_path / "arm.urdf")
    path = write(
        tmp_path,
        "own.yaml",
        "robot: arm.urdf\nsteps:\n"
        "  - keyframes: {rate_hz: 10, keyframes: [{time: 0}, {time: 1, set: {right_elbow: 0.8}}]}\n"
        "  - animate: {file: own.html}\n",
    )
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert (tmp_path / "out" / "own.html").stat().st_size > 100_000
    final = Trajectory.load(tmp_path / "out" / "trajectories" / "keyframes.csv").positions[-1]
    assert final[3] == pytest.approx(0.8)


def test_jobs_must_be_positive(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(SCENARIOS / "reach.yaml"), "--jobs", "0"]) == 2
    assert "--jobs must be a whole number >= 1" in capsys.readouterr().err
