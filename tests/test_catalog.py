"""The built-in robots' catalogue (what ``kinesynth robots`` lists without loading a model) agrees with
the loaded models, and listing imports no model code."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import kinesynth as ks
from kinesynth.robots.catalog import BUILTINS

ROOT = Path(__file__).resolve().parents[1]


def test_catalogue_matches_the_loaded_models(robots: dict[str, ks.Robot]) -> None:
    assert list(BUILTINS) == ks.list_robots()
    for name, robot in robots.items():
        spec = BUILTINS[name]
        assert (spec.dof, spec.active_pairs) == (robot.nq, len(robot.collision_pairs)), name
        assert (spec.kind, spec.skin_count, spec.description) == (
            robot.info.kind,
            robot.info.skin_count,
            robot.info.source,
        ), name


def test_robots_list_loads_no_model() -> None:
    code = (
        "import sys\n"
        "from kinesynth.cli import main\n"
        "assert main(['robots']) == 0\n"
        "print(sorted(m for m in ('pinocchio', 'toppra', 'matplotlib', 'coal', 'rich') if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    ).stdout
    assert out.strip().splitlines()[-1] == "[]"
    for name, spec in BUILTINS.items():
        row = " " + next(line for line in out.splitlines() if line.split()[:1] == [name]) + " "
        assert f" {spec.dof} " in row and f" {spec.active_pairs} " in row, row
