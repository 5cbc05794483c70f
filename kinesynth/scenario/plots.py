"""PNG plots of a scenario's trajectories, drawn like the figures of the verbs-and-adverbs thesis.

- ``joints``: one panel per joint, the joint's angle against time for each trajectory (the thesis'
  "Reaching 1" figures show a recorded motion's joints this way).
- ``examples``: one panel per joint, every example of a verb (thin) and the generated motion(s)
  (thick, black first) against each other ("Reaching, Generated Motion 2, Joint 1").
- ``centroid``: one panel per example, the distance of the kinematic centroid from its start
  against time, with the keytimes found on it; examples the verb dropped are drawn grey ("Reaching
  Example 2").

Angles are drawn in the scenario's angle unit, prismatic joints in its length unit, time in seconds.
Figures use matplotlib's object API (no pyplot, no global state) and the Agg canvas.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from kinesynth.io import atomic_write
from kinesynth.trajectory import Trajectory

__all__ = ["MAX_PANELS", "centroid_figure", "joints_figure", "moving_joints", "save_png"]

MAX_PANELS = 16
#: a joint that moves less than this (rad or m, about half a degree) over every plotted trajectory is left out by default
STILL = 1e-2
EXAMPLE_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
)


def moving_joints(trajectories: Sequence[Trajectory], limit: int = MAX_PANELS) -> list[str]:
    """The joints (in the first trajectory's order) that move in any trajectory, at most ``limit``,
    the ones moving most first when there are more."""
    names = trajectories[0].joint_names
    spans = np.zeros(len(names))
    for traj in trajectories:
        columns = [traj.joint_names.index(n) if n in traj.joint_names else -1 for n in names]
        for j, c in enumerate(columns):
            if c >= 0:
                spans[j] = max(spans[j], float(np.ptp(traj.positions[:, c])))
    moving = [j for j in range(len(names)) if spans[j] > STILL] or list(range(len(names)))
    if len(moving) > limit:
        moving = sorted(sorted(moving, key=lambda j: -spans[j])[:limit])
    return [names[j] for j in moving]


def _grid(count: int) -> tuple[int, int]:
    columns = 1 if count == 1 else 2 if count <= 4 else 3 if count <= 9 else 4
    return math.ceil(count / columns), columns


def _figure(count: int, title: str) -> tuple[Figure, list]:
    rows, columns = _grid(count)
    figure = Figure(figsize=(3.6 * columns + 0.8, 2.5 * rows + 0.9), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for extra in axes[count:]:
        extra.set_visible(False)
    figure.suptitle(title)
    return figure, list(axes[:count])


def joints_figure(
    curves: Sequence[tuple[str, Trajectory]],
    joints: Sequence[str],
    title: str,
    scale: dict[str, tuple[float, str]],
    examples: Sequence[tuple[str, Trajectory]] = (),
) -> Figure:
    """Panels per joint: ``examples`` thin and coloured, ``curves`` thick (black, then coloured dashes).

    ``scale``: per joint, (factor from SI, unit label) for the vertical axis.
    """
    figure, axes = _figure(len(joints), title)
    styles = [("black", "-")] + [(c, "--") for c in ("#c00000", "#0050c0", "#008040", "#806000")]
    for axis, joint in zip(axes, joints, strict=True):
        factor, unit = scale[joint]
        for k, (label, traj) in enumerate(examples):
            if joint in traj.joint_names:
                column = traj.joint_names.index(joint)
                axis.plot(
                    traj.times - traj.start_time,
                    traj.positions[:, column] * factor,
                    color=EXAMPLE_COLOURS[k % len(EXAMPLE_COLOURS)],
                    linewidth=0.9,
                    alpha=0.8,
                    label=label,
                )
        for k, (label, traj) in enumerate(curves):
            if joint in traj.joint_names:
                colour, dash = styles[k % len(styles)]
                column = traj.joint_names.index(joint)
                axis.plot(
                    traj.times - traj.start_time,
                    traj.positions[:, column] * factor,
                    color=colour,
                    linestyle=dash,
                    linewidth=2.0,
                    label=label,
                )
        axis.set_title(joint, fontsize=9)
        axis.set_xlabel("time (s)", fontsize=8)
        axis.set_ylabel(f"angle ({unit})" if unit in ("deg", "rad") else f"position ({unit})", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        figure.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 4), fontsize=8)
    return figure


def centroid_figure(
    examples: Sequence[tuple[str, np.ndarray, np.ndarray, Sequence[float], bool]],
    title: str,
    length: tuple[float, str],
) -> Figure:
    """Panels per example: (label, times, centroid distance (m), keytimes (s), kept)."""
    figure, axes = _figure(len(examples), title)
    factor, unit = length
    for axis, (label, times, distance, keytimes, kept) in zip(axes, examples, strict=True):
        colour = "#1f4e9c" if kept else "0.55"
        axis.plot(times, distance * factor, color=colour, linewidth=1.4)
        for t in keytimes:
            axis.axvline(t, color="#c00000" if kept else "0.6", linestyle=":", linewidth=1.0)
        axis.set_title(f"{label}{'' if kept else ' (dropped)'}", fontsize=9)
        axis.set_xlabel("time (s)", fontsize=8)
        axis.set_ylabel(f"centroid distance ({unit})", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
    return figure


def save_png(figure: Figure, path: Path) -> None:
    """Render ``figure`` and write it to ``path`` atomically."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    data = buffer.getvalue()
    atomic_write(path, lambda fh: fh.write(data))
