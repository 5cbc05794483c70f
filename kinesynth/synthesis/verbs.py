"""Verbs and adverbs: motion generation from examples (thesis ch. III; Rose, Bodenheimer & Cohen 1998).

A *verb* is a set of example motions of one kind, each labelled by its *adverbs* (numbers that
parameterise the motion: a target's range, elevation and azimuth...). ``Verb.fit`` encodes them;
``verb.generate(adverbs)`` makes a new motion of that kind for any adverb values.

Encoding (``Verb.fit``)
    1. Segmentation and selection (:mod:`kinesynth.synthesis.segmentation`): keytimes from the
       kinematic centroid computed by forward kinematics on ``robot``; the largest group of
       examples with the same number of keytimes is kept, every other example is reported in
       ``verb.report`` with the reason.
    2. Alignment: each kept example is resampled piecewise-linearly so its keytimes land on the
       indices of eq. (1); ``num_points`` is the thesis' NumPoints.
    3. Per time index ``tt`` the aligned postures of the E kept examples form ``B[tt]`` (E x NumDOF).
       ``mode="thesis"``: linear least squares ``A x[tt] = B[tt]`` with ``A = [1, adverbs]`` (eq. 8-9),
       residual ``B̄[tt] = B[tt] - A x[tt]`` (eq. 10), radial basis coefficients ``r[tt] = D⁻¹ B̄[tt]``
       (eq. 11-12). ``mode="augmented"``: the RBF and the linear polynomial solved together (SciPy's
       ``RBFInterpolator`` with ``degree=1``; ``smoothing`` > 0 relaxes interpolation for noisy
       examples). All time indices and joints are one right-hand side: ``B`` is E x (NumPoints *
       NumDOF), so each step is a single solve, never a loop over samples.
    4. The keytime instants are encoded the same way (as the logarithms of the segment durations,
       so interpolated durations stay positive): the timing of a generated motion follows its adverbs.

Generation (``verb.generate``)
    Eq. (15), ``B[tt] = D r[tt] + A a[tt]``, for every ``tt`` at once (one matrix product), then the
    timing is restored from the interpolated keytime instants and the motion resampled at
    ``rate_hz`` by point-wise linear interpolation ("Resampling of the new motion"). Adverbs outside
    the convex hull of the kept examples raise a ``KinesynthWarning`` that says how far outside they
    are. With ``project=True`` the motion is made feasible (joint limits, collisions) by the
    trajectory projection of :mod:`kinesynth.solvers`.

Adverb scaling
    The adverbs are centred on the kept examples' mean and, with ``scale="range"`` (the default),
    divided by each adverb's spread over the kept examples, so that adverbs in different units
    (metres and radians) weigh alike in the RBF distances. Least squares is unaffected when it is
    well posed; with fewer examples than adverbs + 1 the minimum-norm solution is taken, and
    centring makes it the examples' mean motion instead of a motion scaled by the adverb values.
    ``scale="none"`` keeps the raw values (centred), as the thesis did.

Kernels (``kernel=``), functions of the distance ``d`` between scaled adverb points
    ``"gaussian"``: ``exp(-(d / w)^2)``. The thesis prints ``e^{d/α}`` with α = 1000 (adverbs in
    inches and degrees); the decaying kernel is meant, and with α = 1000 it would be ~1 for every
    pair of examples, a singular D. The width ``w`` is chosen from the data: the mean distance from
    each kept example to its nearest other example (or ``width=``).
    ``"bspline"``: Rose et al. 1998, a cubic B-spline dilated per example so that its support is
    twice the distance from that example to its nearest other example (value 1 at the example, 1/4
    at its nearest neighbour, 0 beyond twice that distance).
    ``"thin_plate"``: ``d^2 log d``. It is only conditionally positive definite (its D has a zero
    diagonal), so the thesis' two-step solve is well defined but can swing far from the examples
    between and beyond them; the augmented form (``mode="augmented"``) is the well-posed one.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import numbers
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import RBFInterpolator
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from kinesynth.errors import InvalidInputError, KinesynthError, KinesynthWarning
from kinesynth.io import atomic_write
from kinesynth.robots import Robot, list_robots, load_robot
from kinesynth.synthesis.segmentation import (
    ChainKinematics,
    SegmentationSettings,
    align,
    keytime_grid,
    segment,
    select_examples,
)
from kinesynth.trajectory import FloatArray, PathLike, Trajectory, check_rate, uniform_times

__all__ = ["KERNELS", "MODES", "FitReport", "Verb", "VerbFileError"]

KERNELS = ("gaussian", "bspline", "thin_plate")
MODES = ("thesis", "augmented")
#: fewest samples an example may have
MIN_SAMPLES = 4
#: clearance (m) passed to the projection when ``project=True``
PROJECTION_MARGIN = 0.01
#: adverb points per block in ``generate_many`` (bounds the memory of one matrix product)
BLOCK = 256
FILE_FORMAT = "kinesynth.verb"
FILE_VERSION = 1
_SCIPY_KERNELS = {"gaussian": "gaussian", "thin_plate": "thin_plate_spline"}


class VerbFileError(KinesynthError):
    """A verb file could not be read or written."""


@dataclass(frozen=True)
class FitReport:
    """What ``Verb.fit`` did with each example."""

    kept: tuple[int, ...]  #: indices of the examples encoded
    dropped: tuple[tuple[int, str], ...]  #: (index, reason) of every example left out
    keytime_counts: tuple[int, ...]  #: number of keytimes found in each example
    keytimes: tuple[tuple[float, ...], ...]  #: keytime instants (s from the example's start) per example
    num_keytimes: int  #: keytimes of the kept examples

    def __str__(self) -> str:
        lines = [
            f"kept {len(self.kept)} of {len(self.keytime_counts)} examples {list(self.kept)} "
            f"({self.num_keytimes} keytimes each)"
        ]
        lines += [f"dropped example {i}: {reason}" for i, reason in self.dropped]
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------
# Kernels
# ----------------------------------------------------------------------------------------------------
def _cubic_bspline(s: FloatArray) -> FloatArray:
    """The centred cubic B-spline of support [-2, 2], normalised to 1 at 0."""
    s = np.abs(s)
    inner = 2.0 / 3.0 - s**2 + 0.5 * s**3
    outer = (2.0 - np.minimum(s, 2.0)) ** 3 / 6.0
    return np.where(s <= 1.0, inner, outer) * 1.5


def kernel_values(kernel: str, distance: FloatArray, widths: FloatArray) -> FloatArray:
    """Kernel of ``distance`` (M, E) to the E examples; ``widths`` (E,) is the per-example parameter."""
    if kernel == "gaussian":
        return np.exp(-((distance / widths) ** 2))
    if kernel == "bspline":  # widths are the support radii (twice the nearest-neighbour distance)
        return _cubic_bspline(2.0 * distance / widths)
    safe = np.where(distance > 0.0, distance, 1.0)
    return distance**2 * np.log(safe)


def _distances(a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distances (M, E) between the rows of ``a`` (M, A) and ``b`` (E, A)."""
    return np.sqrt(np.maximum(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2), 0.0))


