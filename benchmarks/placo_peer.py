"""PlaCo as the peer of ``project_posture``, set up as close to our problem as PlaCo allows.

- The same URDF (``robot.info.urdf_path``), loaded with ``placo.Flags.ignore_collisions`` (so that
  PlaCo does not add every pair itself), the package folders given through ``ROS_PACKAGE_PATH``.
- The same collision shapes: every geometry object of PlaCo's ``collision_model`` gets our convex
  hull (or primitive) and its placement (our hulls are re-centred), matched by name and parent joint.
- The same active pairs: ``robot.collision_pairs`` written as a JSON list of link-name pairs for
  ``load_collision_pairs``; if expanding link names gives another pair set (a link with several
  shapes of which only some pairs are active) the geometry indices are written instead.
- ``KinematicsSolver`` with a soft joints task to ``q_desired`` (weight 1 on every actuated joint),
  joint limits, the self-collision constraint made hard, ``self_collisions_margin`` = our margin and
  ``self_collisions_trigger`` = our activation distance; the base masked without fixed frames; with
  fixed frames, hard frame tasks at the start placements and, with balance, a hard
  ``add_com_polygon_constraint`` on our support polygon with our balance margin.
- ``solve(True)`` after ``update_kinematics()``, repeated until the step is below ``STEP_TOLERANCE``
  (max-norm) or ``MAX_ITERATIONS``.

    python benchmarks/placo_peer.py     # prints how each robot's peer was set up
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import placo

import kinesynth as ks
from kinesynth.robots.registry import BUILTINS, resolve
from kinesynth.robots.support import SupportPolygon

STEP_TOLERANCE = 1e-6
MAX_ITERATIONS = 100


@dataclass(frozen=True)
class PeerResult:
    """PlaCo's posture in our joint order, its base pose, the iterations and the error it raised."""

    q: np.ndarray
    base_pose: np.ndarray | None
    iterations: int
    error: str | None = None


@dataclass(frozen=True)
class PeerSetup:
    """What the peer shares with ours, for the report."""

    geometry: str
    pairs: str


@contextmanager
def package_path(folders: Sequence[str]):
    """``ROS_PACKAGE_PATH`` extended with ``folders`` (how Pinocchio resolves ``package://`` meshes)."""
    previous = os.environ.get("ROS_PACKAGE_PATH")
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join([*folders, *([previous] if previous else [])])
    try:
        yield
    finally:
        if previous is None:
            del os.environ["ROS_PACKAGE_PATH"]
        else:
            os.environ["ROS_PACKAGE_PATH"] = previous


def package_folders(robot: ks.Robot) -> list[str]:
    urdf = Path(robot.info.urdf_path)
    if robot.name in BUILTINS:
        return resolve(BUILTINS[robot.name])[2]
    return [str(urdf.parent), str(urdf.parent.parent)]


def load_wrapper(robot: ks.Robot) -> placo.RobotWrapper:
    """PlaCo's robot from our URDF, without collision pairs; checked to have our joints and frames."""
    with package_path(package_folders(robot)):
        wrapper = placo.RobotWrapper(robot.info.urdf_path, placo.Flags.ignore_collisions)
    model = wrapper.model
    if list(model.names) != list(robot.model.names) or model.nq != robot.model.nq:
        raise RuntimeError(f"PlaCo's model of {robot.name!r} has other joints than ours")
    if [f.name for f in model.frames] != [f.name for f in robot.model.frames]:
        raise RuntimeError(f"PlaCo's model of {robot.name!r} has other frames than ours")
    return wrapper


def share_geometry(robot: ks.Robot, wrapper: placo.RobotWrapper) -> str:
    """Give PlaCo's collision model our convex shapes and placements (in place); say what was done."""
    ours, theirs = robot.collision_model.geometryObjects, wrapper.collision_model.geometryObjects
    if len(ours) != len(theirs):
        return f"PlaCo's own meshes ({len(theirs)} objects; ours has {len(ours)}, not shared)"
    for mine, other in zip(ours, theirs, strict=True):
        if mine.name != other.name or mine.parentJoint != other.parentJoint:
            return f"PlaCo's own meshes (object {other.name!r} does not match ours, not shared)"
    for mine, other in zip(ours, theirs, strict=True):
        other.geometry = mine.geometry
        other.placement = mine.placement
    kinds = sorted({type(obj.geometry).__name__ for obj in ours})
    return f"ours shared ({len(ours)} objects: {', '.join(kinds)})"


def pair_set(geometry_model: pin.GeometryModel) -> set[frozenset[int]]:
    return {frozenset((p.first, p.second)) for p in geometry_model.collisionPairs}


