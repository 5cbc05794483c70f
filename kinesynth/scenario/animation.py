"""3-D animation pages: a self-contained meshcat HTML file with the robot's meshes playing a trajectory.

Pinocchio's ``MeshcatVisualizer`` loads the robot's visual (or convex collision) geometry into a
``meshcat.Visualizer``; the trajectory becomes a ``meshcat.animation.Animation`` (one position and
quaternion track per mesh). No meshcat server is started: the visualizer is given a window that
records the scene commands, msgpack-encoded exactly as meshcat's own server receives them, and the
page replays them in order into meshcat's viewer, whose JavaScript (``main.min.js`` from the meshcat
package, three.js included) is embedded. The page therefore needs no network and no server: open the
file in a browser. The scene's "Open Controls" menu has the animation's play, pause and time scrubber.

The robot is shifted so that the centre of its bounding box over the trajectory is the origin (the
point the camera orbits), and the camera is placed in front, to the robot's right and a little above,
far enough to see the whole motion. The background is a uniform light grey; grid and axes are hidden.
"""

from __future__ import annotations

import base64
import contextlib
import html
import io
import json
import math
import warnings
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from kinesynth.errors import InvalidInputError, KinesynthError
from kinesynth.io import atomic_write
from kinesynth.robots import Robot
from kinesynth.trajectory import Trajectory

__all__ = ["BACKGROUND", "animation_page", "write_animation"]

#: uniform background colour of the page (RGB in [0, 1])
BACKGROUND = (0.94, 0.95, 0.97)
ROOT = "kinesynth"
#: the camera's vertical field of view (meshcat's default camera), degrees
FIELD_OF_VIEW = 75.0
#: direction from the robot to the camera: front (+x), the robot's right (-y), a little above
VIEW_DIRECTION = np.array([1.0, -0.75, 0.45])
#: frames between repeats of a looping animation
REPEATS = 100_000


class _RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow``: records each command instead of sending it to a server."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: object) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))  # type: ignore[attr-defined]


def _package_dirs(robot: Robot) -> list[str]:
    from kinesynth.robots.registry import BUILTINS, example_robot_data_share, resolve

    if robot.name in BUILTINS and str(resolve(BUILTINS[robot.name])[0]) == robot.info.urdf_path:
        return resolve(BUILTINS[robot.name])[2]
    urdf = Path(robot.info.urdf_path)
    dirs = [str(urdf.parent), str(urdf.parent.parent)]
    with contextlib.suppress(KinesynthError):
        dirs.append(str(example_robot_data_share()))
    return dirs


@cache
def _visual_model(robot: Robot) -> pin.GeometryModel:
    """The robot's visual geometry (meshes as in its URDF)."""
    try:
        return pin.buildGeomFromUrdf(
            robot.model, robot.info.urdf_path, pin.GeometryType.VISUAL, package_dirs=_package_dirs(robot)
        )
    except (RuntimeError, ValueError, OSError) as err:
        raise KinesynthError(f"cannot load the visual meshes of robot {robot.name!r}: {err}") from None