def _nearest_other(points: FloatArray) -> FloatArray:
    if len(points) < 2:
        return np.ones(len(points))
    d = _distances(points, points)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


# ----------------------------------------------------------------------------------------------------
# Convex hull of the examples' adverbs
# ----------------------------------------------------------------------------------------------------
class _Hull:
    """Distance of scaled adverb points from the convex hull of the examples' (0 inside)."""

    def __init__(self, points: FloatArray) -> None:
        self.points = points
        self.equations: FloatArray | None = None
        self.low, self.high = float(points.min()), float(points.max())
        count, dims = points.shape
        if dims > 1 and count > dims:
            try:
                self.equations = ConvexHull(points).equations
            except QhullError:  # flat example set: the projection below handles it
                self.equations = None
        if self.equations is not None:
            self.normals = np.ascontiguousarray(self.equations[:, :-1].T)
            self.offsets = self.equations[:, -1].copy()

    def inside(self, z: FloatArray) -> np.ndarray:
        """True for the rows of ``z`` certainly inside (or on) the hull; False means "look closer"."""
        if self.points.shape[1] == 1:
            return (z[:, 0] >= self.low - 1e-12) & (z[:, 0] <= self.high + 1e-12)
        if self.equations is None:
            return np.zeros(len(z), dtype=bool)
        return np.all(z @ self.normals + self.offsets <= 1e-12, axis=1)

    def nearest(self, z: FloatArray) -> FloatArray:
        """Nearest point (M, A) of the hull to each row of ``z`` (itself if inside)."""
        if self.points.shape[1] == 1:
            return np.clip(z, self.low, self.high)
        out = z.copy()
        inside = self.inside(z)
        weight = 1e4
        matrix = np.vstack([self.points.T, weight * np.ones(len(self.points))])
        for m in np.flatnonzero(~inside):
            lam, _ = nnls(matrix, np.concatenate([z[m], [weight]]))
            out[m] = self.points.T @ (lam / lam.sum())
        return out


# ----------------------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------------------
def _as_example(i: int, example: object, joint_names: Sequence[str] | None) -> Trajectory:
    if isinstance(example, Trajectory):
        traj = example
    elif isinstance(example, tuple | list) and len(example) == 2:
        if joint_names is None:
            raise InvalidInputError(
                f"examples[{i}] is a (times, positions) pair; pass joint_names= (or robot=) to name its columns"
            )
        try:
            traj = Trajectory(example[0], example[1], joint_names)
        except InvalidInputError as err:
            raise InvalidInputError(f"examples[{i}]: {err}") from None
    else:
        raise InvalidInputError(
            f"examples[{i}] must be a Trajectory or a (times, positions) pair, got {type(example).__name__}"
        )
    if traj.n_samples < MIN_SAMPLES:
        raise InvalidInputError(
            f"examples[{i}] has {traj.n_samples} samples; an example needs at least {MIN_SAMPLES}"
        )
    return traj


def _check_examples(
    examples: Sequence[object], joint_names: Sequence[str] | None, robot: Robot | None
) -> list[Trajectory]:
    if isinstance(examples, Trajectory | str | bytes) or not isinstance(examples, Sequence):
        raise InvalidInputError(
            f"examples must be a list of Trajectory (one per example), got {type(examples).__name__}"
        )
    if not len(examples):
        raise InvalidInputError("examples is empty; a verb needs at least one example")
    if joint_names is None and robot is not None:
        joint_names = robot.joint_names
    trajs = [_as_example(i, e, joint_names) for i, e in enumerate(examples)]
    names = trajs[0].joint_names
    out = []
    for i, traj in enumerate(trajs):
        if traj.n_joints != len(names):
            raise InvalidInputError(
                f"examples[{i}] has {traj.n_joints} joints, examples[0] has {len(names)}; "
                "every example must have the same joints"
            )
        if traj.joint_names != names:
            missing = [n for n in names if n not in traj.joint_names]
            if missing:
                raise InvalidInputError(
                    f"examples[{i}] lacks joints {missing} of examples[0]; every example must have the same joints"
                )
            traj = traj.select(names)
        out.append(traj)
    if robot is not None:
        unknown = [n for n in names if n not in robot.joint_names]
        if unknown:
            raise InvalidInputError(
                f"examples[0] has joints {unknown} that robot {robot.name!r} does not have; "
                f"its joints are: {', '.join(robot.joint_names)}"
            )
    return out


