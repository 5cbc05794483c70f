"""Tests for the ``kinesynth`` command, the demo script and the README's Python example."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import kinesynth as ks
from kinesynth.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_python(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run the test's interpreter with the project importable, whatever ``cwd`` is."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=False
    )


def test_robots_lists_every_builtin(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ks.list_robots():
        assert re.search(rf"\b{re.escape(name)}\b", out), name
    isac = ks.load_robot("isac_arm")
    row = " " + next(line for line in out.splitlines() if line.split()[:1] == ["isac_arm"]) + " "
    assert f" {isac.nq} " in row and f" {len(isac.collision_pairs)} " in row


def test_robots_show_lists_joints_and_pair_filter(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "show", "isac_arm"]) == 0
    out = capsys.readouterr().out
    robot = ks.load_robot("isac_arm")
    assert len(robot.joint_names) == 6
    for joint in robot.joint_names:
        assert joint in out
    for posture in robot.posture_names:
        assert posture in out
    for step in (
        "all pairs",
        "adjacent",
        "SRDF-disabled",
        "touching in reference postures",
        "always colliding",
    ):
        assert step in out
    assert "floating base" in out
    assert "3.000" in out  # right_shoulder_pitch upper limit


def test_robots_show_floating_base(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "show", "talos"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"floating base\s*│\s*yes", out)
    assert "half_sitting" in out


def test_robots_show_urdf_path(capsys: pytest.CaptureFixture[str]) -> None:
    urdf = ks.load_robot("isac_arm").info.urdf_path
    assert main(["robots", "show", urdf]) == 0
    assert "right_wrist_yaw" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["no_such_robot", "missing/robot.urdf"])
def test_unknown_robot_is_one_line_error(capsys: pytest.CaptureFixture[str], name: str) -> None:
    assert main(["robots", "show", name]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("kinesynth: error: ")
    assert name in lines[0]
    assert "Traceback" not in captured.err + captured.out


@pytest.mark.parametrize("argv", [["--help"], ["robots", "--help"], ["robots", "show", "--help"]])
def test_help_exits_zero(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    assert main(argv) == 0
    assert "usage: kinesynth" in capsys.readouterr().out


def test_usage_errors_exit_two(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert main(["no-such-command"]) == 2
    assert "usage: kinesynth" in capsys.readouterr().err


def test_console_script_module_runs(tmp_path: Path) -> None:
    result = run_python(["-m", "kinesynth.cli", "robots", "show", "unknown_bot"], tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]
    assert "unknown_bot" in result.stderr and "Traceback" not in result.stderr


def test_demo_writes_csv_and_png(tmp_path: Path) -> None:
    out = tmp_path / "nested" / "demo"
    result = run_python([str(ROOT / "examples" / "demo.py"), "--out", str(out)], tmp_path)
    assert result.returncode == 0, result.stderr
    csvs, pngs = sorted(out.glob("*.csv")), sorted(out.glob("*.png"))
    assert len(csvs) == 1 and len(pngs) == 1
    traj = ks.Trajectory.load(csvs[0])
    robot = ks.load_robot("isac_arm")
    assert traj.joint_names == robot.joint_names
    assert traj.n_samples > 100
    assert robot.within_limits(traj.positions.min(axis=0)) and robot.within_limits(traj.positions.max(axis=0))
    assert pngs[0].stat().st_size > 1024
    assert pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(csvs[0]) in result.stdout and "minimum collision distance" in result.stdout


def test_readme_python_examples_run(tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(blocks) >= 2, "README.md lost its ```python examples"
    for number, block in enumerate(blocks):
        script = tmp_path / f"readme_example_{number}.py"
        script.write_text(block, encoding="utf-8")
        result = run_python([str(script)], tmp_path)
        assert result.returncode == 0, f"README example {number}: {result.stderr}"
    assert (tmp_path / "results" / "edit.json").stat().st_size > 1000


HEAVY = (
    "matplotlib",
    "toppra",
    "pinocchio",
    "numpy",
    "kinesynth.solvers.timing",
    "kinesynth.scenario.runner",
)


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["check", "--help"], ["robots", "--help"]])
def test_help_imports_no_solver_nor_matplotlib(tmp_path: Path, argv: list[str]) -> None:
    """``kinesynth --help`` stays fast: it imports neither matplotlib nor toppra (nor the robot models)."""
    probe = (
        "import contextlib, io, sys\n"
        "from kinesynth.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        f"    code = main({argv!r})\n"
        "assert code == 0 and 'usage: kinesynth' in out.getvalue(), out.getvalue()\n"
        f"print(sorted(name for name in {HEAVY!r} if name in sys.modules))\n"
    )
    result = run_python(["-c", probe], tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]", result.stdout


def test_the_lazy_package_exports_every_public_name() -> None:
    for name in ks.__all__:
        assert getattr(ks, name) is not None, name
    assert ks.load_robot.__module__ == "kinesynth.robots.registry"
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        ks.no_such_name  # noqa: B018


def test_the_package_lists_each_public_name_in_its_three_places() -> None:
    """__all__, the lazy table _MODULES and the TYPE_CHECKING imports of kinesynth/__init__.py agree."""
    import ast

    tree = ast.parse(Path(ks.__file__).read_text(encoding="utf-8"))
    listed: set[str] = set()
    table: dict[str, set[str]] = {}
    typed: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in node.targets):
            listed = {element.value for element in node.value.elts}
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", "") == "_MODULES":
            for key, value in zip(node.value.keys, node.value.values, strict=True):
                table[key.value] = {element.value for element in value.elts}
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            for imported in node.body:
                typed.setdefault(imported.module, set()).update(alias.name for alias in imported.names)
    assert table == typed
    assert listed == set().union(*table.values())
