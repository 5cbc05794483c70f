"""Kinematic-centroid segmentation, example selection and keytime alignment (thesis ch. III).

"Motion Segmentation and KeyTimes": the centroid of the arm's link origins is computed by forward
kinematics for every sample; its distance from the first sample ("the home position") is a 1-D
signal whose local maxima are the keytimes, together with the first and last sample. The thesis
found maxima with "an arbitrarily sized windowing process" and its conclusion asks for a filter on
their magnitude; here ``scipy.signal.find_peaks`` takes a minimum separation (seconds) and a
prominence (a fraction of the signal's range, with an absolute floor in metres), so tremor and
encoder steps make no keytimes.

Selection keeps the largest group of examples with the same number of keytimes (ties go to the
group with more keytimes, the thesis' "keeps the most examples with the highest number of
KeyTimes"); every other example is dropped with its reason.

Alignment resamples each kept example piecewise-linearly in time so that its k-th keytime lands on
grid index ``KT_k = floor(k / (NumKeyTimes - 1) * (NumPoints - 1) + 0.5)`` (eq. 1).

Forward kinematics is batched over samples in NumPy (:class:`ChainKinematics`): one small matrix
product per joint for all samples at once, checked against Pinocchio when it is built.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.signal import find_peaks

from kinesynth.errors import InvalidInputError
from kinesynth.robots import Robot
from kinesynth.trajectory import FloatArray

__all__ = [
    "CentroidPeaks",
    "ChainKinematics",
    "SegmentationSettings",
    "Selection",
    "align",
    "find_keytimes",
    "find_keytimes_and_prominences",
    "keytime_grid",
    "segment",
    "segment_peaks",
    "select_examples",
]


# ----------------------------------------------------------------------------------------------------
# Batched forward kinematics
# ----------------------------------------------------------------------------------------------------
#: samples per batch of forward kinematics: the temporaries stay in cache (larger batches are slower)
CHUNK = 1000


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rmul(a: FloatArray, m: FloatArray) -> FloatArray:
    """``a @ m`` for a rotation ``a`` stored (3, 3) or sample-last (3, 3, T), and a constant (3, 3) ``m``."""
    return a @ m if a.ndim == 2 else np.matmul(m.T, a)


def _apply(a: FloatArray, v: FloatArray) -> FloatArray:
    """``a @ v`` for ``a`` (3, 3) or (3, 3, T) and a constant (3,) ``v``: (3,) or (3, T)."""
    if a.ndim == 2:
        return a @ v
    return a[:, 0] * v[0] + a[:, 1] * v[1] + a[:, 2] * v[2]


def _rotate(r: FloatArray, axis: FloatArray, angle: FloatArray) -> FloatArray:
    """``r @ R(axis, angle)`` (3, 3, T) for a rotation ``r`` (3, 3) or (3, 3, T) and angles (T,)."""
    if r.ndim == 2:
        r = r[:, :, None]
    aligned = np.flatnonzero(np.abs(axis) > 1e-12)
    if aligned.size == 1:  # about +-x, +-y or +-z: columns b, c (cyclic after a) turn by +-angle
        a = int(aligned[0])
        b, c = (a + 1) % 3, (a + 2) % 3
        cos, sin = np.cos(angle), np.sign(axis[a]) * np.sin(angle)
        out = np.empty((*r.shape[:2], len(angle)))
        out[:, a] = r[:, a]
        out[:, b] = r[:, b] * cos + r[:, c] * sin
        out[:, c] = r[:, c] * cos - r[:, b] * sin
        return out
    k = _skew(axis)
    rk = np.matmul(k.T, r)
    rkk = np.matmul(k.T, rk)
    return r + rk * np.sin(angle) + rkk * (1.0 - np.cos(angle))


def _column(p: FloatArray) -> FloatArray:
    """A position (3,) as (3, 1) so it broadcasts against (3, T); (3, T) unchanged."""
    return p[:, None] if p.ndim == 1 else p


class ChainKinematics:
    """Positions of some frames of ``robot`` for many postures at once.

    ``joint_names`` are the columns of the postures passed to :meth:`positions` (a subset of the
    robot's actuated joints, in any order); the other joints stay at the ``neutral`` posture and a
    floating base at ``robot.base_pose``. ``frames`` are frame names (links or joints) of the model;
    by default the joints of ``joint_names``, whose origins are the origins of the links they move.
    """

    def __init__(self, robot: Robot, joint_names: Sequence[str], frames: Sequence[str] | None = None) -> None:
        model = robot.model
        self.robot = robot
        self.joint_names = list(joint_names)
        columns = {robot.joint_ids[robot.joint_index(name)]: k for k, name in enumerate(self.joint_names)}
        if frames is None:
            frames = self.joint_names
        if isinstance(frames, str) or not len(frames):
            raise InvalidInputError(f"chain must be a non-empty list of frame names, got {frames!r}")
        for name in frames:
            if not isinstance(name, str) or not model.existFrame(name):
                raise InvalidInputError(
                    f"chain frame {name!r} is not a frame of robot {robot.name!r}; "
                    f"frames are: {', '.join(f.name for f in model.frames)}"
                )
        self.frames = list(frames)
        reference = robot.to_configuration(robot.posture("neutral"))
        data = model.createData()
        pin.forwardKinematics(model, data, reference)
        # (joint, parent, placement rotation or None for identity, translation, axis, kind)
        self._joints: list[tuple[int, int, FloatArray | None, FloatArray, FloatArray | None, str]] = []
        self._exact = True
        for j in range(1, model.njoints):
            parent = int(model.parents[j])
            if j in columns:
                placement = model.jointPlacements[j]
                motion = np.asarray(data.joints[j].S, dtype=float).reshape(6)
                linear, angular = motion[:3], motion[3:]
                if np.linalg.norm(angular) > 1e-12 and np.linalg.norm(linear) < 1e-12:
                    kind, axis = "revolute", angular / np.linalg.norm(angular)
                elif np.linalg.norm(angular) < 1e-12:
                    kind, axis = "prismatic", linear
                else:  # helical or exotic: fall back to Pinocchio per sample
                    self._exact = False
                    kind, axis = "other", motion
                rotation, translation = np.array(placement.rotation), np.array(placement.translation)
                identity = np.array_equal(rotation, np.eye(3))
                self._joints.append((j, parent, None if identity else rotation, translation, axis, kind))
            else:
                local = data.liMi[j]
                rotation = np.array(local.rotation)
                identity = np.array_equal(rotation, np.eye(3))
                self._joints.append(
                    (j, parent, None if identity else rotation, np.array(local.translation), None, "fixed")
                )
        self._columns = columns
        self._frame_parent = [int(model.frames[model.getFrameId(f)].parentJoint) for f in self.frames]
        self._frame_offset = np.array(
            [model.frames[model.getFrameId(f)].placement.translation for f in self.frames]
        )
        if self._exact:
            self._exact = self._check()

    def _check(self) -> bool:
        """Compare with Pinocchio at two postures inside the limits."""
        rng = np.random.default_rng(0)
        robot = self.robot
        idx = [robot.joint_index(n) for n in self.joint_names]
        lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)[idx]
        upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)[idx]
        q = rng.uniform(lower, upper, (2, len(idx)))
        return bool(np.allclose(self._batched(q), self._loop(q), atol=1e-10))

    def _full(self, q: FloatArray) -> FloatArray:
        posture = self.robot.posture("neutral")
        posture[[self.robot.joint_index(n) for n in self.joint_names]] = q
        return posture

    def _loop(self, q: FloatArray) -> FloatArray:
        """Pinocchio, one sample at a time (reference and fallback)."""
        robot = self.robot
        ids = [robot.frame_id(f) for f in self.frames]
        out = np.empty((len(q), len(self.frames), 3))
        for k, row in enumerate(q):
            data = robot.update_kinematics(self._full(row))
            out[k] = [data.oMf[i].translation for i in ids]
        return out

    def _batched(self, q: FloatArray) -> FloatArray:
        """All samples at once, samples on the last axis so every NumPy loop runs over them.

        A rotation is (3, 3) while it does not depend on the postures and (3, 3, T) after (column
        ``k`` is ``r[:, k]``). A revolute joint about a coordinate axis mixes two columns of its
        parent's rotation (cos / sin); any other axis uses Rodrigues, ``I + sin(q) K + (1 - cos(q)) K^2``.
        """
        columns = np.ascontiguousarray(q.T)  # one contiguous row of angles per joint
        rotations: dict[int, FloatArray] = {0: np.eye(3)}
        translations: dict[int, FloatArray] = {0: np.zeros(3)}
        for j, parent, rotation, translation, axis, kind in self._joints:
            r_parent, p_parent = rotations[parent], translations[parent]
            if r_parent.ndim == 2:
                p = p_parent + r_parent @ translation
            else:
                p = _column(p_parent) + _apply(r_parent, translation)
            r = r_parent if rotation is None else _rmul(r_parent, rotation)
            if kind in ("revolute", "prismatic"):
                angle = columns[self._columns[j]]
                if angle[0] == angle[-1] and np.all(angle == angle[0]):  # a joint that does not move
                    local = pin.exp6(pin.Motion(self._motion(axis, kind) * angle[0]))
                    p = (
                        p + _apply(r, np.array(local.translation))
                        if r.ndim == 2
                        else _column(p) + _apply(r, np.array(local.translation))
                    )
                    r = _rmul(r, np.array(local.rotation))
                elif kind == "revolute":
                    r = _rotate(r, axis, angle)
                else:
                    p = _column(p) + _apply(r if r.ndim == 3 else r[:, :, None], axis) * angle
            rotations[j], translations[j] = r, p
        count = len(q)
        out = np.empty((count, len(self.frames), 3))
        for f, (parent, offset) in enumerate(zip(self._frame_parent, self._frame_offset, strict=True)):
            r = rotations[parent]
            position = _column(translations[parent]) + (
                _apply(r, offset) if r.ndim == 3 else _column(r @ offset)
            )
            out[:, f] = np.broadcast_to(position, (3, count)).T
        return out

    @staticmethod
    def _motion(axis: FloatArray, kind: str) -> FloatArray:
        """The joint's motion subspace (linear, angular) for a unit joint velocity."""
        zero = np.zeros(3)
        return np.concatenate([zero, axis]) if kind == "revolute" else np.concatenate([axis, zero])

    def positions(self, q: FloatArray) -> FloatArray:
        """World positions (T, F, 3) of the chain frames for postures ``q`` (T, n)."""
        q = np.asarray(q, dtype=float)
        if not self._exact:
            return self._loop(q)
        if len(q) <= CHUNK:
            return self._batched(q)
        return np.concatenate([self._batched(q[i : i + CHUNK]) for i in range(0, len(q), CHUNK)])

    def centroid(self, q: FloatArray) -> FloatArray:
        """Kinematic centroid (T, 3): the mean of the chain frames' positions."""
        return self.positions(q).mean(axis=1)

    def centroid_distance(self, q: FloatArray) -> FloatArray:
        """Distance (T,) of the centroid from its position at the first sample (metres)."""
        centroid = self.centroid(q)
        return np.linalg.norm(centroid - centroid[0], axis=1)


# ----------------------------------------------------------------------------------------------------
# Keytimes
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SegmentationSettings:
    """Peak-finder settings for the centroid-distance signal."""

    min_separation: float = 0.2  #: s, between two keytimes (also from the first and last sample)
    prominence: float = 0.05  #: fraction of the signal's range a maximum must stand out by
    min_prominence: float = 0.005  #: m, absolute floor of that prominence

    def __post_init__(self) -> None:
        for name in ("min_separation", "prominence", "min_prominence"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise InvalidInputError(f"{name} must be a finite number >= 0, got {value!r}")

    def to_dict(self) -> dict[str, float]:
        return {
            "min_separation": self.min_separation,
            "prominence": self.prominence,
            "min_prominence": self.min_prominence,
        }


def find_keytimes(distance: FloatArray, times: FloatArray, settings: SegmentationSettings) -> np.ndarray:
    """Sample indices of the keytimes: 0, the prominent maxima of ``distance``, the last sample."""
    return find_keytimes_and_prominences(distance, times, settings)[0]


def find_keytimes_and_prominences(
    distance: FloatArray, times: FloatArray, settings: SegmentationSettings
) -> tuple[np.ndarray, FloatArray]:
    """:func:`find_keytimes` and the prominence of each interior keytime as a fraction of the signal's
    range (the "relative percent increase" the thesis' conclusion proposes to judge maxima by)."""
    last = len(distance) - 1
    if last < 1:
        return np.array([0], dtype=int), np.zeros(0)
    step = float(np.median(np.diff(times)))
    separation = max(1, round(settings.min_separation / step)) if step > 0 else 1
    span = float(np.ptp(distance))
    prominence = max(settings.prominence * span, settings.min_prominence)
    peaks, properties = find_peaks(distance, distance=separation, prominence=prominence)
    keep = (times[peaks] - times[0] >= settings.min_separation) & (
        times[-1] - times[peaks] >= settings.min_separation
    )
    relative = properties["prominences"][keep] / span if span > 0 else np.zeros(int(keep.sum()))
    return np.concatenate([[0], peaks[keep], [last]]).astype(int), relative


#: the centroid is first computed at most this often (s); maxima are then refined at full rate
COARSE_STEP = 0.01


def segment(
    kinematics: ChainKinematics,
    examples: Sequence[tuple[FloatArray, FloatArray]],
    settings: SegmentationSettings,
) -> list[np.ndarray]:
    """Keytime sample indices of each example (times (T,), positions (T, n)); see :func:`segment_peaks`."""
    return [found.indices for found in segment_peaks(kinematics, examples, settings)]


@dataclass(frozen=True)
class CentroidPeaks:
    """One example's keytimes and how much each interior one stands out."""

    indices: np.ndarray  #: keytime sample indices (first and last sample included)
    prominences: FloatArray  #: relative prominence of each interior keytime (fraction of the range)


def segment_peaks(
    kinematics: ChainKinematics,
    examples: Sequence[tuple[FloatArray, FloatArray]],
    settings: SegmentationSettings,
) -> list[CentroidPeaks]:
    """Keytime sample indices of each example (times (T,), positions (T, n)), all examples at once, with
    the relative prominence of each interior keytime (:func:`find_keytimes_and_prominences`).

    The centroid distance is computed at about ``1 / COARSE_STEP`` Hz (every sample of recordings
    at up to 200 Hz; every k-th of faster ones), its maxima found by :func:`find_keytimes`, then each maximum is moved to the
    largest full-rate sample within one coarse step of it. Two batched forward-kinematics passes
    serve every example.
    """
    picks, strides = [], []
    for times, _ in examples:
        step = float(np.median(np.diff(times)))
        stride = max(1, int(COARSE_STEP / step)) if step > 0 else 1
        idx = np.arange(0, len(times), stride)
        if idx[-1] != len(times) - 1:
            idx = np.append(idx, len(times) - 1)
        picks.append(idx)
        strides.append(stride)
    bounds = np.cumsum([0] + [len(i) for i in picks])
    centroids = kinematics.centroid(np.concatenate([q[i] for (_, q), i in zip(examples, picks, strict=True)]))
    coarse, origins, prominences = [], [], []
    for e, ((times, _), idx) in enumerate(zip(examples, picks, strict=True)):
        c = centroids[bounds[e] : bounds[e + 1]]
        origins.append(c[0])
        signal = np.linalg.norm(c - c[0], axis=1)
        found, relative = find_keytimes_and_prominences(signal, times[idx], settings)
        coarse.append(idx[found])
        prominences.append(relative)
    windows = []  # (example, keytime slot, candidate sample indices) for strided examples
    for e, ((times, _), keys, stride) in enumerate(zip(examples, coarse, strides, strict=True)):
        if stride > 1:
            for k in range(1, len(keys) - 1):
                windows.append(
                    (e, k, np.arange(max(keys[k] - stride + 1, 1), min(keys[k] + stride, len(times) - 1)))
                )
    if windows:
        fine = kinematics.centroid(np.concatenate([examples[e][1][w] for e, _, w in windows]))
        start = 0
        for e, k, w in windows:
            distance = np.linalg.norm(fine[start : start + len(w)] - origins[e], axis=1)
            coarse[e][k] = w[int(np.argmax(distance))]
            start += len(w)
    return [CentroidPeaks(keys, relative) for keys, relative in zip(coarse, prominences, strict=True)]


def keytime_grid(num_keytimes: int, num_points: int) -> np.ndarray:
    """Grid indices of the keytimes, eq. (1): ``floor(k / (NumKeyTimes - 1) * (NumPoints - 1) + 0.5)``."""
    if num_keytimes < 2:
        raise InvalidInputError(
            f"a motion needs at least 2 keytimes (first and last sample), got {num_keytimes}"
        )
    if num_points < num_keytimes:
        raise InvalidInputError(
            f"num_points={num_points} is too small for {num_keytimes} keytimes; use num_points >= {num_keytimes}"
        )
    k = np.arange(num_keytimes)
    return np.floor(k / (num_keytimes - 1) * (num_points - 1) + 0.5).astype(int)


def align(times: FloatArray, positions: FloatArray, keytimes: FloatArray, grid: np.ndarray) -> FloatArray:
    """Positions (P, n) on the keytime-aligned grid: keytime instant ``keytimes[k]`` (s) lands on
    index ``grid[k]``, the time between keytimes is stretched linearly, positions are interpolated
    linearly between samples."""
    num_points = int(grid[-1]) + 1
    warped = np.interp(np.arange(num_points, dtype=float), grid.astype(float), keytimes)
    idx = np.clip(np.searchsorted(times, warped, side="right") - 1, 0, len(times) - 2)
    tau = ((warped - times[idx]) / (times[idx + 1] - times[idx]))[:, None]
    return (1.0 - tau) * positions[idx] + tau * positions[idx + 1]


# ----------------------------------------------------------------------------------------------------
# Selection
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Selection:
    """Which examples are kept, which are dropped and why."""

    kept: tuple[int, ...]
    dropped: tuple[tuple[int, str], ...]
    num_keytimes: int


def select_examples(counts: Sequence[int]) -> Selection:
    """Keep the largest group of examples with equal keytime counts (ties: the higher count)."""
    counts = [int(c) for c in counts]
    groups: dict[int, list[int]] = {}
    for i, count in enumerate(counts):
        groups.setdefault(count, []).append(i)
    best = max(groups, key=lambda c: (len(groups[c]), c))
    kept = tuple(groups[best])
    dropped = []
    for i, count in enumerate(counts):
        if count != best:
            dropped.append(
                (
                    i,
                    f"example {i} has {count} keytimes ({count - 2} centroid maxima); the kept examples "
                    f"{list(kept)} have {best}: its structure differs",
                )
            )
    return Selection(kept, tuple(dropped), best)
