"""Simulated demonstrations: a teacher who guides ``isac_arm`` by hand (thesis ch. IV).

The thesis recorded its examples "by manually manipulating the arm through the desired motion while
the encoder values were being logged", for four verbs: *reach* (from rest to a point), *return* (from
such a point back to rest), *handshake* (reach a point at fixed height and distance and varying
azimuth, then pump three times with a fixed amplitude) and *bicep curl* (at a fixed point, curl a
variable number of times). :class:`Demonstrator` plays that teacher on the ``isac_arm`` model.

Units (the edge where thesis units become SI)
    The thesis gives its adverbs in inches and degrees (Appendix A and B). The functions
    :func:`reach_adverbs`, :func:`handshake_adverbs` and :func:`curl_adverbs` take the thesis units
    explicitly and return SI adverb vectors: range and elevation in metres, azimuth in radians,
    repetitions as a count. Everything downstream (:class:`Demonstrator`, ``ks.Verb``) is SI.
    :data:`APPENDIX_A` and :data:`APPENDIX_B` hold the thesis' tables in thesis units;
    :func:`thesis_adverbs` converts one of them.

The polar frame of the right shoulder (Figure 10) and its mapping to this arm
    An adverb triple (range, elevation, azimuth) names a hand target in cylindrical coordinates about
    the vertical axis through the ``right_shoulder`` frame:

    * azimuth phi is measured in the horizontal plane from the robot's left (+y) through straight
      ahead (+x, phi = 90 deg) to the robot's right (-y, phi = 180 deg). The thesis does not state its
      zero; with this choice its examples (60 deg to 160 deg) lie in front of and to the right of the
      right shoulder, the natural workspace of a right arm, and the handshakes (60-120 deg) are
      centred on straight ahead. The azimuth is used as measured (no scaling).
    * elevation is the height above the floor, used as measured: 30-50 in = 0.76-1.27 m, i.e. from
      0.44 m below to 0.07 m above this model's shoulder (1.20 m above the floor).
    * range is the distance from the body. The thesis' ranges (0-17 in = 0-0.43 m) were measured on
      the real ISAC, whose arm is longer than this model's (0.30 + 0.28 + 0.10 = 0.68 m to the grasp
      point). Taken as a horizontal distance from the shoulder axis, range 12 in at elevation 30 in
      would be 0.54 m away horizontally and 0.70 m from the shoulder, out of reach, and range 0 would
      put the hand inside the shoulder's vertical line. :class:`Workspace` therefore maps it
      affinely: rho = ``range_offset`` + ``range_scale`` * range = 0.25 m + 0.5 * range, so range 0
      is a point 0.25 m out from the shoulder axis and every Appendix A / B target is at most 0.60 m
      from the shoulder (88 % of the reach). This mapping is the only change made to the thesis'
      numbers; the adverbs themselves stay the thesis' values, in SI.

    Appendix B's return row 3 reads (70, 40, 114); Table 4 pairs generated motion 3 with example 6,
    which is (17, 40, 114): the 70 is a transposition of 17, and :data:`APPENDIX_B` holds 17
    (:data:`APPENDIX_B_AS_PRINTED` keeps the printed value).

How a demonstration is made
    Each verb is a plan of hand waypoints with nominal segment durations (holds, moves, pumps,
    curls); each move follows a minimum-jerk profile between its waypoints. The hand path is turned
    into joint angles by inverse kinematics with PlaCo's ``KinematicsSolver`` on the isac_arm URDF
    (chosen over a hand-written damped least squares: PlaCo handles the fixed base with
    ``mask_fbase`` and the joint limits as QP constraints). Tasks, all soft with very different
    weights: the hand position (weight 1e4, met to well below a millimetre), the elbow position
    (weight 1, see :func:`elbow_targets`: where a person lets the elbow hang for that hand position,
    which keeps the forearm off the torso) and one joints task per joint toward the ``rest``
    posture (weights 1e-3 at the shoulder to 1e-1 at the wrist: the teacher moves the arm by the
    hand and the wrist stays as it was). The joint path is thus a function of the hand path, not of
    the solver's history; each sample is warm-started from the previous one.

    Human-like variability (:class:`Variability`), all drawn from one seeded generator per example:
    total duration and each segment's duration scaled by factors uniform in [0.8, 1.2]; the target
    point off by a few millimetres (the thesis' yard stick and duct tape, +-1 in); smooth path
    deviations (a half-sine bump perpendicular to each move); physiological tremor (8-12 Hz, about
    1 mrad per joint); encoder quantisation (14-bit); a sample rate drawn in [50, 100] Hz.
    The same teacher with :data:`NOISE_FREE` gives the ground truth at any adverb value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots import Robot, load_robot
from kinesynth.synthesis.keyframes import minimum_jerk_blend
from kinesynth.trajectory import FloatArray, Trajectory

__all__ = [
    "APPENDIX_A",
    "APPENDIX_B",
    "APPENDIX_B_AS_PRINTED",
    "INCH",
    "NOISE_FREE",
    "VERB_NAMES",
    "Demonstrator",
    "Variability",
    "Workspace",
    "curl_adverbs",
    "elbow_targets",
    "handshake_adverbs",
    "reach_adverbs",
    "thesis_adverbs",
]

INCH = 0.0254  # m
VERB_NAMES = ("reach", "return", "handshake", "bicep_curl")

_POLAR = np.array(
    [[9, 30, 65], [4, 40, 69], [10, 50, 90], [5, 35, 121], [0, 30, 159], [17, 40, 114]], dtype=float
)
#: Appendix A, "Recorded data", in thesis units: reach / return (range in, elevation in, azimuth deg),
#: handshake (azimuth deg), bicep_curl (repetitions).
APPENDIX_A: dict[str, np.ndarray] = {
    "reach": _POLAR.copy(),
    "return": _POLAR.copy(),
    "handshake": np.array([[60], [90], [120], [115], [80]], dtype=float),
    "bicep_curl": np.array([[1], [2], [3], [4], [5]], dtype=float),
}
#: Appendix B, "Interpolation adverb values", in thesis units (return row 3: 17 in, see module notes).
APPENDIX_B: dict[str, np.ndarray] = {
    "reach": np.array([[9, 30, 65], [4, 40, 69], [17, 40, 114], [7, 45, 80], [12, 30, 110]], dtype=float),
    "return": np.array([[9, 30, 65], [10, 50, 90], [17, 40, 114], [12, 45, 110], [7, 30, 80]], dtype=float),
    "handshake": np.array([[60], [120], [80], [107], [160]], dtype=float),
    "bicep_curl": np.array([[1], [2], [3], [4], [10]], dtype=float),
}
#: Appendix B exactly as printed (return row 3 reads 70 in).
APPENDIX_B_AS_PRINTED: dict[str, np.ndarray] = {key: value.copy() for key, value in APPENDIX_B.items()}
APPENDIX_B_AS_PRINTED["return"][2, 0] = 70.0


# ----------------------------------------------------------------------------------------------------
# Thesis units -> SI adverbs
# ----------------------------------------------------------------------------------------------------
def _real(value: ArrayLike, field: str) -> FloatArray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{field} must be real numbers, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise InvalidInputError(f"{field} must be finite, got {value!r}")
    return array


def reach_adverbs(range_in: ArrayLike, elevation_in: ArrayLike, azimuth_deg: ArrayLike) -> FloatArray:
    """SI adverbs (range m, elevation m, azimuth rad), shape (..., 3), from the thesis' inches and degrees.

    Used for the reach and return verbs. Arguments broadcast against each other.
    """
    r, e, a = np.broadcast_arrays(
        _real(range_in, "range_in"), _real(elevation_in, "elevation_in"), _real(azimuth_deg, "azimuth_deg")
    )
    return np.stack([r * INCH, e * INCH, np.deg2rad(a)], axis=-1)


def handshake_adverbs(azimuth_deg: ArrayLike) -> FloatArray:
    """SI adverbs (azimuth rad), shape (..., 1), from the thesis' degrees."""
    return np.deg2rad(_real(azimuth_deg, "azimuth_deg"))[..., None]


