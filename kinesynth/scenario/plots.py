"""PNG plots of a scenario's trajectories, drawn like the figures of the verbs-and-adverbs thesis.

- ``joints``: one panel per joint, the joint's angle against time for each trajectory (the thesis'
  "Reaching 1" figures show a recorded motion's joints this way), with the joint's limits.
- ``examples``: one panel per joint, every example of a verb (thin, on top) and the generated motion(s)
  (thick, black first) against each other ("Reaching, Generated Motion 2, Joint 1"); examples the
  verb dropped are grey and dotted.
- ``centroid``: one panel per example, the distance of the kinematic centroid from its start
  against time, with the keytimes found on it; examples the verb dropped are drawn grey ("Reaching
  Example 2").

Every plot draws angles in degrees, prismatic joints and lengths in metres and time in seconds, whatever
units its scenario is written in. Joints a figure leaves out (they barely move, or there are more than
:data:`MAX_PANELS`) are named under it. Examples are numbered from 1.
Figures use matplotlib's object API (no pyplot, no global state) and the Agg canvas.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from kinesynth.io import atomic_write
from kinesynth.trajectory import Trajectory

__all__ = [
    "ANGLE_UNIT",
    "LENGTH_UNIT",
    "MAX_PANELS",
    "centroid_figure",
    "joint_scale",
    "joints_figure",
    "left_out_note",
    "moving_joints",
    "save_png",
]

MAX_PANELS = 16
#: a joint that moves less than this (rad or m, about half a degree) over every plotted trajectory is left out by default
STILL = 1e-2
#: every plot's units, whatever the scenario's (its numbers are converted): angles, lengths
ANGLE_UNIT = "deg"
LENGTH_UNIT = "m"
LIMIT_COLOUR = "#b03030"
DROPPED_COLOUR = "0.6"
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


def _spans(trajectories: Sequence[Trajectory]) -> tuple[list[str], np.ndarray]:
    """The first trajectory's joints and how far each moves over all ``trajectories`` (rad or m)."""
    names = trajectories[0].joint_names
    spans = np.zeros(len(names))
    for traj in trajectories:
        columns = [traj.joint_names.index(n) if n in traj.joint_names else -1 for n in names]
        for j, c in enumerate(columns):
            if c >= 0:
                spans[j] = max(spans[j], float(np.ptp(traj.positions[:, c])))
    return names, spans


def moving_joints(trajectories: Sequence[Trajectory], limit: int = MAX_PANELS) -> list[str]:
    """The joints (in the first trajectory's order) that move in any trajectory, at most ``limit``,
    the ones moving most first when there are more."""
    names, spans = _spans(trajectories)
    moving = [j for j in range(len(names)) if spans[j] > STILL] or list(range(len(names)))
    if len(moving) > limit:
        moving = sorted(sorted(moving, key=lambda j: -spans[j])[:limit])
    return [names[j] for j in moving]


def left_out_note(trajectories: Sequence[Trajectory], shown: Sequence[str]) -> str | None:
    """What a figure of the joints ``shown`` leaves out and why (None when it shows every joint)."""
    names, spans = _spans(trajectories)
    still = [n for n, span in zip(names, spans, strict=True) if n not in shown and span <= STILL]
    beyond = [n for n, span in zip(names, spans, strict=True) if n not in shown and span > STILL]
    parts = []
    if still:
        listed = ", ".join(still[:6]) + (", ..." if len(still) > 6 else "")
        parts.append(f"{len(still)} joint(s) moving less than {np.degrees(STILL):.2g} deg ({listed})")
    if beyond:
        parts.append(f"{len(beyond)} moving joint(s) beyond the {len(shown)} that move most")
    return "not shown: " + "; ".join(parts) if parts else None


def joint_scale(prismatic: bool) -> tuple[float, str]:
    """Factor from SI and unit of a joint's axis: every plot draws angles in degrees, lengths in metres."""
    return (1.0, LENGTH_UNIT) if prismatic else (math.degrees(1.0), ANGLE_UNIT)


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


def _limit_lines(axis: Axes, limits: tuple[float, float], factor: float, unit: str) -> None:
    """The joint's limits as dashed lines when they lie near the curves (else off the axis, so that
    the curves keep their scale), and their values in the panel's corner."""
    low, high = axis.get_ylim()
    span = max(high - low, 1e-9)
    for value in limits:
        scaled = value * factor
        if math.isfinite(scaled) and low - span <= scaled <= high + span:
            axis.axhline(scaled, color=LIMIT_COLOUR, linestyle="--", linewidth=0.9, zorder=1)
    shown = [f"{v * factor:.4g}" if math.isfinite(v) else ("-inf" if v < 0 else "inf") for v in limits]
    axis.text(
        0.99,
        0.02,
        f"limits {shown[0]} / {shown[1]} {unit}",
        transform=axis.transAxes,
        ha="right",
        va="bottom",
        fontsize=6,
        color=LIMIT_COLOUR,
    )


def _draw(axis: Axes, traj: Trajectory, joint: str, factor: float, **style: object) -> None:
    if joint in traj.joint_names:
        column = traj.joint_names.index(joint)
        axis.plot(traj.times - traj.start_time, traj.positions[:, column] * factor, **style)


def joints_figure(
    curves: Sequence[tuple[str, Trajectory]],
    joints: Sequence[str],
    title: str,
    scale: dict[str, tuple[float, str]],
    examples: Sequence[tuple[str, Trajectory, bool]] = (),
    limits: dict[str, tuple[float, float]] | None = None,
    note: str | None = None,
) -> Figure:
    """Panels per joint: ``curves`` thick (black, then coloured dashes), ``examples`` (label, trajectory,
    kept) thin and coloured on top of them, so that an example the curve reproduces stays visible;
    dropped examples grey and dotted. ``scale``: per joint, (factor from SI, unit) for the vertical axis;
    ``limits``: per joint (lower, upper) in SI, drawn as dashed lines; ``note``: under the figure.
    """
    figure, axes = _figure(len(joints), title)
    styles = [("black", "-")] + [(c, "--") for c in ("#c00000", "#0050c0", "#008040", "#806000")]
    for axis, joint in zip(axes, joints, strict=True):
        factor, unit = scale[joint]
        for k, (label, traj) in enumerate(curves):
            colour, dash = styles[k % len(styles)]
            _draw(
                axis, traj, joint, factor, color=colour, linestyle=dash, linewidth=2.6, label=label, zorder=2
            )
        for k, (label, traj, kept) in enumerate(examples):
            if kept:
                style = {"color": EXAMPLE_COLOURS[k % len(EXAMPLE_COLOURS)], "linewidth": 1.0, "alpha": 0.95}
            else:
                style = {"color": DROPPED_COLOUR, "linewidth": 1.0, "linestyle": ":"}
            _draw(axis, traj, joint, factor, label=label if kept else f"{label} (dropped)", zorder=3, **style)
        if limits is not None and joint in limits:
            _limit_lines(axis, limits[joint], factor, unit)
        axis.set_title(joint, fontsize=9)
        axis.set_xlabel("time (s)", fontsize=8)
        axis.set_ylabel(f"angle ({unit})" if unit == ANGLE_UNIT else f"position ({unit})", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        figure.legend(
            handles,
            labels,
            loc="outside lower center",
            ncol=min(len(labels), 4),
            fontsize=8,
            title=note,
            title_fontsize=7,
        )
    elif note:
        figure.supxlabel(note, fontsize=7, color="0.3")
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