def _frames(
    robot: Robot, traj: Trajectory, fps: float, fill: np.ndarray, base: np.ndarray | None = None
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Times at ``fps`` over the trajectory and the full configuration at each (the base at the
    trajectory's per-sample ``base`` poses, interpolated, when given)."""
    count = max(math.floor(traj.duration * fps + 1e-9) + 1, 1)
    times = traj.start_time + np.arange(count) / fps
    positions = traj.at(times) if traj.n_samples > 1 else np.repeat(traj.positions, count, axis=0)
    poses = [None] * count if base is None else _base_poses(robot, traj, base, times)
    columns = [robot.joint_index(name) for name in traj.joint_names]
    out = []
    for row, pose in zip(positions, poses, strict=True):
        q = fill.copy()
        q[columns] = row
        out.append(robot.to_configuration(np.clip(q, robot.lower, robot.upper), pose))
    return times, out


def _base_poses(robot: Robot, traj: Trajectory, base: np.ndarray, times: np.ndarray) -> list[np.ndarray]:
    """Base poses (x, y, z, qx, qy, qz, qw) at ``times``: positions interpolated linearly, orientations
    by normalised linear interpolation of the quaternions (sign-aligned to their predecessor)."""
    pose = np.asarray(base, dtype=float)
    if not robot.has_floating_base:
        raise InvalidInputError(f"robot {robot.name!r} has a fixed base; base must be None")
    if pose.shape != (traj.n_samples, 7) or not np.all(np.isfinite(pose)):
        raise InvalidInputError(
            f"base must be one finite pose (x, y, z, qx, qy, qz, qw) per trajectory sample, shape "
            f"({traj.n_samples}, 7); got shape {pose.shape}"
        )
    quat = pose[:, 3:].copy()
    for k in range(1, len(quat)):
        if quat[k] @ quat[k - 1] < 0:
            quat[k] = -quat[k]
    columns = np.column_stack([pose[:, :3], quat])
    rows = np.column_stack([np.interp(times, traj.times, columns[:, i]) for i in range(7)])
    rows[:, 3:] /= np.linalg.norm(rows[:, 3:], axis=1, keepdims=True)
    return list(rows)


def _placements(
    robot: Robot, geometry: pin.GeometryModel, configurations: list[np.ndarray]
) -> list[list[pin.SE3]]:
    data, geometry_data = robot.model.createData(), pin.GeometryData(geometry)
    out = []
    for configuration in configurations:
        pin.forwardKinematics(robot.model, data, configuration)
        pin.updateGeometryPlacements(robot.model, data, geometry, geometry_data)
        out.append([placement.copy() for placement in geometry_data.oMg])
    return out


def _bounds(geometry: pin.GeometryModel, frames: list[list[pin.SE3]]) -> tuple[np.ndarray, float]:
    """Centre and size (largest side, m) of the box holding every geometry over the frames."""
    from kinesynth.robots.collision import bounding_radius

    radii = []
    for obj in geometry.geometryObjects:
        try:
            radius = bounding_radius(obj.geometry)
        except Exception:
            radius = 0.0
        radii.append(radius * float(np.max(np.abs(obj.meshScale))) if np.isfinite(radius) else 0.0)
    radii_array = np.array(radii)
    step = max(1, len(frames) // 60)
    points = np.array([[p.translation for p in frame] for frame in frames[::step]])  # (F, G, 3)
    low = (points - radii_array[None, :, None]).min(axis=(0, 1))
    high = (points + radii_array[None, :, None]).max(axis=(0, 1))
    return 0.5 * (low + high), float(np.max(high - low))


def _homogeneous(placement: pin.SE3, scale: np.ndarray) -> np.ndarray:
    matrix = placement.homogeneous.copy()
    matrix[:3, :3] = matrix[:3, :3] * np.asarray(scale, dtype=float)[None, :]
    return matrix


def animation_page(
    robot: Robot,
    traj: Trajectory,
    *,
    fps: float = 30.0,
    geometry: str = "visual",
    fill: np.ndarray | None = None,
    base: np.ndarray | None = None,
    repeat: bool = True,
    title: str = "",
    caption: str = "",
    progress: Callable[[float], None] | None = None,
) -> str:
    """The HTML text of an animation page of ``traj`` on ``robot``.

    ``fill``: the posture of the joints ``traj`` does not name (default: the robot's neutral posture);
    ``geometry``: ``"visual"`` (the URDF's visual meshes) or ``"collision"`` (the convex hulls);
    ``base``: optional (T, 7) poses (x, y, z, qx, qy, qz, qw) of a floating base, one per trajectory
    sample (for example simulated ones), so that the robot travels on the page; default: the base at
    the robot's standing pose.
    """
    import meshcat
    import meshcat.transformations as tf
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    model = _visual_model(robot) if geometry == "visual" else robot.collision_model
    fill = robot.posture("neutral") if fill is None else np.asarray(fill, dtype=float)
    _times, configurations = _frames(robot, traj, fps, fill, base)
    frames = _placements(robot, model, configurations)
    centre, size = _bounds(model, frames)

    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    viz = MeshcatVisualizer(robot.model, None, model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=ROOT)
    vis["/Background"].set_property("top_color", list(BACKGROUND))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis[ROOT].set_transform(tf.translation_matrix(-centre))
    direction = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    distance = 0.9 * max(size, 0.3) / math.tan(math.radians(FIELD_OF_VIEW / 2))
    eye = direction * distance  # camera coordinates are y-up: (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
    )

    names = [f"{ROOT}/visuals/{obj.name}" for obj in model.geometryObjects]
    scales = [np.asarray(obj.meshScale, dtype=float) for obj in model.geometryObjects]
    for name, scale, placement in zip(names, scales, frames[0], strict=True):
        vis[name].set_transform(_homogeneous(placement, scale))
    animation = Animation(default_framerate=fps)
    for k, frame in enumerate(frames):
        with animation.at_frame(vis, k) as at:
            for name, placement in zip(names, frame, strict=True):
                at[name].set_transform(placement.homogeneous)
        if progress is not None and k % 20 == 0:
            progress(k / len(frames))
    if len(frames) > 1:
        vis.set_animation(animation, play=True, repetitions=REPEATS if repeat else 1)
    return _html(window.commands, title, caption)


def _html(commands: list[bytes], title: str, caption: str) -> str:
    import meshcat

    script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        viewer_js = script.read_text(encoding="utf-8")
    except OSError as err:
        raise KinesynthError(f"meshcat's viewer script {script} cannot be read: {err}") from None
    viewer_js = viewer_js.replace("</script", "<\\/script")
    encoded = ",\n".join(json.dumps(base64.b64encode(c).decode("ascii")) for c in commands)
    background = "#" + "".join(f"{round(255 * c):02x}" for c in BACKGROUND)
    out = io.StringIO()
    out.write(
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title or 'kinesynth animation')}</title>\n"
        "<style>\n"
        f"body {{ margin: 0; background: {background}; font-family: sans-serif; }}\n"
        "#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }\n"
        "#caption { position: absolute; left: 10px; bottom: 8px; color: #333; font-size: 13px;"
        " background: rgba(255,255,255,0.7); padding: 4px 8px; border-radius: 4px; pointer-events: none; }\n"
        '</style>\n</head>\n<body>\n<div id="meshcat-pane"></div>\n'
        f'<div id="caption">{html.escape(caption)}</div>\n'
        "<script>\n"
    )
    out.write(viewer_js)
    out.write("\n</script>\n<script>\n")
    out.write(
        "// Scene commands recorded by kinesynth (msgpack, base64), replayed in order.\nconst commands = [\n"
    )
    out.write(encoded)
    out.write(
        "\n];\n"
        "function bytes(text) {\n"
        "  const raw = atob(text); const out = new Uint8Array(raw.length);\n"
        "  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);\n"
        "  return out;\n"
        "}\n"
        'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        "for (const command of commands) viewer.handle_command_bytearray(bytes(command));\n"
        "</script>\n</body>\n</html>\n"
    )
    return out.getvalue()


def write_animation(path: Path, page: str) -> None:
    """Write ``page`` to ``path`` atomically."""
    data = page.encode("utf-8")
    atomic_write(path, lambda fh: fh.write(data))