def curl_adverbs(reps: ArrayLike) -> FloatArray:
    """Adverbs (repetitions), shape (..., 1); a count has no unit to convert."""
    return _real(reps, "reps")[..., None]


def thesis_adverbs(verb: str, table: ArrayLike) -> FloatArray:
    """SI adverbs (E, A) of a table in thesis units (rows as in :data:`APPENDIX_A`) for ``verb``."""
    _check_verb(verb)
    rows = _real(table, "table")
    width = 3 if verb in ("reach", "return") else 1
    if rows.ndim != 2 or rows.shape[1] != width:
        raise InvalidInputError(f"a {verb} table must have shape (E, {width}), got {rows.shape}")
    if verb in ("reach", "return"):
        return reach_adverbs(rows[:, 0], rows[:, 1], rows[:, 2])
    return handshake_adverbs(rows[:, 0]) if verb == "handshake" else curl_adverbs(rows[:, 0])


def _check_verb(verb: str) -> str:
    if verb not in VERB_NAMES:
        raise InvalidInputError(f"unknown verb {verb!r}; the teacher demonstrates {', '.join(VERB_NAMES)}")
    return verb


# ----------------------------------------------------------------------------------------------------
# Workspace and variability
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Workspace:
    """How the thesis' polar coordinates become hand targets on isac_arm (see the module notes)."""

    range_offset: float = 0.25  #: m, horizontal distance from the shoulder axis at range 0
    range_scale: float = 0.5  #: metres of rho per metre of thesis range
    handshake_range: float = 10 * INCH  #: thesis range of the handshake point (m)
    handshake_elevation: float = 40 * INCH  #: thesis elevation of the handshake point (m)
    pump_amplitude: float = 0.06  #: m, downward excursion of each handshake pump
    curl_point: tuple[float, float, float] = (0.36, -0.24, 0.92)  #: world point of the curl's low end (m)
    curl_top: tuple[float, float, float] = (0.28, -0.24, 1.10)  #: the "fixed point above" it (m)

    def point(
        self, shoulder: FloatArray, range_m: float, elevation_m: float, azimuth_rad: float
    ) -> FloatArray:
        """World position of the hand target for SI adverbs (range, elevation, azimuth)."""
        rho = self.range_offset + self.range_scale * range_m
        direction = np.array([math.sin(azimuth_rad), math.cos(azimuth_rad), 0.0])
        target = shoulder + rho * direction
        target[2] = elevation_m
        return target


