"""Malformed scenario files: each gives a short ``file:line`` error, exit code 2, no traceback, nothing written.

Every file in ``tests/data/scenarios_bad/`` starts with a comment ``# expect: <text>`` naming a piece of
the message it must produce (the two files that cannot carry one are listed in ``EXPECTED``).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kinesynth.cli import main

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "scenarios_bad"
FILES = sorted(BAD.glob("*.yaml"))
EXPECTED = {"empty.yaml": "empty scenario", "not_utf8.yaml": "not UTF-8"}
MAX_LINES = 8


def expected(path: Path) -> str:
    if path.name in EXPECTED:
        return EXPECTED[path.name]
    first = path.read_text(encoding="utf-8").splitlines()[0]
    match = re.match(r"# expect: (.+)$", first)
    assert match, f"{path.name} must start with '# expect: <text>'"
    return match.group(1).strip()


def test_there_are_enough_malformed_files() -> None:
    assert len(FILES) >= 30


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_malformed_scenario_is_rejected(
    path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results"
    code = main(["run", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.strip().splitlines()
    assert 1 <= len(lines) <= MAX_LINES, captured.err
    assert all(line.startswith("kinesynth: error: ") for line in lines), captured.err
    assert all(len(line) < 400 for line in lines), captured.err
    assert "Traceback" not in captured.err + captured.out
    assert captured.out == ""
    # the first line names the file and a line number
    assert re.search(rf"{re.escape(path.name)}:\d+", lines[0]), lines[0]
    assert expected(path) in captured.err, captured.err
    assert list(tmp_path.iterdir()) == [], "nothing may be written for a malformed scenario"

    # check rejects it the same way and writes no golden trajectories
    code = main(["check", str(path)])
    captured = capsys.readouterr()
    assert code == 2
    assert expected(path) in captured.err and "Traceback" not in captured.err
    assert not (BAD / "golden").exists()


def test_folder_with_one_bad_file_runs_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "good.yaml").write_text(
        "robot: isac_arm\nsteps:\n  - keyframes: {keyframes: [{time: 0}, {time: 1, set: {right_elbow: 0.5}}]}\n"
    )
    (folder / "bad.yaml").write_text((BAD / "unknown_robot.yaml").read_text())
    out = tmp_path / "results"
    assert main(["run", str(folder), "--out", str(out)]) == 2
    assert "unknown robot 'atlas'" in capsys.readouterr().err
    assert not out.exists()


def test_missing_target_and_empty_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(tmp_path / "nope.yaml")]) == 2
    assert "no such scenario file" in capsys.readouterr().err
    assert main(["check", str(tmp_path)]) == 2
    assert "no scenario files" in capsys.readouterr().err
