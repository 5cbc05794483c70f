"""Touch data (slides part 1, "Learning algorithm"): touch instructions, their context, taught examples.

- A **touch instruction** ``I`` is the vector of the tactile sensor values, in [0, 1], one per sensor of
  ``robot.skin`` (the slides' "vector of continuous values in the range [0, 1]").
- Its **context** is what the robot senses apart from touch: the posture ``q`` (the slides' "joint
  potentiometer values") and the gravity direction ``g`` in the torso frame (the "accelerometer values").
  For a floating-base robot the accelerometer sits on the base body (the torso of the model's tree), so
  ``g = R_baseᵀ (0, 0, −1)`` from the base orientation; for a fixed arm it is the constant ``(0, 0, −1)``.
- An **example** is (touch, context, response Δq): the posture change the person meant by the touch.
- A ``TouchDataset`` stores examples in growable arrays (one append is amortised O(1)) and keeps the joint
  and sensor names (and the sensors' positions on their links), so that examples taught on one robot are
  refused on another. It is saved as one NPZ file of arrays with a JSON header, never as a pickle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from kinesynth.errors import InvalidInputError, KinesynthError
from kinesynth.io import atomic_write
from kinesynth.robots.model import Robot
from kinesynth.validation import FloatArray, as_float_array, check_array, check_base_pose

__all__ = [
    "WORLD_GRAVITY",
    "TouchDataFileError",
    "TouchDataset",
    "TouchExample",
    "check_gravity",
    "check_touch",
    "check_touches",
    "gravity_direction",
    "pressed_sensors",
]

#: The direction of gravity in the world frame (z up).
WORLD_GRAVITY = np.array([0.0, 0.0, -1.0])
FILE_FORMAT = "kinesynth.touch_dataset"
FILE_VERSION = 1
#: Two skins are the same when their sensors sit within this distance on the same links (m).
SENSOR_POSITION_TOLERANCE = 1e-9
INITIAL_CAPACITY = 16


class TouchDataFileError(KinesynthError):
    """A touch dataset file could not be read or written."""


# --------------------------------------------------------------------------------- touch vectors
def sensor_label(robot: Robot, index: int) -> str:
    """``sensor 12 on link 'arm_left_4_link'``, for error messages."""
    return f"sensor {index} on link {robot.skin.links[index]!r}"


def require_skin(robot: Robot) -> int:
    """The number of sensors of ``robot.skin``; raises when the robot has none."""
    count = len(robot.skin)
    if count == 0:
        raise InvalidInputError(
            f"robot {robot.name!r} has no tactile skin (robot.skin has 0 sensors: its model has no collision "
            "shapes to carry them), so it cannot be touched; use a robot with collision geometry"
        )
    return count


def shape_error(robot: Robot, name: str, shape: tuple[int, ...], ndim: int, count: int) -> InvalidInputError:
    """The error for touches of the wrong shape (``ndim`` axes wanted): the first sensor without a value, or
    the sensor count."""
    short = len(shape) == ndim and shape[-1] < count
    detail = (
        f"; the first sensor without a value is {sensor_label(robot, shape[-1])}"
        if short
        else f"; robot {robot.name!r}'s sensors are 0 to {count - 1}"
    )
    wanted = f"({count},)" if ndim == 1 else f"(E, {count})"
    return InvalidInputError(
        f"{name} must have shape {wanted}: one value per sensor of robot {robot.name!r}'s skin "
        f"(robot.skin, {count} sensors), got shape {shape}{detail}"
    )


def check_sensor_values(robot: Robot, array: FloatArray, name: str) -> FloatArray:
    """``array`` (S,) or (E, S) if every value is a number in [0, 1]; the error names the sensor and link."""
    if array.size and array.min() >= 0.0 and array.max() <= 1.0:  # a NaN fails both comparisons
        return array
    bad = np.argwhere(~np.isfinite(array) | (array < 0.0) | (array > 1.0))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        raise InvalidInputError(
            f"{name}[{', '.join(map(str, index))}] ({sensor_label(robot, index[-1])}) is {array[index]!r}; "
            "a sensor value must be a number in [0, 1]"
        )
    return array


def check_touches(robot: Robot, touches: ArrayLike, name: str = "touches") -> FloatArray:
    """Touch instructions (E, S): one row per touch, one value in [0, 1] per sensor of ``robot.skin``.

    Errors name the example, the sensor index and its link.
    """
    count = require_skin(robot)
    array = as_float_array(touches, name)
    if array.ndim != 2 or array.shape[1] != count:
        raise shape_error(robot, name, array.shape, 2, count)
    return check_sensor_values(robot, array, name)


def check_touch(robot: Robot, touch: ArrayLike, name: str = "touch") -> FloatArray:
    """One touch instruction (S,): a value in [0, 1] per sensor of ``robot.skin``.

    Errors name the sensor index and its link: a wrong length names the first sensor without a value (or
    says how many sensors there are), a NaN or an out-of-range value names its sensor.
    """
    count = require_skin(robot)
    array = as_float_array(touch, name)
    if array.shape != (count,):
        raise shape_error(robot, name, array.shape, 1, count)
    return check_sensor_values(robot, array, name)


def pressed_sensors(touch: FloatArray, threshold: float) -> np.ndarray:
    """Indices of the sensors of ``touch`` (S,) pressed above ``threshold`` (the slides' Ψ)."""
    return np.flatnonzero(touch > threshold)


# ------------------------------------------------------------------------------------------ context
def gravity_direction(robot: Robot, base_pose: ArrayLike | None = None) -> FloatArray:
    """The unit gravity direction in the torso frame, as the robot's accelerometer measures it.

    Floating base: ``R_baseᵀ (0, 0, −1)``, ``R_base`` the orientation of ``base_pose`` (default
    ``robot.base_pose``, standing upright). Fixed base: the constant ``(0, 0, −1)``; ``base_pose`` must be None.
    """
    if not robot.has_floating_base:
        if base_pose is not None:
            raise InvalidInputError(f"robot {robot.name!r} has a fixed base; base_pose must be None")
        return WORLD_GRAVITY.copy()
    pose = robot.base_pose if base_pose is None else check_base_pose(base_pose)
    return pin.XYZQUATToSE3(pose).rotation.T @ WORLD_GRAVITY


def check_gravity(robot: Robot, gravity: ArrayLike | None, count: int, name: str = "gravity") -> FloatArray:
    """Gravity directions (count, 3), unit length: ``None`` for the robot's default (upright base), one
    direction (3,) for every row, or one per row (count, 3). Directions are normalised; zero is refused."""
    if gravity is None:
        return np.tile(gravity_direction(robot), (count, 1))
    array = as_float_array(gravity, name)
    if array.shape == (3,):
        array = np.tile(array, (count, 1))
    array = check_array(array, name, shape=(count, 3))
    norms = np.linalg.norm(array, axis=1)
    if np.any(norms < 1e-9):
        row = int(np.argmin(norms))
        raise InvalidInputError(
            f"{name}[{row}] is {array[row].tolist()}: a gravity direction must be a non-zero 3-vector "
            "(the accelerometer reading in the torso frame)"
        )
    return array / norms[:, None]


# ------------------------------------------------------------------------------------------ examples
@dataclass(frozen=True)
class TouchExample:
    """One taught example: the touch (S,), its context (posture (n,), gravity (3,)) and the response Δq (n,)."""

    touch: FloatArray
    posture: FloatArray
    gravity: FloatArray
    response: FloatArray


class GrowableArray:
    """Rows appended in amortised O(1): the storage doubles when full; ``view`` is the filled part."""

    __slots__ = ("_data", "_size")

    def __init__(self, width: int, capacity: int = INITIAL_CAPACITY) -> None:
        self._data = np.zeros((max(capacity, 1), width))
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def append(self, rows: FloatArray) -> None:
        rows = np.atleast_2d(rows)
        need = self._size + len(rows)
        if need > len(self._data):
            grown = np.zeros((max(need, 2 * len(self._data)), self._data.shape[1]))
            grown[: self._size] = self._data[: self._size]
            self._data = grown
        self._data[self._size : need] = rows
        self._size = need

    @property
    def view(self) -> FloatArray:
        out = self._data[: self._size]
        out.flags.writeable = False
        return out


class TouchDataset:
    """Taught examples of one robot: touches (E, S), postures (E, n), gravity (E, 3), responses (E, n).

    ``append`` adds one example in amortised constant time. ``save``/``load`` write and read one NPZ file
    (arrays and a JSON header, no pickle). ``check_robot`` refuses a robot whose joints or skin differ.
    """

    def __init__(
        self,
        robot_name: str,
        joint_names: tuple[str, ...],
        sensor_names: tuple[str, ...],
        sensor_positions: FloatArray,
    ) -> None:
        self.robot_name = robot_name
        self.joint_names = tuple(joint_names)
        self.sensor_names = tuple(sensor_names)
        self.sensor_positions = np.array(sensor_positions, dtype=float).reshape(len(self.sensor_names), 3)
        self.sensor_positions.flags.writeable = False
        n, s = len(self.joint_names), len(self.sensor_names)
        self._touches, self._postures = GrowableArray(s), GrowableArray(n)
        self._gravity, self._responses = GrowableArray(3), GrowableArray(n)

    @classmethod
    def for_robot(cls, robot: Robot) -> TouchDataset:
        """An empty dataset for ``robot`` (which must have a skin)."""
        require_skin(robot)
        return cls(robot.name, tuple(robot.joint_names), robot.skin.names, robot.skin.positions)

    def __len__(self) -> int:
        return len(self._touches)

    def __repr__(self) -> str:
        return (
            f"TouchDataset(robot={self.robot_name!r}, {len(self)} examples, {len(self.joint_names)} joints, "
            f"{len(self.sensor_names)} sensors)"
        )

    # ------------------------------------------------------------------------------------ arrays
    @property
    def touches(self) -> FloatArray:
        return self._touches.view

    @property
    def postures(self) -> FloatArray:
        return self._postures.view

    @property
    def gravity(self) -> FloatArray:
        return self._gravity.view

    @property
    def responses(self) -> FloatArray:
        return self._responses.view

    def example(self, index: int) -> TouchExample:
        if not -len(self) <= index < len(self):
            raise InvalidInputError(f"example index {index} is out of range for {len(self)} examples")
        return TouchExample(
            self.touches[index].copy(),
            self.postures[index].copy(),
            self.gravity[index].copy(),
            self.responses[index].copy(),
        )

    def append(
        self, touches: FloatArray, postures: FloatArray, gravity: FloatArray, responses: FloatArray
    ) -> None:
        """Add checked examples (rows of the four arrays); amortised O(1) per example."""
        self._touches.append(touches)
        self._postures.append(postures)
        self._gravity.append(gravity)
        self._responses.append(responses)

    # ---------------------------------------------------------------------------- compatibility
    def check_robot(self, robot: Robot) -> None:
        """Raise ``InvalidInputError`` unless ``robot`` has this dataset's joints and sensors."""
        where = f"examples taught on robot {self.robot_name!r} cannot be used on robot {robot.name!r}"
        if tuple(robot.joint_names) != self.joint_names:
            mine, theirs = self.joint_names, tuple(robot.joint_names)
            diff = next((i for i, (a, b) in enumerate(zip(mine, theirs, strict=False)) if a != b), None)
            detail = (
                f"joint {diff} is {mine[diff]!r} in the dataset and {theirs[diff]!r} on the robot"
                if diff is not None
                else f"the dataset has {len(mine)} joints, the robot {len(theirs)}"
            )
            raise InvalidInputError(f"{where}: the joints differ ({detail})")
        names = robot.skin.names
        if names != self.sensor_names:
            diff = next(
                (i for i, (a, b) in enumerate(zip(self.sensor_names, names, strict=False)) if a != b), None
            )
            detail = (
                f"sensor {diff} is {self.sensor_names[diff]!r} in the dataset and {names[diff]!r} on the robot"
                if diff is not None
                else f"the dataset has {len(self.sensor_names)} sensors, the robot {len(names)}"
            )
            raise InvalidInputError(f"{where}: the tactile sensors differ ({detail})")
        gap = np.linalg.norm(robot.skin.positions - self.sensor_positions, axis=1)
        if np.any(gap > SENSOR_POSITION_TOLERANCE):
            sensor = int(np.argmax(gap))
            raise InvalidInputError(
                f"{where}: sensor {sensor} ({names[sensor]!r}) sits {gap[sensor]:.3g} m from where it was "
                "when the examples were taught (a different skin)"
            )

    # ---------------------------------------------------------------------------------- persist
    def save(self, path: str | PathLike[str]) -> None:
        """Write the dataset to one NPZ file (arrays and a JSON header, no pickle), atomically."""
        meta = {
            "format": FILE_FORMAT,
            "version": FILE_VERSION,
            "robot": self.robot_name,
            "joint_names": list(self.joint_names),
            "sensor_names": list(self.sensor_names),
        }
        arrays = {
            "meta": np.array(json.dumps(meta)),
            "sensor_positions": self.sensor_positions,
            "touches": self.touches,
            "postures": self.postures,
            "gravity": self.gravity,
            "responses": self.responses,
        }
        atomic_write(Path(path), lambda fh: np.savez(fh, **arrays), error=TouchDataFileError)

    @classmethod
    def load(cls, path: str | PathLike[str], robot: Robot | None = None) -> TouchDataset:
        """Read a dataset written by ``save``; with ``robot``, refuse it unless its joints and skin match."""
        file = Path(path)
        if not file.is_file():
            raise TouchDataFileError(f"{file}: no such file")
        try:
            with np.load(file, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
            meta = json.loads(str(arrays["meta"]))
        except (ValueError, OSError, EOFError, KeyError) as err:
            raise TouchDataFileError(
                f"{file}: not a touch dataset (NPZ archive with a JSON header): {err}"
            ) from None
        if (
            not isinstance(meta, dict)
            or meta.get("format") != FILE_FORMAT
            or meta.get("version") != FILE_VERSION
        ):
            raise TouchDataFileError(f"{file}: not a {FILE_FORMAT} version {FILE_VERSION} file")
        try:
            dataset = cls(
                str(meta["robot"]),
                tuple(str(n) for n in meta["joint_names"]),
                tuple(str(n) for n in meta["sensor_names"]),
                arrays["sensor_positions"],
            )
            n, s = len(dataset.joint_names), len(dataset.sensor_names)
            shapes = {"touches": s, "postures": n, "gravity": 3, "responses": n}
            count = len(arrays["touches"])
            for key, width in shapes.items():
                check_array(arrays[key], f"{file}: {key}", shape=(count, width))
            if np.any((arrays["touches"] < 0.0) | (arrays["touches"] > 1.0)):
                raise ValueError("touches holds sensor values outside [0, 1]")
            dataset.append(arrays["touches"], arrays["postures"], arrays["gravity"], arrays["responses"])
        except (KeyError, TypeError, ValueError) as err:
            raise TouchDataFileError(f"{file}: invalid touch dataset: {err}") from None
        if robot is not None:
            dataset.check_robot(robot)
        return dataset