@dataclass(frozen=True)
class Variability:
    """Human-like variability of a demonstration; zeros (:data:`NOISE_FREE`) give the ground truth."""

    timing: float = 0.2  #: total duration factor uniform in [1 - timing, 1 + timing]
    segment_timing: float = 0.2  #: each segment's duration factor uniform in [1 - s, 1 + s]
    target: float = 0.005  #: m, standard deviation of the hand target about the nominal point
    path: float = 0.015  #: m, standard deviation of the half-sine bump across each move
    tremor: float = 0.001  #: rad, amplitude of the tremor on every joint
    tremor_hz: tuple[float, float] = (8.0, 12.0)  #: range of tremor frequencies (Hz)
    quantum: float = 2 * math.pi / 2**14  #: rad, encoder resolution (0 for none)
    rate_hz: tuple[float, float] = (50.0, 100.0)  #: range the sample rate is drawn from

    def __post_init__(self) -> None:
        for name in ("timing", "segment_timing"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise InvalidInputError(f"Variability.{name} must be in [0, 1), got {value!r}")
        for name in ("target", "path", "tremor", "quantum"):
            if not getattr(self, name) >= 0.0:
                raise InvalidInputError(f"Variability.{name} must be >= 0, got {getattr(self, name)!r}")
        low, high = self.rate_hz
        if not 0.0 < low <= high:
            raise InvalidInputError(
                f"Variability.rate_hz must be (low, high) with 0 < low <= high, got {self.rate_hz}"
            )

    @property
    def is_noise_free(self) -> bool:
        return (
            self.timing == self.segment_timing == self.target == self.path == self.tremor == self.quantum == 0
        )


#: No variability: nominal timing, exact targets and paths, no tremor or quantisation, 100 Hz.
NOISE_FREE = Variability(0.0, 0.0, 0.0, 0.0, 0.0, (8.0, 12.0), 0.0, (100.0, 100.0))


# ----------------------------------------------------------------------------------------------------
# Plans: hand waypoints and nominal segment durations
# ----------------------------------------------------------------------------------------------------
HOLD = 0.3  # s, still period at the start and end of a recording
PUMP_HALF = 0.25  # s, down or up half of a handshake pump
CURL_HALF = 0.6  # s, up or down half of a curl


def move_duration(distance: float) -> float:
    """Nominal duration (s) of a guided move over ``distance`` metres (grows with distance, Fitts-like)."""
    return 0.6 + 1.5 * distance


@dataclass(frozen=True)
class Segment:
    """One segment of a plan: the hand goes from ``start`` to ``end`` in ``duration`` seconds."""

    start: FloatArray
    end: FloatArray
    duration: float
    moving: bool = True


@dataclass
class _Plan:
    segments: list[Segment] = field(default_factory=list)

    def hold(self, point: FloatArray, duration: float = HOLD) -> None:
        self.segments.append(Segment(point, point, duration, moving=False))

    def move(self, start: FloatArray, end: FloatArray, duration: float | None = None) -> None:
        length = float(np.linalg.norm(end - start))
        self.segments.append(Segment(start, end, move_duration(length) if duration is None else duration))


# ----------------------------------------------------------------------------------------------------
# The teacher
# ----------------------------------------------------------------------------------------------------
class Demonstrator:
    """A simulated teacher guiding ``robot`` (default ``isac_arm``) through the thesis' four verbs.

    ``robot`` must have isac_arm's frames (``right_shoulder``, ``right_forearm``, ``right_hand``).

    ``demonstrate(verb, adverbs, seed)`` gives one noisy example per adverb row, deterministic per
    seed; ``ground_truth(verb, adverbs)`` the same teacher without variability.
    """

    HAND = "right_hand"
    SHOULDER = "right_shoulder"
    #: per-joint weights of the soft joints tasks toward ``rest``: the shoulder is free, the elbow a
    #: little and the wrist more held (a person guiding the arm moves it by the hand, the wrist stays)
    POSTURE_WEIGHT = (1e-3, 1e-3, 1e-3, 1e-2, 1e-1, 1e-1)
    #: IK iterations per sample after the first (warm-started from the previous sample)
    IK_ITERATIONS = 4

    def __init__(
        self,
        robot: Robot | None = None,
        variability: Variability | None = None,
        workspace: Workspace | None = None,
    ) -> None:
        self.robot = load_robot("isac_arm") if robot is None else robot
        for frame in (self.HAND, self.SHOULDER, ELBOW_FRAME):
            self.robot.frame_id(frame)
        self.variability = Variability() if variability is None else variability
        self.workspace = Workspace() if workspace is None else workspace
        self.rest = self.robot.posture("rest")
        self.shoulder = self.robot.frame_position(self.rest, self.SHOULDER)
        self.rest_hand = self.robot.frame_position(self.rest, self.HAND)
        self._ik = _PlacoIK(self.robot, self.HAND, self.rest, self.POSTURE_WEIGHT)

    # --------------------------------------------------------------------------------- public
    def demonstrate(self, verb: str, adverbs: ArrayLike, seed: int = 0) -> list[Trajectory]:
        """One demonstration per row of ``adverbs`` (E, A), SI units; example ``i`` uses seed (seed, i)."""
        rows = self._adverb_rows(verb, adverbs)
        out = []
        for i, row in enumerate(rows):
            rng = np.random.default_rng([int(seed), VERB_NAMES.index(verb), i])
            out.append(self._perform(verb, row, self.variability, rng))
        return out

    def ground_truth(self, verb: str, adverbs: ArrayLike, rate_hz: float = 100.0) -> list[Trajectory]:
        """The noise-free teacher at each row of ``adverbs`` (E, A): nominal timing, exact path."""
        rows = self._adverb_rows(verb, adverbs)
        variability = replace(NOISE_FREE, rate_hz=(float(rate_hz), float(rate_hz)))
        return [self._perform(verb, row, variability, np.random.default_rng(0)) for row in rows]

    def target(self, verb: str, adverb: ArrayLike) -> FloatArray:
        """Nominal world position of the hand at the verb's target point (the curl's low point)."""
        row = self._adverb_rows(verb, np.atleast_2d(adverb))[0]
        ws = self.workspace
        if verb in ("reach", "return"):
            return ws.point(self.shoulder, row[0], row[1], row[2])
        if verb == "handshake":
            return ws.point(self.shoulder, ws.handshake_range, ws.handshake_elevation, row[0])
        return np.array(ws.curl_point, dtype=float)

    def plan(self, verb: str, adverb: ArrayLike) -> list[Segment]:
        """The nominal plan of ``verb`` at one adverb vector: hand waypoints and segment durations."""
        row = self._adverb_rows(verb, np.atleast_2d(adverb))[0]
        return self._plan(verb, row, np.zeros(3)).segments

    # ------------------------------------------------------------------------------- internals
    def _adverb_rows(self, verb: str, adverbs: ArrayLike) -> FloatArray:
        _check_verb(verb)
        rows = _real(adverbs, "adverbs")
        width = 3 if verb in ("reach", "return") else 1
        if rows.ndim == 1 and width == 1:
            rows = rows[:, None]
        if rows.ndim != 2 or rows.shape[1] != width:
            raise InvalidInputError(
                f"{verb} adverbs must have shape (E, {width}) in SI units, got {rows.shape}"
            )
        if verb == "bicep_curl":
            bad = np.flatnonzero((rows[:, 0] < 1) | (rows[:, 0] != np.round(rows[:, 0])))
            if bad.size:
                raise InvalidInputError(
                    f"adverbs[{bad[0]}]: bicep_curl repetitions must be a whole number >= 1, got {rows[bad[0], 0]!r}"
                )
        return rows

    def _plan(self, verb: str, row: FloatArray, target_error: FloatArray) -> _Plan:
        plan = _Plan()
        rest = self.rest_hand
        if verb in ("reach", "return", "handshake"):
            point = self.target(verb, row) + target_error
            if verb == "return":
                plan.hold(point)
                plan.move(point, rest)
                plan.hold(rest)
                return plan
            plan.hold(rest)
            plan.move(rest, point)
            if verb == "reach":
                plan.hold(point)
                return plan
            low = point - np.array([0.0, 0.0, self.workspace.pump_amplitude])
            for _ in range(3):
                plan.move(point, low, PUMP_HALF)
                plan.move(low, point, PUMP_HALF)
            plan.move(point, rest)
            plan.hold(rest)
            return plan
        low = np.array(self.workspace.curl_point) + target_error
        top = np.array(self.workspace.curl_top) + target_error
        plan.hold(rest)
        plan.move(rest, low)
        for _ in range(int(row[0])):
            plan.move(low, top, CURL_HALF)
            plan.move(top, low, CURL_HALF)
        plan.move(low, rest)
        plan.hold(rest)
        return plan

    def _perform(self, verb: str, row: FloatArray, var: Variability, rng: np.random.Generator) -> Trajectory:
        target_error = rng.normal(0.0, var.target, 3) if var.target > 0 else np.zeros(3)
        plan = self._plan(verb, row, target_error)
        total = rng.uniform(1 - var.timing, 1 + var.timing) if var.timing > 0 else 1.0
        n_seg = len(plan.segments)
        seg = (
            rng.uniform(1 - var.segment_timing, 1 + var.segment_timing, n_seg)
            if var.segment_timing > 0
            else None
        )
        durations = np.array([s.duration for s in plan.segments]) * total
        if seg is not None:
            durations = durations * seg
        bumps = []
        for s in plan.segments:
            if var.path > 0 and s.moving:
                bumps.append(_perpendicular(s.end - s.start, rng) * rng.normal(0.0, var.path))
            else:
                bumps.append(np.zeros(3))
        rate = rng.uniform(*var.rate_hz) if var.rate_hz[1] > var.rate_hz[0] else var.rate_hz[0]
        bounds = np.concatenate([[0.0], np.cumsum(durations)])
        count = max(math.floor(bounds[-1] * rate) + 1, 2)
        times = np.arange(count) / rate
        hand = _hand_path(plan.segments, bounds, np.array(bumps), times)
        q = self._ik.solve_path(hand)
        if var.tremor > 0:
            n = q.shape[1]
            freq = rng.uniform(*var.tremor_hz, n)
            phase = rng.uniform(0.0, 2 * math.pi, n)
            amplitude = var.tremor * rng.uniform(0.5, 1.0, n)
            q = q + amplitude * np.sin(2 * math.pi * freq * times[:, None] + phase)
        if var.quantum > 0:
            q = np.round(q / var.quantum) * var.quantum
        q = np.clip(q, self.robot.lower, self.robot.upper)
        return Trajectory(times, q, self.robot.joint_names)


def _perpendicular(direction: FloatArray, rng: np.random.Generator) -> FloatArray:
    """A random unit vector perpendicular to ``direction``."""
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        return np.zeros(3)
    d = direction / norm
    v = rng.normal(size=3)
    v -= d * float(v @ d)
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _hand_path(
    segments: Sequence[Segment], bounds: FloatArray, bumps: FloatArray, times: FloatArray
) -> FloatArray:
    """Hand positions (T, 3): minimum-jerk along each segment plus its half-sine bump."""
    idx = np.clip(np.searchsorted(bounds, times, side="right") - 1, 0, len(segments) - 1)
    tau = np.clip((times - bounds[idx]) / (bounds[idx + 1] - bounds[idx]), 0.0, 1.0)
    start = np.array([s.start for s in segments])[idx]
    end = np.array([s.end for s in segments])[idx]
    s = minimum_jerk_blend(tau)[:, None]
    return start + (end - start) * s + bumps[idx] * np.sin(math.pi * tau)[:, None]


ELBOW_FRAME = "right_forearm"  # its origin is the elbow
ELBOW_WEIGHT = 1.0
HAND_WEIGHT = 1e4  # the hand task dominates: it is met to well below a millimetre
ELBOW_DROP = (-0.2, -2.0, -1.0)  # direction (x, y, z) the elbow drops toward: out (-y), down, a little back
UPPER_ARM, FOREARM_AND_HAND = 0.30, 0.38


def elbow_targets(shoulder: FloatArray, hand: FloatArray) -> FloatArray:
    """Where a person's elbow goes for hand positions ``hand`` (T, 3), as people place it.

    With the wrist straight the elbow lies on a circle about the shoulder-hand axis; the chosen point
    is the one lowest and most outward (the swivel angle of a relaxed arm), which keeps the upper arm
    and forearm off the torso.
    """
    axis = hand - shoulder
    length = np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)
    axis = axis / length
    reach = np.clip(length, abs(UPPER_ARM - FOREARM_AND_HAND) + 1e-3, UPPER_ARM + FOREARM_AND_HAND - 1e-3)
    along = (UPPER_ARM**2 - FOREARM_AND_HAND**2 + reach**2) / (2 * reach)
    radius = np.sqrt(np.maximum(UPPER_ARM**2 - along**2, 0.0))
    drop = np.array(ELBOW_DROP, dtype=float)
    drop = drop - axis * (axis @ drop)[:, None]
    drop /= np.maximum(np.linalg.norm(drop, axis=1, keepdims=True), 1e-9)
    return shoulder + along * axis + radius * drop


