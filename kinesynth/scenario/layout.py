"""The layout of a results folder and of a scenario's golden trajectories, defined once.

A run of ``scenarios/<name>.yaml`` writes a results folder::

    metrics.json                what each step did, per-trajectory metrics (SI); marks a results folder
    scenario.yaml               the scenario file as run
    trajectories/<name>.csv     every trajectory a step made
    ...                         the files of the export, plot and animate steps

and, for a sweep, one such folder per sweep point (``<folder>/<point id>/``) beside a ``metrics.json``
that summarises the points. Golden trajectories are ``<scenario folder>/golden/<name>/<trajectory>.csv``
(``golden/<name>/<point id>/`` for a sweep), golden figures ``<figures name>.figures.json`` beside them.

A run writes into a temporary folder beside its destination (:func:`temporary_folder`) and
:func:`commit` moves it into place: an existing results folder is first renamed to
``<folder>.previous`` (replacing an older one), so a results folder is never half written.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from pathlib import Path

from kinesynth.errors import KinesynthError

__all__ = [
    "FIGURES_SUFFIX",
    "GOLDEN_FOLDER",
    "METRICS_FILE",
    "PREVIOUS_SUFFIX",
    "RESERVED_FILES",
    "SCENARIO_COPY",
    "SCENARIO_SUFFIXES",
    "TRAJECTORY_FOLDER",
    "TRAJECTORY_SUFFIX",
    "check_destination",
    "commit",
    "discard",
    "golden_dir",
    "golden_figure_names",
    "golden_figures_file",
    "golden_file",
    "golden_folder",
    "golden_names",
    "point_folder",
    "temporary_folder",
    "trajectory_file",
]

METRICS_FILE = "metrics.json"
SCENARIO_COPY = "scenario.yaml"
TRAJECTORY_FOLDER = "trajectories"
#: files and folders every run writes itself (no step may write them)
RESERVED_FILES = (METRICS_FILE, SCENARIO_COPY)
PREVIOUS_SUFFIX = ".previous"
GOLDEN_FOLDER = "golden"
SCENARIO_SUFFIXES = (".yaml", ".yml")
#: trajectories in results folders and goldens are CSV files (full precision)
TRAJECTORY_SUFFIX = ".csv"
#: golden figures (a step's checked numbers) are JSON files
FIGURES_SUFFIX = ".figures.json"


def trajectory_file(name: str) -> str:
    """The results-folder path of trajectory ``name``."""
    return f"{TRAJECTORY_FOLDER}/{name}{TRAJECTORY_SUFFIX}"


def golden_file(folder: Path, name: str) -> Path:
    """The golden trajectory ``name`` in the golden folder of one sweep point."""
    return folder / f"{name}{TRAJECTORY_SUFFIX}"


def golden_figures_file(folder: Path, name: str) -> Path:
    """The golden figures ``name`` (:mod:`kinesynth.scenario.figures`) in the golden folder of one point."""
    return folder / f"{name}{FIGURES_SUFFIX}"


def golden_figure_names(folder: Path) -> list[str]:
    """The names of the golden figures stored in ``folder`` (sorted)."""
    found = folder.glob(f"*{FIGURES_SUFFIX}") if folder.is_dir() else []
    return sorted(p.name.removesuffix(FIGURES_SUFFIX) for p in found)


def golden_names(folder: Path) -> list[str]:
    """The names of the golden trajectories stored in ``folder`` (sorted)."""
    return sorted(p.stem for p in folder.glob(f"*{TRAJECTORY_SUFFIX}")) if folder.is_dir() else []


def point_folder(folder: Path, point: str) -> Path:
    """The folder of one sweep point (``point`` is its id, "" without a sweep) inside ``folder``."""
    return folder / point if point else folder


def golden_dir(scenario_path: Path) -> Path:
    """The golden trajectories' folder of the scenario file ``scenario_path``."""
    return scenario_path.parent / GOLDEN_FOLDER / scenario_path.stem


def golden_folder(golden: Path, point: str) -> Path:
    """The golden trajectories of one sweep point."""
    return point_folder(golden, point)


def temporary_folder(out: Path) -> Path:
    """A new empty folder beside ``out`` for a run to write into (moved to ``out`` by :func:`commit`)."""
    check_destination(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp-{uuid.uuid4().hex[:10]}"
    tmp.mkdir()
    return tmp


def check_destination(out: Path) -> None:
    """Refuse to replace a folder that is not a kinesynth results folder (nor empty)."""
    if out.exists() and not out.is_dir():
        raise KinesynthError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / METRICS_FILE).is_file():
        raise KinesynthError(
            f"--out {out} exists and is not a kinesynth results folder (it has no {METRICS_FILE}); "
            "choose a new or empty folder"
        )


def commit(tmp: Path, out: Path) -> Path | None:
    """Move the finished folder ``tmp`` to ``out``; an existing ``out`` becomes ``out.previous``.

    Returns the path of the folder moved aside (None when ``out`` did not exist or was empty).
    """
    check_destination(out)
    previous = None
    if out.is_dir() and any(out.iterdir()):
        previous = out.with_name(out.name + PREVIOUS_SUFFIX)
        if previous.exists():
            shutil.rmtree(previous)
        os.replace(out, previous)
    elif out.is_dir():
        out.rmdir()
    os.replace(tmp, out)
    return previous


def discard(tmp: Path) -> None:
    """Remove a temporary folder (and everything in it)."""
    with contextlib.suppress(OSError):
        shutil.rmtree(tmp)