def _check_adverbs(adverbs: ArrayLike, count: int) -> FloatArray:
    try:
        raw = np.asarray(adverbs)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(f"adverbs cannot be read as a numeric array: {err}") from None
    if raw.dtype.kind not in "iuf":
        raise InvalidInputError(f"adverbs must be real numbers, got an array of dtype {raw.dtype}")
    values = np.array(raw, dtype=float)
    if values.ndim == 1 and values.shape[0] == count:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != count or values.shape[1] < 1:
        raise InvalidInputError(
            f"adverbs must have shape (E, A) = ({count}, A), one row per example and one column per adverb; "
            f"got shape {values.shape} for {count} examples"
        )
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        i, k = (int(v) for v in bad[0])
        raise InvalidInputError(
            f"adverbs[{i}, {k}] (example {i}) is {values[i, k]!r}; adverbs must be finite"
        )
    return values


def _choice(value: object, valid: Sequence[str], field: str) -> str:
    if not isinstance(value, str) or value not in valid:
        raise InvalidInputError(f"{field} must be one of {', '.join(map(repr, valid))}; got {value!r}")
    return value


def _positive(value: object, field: str, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise InvalidInputError(f"{field} must be a finite number > 0, got {value!r}")
    return float(value)


def _optional_attr(module: str, name: str) -> object | None:
    """``module.name`` if the module exists and defines it, else None (other import errors propagate)."""
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as err:
        if err.name is not None and module.startswith(err.name):
            return None
        raise
    return getattr(mod, name, None)


# ----------------------------------------------------------------------------------------------------
# Verb
# ----------------------------------------------------------------------------------------------------
class Verb:
    """A fitted verb. Build it with :meth:`fit` or :meth:`load`; call :meth:`generate`."""

    def __init__(
        self,
        *,
        name: str,
        joint_names: Sequence[str],
        mode: str,
        kernel: str,
        grid: np.ndarray,
        center: FloatArray,
        scale: FloatArray,
        points: FloatArray,
        widths: FloatArray,
        coefficients: FloatArray,
        aligned: FloatArray,
        adverbs: FloatArray,
        report: FitReport,
        smoothing: float,
        settings: SegmentationSettings,
        chain: Sequence[str] | None,
        robot: Robot | None,
        robot_name: str | None,
    ) -> None:
        self.name = name
        self.joint_names = list(joint_names)
        self.mode = mode
        self.kernel = kernel
        self.grid = np.asarray(grid, dtype=int)
        self.center = np.asarray(center, dtype=float)
        self.scale = np.asarray(scale, dtype=float)
        self.points = np.asarray(points, dtype=float)
        self.widths = np.asarray(widths, dtype=float)
        self.coefficients = np.ascontiguousarray(coefficients, dtype=float)
        self.aligned_examples = np.asarray(aligned, dtype=float)
        self.adverbs = np.asarray(adverbs, dtype=float)
        self.report = report
        self.smoothing = float(smoothing)
        self.settings = settings
        self.chain = None if chain is None else list(chain)
        self.robot = robot
        self.robot_name = robot_name
        self._hull = _Hull(self.points)
        for array in (
            self.coefficients,
            self.points,
            self.widths,
            self.center,
            self.scale,
            self.aligned_examples,
        ):
            array.setflags(write=False)

    # -------------------------------------------------------------------------------- sizes
    @property
    def num_points(self) -> int:
        """NumPoints: samples of the keytime-aligned representation."""
        return int(self.grid[-1]) + 1

    @property
    def num_adverbs(self) -> int:
        return int(self.center.size)

    @property
    def num_keytimes(self) -> int:
        return int(self.grid.size)

    @property
    def num_examples(self) -> int:
        """Number of kept (encoded) examples."""
        return int(self.points.shape[0])

    @property
    def example_adverbs(self) -> FloatArray:
        """Adverbs (E, A) of the kept examples."""
        return self.adverbs[list(self.report.kept)]

    def __repr__(self) -> str:
        return (
            f"Verb({self.name!r}, {self.num_examples} examples, {self.num_adverbs} adverbs, "
            f"{len(self.joint_names)} joints, {self.num_keytimes} keytimes, mode={self.mode!r}, "
            f"kernel={self.kernel!r})"
        )

    # ---------------------------------------------------------------------------------- fit
    @classmethod
    def fit(
        cls,
        examples: Sequence[Trajectory],
        adverbs: ArrayLike,
        *,
        robot: Robot | None = None,
        chain: Sequence[str] | None = None,
        mode: str = "thesis",
        kernel: str = "gaussian",
        num_points: int = 1000,
        width: float | None = None,
        smoothing: float = 0.0,
        scale: str | ArrayLike = "range",
        segmentation: SegmentationSettings | None = None,
        keytimes: Sequence[Sequence[float]] | None = None,
        joint_names: Sequence[str] | None = None,
        name: str = "verb",
    ) -> Verb:
        """Encode ``examples`` (E trajectories) labelled by ``adverbs`` (E, A).

        ``robot`` gives the forward kinematics of the kinematic-centroid segmentation; ``chain``
        names the frames whose origins make the centroid (default: the examples' joints). Instead of
        segmenting, ``keytimes`` may give each example's keytime instants (s from its start, first
        and last sample included). ``joint_names`` names the columns of examples given as
        (times, positions) pairs (default: the robot's joints). ``num_points`` is NumPoints.

        ``width``: the Gaussian's width, or the B-spline's support radius, in scaled adverb units
        (default: from the data, see the module notes). ``smoothing`` is added to the diagonal of
        D (both modes; SciPy's ``smoothing`` in augmented mode): 0 interpolates the examples
        exactly, > 0 trades that for robustness to noisy examples. ``segmentation`` sets the peak
        finder (:class:`~kinesynth.synthesis.segmentation.SegmentationSettings`).
        Dropped examples are listed in ``verb.report`` and announced by a ``KinesynthWarning``.
        """
        mode = _choice(mode, MODES, "mode")
        kernel = _choice(kernel, KERNELS, "kernel")
        if isinstance(num_points, bool) or not isinstance(num_points, numbers.Integral) or num_points < 2:
            raise InvalidInputError(f"num_points must be an integer >= 2, got {num_points!r}")
        width = _positive(width, "width", allow_none=True)
        if isinstance(smoothing, bool) or not isinstance(smoothing, numbers.Real) or not smoothing >= 0:
            raise InvalidInputError(f"smoothing must be a number >= 0, got {smoothing!r}")
        settings = SegmentationSettings() if segmentation is None else segmentation
        if not isinstance(settings, SegmentationSettings):
            raise InvalidInputError(
                f"segmentation must be a SegmentationSettings, got {type(settings).__name__}"
            )
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(
                f"robot must be a kinesynth Robot (ks.load_robot), got {type(robot).__name__}"
            )
        trajs = _check_examples(examples, joint_names, robot)
        values = _check_adverbs(adverbs, len(trajs))
        names = trajs[0].joint_names

        # 1. keytimes and selection
        instants = cls._keytimes(trajs, robot, chain, settings, keytimes)
        selection = select_examples([len(k) for k in instants])
        kept = list(selection.kept)
        report = FitReport(
            kept=selection.kept,
            dropped=selection.dropped,
            keytime_counts=tuple(len(k) for k in instants),
            keytimes=tuple(tuple(float(t) for t in k) for k in instants),
            num_keytimes=selection.num_keytimes,
        )
        if report.dropped:
            warnings.warn(
                f"verb {name!r}: {len(report.dropped)} of {len(trajs)} examples dropped\n" + str(report),
                KinesynthWarning,
                stacklevel=2,
            )
        if len(kept) == 1:
            warnings.warn(
                f"verb {name!r}: only example {kept[0]} is kept ({selection.num_keytimes} keytimes); the others "
                "have different structures. A verb fitted on one example cannot generalise: every adverb value "
                "will give that example's motion",
                KinesynthWarning,
                stacklevel=2,
            )

        # 2. alignment (eq. 1)
        grid = keytime_grid(selection.num_keytimes, int(num_points))
        aligned = np.stack(
            [
                align(trajs[i].times - trajs[i].start_time, trajs[i].positions, np.asarray(instants[i]), grid)
                for i in kept
            ]
        )
        durations = np.diff(np.array([instants[i] for i in kept]), axis=1)

        # 3. adverb scaling
        kept_adverbs = values[kept]
        center = kept_adverbs.mean(axis=0)
        spread = cls._scale(scale, kept_adverbs)
        points = (kept_adverbs - center) / spread
        cls._check_distinct(points, kept, smoothing)

        # 4. encoding: one right-hand side for every time index, joint and segment duration
        rhs = np.concatenate([aligned.reshape(len(kept), -1), np.log(durations)], axis=1)
        widths = cls._widths(kernel, points, width)
        if mode == "thesis":
            coefficients = cls._fit_thesis(kernel, points, widths, rhs, smoothing)
        else:
            coefficients = cls._fit_augmented(kernel, points, widths, rhs, smoothing, kept)
        return cls(
            name=name,
            joint_names=names,
            mode=mode,
            kernel=kernel,
            grid=grid,
            center=center,
            scale=spread,
            points=points,
            widths=widths,
            coefficients=coefficients,
            aligned=aligned,
            adverbs=values,
            report=report,
            smoothing=float(smoothing),
            settings=settings,
            chain=chain,
            robot=robot,
            robot_name=None if robot is None else robot.name,
        )

    @staticmethod
    def _keytimes(
        trajs: list[Trajectory],
        robot: Robot | None,
        chain: Sequence[str] | None,
        settings: SegmentationSettings,
        given: Sequence[Sequence[float]] | None,
    ) -> list[FloatArray]:
        if given is not None:
            if len(given) != len(trajs):
                raise InvalidInputError(
                    f"keytimes must give one list per example ({len(trajs)}), got {len(given)}"
                )
            out = []
            for i, (times, traj) in enumerate(zip(given, trajs, strict=True)):
                k = np.asarray(times, dtype=float)
                if k.ndim != 1 or k.size < 2 or not np.all(np.diff(k) > 0):
                    raise InvalidInputError(
                        f"keytimes[{i}] (example {i}) must be >= 2 strictly increasing instants, got {list(k)}"
                    )
                if abs(k[0]) > 1e-9 or abs(k[-1] - traj.duration) > 1e-9:
                    raise InvalidInputError(
                        f"keytimes[{i}] (example {i}) must start at 0 and end at the example's duration "
                        f"{traj.duration!r} s, got {k[0]!r} .. {k[-1]!r}"
                    )
                k[0], k[-1] = 0.0, traj.duration
                out.append(k)
            return out
        if robot is None:
            raise InvalidInputError(
                "Verb.fit needs robot= for the kinematic-centroid segmentation (or keytimes= for each example)"
            )
        kinematics = _kinematics(robot, tuple(trajs[0].joint_names), None if chain is None else tuple(chain))
        indices = segment(kinematics, [(t.times, t.positions) for t in trajs], settings)
        return [t.times[idx] - t.start_time for t, idx in zip(trajs, indices, strict=True)]

    @staticmethod
    def _scale(scale: str | ArrayLike, adverbs: FloatArray) -> FloatArray:
        dims = adverbs.shape[1]
        if isinstance(scale, str):
            if scale == "none":
                return np.ones(dims)
            if scale == "range":
                spread = np.ptp(adverbs, axis=0)
                return np.where(spread > 0, spread, 1.0)
            raise InvalidInputError(
                f"scale must be 'range', 'none' or {dims} positive numbers; got {scale!r}"
            )
        values = np.asarray(scale, dtype=float)
        if values.shape != (dims,) or not np.all(np.isfinite(values) & (values > 0)):
            raise InvalidInputError(
                f"scale must be 'range', 'none' or {dims} positive numbers; got {scale!r}"
            )
        return values

    @staticmethod
    def _check_distinct(points: FloatArray, kept: list[int], smoothing: float) -> None:
        if smoothing > 0 or len(points) < 2:
            return
        d = _distances(points, points)
        np.fill_diagonal(d, np.inf)
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] < 1e-12:
            a, b = sorted((kept[i], kept[j]))
            raise InvalidInputError(
                f"examples {a} and {b} have the same adverbs; exact interpolation cannot pass through two "
                "different motions at one point (drop one, or use mode='augmented' with smoothing > 0)"
            )

    @staticmethod
    def _widths(kernel: str, points: FloatArray, width: float | None) -> FloatArray:
        count = len(points)
        if kernel == "gaussian":
            w = float(np.mean(_nearest_other(points))) if width is None else width
            return np.full(count, w)
        if kernel == "bspline":
            nearest = _nearest_other(points) if width is None else np.full(count, width / 2.0)
            return 2.0 * nearest
        return np.ones(count)

    @staticmethod
    def _solve(matrix: FloatArray, rhs: FloatArray, what: str) -> FloatArray:
        """``matrix⁻¹ rhs`` for a small square ``matrix`` and a wide ``rhs`` (thousands of columns).

        The inverse of the (E x E) matrix times ``rhs`` is one BLAS product, much faster here than
        a LAPACK solve with thousands of right-hand sides; it is accurate to about ``cond * eps``, and
        an ill-conditioned matrix (cond > 1e12) falls back to the pseudo-inverse with a warning.
        """
        condition = float(np.linalg.cond(matrix))
        if not np.isfinite(condition) or condition > 1e12:
            warnings.warn(
                f"the {what} matrix is singular or ill-conditioned (condition number {condition:.3g}); "
                "using the least-squares (pseudo-inverse) solution",
                KinesynthWarning,
                stacklevel=4,
            )
            return np.linalg.pinv(matrix) @ rhs
        return np.linalg.inv(matrix) @ rhs

    @classmethod
    def _fit_thesis(
        cls, kernel: str, points: FloatArray, widths: FloatArray, rhs: FloatArray, smoothing: float
    ) -> FloatArray:
        count = len(points)
        design = np.hstack([np.ones((count, 1)), points])  # A of eq. (3) / (8)
        # x[tt] of eq. (8) for every tt at once; the pseudo-inverse is the least-squares solution
        # (eq. 6) and the minimum-norm one when there are fewer examples than adverbs + 1
        linear = np.linalg.pinv(design) @ rhs
        residual = rhs - design @ linear  # B̄[tt] of eq. (10)
        gram = kernel_values(kernel, _distances(points, points), widths) + smoothing * np.eye(
            count
        )  # D, eq. (11)
        radial = cls._solve(gram, residual, "radial-basis (D)")  # r[tt] of eq. (12)
        return np.vstack([linear, radial])

    @classmethod
    def _fit_augmented(
        cls,
        kernel: str,
        points: FloatArray,
        widths: FloatArray,
        rhs: FloatArray,
        smoothing: float,
        kept: list[int],
    ) -> FloatArray:
        count, dims = points.shape
        if count < dims + 1:
            raise InvalidInputError(
                f"mode='augmented' needs at least {dims + 1} kept examples for a degree-1 polynomial in "
                f"{dims} adverbs; {count} kept (examples {kept}); use mode='thesis' or add examples"
            )
        if kernel in _SCIPY_KERNELS:
            # RBFInterpolator is linear in its data: fitted on the identity (the cardinal functions,
            # E right-hand sides) its coefficients times the data are those of a fit on the data,
            # without a LAPACK solve over thousands of right-hand sides.
            epsilon = 1.0 / widths[0] if kernel == "gaussian" else 1.0
            cardinal = RBFInterpolator(
                points,
                np.eye(count),
                kernel=_SCIPY_KERNELS[kernel],
                epsilon=epsilon,
                degree=1,
                smoothing=smoothing,
            )
            weights = cls._from_scipy(cardinal, count, dims)
            if weights is not None:
                probe = np.vstack([points, points.mean(axis=0) + 0.37 * np.ptp(points, axis=0) + 0.1])
                ours = _features(kernel, probe, points, widths) @ weights
                if np.allclose(ours, cardinal(probe), rtol=0.0, atol=1e-9):
                    return weights @ rhs
        # the B-spline kernel (not in SciPy), or SciPy's internals changed: the same augmented system
        gram = kernel_values(kernel, _distances(points, points), widths) + smoothing * np.eye(count)
        poly = np.hstack([np.ones((count, 1)), points])
        system = np.block([[gram, poly], [poly.T, np.zeros((dims + 1, dims + 1))]])
        solution = cls._solve(system, np.vstack([rhs, np.zeros((dims + 1, rhs.shape[1]))]), "augmented RBF")
        return np.vstack([solution[count:], solution[:count]])

    @staticmethod
    def _from_scipy(interpolator: RBFInterpolator, count: int, dims: int) -> FloatArray | None:
        """Our [linear; radial] coefficients from a fitted ``RBFInterpolator`` (degree 1), or None."""
        try:
            coeffs = np.asarray(interpolator._coeffs, dtype=float)
            shift = np.asarray(interpolator._shift, dtype=float)
            scale = np.asarray(interpolator._scale, dtype=float)
            powers = np.asarray(interpolator.powers)
        except AttributeError:
            return None
        if coeffs.shape[0] != count + dims + 1 or powers.shape != (dims + 1, dims):
            return None
        radial, poly = coeffs[:count], coeffs[count:]
        linear = np.zeros((dims + 1, coeffs.shape[1]))
        for row, power in zip(poly, powers, strict=True):
            if power.sum() == 0:
                linear[0] += row
            else:  # (z_k - shift_k) / scale_k
                k = int(np.flatnonzero(power)[0])
                linear[1 + k] += row / scale[k]
                linear[0] -= row * shift[k] / scale[k]
        return np.vstack([linear, radial])

    # ----------------------------------------------------------------------------- generate
    def _check_query(self, adverbs: ArrayLike, batch: bool) -> FloatArray:
        try:
            values = np.asarray(adverbs, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(f"adverbs must be real numbers, got {adverbs!r}") from None
        dims = self.num_adverbs
        if batch:
            if values.ndim == 1 and dims == 1:
                values = values[:, None]
            if values.ndim != 2 or values.shape[1] != dims:
                raise InvalidInputError(
                    f"adverbs must have shape (M, {dims}) for verb {self.name!r}, got {values.shape}"
                )
        else:
            if values.ndim == 0 and dims == 1:
                values = values[None]
            if values.ndim == 2 and values.shape[0] == 1:
                values = values[0]
            if values.shape != (dims,):
                raise InvalidInputError(
                    f"adverbs must have shape ({dims},) for verb {self.name!r} (one value per adverb), "
                    f"got {values.shape}"
                )
            values = values[None]
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            m, k = (int(v) for v in bad[0])
            raise InvalidInputError(f"adverbs[{m}, {k}] is {values[m, k]!r}; adverbs must be finite")
        return values

    def hull_distance(self, adverbs: ArrayLike) -> FloatArray:
        """Distance (M,) of adverb points (M, A) from the convex hull of the kept examples' adverbs,
        in units of the examples' spread (0 inside); see :meth:`nearest_in_hull`."""
        z = (self._check_query(adverbs, batch=True) - self.center) / self.scale
        return np.linalg.norm(z - self._hull.nearest(z), axis=1)

    def nearest_in_hull(self, adverbs: ArrayLike) -> FloatArray:
        """Nearest point (M, A), in adverb units, of the kept examples' convex hull to each adverb point."""
        z = (self._check_query(adverbs, batch=True) - self.center) / self.scale
        return self._hull.nearest(z) * self.scale + self.center

    def _warn(self, values: FloatArray) -> None:
        if self.num_examples == 1:
            warnings.warn(
                f"verb {self.name!r} was fitted on a single example (example {self.report.kept[0]}, "
                f"{self.num_keytimes} keytimes); it cannot generalise: every adverb value gives that "
                f"example's motion. Dropped: " + "; ".join(f"example {i}" for i, _ in self.report.dropped),
                KinesynthWarning,
                stacklevel=3,
            )
            return
        z = (values - self.center) / self.scale
        inside = self._hull.inside(z)
        if inside.all():
            return
        candidates = np.flatnonzero(~inside)
        if len(candidates) > 1 and self._hull.equations is not None:
            # the largest facet violation bounds the distance from below: measure that point only
            violation = (z[candidates] @ self._hull.normals + self._hull.offsets).max(axis=1)
            candidates = candidates[[int(np.argmax(violation))]]
        nearest = self._hull.nearest(z[candidates])
        distance = np.linalg.norm(z[candidates] - nearest, axis=1)
        outside = np.flatnonzero(distance > 1e-6)
        if outside.size:
            k = int(outside[np.argmax(distance[outside])])
            m = int(candidates[k])
            point = nearest[k] * self.scale + self.center
            offset = values[m] - point
            count = int((~inside).sum())
            which = "these adverbs lie" if len(values) == 1 else f"{count} of {len(values)} adverb points lie"
            warnings.warn(
                f"verb {self.name!r}: {which} outside the convex hull of the {self.num_examples} kept examples "
                f"(examples {list(self.report.kept)}); the farthest, {np.round(values[m], 6).tolist()}, is "
                f"{distance[k]:.3g} example spreads from the hull's nearest point {np.round(point, 6).tolist()} "
                f"(offset {np.round(offset, 6).tolist()} in adverb units): the motion is extrapolated",
                KinesynthWarning,
                stacklevel=3,
            )

    def evaluate(self, adverbs: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Eq. (15) at adverb points (M, A) or (A,): the keytime-aligned motions (M, NumPoints, n) and
        their keytime instants (M, NumKeyTimes) in seconds. No warning, no resampling."""
        dims = np.ndim(adverbs)
        values = self._check_query(adverbs, batch=dims == 2 or (dims == 1 and self.num_adverbs == 1))
        rows = self._rows(values)
        count, joints = self.num_points, len(self.joint_names)
        aligned = rows[:, : count * joints].reshape(len(values), count, joints)
        instants = np.concatenate(
            [np.zeros((len(values), 1)), np.cumsum(np.exp(rows[:, count * joints :]), axis=1)], axis=1
        )
        return aligned, instants

    def _rows(self, values: FloatArray) -> FloatArray:
        """Eq. (15) for every time index, joint and segment duration: (M, C)."""
        z = (values - self.center) / self.scale
        dims = self.num_adverbs
        radial = kernel_values(self.kernel, _distances(z, self.points), self.widths)
        c = self.coefficients
        return c[0] + z @ c[1 : dims + 1] + radial @ c[dims + 1 :]

    def _motion(self, row: FloatArray, rate_hz: float, duration: float | None) -> Trajectory:
        count, joints = self.num_points, len(self.joint_names)
        aligned = row[: count * joints].reshape(count, joints)
        durations = np.exp(row[count * joints :])
        if duration is not None:
            durations = durations * (duration / durations.sum())
        instants = np.concatenate([[0.0], np.cumsum(durations)])
        times = uniform_times(0.0, float(instants[-1]), rate_hz)
        index = np.interp(times, instants, self.grid.astype(float))
        low = np.minimum(index.astype(int), count - 2)
        frac = (index - low)[:, None]
        positions = (1.0 - frac) * aligned[low] + frac * aligned[low + 1]
        return Trajectory(times, positions, self.joint_names)

    def generate(
        self, adverbs: ArrayLike, rate_hz: float = 100.0, duration: float | None = None, project: bool = True
    ) -> Trajectory:
        """A new motion at ``adverbs`` (A,), sampled at ``rate_hz`` from t = 0.

        Its duration follows the adverbs (interpolated keytime instants) unless ``duration`` (s)
        is given, which scales every segment alike. ``project=True`` makes it feasible (joint
        limits, collisions) with the trajectory projection; ``project=False`` returns eq. (15) as is.
        """
        values = self._check_query(adverbs, batch=False)
        rate = check_rate(rate_hz)
        duration = _positive(duration, "duration", allow_none=True)
        self._warn(values)
        motion = self._motion(self._rows(values)[0], rate, duration)
        return self._project(motion) if project else motion

    def generate_many(
        self, adverbs: ArrayLike, rate_hz: float = 100.0, duration: float | None = None, project: bool = True
    ) -> list[Trajectory]:
        """:meth:`generate` at each row of ``adverbs`` (M, A): one matrix product per block of points."""
        values = self._check_query(adverbs, batch=True)
        rate = check_rate(rate_hz)
        duration = _positive(duration, "duration", allow_none=True)
        self._warn(values)
        out = []
        for start in range(0, len(values), BLOCK):
            rows = self._rows(values[start : start + BLOCK])
            out.extend(self._motion(row, rate, duration) for row in rows)
        return [self._project(m) for m in out] if project else out

    # ------------------------------------------------------------------------------ project
    def _projection_robot(self) -> Robot:
        if self.robot is None and self.robot_name in list_robots():
            self.robot = load_robot(self.robot_name)
        if self.robot is None:
            raise InvalidInputError(
                f"verb {self.name!r} has no robot to project onto; pass robot= to Verb.fit / Verb.load, "
                "or generate(..., project=False)"
            )
        return self.robot

    def _project(self, motion: Trajectory) -> Trajectory:
        """Make ``motion`` feasible: ``project_trajectory`` if available, else ``project_posture`` per sample."""
        robot = self._projection_robot()
        project_trajectory = _optional_attr("kinesynth.solvers.trajectory_projection", "project_trajectory")
        project_posture = _optional_attr("kinesynth.solvers.posture", "project_posture")
        if project_trajectory is None and project_posture is None:
            raise KinesynthError(
                "projection is unavailable: neither kinesynth.solvers.trajectory_projection.project_trajectory nor "
                "kinesynth.solvers.posture.project_posture exists in this installation; call "
                "generate(..., project=False) for the unprojected motion"
            )
        columns = [robot.joint_index(n) for n in self.joint_names]
        full = np.tile(robot.posture("neutral"), (motion.n_samples, 1))
        full[:, columns] = motion.positions
        if project_trajectory is not None:
            result = project_trajectory(
                robot, Trajectory(motion.times, full, robot.joint_names), margin=PROJECTION_MARGIN
            )
            status = getattr(result, "status", "solved")
            if status != "solved":
                warnings.warn(
                    f"verb {self.name!r}: the trajectory projection ended with status {status!r}",
                    KinesynthWarning,
                    stacklevel=3,
                )
            projected = result.trajectory.select(robot.joint_names).positions
            return Trajectory(result.trajectory.times, projected[:, columns], self.joint_names)
        results = [project_posture(robot, q, margin=PROJECTION_MARGIN) for q in full]
        unsolved = [k for k, r in enumerate(results) if getattr(r, "status", "solved") != "solved"]
        if unsolved:
            warnings.warn(
                f"verb {self.name!r}: the posture projection did not solve {len(unsolved)} of {len(results)} "
                f"samples (first: sample {unsolved[0]}, status {results[unsolved[0]].status!r})",
                KinesynthWarning,
                stacklevel=3,
            )
        projected = np.array([r.q for r in results])
        return Trajectory(motion.times, projected[:, columns], self.joint_names)

    # ------------------------------------------------------------------------------ persist
    def save(self, path: PathLike) -> None:
        """Write the fitted verb to one NPZ file (arrays + a JSON header, no pickle), atomically."""
        meta = {
            "format": FILE_FORMAT,
            "version": FILE_VERSION,
            "name": self.name,
            "joint_names": self.joint_names,
            "mode": self.mode,
            "kernel": self.kernel,
            "smoothing": self.smoothing,
            "robot": self.robot_name,
            "chain": self.chain,
            "segmentation": self.settings.to_dict(),
            "report": {
                "kept": list(self.report.kept),
                "dropped": [[i, reason] for i, reason in self.report.dropped],
                "keytime_counts": list(self.report.keytime_counts),
                "keytimes": [list(k) for k in self.report.keytimes],
                "num_keytimes": self.report.num_keytimes,
            },
        }
        arrays = {
            "meta": np.array(json.dumps(meta)),
            "grid": self.grid,
            "center": self.center,
            "scale": self.scale,
            "points": self.points,
            "widths": self.widths,
            "coefficients": self.coefficients,
            "aligned": self.aligned_examples,
            "adverbs": self.adverbs,
        }
        atomic_write(Path(path), lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path: PathLike, robot: Robot | None = None) -> Verb:
        """Read a verb written by :meth:`save`. ``robot`` is only needed for ``project=True`` (a
        built-in robot named in the file is loaded when needed)."""
        file = Path(path)
        if not file.is_file():
            raise VerbFileError(f"{file}: no such file")
        try:
            with np.load(file, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (ValueError, OSError, EOFError) as err:
            raise VerbFileError(f"{file}: not a verb file (NPZ archive): {err}") from None
        needed = ("meta", "grid", "center", "scale", "points", "widths", "coefficients", "aligned", "adverbs")
        missing = [key for key in needed if key not in arrays]
        if missing:
            raise VerbFileError(f"{file}: missing array(s) {missing}")
        try:
            meta = json.loads(str(arrays["meta"]))
        except json.JSONDecodeError as err:
            raise VerbFileError(f"{file}: header is not valid JSON: {err}") from None
        if (
            not isinstance(meta, dict)
            or meta.get("format") != FILE_FORMAT
            or meta.get("version") != FILE_VERSION
        ):
            raise VerbFileError(f"{file}: not a {FILE_FORMAT} version {FILE_VERSION} file")
        try:
            report_meta = meta["report"]
            report = FitReport(
                kept=tuple(int(i) for i in report_meta["kept"]),
                dropped=tuple((int(i), str(r)) for i, r in report_meta["dropped"]),
                keytime_counts=tuple(int(c) for c in report_meta["keytime_counts"]),
                keytimes=tuple(tuple(float(t) for t in k) for k in report_meta["keytimes"]),
                num_keytimes=int(report_meta["num_keytimes"]),
            )
            mode = _choice(meta["mode"], MODES, "mode")
            kernel = _choice(meta["kernel"], KERNELS, "kernel")
            verb = cls(
                name=str(meta["name"]),
                joint_names=[str(n) for n in meta["joint_names"]],
                mode=mode,
                kernel=kernel,
                grid=arrays["grid"],
                center=arrays["center"],
                scale=arrays["scale"],
                points=arrays["points"],
                widths=arrays["widths"],
                coefficients=arrays["coefficients"],
                aligned=arrays["aligned"],
                adverbs=arrays["adverbs"],
                report=report,
                smoothing=float(meta["smoothing"]),
                settings=SegmentationSettings(**meta["segmentation"]),
                chain=meta["chain"],
                robot=robot,
                robot_name=meta["robot"] if robot is None else robot.name,
            )
        except (KeyError, TypeError, ValueError, InvalidInputError) as err:
            raise VerbFileError(f"{file}: invalid verb file: {err}") from None
        count = verb.num_examples
        expected = (
            verb.num_adverbs + 1 + count,
            verb.num_points * len(verb.joint_names) + verb.num_keytimes - 1,
        )
        if verb.coefficients.shape != expected or verb.points.shape != (count, verb.num_adverbs):
            raise VerbFileError(f"{file}: inconsistent array shapes (coefficients {verb.coefficients.shape})")
        return verb


@functools.lru_cache(maxsize=32)
def _kinematics(robot: Robot, joint_names: tuple[str, ...], chain: tuple[str, ...] | None) -> ChainKinematics:
    """One batched forward-kinematics model per robot, joint set and chain (built once: it is checked
    against Pinocchio on construction)."""
    return ChainKinematics(robot, joint_names, chain)


def _features(kernel: str, z: FloatArray, points: FloatArray, widths: FloatArray) -> FloatArray:
    """Rows ``[1, z, D(z)]`` (M, 1 + A + E): the A of eq. (13) and the D of eq. (14) side by side."""
    radial = kernel_values(kernel, _distances(z, points), widths)
    return np.hstack([np.ones((len(z), 1)), z, radial])
