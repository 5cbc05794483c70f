"""Built-in robots (offline, from example-robot-data and the project's own URDFs) and URDF loading.

``load_robot(name_or_path)`` builds a `Robot` once per process and returns the same instance after.
"""

from __future__ import annotations

import os
import site
import sys
import xml.etree.ElementTree as ET
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from kinesynth import validation
from kinesynth.errors import InvalidInputError, RobotLoadError
from kinesynth.robots.catalog import BUILTINS, RobotSpec
from kinesynth.robots.collision import bounding_radius, convexify, filter_pairs, shape_points
from kinesynth.robots.model import Robot, RobotInfo, actuated_joints
from kinesynth.robots.native import native_call
from kinesynth.robots.sanity import check_model

#: Postures sampled to find pairs that are (almost) always in collision, for robots whose SRDF
#: disables no pair (MoveIt's setup assistant does the same with more samples).
RANDOM_FILTER_SAMPLES = 150
RANDOM_FILTER_SEED = 0


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds example-robot-data (its mesh URIs are ``package://``-relative)."""
    roots = [*(Path(p) for p in [*site.getsitepackages(), site.getusersitepackages()]), Path(sys.prefix)]
    for root in roots:
        share = root / "cmeel.prefix" / "share"
        if (share / "example-robot-data" / "robots").is_dir():
            return share
    raise RobotLoadError("example-robot-data is not installed: install the 'example-robot-data' package")


def project_data() -> Path:
    return Path(str(resources.files("kinesynth.robots") / "data"))


def resolve(spec: RobotSpec) -> tuple[Path, Path | None, list[str]]:
    if spec.in_project:
        root = project_data()
        return root / spec.urdf, root / spec.srdf if spec.srdf else None, [str(root)]
    share = example_robot_data_share()
    robots = share / "example-robot-data" / "robots"
    return robots / spec.urdf, robots / spec.srdf if spec.srdf else None, [str(share)]


def load_robot(
    name_or_path: str | Path, *, floating_base: bool | None = None, srdf: str | Path | None = None
) -> Robot:
    """A built-in robot by name (see ``list_robots()``) or a robot from a URDF file path.

    For a URDF path, ``floating_base`` (default False) and an optional ``srdf`` may be given. The robot is
    built once per process; later calls return the same instance.
    """
    key = check_robot_name(name_or_path)
    if floating_base is not None:
        floating_base = validation.check_bool(floating_base, "floating_base")
    if srdf is not None and not isinstance(srdf, str | os.PathLike):
        raise InvalidInputError(
            f"srdf must be the path of an .srdf file or None, got {type(srdf).__name__} {validation.describe(srdf)}"
        )
    if key in BUILTINS:
        if floating_base is not None or srdf is not None:
            raise InvalidInputError(
                f"robot {key!r} is built in; floating_base and srdf apply to URDF paths only"
            )
        return _load_builtin(key)
    path = Path(key).expanduser()
    if path.suffix.lower() != ".urdf" and not path.exists():
        raise RobotLoadError(
            f"unknown robot {key!r}: give a built-in name ({', '.join(BUILTINS)}) or the path of a .urdf file"
        )
    if path.is_dir():
        raise RobotLoadError(f"{key!r} is a folder, not a URDF file: give the path of a .urdf file")
    srdf_path = None if srdf is None else str(Path(srdf).expanduser().resolve())
    if srdf_path is not None and Path(srdf_path).is_dir():
        raise RobotLoadError(
            f"srdf {str(srdf)!r} is a folder, not an SRDF file: give the path of an .srdf file"
        )
    return _load_urdf(str(path.resolve()), bool(floating_base), srdf_path)


def check_robot_name(name_or_path: object) -> str:
    """``name_or_path`` as a non-empty string (a built-in name or a path); refuses other types."""
    valid = f"a built-in robot name ({', '.join(BUILTINS)}) or the path of a .urdf file"
    if not isinstance(name_or_path, str | os.PathLike):
        raise InvalidInputError(
            f"name_or_path must be {valid}, got {type(name_or_path).__name__} {validation.describe(name_or_path)}"
        )
    key = os.fspath(name_or_path)
    if not isinstance(key, str) or not key.strip() or "\x00" in key:
        raise InvalidInputError(f"name_or_path must be {valid}, got {validation.describe(name_or_path)}")
    return key


@cache
def _load_builtin(name: str) -> Robot:
    spec = BUILTINS[name]
    urdf, srdf, package_dirs = resolve(spec)
    return build_robot(spec, urdf, srdf, package_dirs)


@cache
def _load_urdf(path: str, floating_base: bool, srdf: str | None) -> Robot:
    urdf = Path(path)
    if not urdf.is_file():
        raise RobotLoadError(f"URDF file {path} does not exist")
    if srdf is not None and not Path(srdf).is_file():
        raise RobotLoadError(f"SRDF file {srdf} does not exist")
    kind = "humanoid" if floating_base else "arm"
    spec = RobotSpec(urdf.stem, kind, path, srdf, f"URDF {path}", floating_base, 90 if floating_base else 30)
    share = [str(example_robot_data_share())] if _has_erd() else []
    return build_robot(
        spec, urdf, Path(srdf) if srdf else None, [str(urdf.parent), str(urdf.parent.parent), *share]
    )


def _has_erd() -> bool:
    try:
        example_robot_data_share()
    except RobotLoadError:
        return False
    return True


def parse_models(spec: RobotSpec, urdf: Path, package_dirs: list[str]) -> tuple[pin.Model, pin.GeometryModel]:
    """Kinematic and collision models from a URDF; parse failures name the file."""
    try:
        ET.parse(urdf)
    except ET.ParseError as error:
        raise RobotLoadError(f"URDF file {urdf} is not valid XML: {error}") from None
    except OSError as error:
        raise RobotLoadError(f"URDF file {urdf} could not be read: {error.strerror or error}") from None
    root = pin.JointModelFreeFlyer() if spec.floating_base else None
    model: pin.Model = native_call(
        f"URDF file {urdf}",
        lambda: (
            pin.buildModelFromUrdf(str(urdf), root) if root is not None else pin.buildModelFromUrdf(str(urdf))
        ),
    )
    collision: pin.GeometryModel = native_call(
        f"URDF file {urdf}",
        lambda: pin.buildGeomFromUrdf(
            model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs
        ),
    )
    unsupported = [
        model.names[j]
        for j in range(2 if spec.floating_base else 1, model.njoints)
        if model.joints[j].nq != 1 or model.joints[j].nv != 1
    ]
    if unsupported:
        raise RobotLoadError(
            f"URDF file {urdf}: joints {unsupported} are not 1-DOF revolute or prismatic joints with limits "
            "(continuous and multi-DOF joints are not supported; give them position limits)"
        )
    return model, collision


def srdf_postures(model: pin.Model, srdf: Path | None) -> dict[str, np.ndarray]:
    """Full configurations of the SRDF's group states (empty without an SRDF)."""
    if srdf is None:
        return {}
    native_call(f"SRDF file {srdf}", lambda: pin.loadReferenceConfigurations(model, str(srdf), False))
    references = model.referenceConfigurations
    return {entry.key(): np.array(entry.data()) for entry in references}


def standing_base_height(model: pin.Model, collision: pin.GeometryModel, configuration: np.ndarray) -> float:
    """Base height that puts the lowest point of the collision model on the floor (z = 0)."""
    data, geometry_data = model.createData(), pin.GeometryData(collision)
    pin.framesForwardKinematics(model, data, configuration)
    pin.updateGeometryPlacements(model, data, collision, geometry_data)
    lowest = np.inf
    for obj, placement in zip(collision.geometryObjects, geometry_data.oMg, strict=True):
        try:
            points = shape_points(obj.geometry) @ placement.rotation.T + placement.translation
            lowest = min(lowest, float(points[:, 2].min()))
        except RobotLoadError:
            lowest = min(lowest, float(placement.translation[2] - bounding_radius(obj.geometry)))
    return configuration[2] - lowest


def random_configurations(model: pin.Model, reference: np.ndarray, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lower = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    upper = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    out = []
    for _ in range(count):
        q = reference.copy()
        start = 7 if model.joints[1].nq == 7 else 0
        q[start:] = rng.uniform(lower[start:], upper[start:])
        out.append(q)
    return out


def build_robot(spec: RobotSpec, urdf: Path, srdf: Path | None, package_dirs: list[str]) -> Robot:
    """Parse, convexify, name postures, set the base on the floor, filter pairs: a ready `Robot`."""
    if not urdf.is_file():
        raise RobotLoadError(f"URDF file {urdf} for robot {spec.name!r} does not exist")
    model, collision = parse_models(spec, urdf, package_dirs)
    native_call(f"URDF file {urdf}", lambda: convexify(collision))
    radii = np.array([bounding_radius(obj.geometry) for obj in collision.geometryObjects])
    check_model(urdf, model, collision, actuated_joints(model), radii)
    references = srdf_postures(model, srdf)
    neutral = pin.neutral(model)
    neutral[:] = np.clip(neutral, model.lowerPositionLimit, model.upperPositionLimit)
    references["neutral"] = neutral
    if spec.floating_base:
        references["standing"] = (
            references.get(spec.standing, neutral).copy() if spec.standing else neutral.copy()
        )
        base = pin.neutral(model)[:7]
        for q in references.values():
            q[:7] = base
        base[2] = standing_base_height(model, collision, references["standing"])
        for q in references.values():
            q[:7] = base

    def randoms() -> list[np.ndarray]:
        return random_configurations(model, neutral, RANDOM_FILTER_SAMPLES, RANDOM_FILTER_SEED)

    report = filter_pairs(model, collision, str(srdf) if srdf else None, list(references.values()), randoms)
    robot_info = RobotInfo(
        spec.name,
        spec.kind,
        spec.description,
        str(urdf),
        str(srdf) if srdf else None,
        report,
        spec.skin_count,
        spec.feet,
    )
    return Robot(
        model,
        collision,
        references,
        robot_info,
        spec.velocity_limit,
        spec.acceleration_limit,
        spec.jerk_limit,
    )
