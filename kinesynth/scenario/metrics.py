"""The figures ``metrics.json`` gives for every trajectory of a run, and its JSON encoding.

Per trajectory of the robot: samples, duration, the worst ratio to each joint limit (position: distance from the
middle of the range over half the range; velocity and acceleration by finite differences of the
samples) with its joint and time, and the minimum collision distance over (at most
:data:`DISTANCE_SAMPLES` of) the samples with its pair. All SI. JSON has no inf or NaN: non-finite
figures are written as null. A path (named coordinates, :mod:`kinesynth.scenario.figures`) gets its
samples, duration and coordinate names.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from kinesynth.robots import Robot
from kinesynth.trajectory import Trajectory

__all__ = ["DISTANCE_HORIZON", "DISTANCE_SAMPLES", "finite", "json_bytes", "path_report", "trajectory_report"]

#: collision distances are computed exactly below this (m); farther pairs only by bounding spheres
DISTANCE_HORIZON = 0.2
#: at most this many samples of a trajectory are checked for collision distances
DISTANCE_SAMPLES = 120


def _limit_ratios(robot: Robot, traj: Trajectory) -> dict[str, Any]:
    columns = [robot.joint_index(n) for n in traj.joint_names]
    lower, upper = robot.lower[columns], robot.upper[columns]
    middle, half = 0.5 * (lower + upper), np.maximum(0.5 * (upper - lower), 1e-12)
    ratios = {"position": np.abs(traj.positions - middle) / half}
    if traj.n_samples > 2:
        ratios["velocity"] = np.abs(traj.velocities()) / robot.velocity_limit[columns]
        ratios["acceleration"] = np.abs(traj.accelerations()) / robot.acceleration_limit[columns]
    limits: dict[str, Any] = {}
    for kind, ratio in ratios.items():
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        limits[kind] = {
            "ratio": float(ratio[k, j]),
            "joint": traj.joint_names[j],
            "time_s": float(traj.times[k]),
        }
    return limits


def _min_distance(robot: Robot, traj: Trajectory, full: np.ndarray) -> dict[str, Any]:
    picks = np.unique(np.linspace(0, traj.n_samples - 1, min(traj.n_samples, DISTANCE_SAMPLES)).astype(int))
    best: tuple[float, tuple[str, str] | None, float] = (np.inf, None, 0.0)
    for k in picks:
        d = robot.collision_distances(full[k], max_distance=DISTANCE_HORIZON)
        if d.min_distance < best[0]:
            best = (d.min_distance, d.closest_pair, float(traj.times[k]))
    return {
        "distance_m": None if not np.isfinite(best[0]) else float(best[0]),
        "pair": list(best[1]) if best[1] else None,
        "time_s": best[2],
        "samples_checked": len(picks),
    }


def trajectory_report(robot: Robot, traj: Trajectory, full: np.ndarray) -> dict[str, Any]:
    """The figures of ``traj``; ``full``: its positions over every joint of ``robot`` (T, nq)."""
    return {
        "samples": traj.n_samples,
        "duration_s": traj.duration,
        "joints": traj.n_joints,
        "worst_limit_ratio": _limit_ratios(robot, traj),
        "min_distance": _min_distance(robot, traj, full),
    }


def path_report(path: Trajectory) -> dict[str, Any]:
    """The figures of a path (named coordinates, not joints: no limits, no collision distances)."""
    return {"samples": path.n_samples, "duration_s": path.duration, "coordinates": list(path.joint_names)}


def finite(value: Any) -> Any:
    """``value`` with non-finite floats as None (JSON has no inf or NaN)."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def json_bytes(data: Any) -> bytes:
    """``data`` as indented JSON text (UTF-8, final newline), NumPy values as plain numbers."""
    return (json.dumps(data, indent=2, allow_nan=False, default=_json_default) + "\n").encode("utf-8")
