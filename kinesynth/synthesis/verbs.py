"""Verbs and adverbs: motion generation from examples (thesis ch. III; Rose, Bodenheimer & Cohen 1998).

A *verb* is a set of example motions of one kind, each labelled by its *adverbs* (numbers that
parameterise the motion: a target's range, elevation and azimuth...). ``Verb.fit`` encodes them;
``verb.generate(adverbs)`` makes a new motion of that kind for any adverb values.

Encoding (``Verb.fit``)
    1. Segmentation and keytime correspondence (:mod:`kinesynth.synthesis.segmentation`,
       :mod:`kinesynth.synthesis.alignment`): keytimes from the kinematic centroid computed by forward
       kinematics on ``robot``. ``alignment="matched"`` (default) matches the centroid maxima across
       the examples and keeps every example that can be registered (a spurious maximum is left out of
       the keytime set); ``alignment="thesis"`` keeps the largest group of examples with the same
       number of keytimes. Every example left out is reported in ``verb.report`` with the reason.
    2. Alignment: each kept example is resampled piecewise-linearly so its keytimes land on the
       indices of eq. (1); ``num_points`` is the thesis' NumPoints.
    3. Per time index ``tt`` the aligned postures of the E kept examples form ``B[tt]`` (E x NumDOF).
       All time indices, joints and segment durations are one right-hand side ``B`` (E x C): the
       :class:`~kinesynth.synthesis.kernels.RadialBasisRegressor` fits eq. (8) and eq. (11-12)
       (``mode="thesis"``) or the augmented system (``mode="augmented"``) once for all of them.
    4. The keytime instants are encoded the same way (as the logarithms of the segment durations,
       so interpolated durations stay positive): the timing of a generated motion follows its adverbs.

Generation (``verb.generate``)
    Eq. (15), ``B[tt] = D r[tt] + A a[tt]``, for every ``tt`` at once (one matrix product), then the
    timing is restored from the interpolated keytime instants and the motion resampled at
    ``rate_hz`` by point-wise linear interpolation ("Resampling of the new motion"). Adverbs outside
    the convex hull of the kept examples (:mod:`kinesynth.synthesis.hull`) raise a
    ``KinesynthWarning`` that says how far outside they are. With ``project=True`` the motion is made
    feasible (joint limits, collisions) by the trajectory projection of :mod:`kinesynth.solvers`.

Self-check (``verb.report``)
    After fitting, the verb is evaluated at every example's adverbs, kept or dropped, and compared with
    that example at its own sample times: ``report.example_rms``, ``example_max_error`` and
    ``duration_error``; a ``KinesynthWarning`` names every example whose RMS exceeds ``tolerance``.

Adverb scaling and kernels: see :mod:`kinesynth.synthesis.kernels` (``scale=``, ``kernel=``,
``width=``, ``smoothing=``). With fewer examples than adverbs + 1 the minimum-norm solution is taken;
centring makes it the examples' mean motion.

Defaults ``kernel="thin_plate"``, ``mode="augmented"``, chosen by the RMS against the true motion at
held-out adverbs inside the hull (``benchmarks/adverbs.py``): on five synthetic families
(:mod:`kinesynth.synthesis.families`, three robots, every example kept) the thin plate's RMS is about half
the Gaussian's and the B-spline's in either mode (0.0025-0.0026 rad mean against 0.0050-0.0055), and in
leave-one-out on a 27-reach design of the simulated teacher it is lower too (0.008 rad mean inside the
hull against 0.012 for the thesis' Gaussian). Its two modes are within 5 % of each other there; the
augmented one is taken because it is the well-posed form for the thin plate, which is only conditionally
positive definite: in the thesis' two steps its D has a zero diagonal and zero entries at unit distance,
so D can be singular (three equally spaced examples of one adverb). The thesis' own combination
(``mode="thesis", kernel="gaussian"``) reproduces its tables.

Files: :meth:`Verb.save` and :meth:`Verb.load` use :mod:`kinesynth.synthesis.verb_file`.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.errors import InvalidInputError, KinesynthWarning
from kinesynth.robots import Robot, list_robots, load_robot
from kinesynth.solvers.trajectory_projection import project_motion
from kinesynth.synthesis.alignment import ALIGNMENTS, Peaks, align_examples
from kinesynth.synthesis.hull import PointHull
from kinesynth.synthesis.kernels import KERNELS, MODES, RadialBasisRegressor, coincident_pair
from kinesynth.synthesis.segmentation import (
    ChainKinematics,
    SegmentationSettings,
    align,
    keytime_grid,
    segment_peaks,
)
from kinesynth.synthesis.verb_file import (
    FILE_FORMAT,
    FILE_VERSION,
    VerbFileError,
    read_verb_file,
    write_verb_file,
)
from kinesynth.trajectory import MAX_SAMPLES, FloatArray, PathLike, Trajectory, uniform_times
from kinesynth.validation import (
    as_float_array,
    check_array,
    check_bool,
    check_choice,
    check_count,
    check_finite,
    check_names,
    check_nonnegative,
    check_positive,
    describe,
)

__all__ = ["ALIGNMENTS", "KERNELS", "MAX_NUM_POINTS", "MODES", "FitReport", "Verb", "VerbFileError"]

#: fewest samples an example may have
MIN_SAMPLES = 4
#: most samples of the keytime-aligned representation (the thesis used 1000)
MAX_NUM_POINTS = 100_000
#: clearance (m) passed to the projection when ``project=True``
PROJECTION_MARGIN = 0.01
#: adverb points per block in ``generate_many`` (bounds the memory of one matrix product)
BLOCK = 256


@dataclass(frozen=True)
class FitReport:
    """What ``Verb.fit`` did with each example, and how well the verb reproduces each one.

    The reproduction figures are exact for the stated measure: the verb is evaluated at each example's
    adverbs (eq. 15, timing restored, no projection) at that example's own sample times (held at its last
    posture past the generated motion's end) and compared with the example sample by sample.
    """

    kept: tuple[int, ...]  #: indices of the examples encoded
    dropped: tuple[tuple[int, str], ...]  #: (index, reason) of every example left out
    keytime_counts: tuple[int, ...]  #: number of keytimes the segmentation found in each example
    keytimes: tuple[
        tuple[float, ...], ...
    ]  #: keytime instants (s from the start): kept examples' shared ones
    num_keytimes: int  #: keytimes of the kept examples
    alignment: str = "thesis"  #: how the keytimes were put in correspondence (kinesynth.synthesis.alignment)
    reference: int | None = None  #: the reference example of the matched alignment
    mismatch: tuple[float | None, ...] = ()  #: per example: largest unmatched relative prominence (matched)
    example_rms: tuple[float, ...] = ()  #: per example: RMS (rad) of the verb at its adverbs against it
    example_max_error: tuple[float, ...] = ()  #: per example: largest absolute joint error (rad)
    duration_error: tuple[float, ...] = ()  #: per example: generated minus recorded duration (s)
    tolerance: float = 1e-3  #: RMS (rad) above which an example counts as not reproduced

    @property
    def not_reproduced(self) -> tuple[int, ...]:
        """Examples whose RMS exceeds ``tolerance``."""
        return tuple(i for i, rms in enumerate(self.example_rms) if not rms <= self.tolerance)

    def __str__(self) -> str:
        lines = [
            f"kept {len(self.kept)} of {len(self.keytime_counts)} examples {list(self.kept)} "
            f"({self.num_keytimes} keytimes each, alignment {self.alignment!r}"
            + (f", reference example {self.reference})" if self.reference is not None else ")")
        ]
        lines += [f"dropped example {i}: {reason}" for i, reason in self.dropped]
        for i, rms in enumerate(self.example_rms):
            state = "kept" if i in self.kept else "dropped"
            lines.append(
                f"example {i} ({state}): RMS {rms:.3g} rad, max {self.example_max_error[i]:.3g} rad, "
                f"duration {self.duration_error[i]:+.4f} s at its adverbs"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready lists (the verb file's ``report`` header field)."""
        return {
            "kept": list(self.kept),
            "dropped": [[i, reason] for i, reason in self.dropped],
            "keytime_counts": list(self.keytime_counts),
            "keytimes": [list(k) for k in self.keytimes],
            "num_keytimes": self.num_keytimes,
            "alignment": self.alignment,
            "reference": self.reference,
            "mismatch": list(self.mismatch),
            "example_rms": list(self.example_rms),
            "example_max_error": list(self.example_max_error),
            "duration_error": list(self.duration_error),
            "tolerance": self.tolerance,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FitReport:
        """The inverse of :meth:`to_dict` (``KeyError``, ``TypeError``, ``ValueError`` on bad content);
        the fields after ``num_keytimes`` take their defaults when absent (files of earlier versions)."""
        reference = data.get("reference")
        return cls(
            kept=tuple(int(i) for i in data["kept"]),
            dropped=tuple((int(i), str(r)) for i, r in data["dropped"]),
            keytime_counts=tuple(int(c) for c in data["keytime_counts"]),
            keytimes=tuple(tuple(float(t) for t in k) for k in data["keytimes"]),
            num_keytimes=int(data["num_keytimes"]),
            alignment=check_choice(data.get("alignment", "thesis"), "report alignment", ALIGNMENTS),
            reference=None if reference is None else int(reference),
            mismatch=tuple(None if m is None else float(m) for m in data.get("mismatch", ())),
            example_rms=tuple(float(v) for v in data.get("example_rms", ())),
            example_max_error=tuple(float(v) for v in data.get("example_max_error", ())),
            duration_error=tuple(float(v) for v in data.get("duration_error", ())),
            tolerance=float(data.get("tolerance", 1e-3)),
        )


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
    if joint_names is not None:
        joint_names = check_names(joint_names, "joint_names", allow_empty=False)
    elif robot is not None:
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
    values = as_float_array(adverbs, "adverbs")
    if values.ndim == 1 and values.shape[0] == count:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != count or values.shape[1] < 1:
        raise InvalidInputError(
            f"adverbs must have shape (E, A) = ({count}, A), one row per example and one column per adverb; "
            f"got shape {values.shape} for {count} examples"
        )
    check_finite(values, "adverbs", context=lambda index: f"example {index[0]}")
    return values


def _check_keytimes(given: object, trajs: list[Trajectory]) -> list[FloatArray]:
    """Keytime instants given per example: >= 2 strictly increasing, from 0 to the example's duration."""
    if isinstance(given, str | bytes) or not isinstance(given, Sequence):
        raise InvalidInputError(
            f"keytimes must be a list with one list of instants per example, got {describe(given)}"
        )
    if len(given) != len(trajs):
        raise InvalidInputError(f"keytimes must give one list per example ({len(trajs)}), got {len(given)}")
    out = []
    for i, (times, traj) in enumerate(zip(given, trajs, strict=True)):
        k = check_array(times, f"keytimes[{i}]", shape=(None,))
        if k.size < 2 or not np.all(np.diff(k) > 0):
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


def _check_robot(robot: object) -> Robot | None:
    if robot is not None and not isinstance(robot, Robot):
        raise InvalidInputError(
            f"robot must be a kinesynth Robot (ks.load_robot), got {type(robot).__name__}"
        )
    return robot


def _check_name(name: object) -> str:
    if not isinstance(name, str):
        raise InvalidInputError(f"name must be a string, got {type(name).__name__} {describe(name)}")
    return name


@functools.lru_cache(maxsize=32)
def _kinematics(robot: Robot, joint_names: tuple[str, ...], chain: tuple[str, ...] | None) -> ChainKinematics:
    """One batched forward-kinematics model per robot, joint set and chain (built once: it is checked
    against Pinocchio on construction)."""
    return ChainKinematics(robot, joint_names, chain)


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
        regressor: RadialBasisRegressor,
        grid: np.ndarray,
        aligned: FloatArray,
        adverbs: FloatArray,
        report: FitReport,
        settings: SegmentationSettings,
        chain: Sequence[str] | None,
        robot: Robot | None,
        robot_name: str | None,
    ) -> None:
        self.name = name
        self.joint_names = list(joint_names)
        self.regressor = regressor
        self.grid = np.asarray(grid, dtype=int)
        self.aligned_examples = np.asarray(aligned, dtype=float)
        self.adverbs = np.asarray(adverbs, dtype=float)
        self.report = report
        self.settings = settings
        self.chain = None if chain is None else list(chain)
        self.robot = robot
        self.robot_name = robot_name
        self._hull = PointHull(regressor.points_)
        self.aligned_examples.setflags(write=False)

    # ------------------------------------------------------------------------- the regressor
    @property
    def mode(self) -> str:
        return str(self.regressor.mode)

    @property
    def kernel(self) -> str:
        return str(self.regressor.kernel)

    @property
    def smoothing(self) -> float:
        return float(self.regressor.smoothing)

    @property
    def center(self) -> FloatArray:
        """Adverb centre (A,): the kept examples' mean."""
        return self.regressor.center_

    @property
    def scale(self) -> FloatArray:
        """Adverb scale (A,): scaled adverbs are ``(adverbs - center) / scale``."""
        return self.regressor.scale_

    @property
    def points(self) -> FloatArray:
        """Scaled adverbs (E, A) of the kept examples."""
        return self.regressor.points_

    @property
    def widths(self) -> FloatArray:
        """Each kept example's kernel parameter (E,)."""
        return self.regressor.widths_

    @property
    def coefficients(self) -> FloatArray:
        """Rows ``[x; r]`` (1 + A + E, C) of eq. (15)."""
        return self.regressor.coefficients_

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
        mode: str = "augmented",
        kernel: str = "thin_plate",
        num_points: int = 1000,
        width: float | None = None,
        smoothing: float = 0.0,
        scale: str | ArrayLike = "range",
        segmentation: SegmentationSettings | None = None,
        keytimes: Sequence[Sequence[float]] | None = None,
        joint_names: Sequence[str] | None = None,
        name: str = "verb",
        alignment: str = "matched",
        tolerance: float = 1e-3,
    ) -> Verb:
        """Encode ``examples`` (E trajectories) labelled by ``adverbs`` (E, A).

        ``robot`` gives the forward kinematics of the kinematic-centroid segmentation; ``chain``
        names the frames whose origins make the centroid (default: the examples' joints). Instead of
        segmenting, ``keytimes`` may give each example's keytime instants (s from its start, first
        and last sample included). ``joint_names`` names the columns of examples given as
        (times, positions) pairs (default: the robot's joints). ``num_points`` is NumPoints
        (at most ``MAX_NUM_POINTS``).

        ``width``: the Gaussian's width, or the B-spline's support radius, in scaled adverb units
        (default: from the data, see :mod:`kinesynth.synthesis.kernels`). ``smoothing`` is added to
        the diagonal of D (both modes): 0 interpolates the examples exactly, > 0 trades that for
        robustness to noisy examples. ``segmentation`` sets the peak finder
        (:class:`~kinesynth.synthesis.segmentation.SegmentationSettings`).
        Dropped examples are listed in ``verb.report`` and announced by a ``KinesynthWarning``.

        ``alignment``: ``"matched"`` (default) matches centroid maxima across the examples and keeps every
        example that can be registered; ``"thesis"`` keeps the largest group with equal keytime counts
        (:mod:`kinesynth.synthesis.alignment`). With ``keytimes=`` the given keytimes are the
        correspondence (examples with equal counts are kept). After fitting the verb is evaluated at every
        example's adverbs; ``verb.report`` gives the RMS at each example and a ``KinesynthWarning`` names
        every example whose RMS exceeds ``tolerance`` (rad).
        """
        name = _check_name(name)
        alignment = check_choice(alignment, "alignment", ALIGNMENTS)
        tolerance = check_positive(tolerance, "tolerance", unit="rad")
        regressor = RadialBasisRegressor(
            kernel=check_choice(kernel, "kernel", KERNELS),
            mode=check_choice(mode, "mode", MODES),
            width=None if width is None else check_positive(width, "width"),
            smoothing=check_nonnegative(smoothing, "smoothing"),
            scale=scale,
        )
        num_points = check_count(
            num_points,
            "num_points",
            minimum=2,
            maximum=MAX_NUM_POINTS,
            advice="the aligned representation needs no more samples than the examples have; the thesis used 1000",
        )
        settings = SegmentationSettings() if segmentation is None else segmentation
        if not isinstance(settings, SegmentationSettings):
            raise InvalidInputError(
                f"segmentation must be a SegmentationSettings, got {type(settings).__name__}"
            )
        robot = _check_robot(robot)
        if chain is not None:
            chain = list(check_names(chain, "chain", allow_empty=False))
        trajs = _check_examples(examples, joint_names, robot)
        values = _check_adverbs(adverbs, len(trajs))

        # 1. keytimes and their correspondence across the examples
        if keytimes is not None:  # the user's correspondence: examples with equal keytime counts
            given = _check_keytimes(keytimes, trajs)
            peaks = [Peaks(k, np.ones(len(k) - 2)) for k in given]
            registration = align_examples(peaks, "thesis")
        else:
            peaks = cls._segment(trajs, robot, chain, settings)
            registration = align_examples(peaks, alignment)
        kept = list(registration.kept)
        instants = registration.keytimes
        report = FitReport(
            kept=registration.kept,
            dropped=registration.dropped,
            keytime_counts=tuple(len(p.instants) for p in peaks),
            keytimes=tuple(tuple(float(t) for t in k) for k in instants),
            num_keytimes=registration.num_keytimes,
            alignment="thesis" if keytimes is not None else alignment,
            reference=registration.reference,
            mismatch=tuple(None if not np.isfinite(m) else float(m) for m in registration.mismatch),
            tolerance=tolerance,
        )
        cls._warn_dropped(name, report, len(trajs))

        # 2. alignment (eq. 1)
        grid = keytime_grid(registration.num_keytimes, num_points)
        aligned = np.stack(
            [
                align(trajs[i].times - trajs[i].start_time, trajs[i].positions, np.asarray(instants[i]), grid)
                for i in kept
            ]
        )
        durations = np.diff(np.array([instants[i] for i in kept]), axis=1)

        # 3. encoding: one right-hand side for every time index, joint and segment duration
        cls._check_distinct(values[kept], kept, regressor)
        rhs = np.concatenate([aligned.reshape(len(kept), -1), np.log(durations)], axis=1)
        try:
            regressor.fit(values[kept], rhs)
        except InvalidInputError as err:
            raise InvalidInputError(f"verb {name!r} (kept examples {kept}): {err}") from None
        verb = cls(
            name=name,
            joint_names=trajs[0].joint_names,
            regressor=regressor,
            grid=grid,
            aligned=aligned,
            adverbs=values,
            report=report,
            settings=settings,
            chain=chain,
            robot=robot,
            robot_name=None if robot is None else robot.name,
        )
        verb._self_check(trajs)
        return verb

    def _self_check(self, trajs: list[Trajectory]) -> None:
        """Evaluate the verb at every example's adverbs (kept or dropped), record the figures in the
        report, and warn about every example not reproduced within the report's tolerance."""
        rows = self._rows(self.adverbs)
        count, joints = self.num_points, len(self.joint_names)
        rms, worst, duration = [], [], []
        for row, traj in zip(rows, trajs, strict=True):
            instants = np.concatenate([[0.0], np.cumsum(np.exp(row[count * joints :]))])
            times = np.minimum(traj.times - traj.start_time, instants[-1])
            error = (
                self._sample(row[: count * joints].reshape(count, joints), instants, times) - traj.positions
            )
            rms.append(float(np.sqrt(np.mean(error**2))))
            worst.append(float(np.abs(error).max()))
            duration.append(float(instants[-1] - traj.duration))
        self.report = replace(
            self.report,
            example_rms=tuple(rms),
            example_max_error=tuple(worst),
            duration_error=tuple(duration),
        )
        missed = self.report.not_reproduced
        if missed:
            details = "; ".join(
                f"example {i} ({'kept' if i in self.report.kept else 'dropped'}): RMS {rms[i]:.3g} rad, "
                f"max {worst[i]:.3g} rad, duration {duration[i]:+.3f} s"
                for i in missed
            )
            warnings.warn(
                f"verb {self.name!r} does not reproduce {len(missed)} of {len(trajs)} examples within "
                f"{self.report.tolerance:g} rad RMS at their own adverbs: {details}",
                KinesynthWarning,
                stacklevel=3,
            )

    @staticmethod
    def _segment(
        trajs: list[Trajectory],
        robot: Robot | None,
        chain: Sequence[str] | None,
        settings: SegmentationSettings,
    ) -> list[Peaks]:
        if robot is None:
            raise InvalidInputError(
                "Verb.fit needs robot= for the kinematic-centroid segmentation (or keytimes= for each example)"
            )
        kinematics = _kinematics(robot, tuple(trajs[0].joint_names), None if chain is None else tuple(chain))
        found = segment_peaks(kinematics, [(t.times, t.positions) for t in trajs], settings)
        return [
            Peaks(t.times[f.indices] - t.start_time, f.prominences) for t, f in zip(trajs, found, strict=True)
        ]

    @staticmethod
    def _warn_dropped(name: str, report: FitReport, count: int) -> None:
        if report.dropped:
            warnings.warn(
                f"verb {name!r}: {len(report.dropped)} of {count} examples dropped\n" + str(report),
                KinesynthWarning,
                stacklevel=3,
            )
        if len(report.kept) == 1:
            warnings.warn(
                f"verb {name!r}: only example {report.kept[0]} is kept ({report.num_keytimes} keytimes); the "
                "others have different structures. A verb fitted on one example cannot generalise: every adverb "
                "value will give that example's motion",
                KinesynthWarning,
                stacklevel=3,
            )

    @staticmethod
    def _check_distinct(adverbs: FloatArray, kept: list[int], regressor: RadialBasisRegressor) -> None:
        if regressor.smoothing > 0:
            return
        pair = coincident_pair(adverbs)
        if pair is not None:
            a, b = kept[pair[0]], kept[pair[1]]
            raise InvalidInputError(
                f"examples {a} and {b} have the same adverbs; exact interpolation cannot pass through two "
                "different motions at one point (drop one, or use mode='augmented' with smoothing > 0)"
            )

    # ----------------------------------------------------------------------------- generate
    def _check_query(self, adverbs: ArrayLike, batch: bool) -> FloatArray:
        values = as_float_array(adverbs, "adverbs")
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

    def _scaled(self, values: FloatArray) -> FloatArray:
        return (values - self.center) / self.scale

    def hull_distance(self, adverbs: ArrayLike) -> FloatArray:
        """Distance (M,) of adverb points (M, A) from the convex hull of the kept examples' adverbs,
        in units of the examples' spread (0 inside); see :meth:`nearest_in_hull`."""
        return self._hull.distance(self._scaled(self._check_query(adverbs, batch=True)))

    def nearest_in_hull(self, adverbs: ArrayLike) -> FloatArray:
        """Nearest point (M, A), in adverb units, of the kept examples' convex hull to each adverb point."""
        z = self._scaled(self._check_query(adverbs, batch=True))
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
        outside = self._hull.farthest_outside(self._scaled(values))
        if outside is None:
            return
        m = outside.index
        point = outside.nearest * self.scale + self.center
        offset = values[m] - point
        which = (
            "these adverbs lie" if len(values) == 1 else f"{outside.count} of {len(values)} adverb points lie"
        )
        warnings.warn(
            f"verb {self.name!r}: {which} outside the convex hull of the {self.num_examples} kept examples "
            f"(examples {list(self.report.kept)}); the farthest, {np.round(values[m], 6).tolist()}, is "
            f"{outside.distance:.3g} example spreads from the hull's nearest point {np.round(point, 6).tolist()} "
            f"(offset {np.round(offset, 6).tolist()} in adverb units): the motion is extrapolated",
            KinesynthWarning,
            stacklevel=3,
        )

    def _rows(self, values: FloatArray) -> FloatArray:
        """Eq. (15) for every time index, joint and segment duration: (M, C)."""
        with np.errstate(over="ignore", invalid="ignore"):
            rows = self.regressor.predict_scaled(self._scaled(values))
        bad = ~np.all(np.isfinite(rows), axis=1)
        if bad.any():
            m = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(
                f"verb {self.name!r}: adverbs {values[m].tolist()} are so far outside the examples' hull "
                f"({float(self._hull.distance(self._scaled(values[m : m + 1]))[0]):.3g} example spreads) that "
                "eq. (15) overflows; ask for adverbs near the examples"
            )
        return rows

    def evaluate(self, adverbs: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Eq. (15) at adverb points (M, A) or (A,): the keytime-aligned motions (M, NumPoints, n) and
        their keytime instants (M, NumKeyTimes) in seconds. No warning, no resampling."""
        dims = np.ndim(adverbs)
        values = self._check_query(adverbs, batch=dims == 2 or (dims == 1 and self.num_adverbs == 1))
        rows = self._rows(values)
        count, joints = self.num_points, len(self.joint_names)
        aligned = rows[:, : count * joints].reshape(len(values), count, joints)
        with np.errstate(over="ignore"):
            durations = np.exp(rows[:, count * joints :])
        instants = np.concatenate([np.zeros((len(values), 1)), np.cumsum(durations, axis=1)], axis=1)
        return aligned, instants

    def _motion(
        self, row: FloatArray, rate_hz: float, duration: float | None, values: FloatArray
    ) -> Trajectory:
        count, joints = self.num_points, len(self.joint_names)
        aligned = row[: count * joints].reshape(count, joints)
        with np.errstate(over="ignore"):
            durations = np.exp(row[count * joints :])
        total = float(durations.sum())
        if duration is not None and np.isfinite(total):
            durations = durations * (duration / total)
            total = duration
        if not np.isfinite(total) or total * rate_hz + 2 > MAX_SAMPLES:
            examples = np.exp(self._example_log_durations()).sum(axis=1)
            raise InvalidInputError(
                f"verb {self.name!r}: adverbs {values.tolist()} give a motion of {total:.4g} s, which at "
                f"rate_hz={rate_hz:g} is more than the {MAX_SAMPLES:,} samples allowed (the examples last "
                f"{examples.min():.3g} to {examples.max():.3g} s); ask for adverbs near the examples, pass "
                "duration=, or lower rate_hz"
            )
        instants = np.concatenate([[0.0], np.cumsum(durations)])
        times = uniform_times(0.0, float(instants[-1]), rate_hz)
        return Trajectory(times, self._sample(aligned, instants, times), self.joint_names)

    def _sample(self, aligned: FloatArray, instants: FloatArray, times: FloatArray) -> FloatArray:
        """Positions at ``times`` of a keytime-aligned motion whose keytimes fall at ``instants`` (s):
        the timing restored piecewise-linearly, positions interpolated linearly between grid points."""
        index = np.interp(times, instants, self.grid.astype(float))
        low = np.minimum(index.astype(int), self.num_points - 2)
        frac = (index - low)[:, None]
        return (1.0 - frac) * aligned[low] + frac * aligned[low + 1]

    def _example_log_durations(self) -> FloatArray:
        return np.log(np.diff(np.array([self.report.keytimes[i] for i in self.report.kept]), axis=1))

    def _generation_options(
        self, rate_hz: object, duration: object, project: object
    ) -> tuple[float, float | None, bool]:
        rate = check_positive(rate_hz, "rate_hz", unit="Hz")
        length = None if duration is None else check_positive(duration, "duration", unit="s")
        return rate, length, check_bool(project, "project")

    def generate(
        self, adverbs: ArrayLike, rate_hz: float = 100.0, duration: float | None = None, project: bool = True
    ) -> Trajectory:
        """A new motion at ``adverbs`` (A,), sampled at ``rate_hz`` from t = 0.

        Its duration follows the adverbs (interpolated keytime instants) unless ``duration`` (s)
        is given, which scales every segment alike. ``project=True`` makes it feasible (joint
        limits, collisions) with the trajectory projection; ``project=False`` returns eq. (15) as is.
        """
        values = self._check_query(adverbs, batch=False)
        rate, length, project = self._generation_options(rate_hz, duration, project)
        self._warn(values)
        motion = self._motion(self._rows(values)[0], rate, length, values[0])
        return self._project(motion) if project else motion

    def generate_many(
        self, adverbs: ArrayLike, rate_hz: float = 100.0, duration: float | None = None, project: bool = True
    ) -> list[Trajectory]:
        """:meth:`generate` at each row of ``adverbs`` (M, A): one matrix product per block of points."""
        values = self._check_query(adverbs, batch=True)
        rate, length, project = self._generation_options(rate_hz, duration, project)
        self._warn(values)
        out = []
        for start in range(0, len(values), BLOCK):
            block = values[start : start + BLOCK]
            out.extend(
                self._motion(row, rate, length, v) for row, v in zip(self._rows(block), block, strict=True)
            )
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
        """Make ``motion`` feasible with the trajectory projection, the robot's other joints held at its
        ``neutral`` posture. ``project_motion`` verifies what it returns and raises ``InfeasibleError``
        when it cannot."""
        result = project_motion(self._projection_robot(), motion, hold="neutral", margin=PROJECTION_MARGIN)
        return result.trajectory

    # ------------------------------------------------------------------------------ persist
    def save(self, path: PathLike) -> None:
        """Write the fitted verb to one NPZ file (arrays + a JSON header, no pickle), atomically."""
        header = {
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
            "report": self.report.to_dict(),
        }
        arrays = {
            "grid": self.grid,
            "center": self.center,
            "scale": self.scale,
            "points": self.points,
            "widths": self.widths,
            "coefficients": self.coefficients,
            "aligned": self.aligned_examples,
            "adverbs": self.adverbs,
        }
        write_verb_file(path, header, arrays)

    @classmethod
    def load(cls, path: PathLike, robot: Robot | None = None) -> Verb:
        """Read a verb written by :meth:`save` (checked: :func:`~kinesynth.synthesis.verb_file.read_verb_file`).
        ``robot`` is only needed for ``project=True`` (a built-in robot named in the file is loaded when needed)."""
        robot = _check_robot(robot)
        header, arrays = read_verb_file(path)
        try:
            if not isinstance(header["report"], dict):
                raise TypeError("header field 'report' must be an object")
            missing = [
                k
                for k in ("kept", "dropped", "keytime_counts", "keytimes", "num_keytimes")
                if k not in header["report"]
            ]
            if missing:
                raise KeyError(f"the report lacks field(s) {missing}")
            report = FitReport.from_dict(header["report"])
            regressor = RadialBasisRegressor.from_arrays(
                kernel=header["kernel"],
                mode=header["mode"],
                smoothing=header["smoothing"],
                **{k: arrays[k] for k in ("center", "scale", "points", "widths", "coefficients")},
            )
            verb = cls(
                name=header["name"],
                joint_names=header["joint_names"],
                regressor=regressor,
                grid=arrays["grid"],
                aligned=arrays["aligned"],
                adverbs=arrays["adverbs"],
                report=report,
                settings=SegmentationSettings(**header["segmentation"]),
                chain=header["chain"],
                robot=robot,
                robot_name=header["robot"] if robot is None else robot.name,
            )
        except KeyError as err:
            raise VerbFileError(f"{path}: invalid verb file: {err.args[0]}") from None
        except (TypeError, ValueError, InvalidInputError) as err:
            raise VerbFileError(f"{path}: invalid verb file: {err}") from None
        kept = set(report.kept)
        if (
            len(kept) != len(report.kept)
            or not kept <= set(range(len(verb.adverbs)))
            or len(report.keytimes) != len(verb.adverbs)
        ):
            raise VerbFileError(
                f"{path}: invalid verb file: the report's kept examples {list(report.kept)} and keytimes "
                f"({len(report.keytimes)} lists) do not match the {len(verb.adverbs)} examples' adverbs"
            )
        if len(report.kept) != verb.num_examples or report.num_keytimes != verb.num_keytimes:
            raise VerbFileError(
                f"{path}: invalid verb file: the report keeps {len(report.kept)} examples with "
                f"{report.num_keytimes} keytimes, the arrays hold {verb.num_examples} with {verb.num_keytimes}"
            )
        return verb