def load_pairs(robot: ks.Robot, wrapper: placo.RobotWrapper) -> str:
    """Load our active pairs into PlaCo through a JSON file; say which format gave the same set."""
    wanted = pair_set(robot.collision_model)
    indices = [[int(p.first), int(p.second)] for p in robot.collision_model.collisionPairs]
    for label, entries in (
        ("link names", [list(pair) for pair in robot.collision_pairs]),
        ("indices", indices),
    ):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "collisions.json"
            path.write_text(json.dumps(entries))
            wrapper.load_collision_pairs(str(path))
        if pair_set(wrapper.collision_model) == wanted:
            return f"same {len(wanted)} pairs (JSON of {label})"
    raise RuntimeError(f"PlaCo did not load the {len(wanted)} active pairs of {robot.name!r}")


def clockwise(vertices: np.ndarray) -> list[np.ndarray]:
    """Polygon vertices in clockwise order (what PlaCo's polygon constraint requires)."""
    centre = vertices.mean(axis=0)
    angles = np.arctan2(vertices[:, 1] - centre[1], vertices[:, 0] - centre[0])
    return [np.array(v, dtype=float) for v in vertices[np.argsort(-angles)]]


class PlacoPeer:
    """A PlaCo ``KinematicsSolver`` for one robot and one kind of request (fixed frames or not)."""

    def __init__(
        self,
        robot: ks.Robot,
        margin: float,
        trigger: float,
        fixed_frames: Sequence[str] = (),
        frame_targets: Sequence[pin.SE3] = (),
        support: SupportPolygon | None = None,
        balance_margin: float = 0.0,
    ) -> None:
        self.robot = robot
        self.wrapper = load_wrapper(robot)
        self.setup = PeerSetup(share_geometry(robot, self.wrapper), load_pairs(robot, self.wrapper))
        self.q_offsets = np.array([self.wrapper.get_joint_offset(name) for name in robot.joint_names])
        solver = placo.KinematicsSolver(self.wrapper)
        solver.enable_joint_limits(True)
        solver.mask_fbase(not fixed_frames)
        self.joints_task = solver.add_joints_task()
        self.joints_task.configure("posture", "soft", 1.0)
        collisions = solver.add_avoid_self_collisions_constraint()
        collisions.configure("self_collisions", "hard", 1.0)  # soft by default
        collisions.self_collisions_margin = margin
        collisions.self_collisions_trigger = trigger
        for frame, target in zip(fixed_frames, frame_targets, strict=True):
            solver.add_frame_task(frame, target.homogeneous).configure(frame, "hard", 1.0, 1.0)
        if support is not None:
            polygon = solver.add_com_polygon_constraint(clockwise(support.vertices), balance_margin)
            polygon.configure("balance", "hard", 1.0)
        self.solver = solver

    def distance_gap(self, q: np.ndarray) -> float:
        """Largest difference between PlaCo's and our distances at ``q`` (same shapes and pairs: ~0)."""
        self.wrapper.state.q = self.robot.to_configuration(q)
        self.wrapper.update_kinematics()
        theirs = {frozenset((d.objA, d.objB)): d.min_distance for d in self.wrapper.distances()}
        ours = self.robot.collision_distances(q)
        gaps = [
            abs(theirs[frozenset((int(a), int(b)))] - d)
            for (a, b), d in zip(ours.pairs, ours.distance, strict=True)
        ]
        return float(max(gaps, default=0.0))

    def solve(self, q_desired: np.ndarray, start_configuration: np.ndarray) -> PeerResult:
        """Iterate PlaCo from ``start_configuration`` towards ``q_desired`` (our joint order)."""
        wrapper, solver = self.wrapper, self.solver
        wrapper.state.q = start_configuration.copy()
        self.joints_task.set_joints(dict(zip(self.robot.joint_names, q_desired.tolist(), strict=True)))
        iterations, error = 0, None
        try:
            while iterations < MAX_ITERATIONS:
                iterations += 1
                wrapper.update_kinematics()
                step = solver.solve(True)
                if np.abs(step).max() < STEP_TOLERANCE:
                    break
        except Exception as exception:  # PlaCo's QPError arrives as a RuntimeError("QPError: ...")
            error = str(exception) or type(exception).__name__
        configuration = np.array(wrapper.state.q)
        base = configuration[:7].copy() if self.robot.has_floating_base else None
        return PeerResult(configuration[self.q_offsets], base, iterations, error)


def main() -> None:
    for name in ("talos", "g1"):
        robot = ks.load_robot(name)
        peer = PlacoPeer(robot, 0.01, 0.03)
        gap = peer.distance_gap(robot.posture("standing"))
        print(
            f"{name}: geometry {peer.setup.geometry}; pairs {peer.setup.pairs}; "
            f"largest distance difference at standing {gap:.2e} m"
        )


if __name__ == "__main__":
    main()
