"""The README's code blocks: the commands it shows work as written from the repository root, and what its
examples write goes into a folder that ``.gitignore`` covers (never the repository root)."""

from __future__ import annotations

import fnmatch
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", README, re.S)
#: What the examples write: save("path") and --out DIR.
WRITES = (re.compile(r"""\.save\(\s*["']([^"']+)["']"""), re.compile(r"--out\s+(\S+)"))


def ignored_folders() -> list[str]:
    """The folder patterns of .gitignore (lines ending in /)."""
    lines = (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()
    return [line.strip().rstrip("/") for line in lines if line.strip().endswith("/")]


def shell_commands(program: str) -> list[list[str]]:
    """Every line of the README's ```sh blocks that runs ``program``, comments removed, split."""
    commands = []
    for language, body in BLOCKS:
        if language != "sh":
            continue
        for line in body.splitlines():
            words = shlex.split(line, comments=True)
            if words[:1] == [program]:
                commands.append(words)
    return commands


def test_every_output_path_of_the_readme_is_in_an_ignored_folder() -> None:
    folders = ignored_folders()
    written = [
        m.group(1)
        for language, body in BLOCKS
        if language in ("python", "sh")
        for pattern in WRITES
        for m in pattern.finditer(body)
    ]
    assert any(path.endswith("edit.json") for path in written), written  # the parser sees the examples
    for path in written:
        if path.upper() == path and "/" not in path:  # a placeholder such as DIR
            continue
        first = Path(path).parts[0]
        assert any(fnmatch.fnmatch(first, pattern) for pattern in folders), (
            f"README writes {path!r} outside the folders .gitignore covers ({', '.join(folders)})"
        )


@pytest.mark.parametrize("words", [w for w in shell_commands("kinesynth") if w[1:3] == ["robots", "show"]])
def test_readme_robots_show_commands_work_as_written(words: list[str]) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run(
        [sys.executable, "-m", "kinesynth.cli", *words[1:]],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "collision-pair filter" in result.stdout and "joints" in result.stdout


def test_the_example_urdf_is_shown() -> None:
    assert ["kinesynth", "robots", "show", "examples/my_arm.urdf"] in shell_commands("kinesynth")