class _PlacoIK:
    """PlaCo kinematics (fixed base, joint limits): soft tasks on the hand position (dominant), the
    elbow position (:func:`elbow_targets`) and each joint toward ``rest``."""

    def __init__(
        self, robot: Robot, hand: str, rest: FloatArray, posture_weight: float | Sequence[float]
    ) -> None:
        import placo

        self.names = list(robot.joint_names)
        self.robot = robot
        self.rest = np.asarray(rest, dtype=float)
        self.wrapper = placo.RobotWrapper(robot.info.urdf_path, placo.Flags.ignore_collisions)
        self.solver = placo.KinematicsSolver(self.wrapper)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        self.hand = hand
        self.task = self.solver.add_position_task(hand, np.zeros(3))
        self.task.configure("hand", "soft", HAND_WEIGHT)
        weights = np.broadcast_to(np.asarray(posture_weight, dtype=float), (len(self.names),))
        self.posture_tasks = []
        for name, value, weight in zip(self.names, self.rest, weights, strict=True):
            joints = self.solver.add_joints_task()
            joints.set_joint(name, float(value))
            joints.configure(f"posture {name}", "soft", float(weight))
            self.posture_tasks.append(joints)
        self.offsets = [self.wrapper.get_joint_offset(name) for name in self.names]
        self.elbow_task = self.solver.add_position_task(ELBOW_FRAME, np.zeros(3))
        self.elbow_task.configure("elbow", "soft", ELBOW_WEIGHT)
        self.shoulder = robot.frame_position(self.rest, "right_shoulder")
        rest_hand = robot.frame_position(self.rest, hand)[None]
        # the elbow target at the rest hand position is the rest elbow, so rest is the IK's optimum there
        self.elbow_offset = (
            robot.frame_position(self.rest, ELBOW_FRAME) - elbow_targets(self.shoulder, rest_hand)[0]
        )

    def _set(self, q: FloatArray) -> None:
        for name, value in zip(self.names, q, strict=True):
            self.wrapper.set_joint(name, float(value))

    def _get(self) -> FloatArray:
        return np.asarray(self.wrapper.state.q, dtype=float)[self.offsets].copy()

    def _hand(self) -> FloatArray:
        self.wrapper.update_kinematics()
        return np.asarray(self.wrapper.get_T_world_frame(self.hand), dtype=float)[:3, 3].copy()

    def solve_path(self, path: FloatArray) -> FloatArray:
        """Joint angles (T, n) following hand positions ``path`` (T, 3), starting from the rest posture.

        If the path does not start at the rest hand position (the return verb), the hand is first
        brought to ``path[0]`` along a straight minimum-jerk line that is not recorded, so the start
        posture is the one the teacher's reach would have ended in.
        """
        self._set(self.rest)
        start = self._hand()
        lead = float(np.linalg.norm(path[0] - start))
        if lead > 1e-9:
            steps = max(math.ceil(lead / 0.005), 2)
            s = minimum_jerk_blend(np.linspace(0.0, 1.0, steps + 1)[1:])[:, None]
            self._follow(start + (path[0] - start) * s)
        out = self._follow(path, first_iterations=60)
        error = float(np.linalg.norm(self._hand() - path[-1]))
        if error > 1e-4:
            raise InfeasibleError(
                f"the teacher's IK misses the hand target {np.round(path[-1], 4).tolist()} m by {error:.4f} m; "
                "the target is out of this arm's reach (see Workspace)",
                ("right_hand position", "joint limits"),
            )
        return out

    def _follow(self, path: FloatArray, first_iterations: int | None = None) -> FloatArray:
        out = np.empty((len(path), len(self.names)))
        elbows = elbow_targets(self.shoulder, path) + self.elbow_offset
        for k, point in enumerate(path):
            self.task.target_world = np.asarray(point, dtype=float)
            self.elbow_task.target_world = elbows[k]
            iterations = first_iterations if (k == 0 and first_iterations) else Demonstrator.IK_ITERATIONS
            try:
                for _ in range(iterations):
                    self.wrapper.update_kinematics()
                    self.solver.solve(True)
            except RuntimeError as err:  # placo reports an infeasible QP as a RuntimeError (QPError)
                raise InfeasibleError(
                    f"the teacher's IK failed at sample {k}, hand target {np.round(point, 4).tolist()} m: {err}",
                    ("right_hand position", "joint limits"),
                ) from None
            out[k] = self._get()
        return out
