"""Regression tests on generated trajectories: comparison with the golden trajectories of a scenario.

The golden trajectories of ``scenarios/<name>.yaml`` are ``scenarios/golden/<name>/<trajectory>.csv``
(``scenarios/golden/<name>/<sweep point>/<trajectory>.csv`` for a sweep), written with full precision
(``%.17g``) by ``kinesynth check --update``. A regenerated trajectory passes when it has the golden's
joints and samples, its sample times are within ``tolerances.time`` and, per joint, its largest
deviation is within ``tolerances.position`` and its RMS deviation within ``tolerances.rms``.
A golden trajectory the scenario no longer makes, or a trajectory without a golden, fails too.
A path (named coordinates, not joints) is compared the same way, its tolerances in its coordinates'
units. Checked figures (:mod:`kinesynth.scenario.figures`) are compared by :func:`compare_figures`,
each within the tolerance its step declares, with the same rules for missing and extra goldens.
Goldens are only written by :func:`update_goldens`, and then all of a scenario's at once (written
beside them, then swapped in).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from kinesynth.errors import KinesynthError
from kinesynth.scenario.figures import Figures, load_figures
from kinesynth.scenario.layout import (
    golden_figure_names,
    golden_figures_file,
    golden_file,
    golden_folder,
    golden_names,
)
from kinesynth.trajectory import Trajectory

__all__ = ["Comparison", "compare", "compare_figures", "golden_folder", "update_goldens"]

G = TypeVar("G")

STATUS_OK = "ok"
STATUS_REGRESSION = "REGRESSION"
STATUS_UPDATED = "updated"


@dataclass(frozen=True)
class Comparison:
    """One trajectory against its golden: deviations in SI (rad or m, s)."""

    scenario: str
    variant: str
    trajectory: str
    status: str
    samples: int | None = None
    max_deviation: float | None = None
    rms_deviation: float | None = None
    time_deviation: float | None = None
    joint: str | None = None
    tolerance: float | None = None
    rms_tolerance: float | None = None
    detail: str = ""

    @property
    def failed(self) -> bool:
        return self.status == STATUS_REGRESSION


def _load(path: Path) -> Trajectory:
    return Trajectory.load(path)


def compare(
    scenario: str,
    variant: str,
    produced: dict[str, Trajectory],
    names: list[str],
    folder: Path,
    tolerances: tuple[float, float, float],
) -> list[Comparison]:
    """Compare the trajectories ``names`` of ``produced`` with the goldens in ``folder``."""
    position_tol, rms_tol, time_tol = tolerances
    rows = []
    stored = golden_names(folder)
    for name in names:
        traj = produced[name]
        base = {"scenario": scenario, "variant": variant, "trajectory": name, "samples": traj.n_samples}
        rows.append(
            _golden_row(
                base,
                golden_file(folder, name),
                _load,
                lambda golden, base=base, traj=traj: _compare_one(
                    base, traj, golden, position_tol, rms_tol, time_tol
                ),
                "no golden trajectory; run check --update to add it",
            )
        )
    gone = "golden trajectory no longer made by the scenario (check --update removes it)"
    rows += [
        Comparison(scenario, variant, n, STATUS_REGRESSION, detail=gone) for n in stored if n not in names
    ]
    return rows


def _golden_row(
    base: dict[str, Any],
    path: Path,
    load: Callable[[Path], G],
    compare_one: Callable[[G], Comparison],
    missing: str,
) -> Comparison:
    """``compare_one(golden)`` for the golden at ``path``; a regression when it is missing or unreadable."""
    if not path.is_file():
        return Comparison(**base, status=STATUS_REGRESSION, detail=missing)
    try:
        golden = load(path)
    except KinesynthError as err:
        return Comparison(**base, status=STATUS_REGRESSION, detail=f"golden unreadable: {err}")
    return compare_one(golden)


def _compare_one(
    base: dict, traj: Trajectory, golden: Trajectory, position_tol: float, rms_tol: float, time_tol: float
) -> Comparison:
    tolerance = {"tolerance": position_tol, "rms_tolerance": rms_tol}
    if set(traj.joint_names) != set(golden.joint_names):
        extra = sorted(set(traj.joint_names) - set(golden.joint_names))
        gone = sorted(set(golden.joint_names) - set(traj.joint_names))
        return Comparison(
            **base,
            **tolerance,
            status=STATUS_REGRESSION,
            detail=f"joints differ: new {extra[:3]}, missing {gone[:3]}",
        )
    golden = golden.select(traj.joint_names)
    detail = []
    if traj.n_samples != golden.n_samples:
        detail.append(f"{traj.n_samples} samples, golden has {golden.n_samples}")
        time_deviation = None
        lo, hi = max(traj.start_time, golden.start_time), min(traj.end_time, golden.end_time)
        times = golden.times[(golden.times >= lo) & (golden.times <= hi)]
        if times.size == 0 or traj.n_samples < 2:
            return Comparison(**base, **tolerance, status=STATUS_REGRESSION, detail="; ".join(detail))
        difference = traj.at(times) - golden.at(times)
    else:
        time_deviation = float(np.max(np.abs(traj.times - golden.times)))
        if time_deviation > time_tol:
            detail.append(f"sample times differ by {time_deviation:.3g} s (tolerance {time_tol:.3g})")
        difference = traj.positions - golden.positions
    absolute = np.abs(difference)
    k, j = np.unravel_index(int(np.argmax(absolute)), absolute.shape)
    worst = float(absolute[k, j])
    rms = np.sqrt(np.mean(difference**2, axis=0))
    rms_worst = float(rms.max())
    if worst > position_tol:
        detail.append(
            f"max deviation {worst:.3g} at joint {traj.joint_names[j]!r} (tolerance {position_tol:.3g})"
        )
    if rms_worst > rms_tol:
        detail.append(f"RMS deviation {rms_worst:.3g} at joint {traj.joint_names[int(np.argmax(rms))]!r}")
    return Comparison(
        **base,
        **tolerance,
        status=STATUS_REGRESSION if detail else STATUS_OK,
        max_deviation=worst,
        rms_deviation=rms_worst,
        time_deviation=time_deviation,
        joint=traj.joint_names[j],
        detail="; ".join(detail),
    )


def compare_figures(
    scenario: str, variant: str, produced: dict[str, Figures], folder: Path
) -> list[Comparison]:
    """Compare every figure of ``produced`` with the golden figures in ``folder`` (one row per set)."""
    rows = []
    for name, figures in produced.items():
        base = {"scenario": scenario, "variant": variant, "trajectory": f"{name} (figures)"}
        rows.append(
            _golden_row(
                base,
                golden_figures_file(folder, name),
                load_figures,
                lambda golden, base=base, figures=figures: _compare_figures(base, figures, golden),
                "no golden figures; run check --update to add them",
            )
        )
    gone = "golden figures no longer made by the scenario (check --update removes them)"
    stored = golden_figure_names(folder)
    rows += [
        Comparison(scenario, variant, f"{n} (figures)", STATUS_REGRESSION, detail=gone)
        for n in stored
        if n not in produced
    ]
    return rows


def _compare_figures(base: dict, figures: Figures, golden: dict[str, float | None]) -> Comparison:
    detail = [f"figure {n!r} is new" for n in figures.values if n not in golden]
    detail += [f"figure {n!r} is no longer made" for n in golden if n not in figures.values]
    shared = [n for n in figures.values if n in golden]
    worst_name, worst_ratio = None, -1.0
    for name in shared:
        deviation = figures.deviation(name, golden[name])
        tolerance = figures.tolerances[name]
        if deviation > tolerance:
            detail.append(
                f"{name} = {figures.values[name]!r}, golden {golden[name]!r} (tolerance {tolerance:.3g})"
            )
        ratio = deviation / tolerance if tolerance > 0 else (np.inf if deviation > 0 else 0.0)
        if ratio > worst_ratio:  # the figure closest to (or furthest beyond) its tolerance
            worst_name, worst_ratio = name, ratio
    worst = None if worst_name is None else figures.deviation(worst_name, golden[worst_name])
    return Comparison(
        **base,
        status=STATUS_REGRESSION if detail else STATUS_OK,
        samples=len(figures.values),
        max_deviation=worst,
        joint=worst_name,
        tolerance=None if worst_name is None else figures.tolerances[worst_name],
        detail="; ".join(detail),
    )


def update_goldens(
    golden_dir: Path,
    runs: list[tuple[str, dict[str, Trajectory], list[str]]],
    figures: dict[str, dict[str, Figures]] | None = None,
) -> None:
    """Replace every golden of a scenario by ``runs``: (variant id, trajectories, names to keep), and
    the golden figures by ``figures`` (variant id -> name -> figures).

    The new goldens are written into a folder beside ``golden_dir`` and swapped in, so a failure
    leaves the old goldens as they were.
    """
    golden_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = golden_dir.parent / f".{golden_dir.name}.tmp-{uuid.uuid4().hex[:10]}"
    old = golden_dir.parent / f".{golden_dir.name}.old-{uuid.uuid4().hex[:10]}"
    tmp.mkdir()
    try:
        for variant, trajectories, names in runs:
            folder = golden_folder(tmp, variant)
            folder.mkdir(parents=True, exist_ok=True)
            for name in names:
                trajectories[name].save(golden_file(folder, name))
            for name, values in (figures or {}).get(variant, {}).items():
                values.save(golden_figures_file(folder, name))
        if golden_dir.exists():
            os.replace(golden_dir, old)
        os.replace(tmp, golden_dir)
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
        if old.exists() and not golden_dir.exists():
            os.replace(old, golden_dir)
        raise
    with contextlib.suppress(OSError):
        shutil.rmtree(old)
