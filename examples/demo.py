"""kinesynth demo: two robots, a keyframe motion on the ISAC arm, its checks, a CSV and a plot.

Run ``python examples/demo.py --out results/demo`` (``make demo`` does). It

1. prints the ``kinesynth robots show`` tables of ``isac_arm`` and ``talos``;
2. builds a minimum-jerk ``KeyframeMotion`` on ``isac_arm``: rest -> reach forward -> wave -> rest;
3. samples it at 100 Hz, checks every sample against the joint limits, reports the peak velocity and
   acceleration against their limits and the minimum collision distance over the samples;
4. writes the trajectory (CSV) and a plot of the joint angles (PNG) into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import kinesynth as ks
from kinesynth.cli import make_console, print_robot

RATE_HZ = 100.0
# Shoulder yaw swing of the wave, rad each side of the centre. Minimum jerk peaks at 1.875 d/T (velocity)
# and 5.77 d/T^2 (acceleration): a 0.7 rad swing in 0.7 s gives 1.9 rad/s and 8.2 rad/s^2, under the
# 2 rad/s and 10 rad/s^2 limits of the joint.
WAVE_YAW = 0.35


def posture(robot: ks.Robot, base: np.ndarray, **joints: float) -> np.ndarray:
    """``base`` with the named joints (without the ``right_`` prefix) set, in rad."""
    q = base.copy()
    for joint, value in joints.items():
        q[robot.joint_index(f"right_{joint}")] = value
    return q


def wave_motion(robot: ks.Robot) -> ks.KeyframeMotion:
    """Rest, reach forward, raise the hand and wave (humeral rotation swings the forearm), back to rest."""
    rest = robot.posture("rest")
    reach = posture(robot, rest, shoulder_pitch=1.2, elbow=0.6)
    raised = posture(robot, rest, shoulder_pitch=1.0, shoulder_roll=-1.0, elbow=1.6, wrist_yaw=0.0)
    left = posture(robot, raised, shoulder_yaw=WAVE_YAW)
    right = posture(robot, raised, shoulder_yaw=-WAVE_YAW)
    keyframes = [
        (0.0, rest),
        (1.8, reach),
        (3.3, raised),
        (3.8, left),
        (4.5, right),
        (5.2, left),
        (5.9, right),
        (6.4, raised),
        (8.4, rest),
    ]
    times, postures = zip(*keyframes, strict=True)
    return ks.KeyframeMotion(times, np.array(postures), robot.joint_names, interpolation="minimum_jerk")


def check_limits(robot: ks.Robot, traj: ks.Trajectory) -> list[str]:
    """One line per joint whose samples leave [lower, upper]; empty when every sample is within."""
    problems = []
    for j, name in enumerate(traj.joint_names):
        column = traj.positions[:, j]
        below = np.flatnonzero(column < robot.lower[j])
        above = np.flatnonzero(column > robot.upper[j])
        for kind, index, bound in (("below", below, robot.lower[j]), ("above", above, robot.upper[j])):
            if len(index):
                k = int(index[0])
                problems.append(
                    f"joint {name!r}: {len(index)} samples {kind} the limit {bound:.3f} rad, first at "
                    f"t={traj.times[k]:.2f} s ({column[k]:.3f} rad)"
                )
    return problems


def plot(traj: ks.Trajectory, motion: ks.KeyframeMotion, path: Path) -> None:
    """Joint angles in degrees against time, one line per joint, keyframe times dotted."""
    figure = Figure(figsize=(9, 5), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for j, name in enumerate(traj.joint_names):
        axes.plot(traj.times, np.degrees(traj.positions[:, j]), label=name)
    for t in motion.times:
        axes.axvline(t, color="0.8", linestyle=":", linewidth=0.8, zorder=0)
    axes.set_xlabel("time (s)")
    axes.set_ylabel("joint angle (deg)")
    axes.set_title("isac_arm: rest, reach, wave, rest (minimum-jerk keyframes, 100 Hz)")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    figure.savefig(path, dpi=120)


def run(out: Path) -> int:
    console = make_console()

    def say(line: str) -> None:
        console.print(line, markup=False, highlight=False)

    isac = ks.load_robot("isac_arm")
    talos = ks.load_robot("talos")
    for robot in (isac, talos):
        print_robot(console, robot)

    motion = wave_motion(isac)
    traj = motion.sample(RATE_HZ)
    say(f"\n{motion!r}\nsampled at {RATE_HZ:g} Hz: {traj.n_samples} samples over {traj.duration:.2f} s")

    problems = check_limits(isac, traj)
    if problems:
        for line in problems:
            print(f"demo: error: {line}", file=sys.stderr)
        return 1
    say(f"joint limits: all {traj.n_samples} samples within [lower, upper] for every joint")

    velocity = np.abs(traj.velocities()).max(axis=0) / isac.velocity_limit
    acceleration = np.abs(traj.accelerations()).max(axis=0) / isac.acceleration_limit
    for label, ratio in (("velocity", velocity), ("acceleration", acceleration)):
        j = int(np.argmax(ratio))
        verdict = "within" if ratio[j] <= 1.0 else "EXCEEDS"
        say(
            f"peak {label}: {100 * ratio[j]:.0f} % of its limit, {verdict} "
            f"({traj.joint_names[j]}, finite differences)"
        )

    distances = [isac.collision_distances(q) for q in traj.positions]
    closest = int(np.argmin([d.min_distance for d in distances]))
    pair = " - ".join(distances[closest].closest_pair or ("", ""))
    say(
        f"minimum collision distance over the samples: {distances[closest].min_distance * 1000:.1f} mm "
        f"({pair}, t={traj.times[closest]:.2f} s, {len(isac.collision_pairs)} active pairs)"
    )

    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "isac_arm_wave.csv"
    png_path = out / "isac_arm_wave.png"
    traj.save(csv_path)
    plot(traj, motion, png_path)
    say(f"wrote {csv_path} (trajectory, {traj.n_samples} x {traj.n_joints} joints, rad)")
    say(f"wrote {png_path} (joint angles in degrees)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder (created)")
    args = parser.parse_args(argv)
    try:
        return run(args.out)
    except ks.KinesynthError as error:
        print(f"demo: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"demo: error: cannot write into {args.out}: {error.strerror or error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
