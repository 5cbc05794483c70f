"""Simulated teachers, for evaluating teaching by touching as the slides' four subjects did (slides part 1,
"Experimental setup", "Results", "Different levels of abstraction", "Active - passive").

A teacher has a hidden **convention**, the meaning M(I, q, g) (a posture change) of a touch I in the
context (posture q, gravity direction g in the torso frame). The conventions:

- ``PassiveConvention``: the pushed surface yields, as with elastic joints ("pin and drag"):
  M = gain · K⁻¹ Σ_s J_sᵀ(−n_s) I_s with the teacher's own joint stiffness K (``PassiveModel``);
- ``ActiveConvention``: the opposite direction, M = −M_passive (the "active" end of the slides' range);
- ``SymbolicConvention``: arbitrary but consistent sensor-to-joint associations, M = step · Σ_s I_s v_s,
  v_s a signed unit change of one or two joints, mostly of the touched limb ("arbitrary association
  between sensors and close joints") and with a given probability of another limb ("touch right knee =
  move right leg forward"; inter-limb associations);
- ``MixedConvention``: each sensor follows one of several conventions (levels of abstraction mixed);
- ``ContextSwitch``: one convention while the torso is upright, another otherwise (context dependence:
  the same touch means different things standing and lying).

A ``Teacher`` presses one of its **instructions** (groups of one to three neighbouring sensors, each with
the share of the push it gets), with a strength chosen for the change it wants, multiplicative noise on
the readings and, now and then, a slip onto a neighbouring instruction.

A **session** (``run_session``) develops a target keyframe motion with a ``TouchEditor`` (feet held and
balance kept while standing): while a keyframe is farther than ``tolerance`` from its target on a joint
the teacher watches (the joints outside the legs, which follow the feet), the teacher takes the keyframe
farthest from its target, picks the instruction and strength whose meaning brings it closest to the
target (at most ``max_step`` rad per touch), touches, and looks at the edit: it accepts when the change
of the watched joints is within ``accept_cosine`` of what it meant (cosine) and half to twice its size,
and otherwise corrects it with what it meant, which the editor teaches to the interpreter. The session
counts touches, corrections (taught instructions), the distinct instructions taught and a person's time:
``PER_TOUCH_SECONDS`` for each touch (watch, decide, press, watch the result) and
``PER_CORRECTION_SECONDS`` for showing the meant change, chosen so that the slides' averages (867
touches, 96 taught instructions) take their reported 6 hours: 867 · 20 s + 96 · 45 s = 6.02 h.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linprog, nnls

from kinesynth.errors import InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers.posture import project_posture
from kinesynth.synthesis.keyframes import KeyframeMotion
from kinesynth.synthesis.touch.classifier import TouchClassifier
from kinesynth.synthesis.touch.data import WORLD_GRAVITY, gravity_direction, require_skin
from kinesynth.synthesis.touch.editor import TouchEditor
from kinesynth.synthesis.touch.interpreters import TouchInterpreter
from kinesynth.synthesis.touch.passive import PassiveModel
from kinesynth.validation import FloatArray, check_count, check_real

__all__ = [
    "PER_CORRECTION_SECONDS",
    "PER_TOUCH_SECONDS",
    "ActiveConvention",
    "ContextSwitch",
    "Convention",
    "MixedConvention",
    "PassiveConvention",
    "SessionResult",
    "SymbolicConvention",
    "Teacher",
    "gini_index",
    "run_session",
    "target_motion",
    "teacher_distance",
    "watched_joints",
]

PER_TOUCH_SECONDS = 20.0
PER_CORRECTION_SECONDS = 45.0
#: Damping of the teacher's plan, relative to the mean squared size of its instructions' meanings: a
#: plan of small presses is preferred to one whose large presses cancel each other.
PLAN_DAMPING = 0.1
#: The lightest press a teacher gives (a reading of 0.1).
MIN_STRENGTH = 0.1
#: A full press (value 1) of a symbolic instruction moves its joint by this much (rad).
SYMBOLIC_STEP = 0.25
#: The passive teacher's full press moves a typical arm joint by about this much (rad).
PASSIVE_STEP = 0.25
#: The target motions, nine keyframes one second apart, as displacements from standing (rad) of joint roles:
#: a greeting (raise the right arm to the side, wave the forearm twice, bow and nod, lower the arm) and a
#: dance (arms raised in turn, the torso and the head turning with them), repetitive as dances are.
TARGET_ROLES = {
    "greeting": {
        "right_shoulder_roll": (0.0, -1.2, -1.4, -1.4, -1.4, -1.4, -1.2, -0.5, 0.0),
        "right_elbow": (0.0, -0.6, -1.2, -0.5, -1.2, -0.5, -1.0, -0.5, 0.0),
        "head_yaw": (0.0, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.0, 0.0),
        "torso_pitch": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 0.1, 0.0),
    },
    "dance": {
        "left_shoulder_roll": (0.0, 0.8, 0.2, 0.8, 0.2, 0.8, 0.2, 0.8, 0.0),
        "right_shoulder_roll": (0.0, -0.2, -0.8, -0.2, -0.8, -0.2, -0.8, -0.2, 0.0),
        "left_elbow": (0.0, -0.8, -0.3, -0.8, -0.3, -0.8, -0.3, -0.8, 0.0),
        "right_elbow": (0.0, -0.3, -0.8, -0.3, -0.8, -0.3, -0.8, -0.3, 0.0),
        "torso_yaw": (0.0, 0.25, -0.25, 0.25, -0.25, 0.25, -0.25, 0.25, 0.0),
        "head_yaw": (0.0, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3, -0.3, 0.0),
    },
}
#: Each robot's joint for each role, and the sign that makes the role's positive direction the same
#: motion (a talos elbow bends with negative angles, a g1 elbow with positive ones).
ROLE_JOINTS = {
    "talos": {
        "right_shoulder_roll": ("arm_right_2_joint", 1.0),
        "left_shoulder_roll": ("arm_left_2_joint", 1.0),
        "right_elbow": ("arm_right_4_joint", 1.0),
        "left_elbow": ("arm_left_4_joint", 1.0),
        "head_yaw": ("head_2_joint", 1.0),
        "torso_pitch": ("torso_2_joint", 1.0),
        "torso_yaw": ("torso_1_joint", 1.0),
    },
    "g1": {
        "right_shoulder_roll": ("right_shoulder_roll_joint", 1.0),
        "left_shoulder_roll": ("left_shoulder_roll_joint", 1.0),
        "right_elbow": ("right_elbow_joint", -1.0),
        "left_elbow": ("left_elbow_joint", -1.0),
        "head_yaw": ("waist_yaw_joint", 0.5),
        "torso_pitch": ("waist_pitch_joint", 1.0),
        "torso_yaw": ("waist_yaw_joint", 1.0),
    },
}


# ------------------------------------------------------------------------------------- conventions
class Convention(abc.ABC):
    """The meaning M(I, q, g) (M, n) of touches (M, S) at postures (M, n) and gravity directions (M, 3)."""

    name = "convention"

    @abc.abstractmethod
    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        """Each row's intended posture change (M, n), rad."""


class PassiveConvention(Convention):
    """M = gain · K⁻¹ Σ J_sᵀ(−n_s) I_s, the teacher's stiffness K; ``gain`` scaled so that a full press on
    an arm moves its joints by about ``PASSIVE_STEP`` rad."""

    name = "passive"

    def __init__(self, robot: Robot, stiffness: FloatArray | float = 20.0, gain: float = 10.0) -> None:
        self.model = PassiveModel(robot, gain, stiffness)

    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        return self.model.predict(touches, postures)


class ActiveConvention(PassiveConvention):
    """M = −(passive meaning): the touched part moves towards the hand that touches it."""

    name = "active"

    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        return -super().meaning(touches, postures, gravity)


class SymbolicConvention(Convention):
    """M = Σ_s I_s v_s with one association v_s (n,) per sensor (``associations`` (S, n))."""

    name = "symbolic"

    def __init__(self, associations: FloatArray, vocabulary: Sequence[int] = ()) -> None:
        self.associations = np.asarray(associations, dtype=float)
        self.vocabulary = tuple(int(s) for s in vocabulary)

    @classmethod
    def random(
        cls, robot: Robot, rng: np.random.Generator, joints: np.ndarray, inter_limb: float = 0.2
    ) -> SymbolicConvention:
        """Arbitrary associations over ``joints``: every (joint, sign) among them gets a sensor first (so
        that any change of those joints can be asked for), then the other sensors get one at random;
        a sensor's joint is on its own limb unless drawn inter-limb (probability ``inter_limb``), and one
        association in four moves a second joint of that limb as well (a synergy). ``vocabulary`` lists the
        sensors of the first kind: a teacher who keeps to them has one touch for each joint and direction."""
        limb = limbs(robot)
        joint_limb = limb[robot.joint_ids]
        sensor_limb = np.array([limb[link_joint(robot, s)] for s in range(len(robot.skin))])
        wanted = [(j, sign) for j in joints for sign in (1.0, -1.0)]
        order = rng.permutation(len(robot.skin))
        associations = np.zeros((len(robot.skin), robot.nq))
        for k, s in enumerate(order):
            if k < len(wanted):
                j, sign = wanted[k]
            else:
                own = [j for j in joints if joint_limb[j] == sensor_limb[s]]
                pool = own if own and rng.random() > inter_limb else list(joints)
                j, sign = int(rng.choice(pool)), float(rng.choice([-1.0, 1.0]))
            associations[s, j] = sign * SYMBOLIC_STEP
            same = [i for i in joints if joint_limb[i] == joint_limb[j] and i != j]
            if same and rng.random() < 0.25:
                associations[s, int(rng.choice(same))] = float(rng.choice([-0.5, 0.5])) * SYMBOLIC_STEP
        return cls(associations, order[: len(wanted)])

    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        return touches @ self.associations


class MixedConvention(Convention):
    """Each sensor follows one of ``conventions``: ``assignment`` (S,) the index of its convention."""

    name = "mixed"

    def __init__(self, conventions: Sequence[Convention], assignment: np.ndarray) -> None:
        self.conventions = list(conventions)
        self.assignment = np.asarray(assignment, dtype=int)

    @classmethod
    def random(
        cls,
        conventions: Sequence[Convention],
        weights: Sequence[float],
        sensors: int,
        rng: np.random.Generator,
    ) -> MixedConvention:
        p = np.asarray(weights, dtype=float)
        return cls(conventions, rng.choice(len(conventions), size=sensors, p=p / p.sum()))

    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        out = np.zeros((len(touches), postures.shape[1]))
        for k, convention in enumerate(self.conventions):
            part = np.where(self.assignment == k, touches, 0.0)
            rows = np.flatnonzero(part.any(axis=1))
            if len(rows):
                out[rows] += convention.meaning(part[rows], postures[rows], gravity[rows])
        return out


class ContextSwitch(Convention):
    """``upright``'s meaning while the torso is upright (gravity within 45° of its standing direction),
    ``otherwise``'s meaning else: the same touch means different things standing and lying."""

    name = "context"

    def __init__(self, upright: Convention, otherwise: Convention, standing_gravity: FloatArray) -> None:
        self.upright, self.otherwise = upright, otherwise
        self.standing_gravity = np.asarray(standing_gravity, dtype=float)

    def meaning(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        up = gravity @ self.standing_gravity > np.cos(np.pi / 4)
        out = np.zeros((len(touches), postures.shape[1]))
        for mask, convention in ((up, self.upright), (~up, self.otherwise)):
            if mask.any():
                out[mask] = convention.meaning(touches[mask], postures[mask], gravity[mask])
        return out


def link_joint(robot: Robot, sensor: int) -> int:
    """The Pinocchio joint that carries a sensor's link."""
    return int(robot.model.frames[int(robot.skin.frame_ids[sensor])].parentJoint)


def limbs(robot: Robot) -> np.ndarray:
    """The limb of every Pinocchio joint (njoints,): the first joint below the last branching of its chain
    (the torso's branching into arms and head, the pelvis's into legs); 0 for the universe."""
    model = robot.model
    children = np.bincount(np.array(model.parents[1:], dtype=int), minlength=model.njoints)
    out = np.zeros(model.njoints, dtype=int)
    for j in range(1, model.njoints):
        k = j
        while model.parents[k] > 0 and children[model.parents[k]] <= 1:
            k = model.parents[k]
        out[j] = k
    return out


# ---------------------------------------------------------------------------------------- teachers
@dataclass
class Teacher:
    """A simulated teacher: ``convention``, ``instructions`` (tuples of sensor indices) with their push
    ``profiles`` (share of each sensor, max 1), reading ``noise`` (relative), ``slip`` (probability of
    pressing a neighbouring instruction instead), ``accept_cosine``, ``max_step`` (rad per touch) and
    ``habit``: an instruction the teacher has already used counts (1 + habit) times its improvement, so
    that a new one is only tried when it helps that much more (people keep to the touches they know)."""

    name: str
    convention: Convention
    instructions: tuple[tuple[int, ...], ...]
    profiles: tuple[FloatArray, ...]
    noise: float = 0.05
    slip: float = 0.03
    accept_cosine: float = 0.8
    max_step: float = 0.1
    habit: float = 1.0
    neighbours: tuple[tuple[int, ...], ...] = field(default=())

    @classmethod
    def create(
        cls,
        robot: Robot,
        name: str,
        convention: Convention,
        rng: np.random.Generator,
        sensors: Sequence[int] | None = None,
        **options: float,
    ) -> Teacher:
        """A teacher with an instruction for each of ``sensors`` (default every sensor): the sensor with up
        to two of its nearest sensors within 12 cm (one to three sensors pressed), profiles drawn in
        [0.6, 1]."""
        require_skin(robot)
        positions, _ = robot.skin_world(
            robot.posture("standing") if "standing" in robot.posture_names else robot.posture("neutral")
        )
        distance = np.linalg.norm(positions[:, None] - positions[None], axis=2)
        instructions, profiles, neighbours = [], [], []
        for s in range(len(positions)) if sensors is None else sensors:
            near = np.argsort(distance[s])[1:4]
            extra = int(rng.integers(0, 3))
            group = tuple(sorted({s, *[int(k) for k in near[:extra] if distance[s, k] < 0.12]}))
            instructions.append(group)
            profiles.append(rng.uniform(0.6, 1.0, len(group)))
            neighbours.append(tuple(int(k) for k in near))
        return cls(
            name, convention, tuple(instructions), tuple(profiles), neighbours=tuple(neighbours), **options
        )

    def touch_of(self, robot: Robot, k: int, strength: float) -> FloatArray:
        touch = np.zeros(len(robot.skin))
        touch[list(self.instructions[k])] = strength * self.profiles[k]
        return touch

    def unit_touches(self, robot: Robot) -> FloatArray:
        """Every instruction pressed at full strength (K, S)."""
        return np.array([self.touch_of(robot, k, 1.0) for k in range(len(self.instructions))])

    def choose(
        self,
        robot: Robot,
        desired: FloatArray,
        posture: FloatArray,
        gravity: FloatArray,
        watched: np.ndarray,
        known: Sequence[int] = (),
    ) -> tuple[int, float, FloatArray]:
        """The instruction and strength to press next, and its meaning, towards the change ``desired`` of
        the watched joints.

        The teacher plans the whole change as a sum of presses: nonnegative strengths s minimising
        ‖Δ_w − Σ_k s_k M_k,w‖ over the instructions' meanings M_k at this posture (``scipy.optimize.nnls``;
        a press cannot pull, so s ≥ 0), the ``known`` instructions' columns weighted by (1 + habit) so
        that the plan takes them first (people keep to the touches they know). It presses the planned
        instruction whose press alone (at its planned strength, or less if less brings the change closer)
        helps most, within [``MIN_STRENGTH``, 1] and a change of at most ``max_step`` rad on any joint: so
        each press makes the posture better (when understood as meant) and the presses keep to one
        consistent plan. Choosing the single best press among all (matching pursuit) zig-zags when, as with
        a passive or active convention, every press moves several joints at once; pressing the plan's
        largest term first makes the posture worse until the rest of the plan follows. With no planned
        press that helps, the single press of largest gain is taken."""
        units = self.unit_touches(robot)
        count = len(units)
        meanings = self.convention.meaning(units, np.tile(posture, (count, 1)), np.tile(gravity, (count, 1)))
        seen = meanings[:, watched]
        weight = np.ones(count)
        weight[list(known)] += self.habit
        columns = seen.T * weight
        damping = np.sqrt(PLAN_DAMPING * np.mean(np.einsum("jk,jk->k", columns, columns)))
        system = np.vstack([columns, damping * np.eye(count)])
        target = np.concatenate([desired[watched], np.zeros(count)])
        plan = nnls(system, target, maxiter=50 * count)[0] * weight
        along = seen @ desired[watched]
        norms = np.einsum("kj,kj->k", seen, seen)
        usable = (along > 0) & (norms > 1e-12)
        alone = np.where(usable, along / np.where(norms > 0, norms, 1.0), 0.0)
        planned = plan > 1e-9
        wanted = np.where(planned, np.minimum(plan, alone), alone)
        ceiling = np.minimum(1.0, self.max_step / np.maximum(np.abs(meanings).max(axis=1), 1e-12))
        strength = np.clip(wanted, MIN_STRENGTH, ceiling)
        gain = np.where(usable, 2 * strength * along - strength**2 * norms, -np.inf) * weight
        helps = planned & (gain > 0)
        k = int(np.argmax(np.where(helps, gain, -np.inf) if helps.any() else gain))
        return k, float(strength[k]), strength[k] * meanings[k]

    def press(self, robot: Robot, k: int, strength: float, rng: np.random.Generator) -> FloatArray:
        """The reading of pressing instruction ``k``: its sensors at ``strength`` times their shares, each
        with relative noise; with probability ``slip`` the hand lands on a neighbouring sensor instead."""
        if rng.random() < self.slip and self.neighbours:
            touch = np.zeros(len(robot.skin))
            touch[int(rng.choice(self.neighbours[k]))] = strength
        else:
            touch = self.touch_of(robot, k, strength)
        pressed = touch > 0
        touch[pressed] *= 1.0 + rng.normal(0.0, self.noise, int(pressed.sum()))
        return np.clip(touch, 0.0, 1.0)

    def satisfied(self, applied: FloatArray, meant: FloatArray) -> bool:
        a, m = np.linalg.norm(applied), np.linalg.norm(meant)
        if m < 1e-9:
            return a < 1e-3
        if a < 1e-9:
            return False
        return bool(applied @ meant / (a * m) >= self.accept_cosine and 0.5 <= a / m <= 2.0)


# --------------------------------------------------------------------------------------- sessions
def watched_joints(robot: Robot) -> np.ndarray:
    """Posture indices of the joints outside the chains of the feet (all joints for a robot without feet)."""
    model = robot.model
    actuated = {int(j): i for i, j in enumerate(robot.joint_ids)}
    legs: set[int] = set()
    for frame in robot.feet:
        joint = model.frames[robot.frame_id(frame)].parentJoint
        while joint > 0:
            if joint in actuated:
                legs.add(actuated[joint])
            joint = model.parents[joint]
    return np.array([i for i in range(robot.nq) if i not in legs], dtype=int)


def target_motion(robot: Robot, kind: str = "greeting") -> tuple[KeyframeMotion, KeyframeMotion]:
    """(start, target): nine keyframes one second apart, all standing at the start; the target a greeting
    or a dance (``TARGET_ROLES`` on the joints of ``ROLE_JOINTS``), each keyframe projected onto the
    feasible set with both feet held and balance (so that every target keyframe can be reached)."""
    if robot.name not in ROLE_JOINTS or kind not in TARGET_ROLES:
        raise InvalidInputError(
            f"no target motion {kind!r} for robot {robot.name!r}; motions {', '.join(TARGET_ROLES)} exist "
            f"for robots {', '.join(ROLE_JOINTS)}"
        )
    roles = TARGET_ROLES[kind]
    standing = robot.posture("standing")
    count = len(next(iter(roles.values())))
    targets = np.tile(standing, (count, 1))
    for role, values in roles.items():
        joint, sign = ROLE_JOINTS[robot.name][role]
        targets[:, robot.joint_index(joint)] += sign * np.asarray(values)
    feasible = [
        project_posture(robot, q, fixed_frames="feet", balance=True, start=standing).q for q in targets
    ]
    times = np.arange(count, dtype=float)
    start = KeyframeMotion(times, np.tile(standing, (count, 1)), robot.joint_names, "minimum_jerk")
    return start, KeyframeMotion(times, np.array(feasible), robot.joint_names, "minimum_jerk")


@dataclass(frozen=True)
class SessionResult:
    """What a session did: whether every keyframe ``reached`` its target within the tolerance; the counts
    (``touches``, ``corrections``, ``instructions`` = distinct instructions taught) and a person's
    ``seconds``; per touch whether it was ``corrected`` and the largest keyframe ``errors`` (rad) before
    it; the examples (touch readings, postures, gravity, meant responses); every posture the editor
    produced with its base pose; the final motion; ``why`` it stopped short of the target ("" if it
    reached it)."""

    teacher: str
    reached: bool
    touches: int
    corrections: int
    instructions: int
    seconds: float
    corrected: np.ndarray
    errors: FloatArray
    readings: FloatArray
    postures: FloatArray
    gravity: FloatArray
    responses: FloatArray
    produced: tuple[tuple[FloatArray, FloatArray | None], ...]
    motion: KeyframeMotion
    why: str = ""

    def corrections_per(self, window: int = 10) -> FloatArray:
        """Corrections in each block of ``window`` consecutive touches (the learning curve)."""
        blocks = len(self.corrected) // window
        return self.corrected[: blocks * window].reshape(blocks, window).sum(axis=1).astype(float)


def run_session(
    robot: Robot,
    teacher: Teacher,
    start: KeyframeMotion,
    target: KeyframeMotion,
    *,
    interpreter: TouchInterpreter | None = None,
    classifier: TouchClassifier | None = None,
    tolerance: float = 0.05,
    max_touches: int = 300,
    seed: int = 0,
) -> SessionResult:
    """Develop ``start`` into ``target`` by touch (module docstring). The editor holds both feet and keeps
    balance on a humanoid; ``interpreter`` defaults to a fresh kernel interpreter."""
    tolerance = check_real(tolerance, "tolerance", minimum=0.0, include_minimum=False, unit="rad")
    max_touches = check_count(max_touches, "max_touches")
    if target.joint_names != start.joint_names or not np.array_equal(target.times, start.times):
        raise InvalidInputError("target must have the start motion's joints and keyframe times")
    rng = np.random.default_rng(check_count(seed, "seed", minimum=0))
    interpreter = interpreter or TouchInterpreter(robot, "kernel")
    humanoid = bool(robot.feet) and robot.has_floating_base
    editor = TouchEditor(
        robot,
        start,
        interpreter,
        fixed_frames="feet" if humanoid else (),
        balance=humanoid,
        classifier=classifier,
    )
    watched = watched_joints(robot)
    log = SessionLog()
    while len(log.corrected) < max_touches:
        postures = editor.motion.postures
        gaps = np.abs(target.postures[:, watched] - postures[:, watched]).max(axis=1)
        log.totals.append(float(np.abs(target.postures[:, watched] - postures[:, watched]).sum()))
        if gaps.max() <= tolerance or log.stalled():
            break
        k = int(np.flatnonzero(gaps > tolerance)[0])  # frame by frame, in time order
        base = editor.base_poses[k]
        gravity = gravity_direction(robot, base) if robot.has_floating_base else WORLD_GRAVITY.copy()
        desired = target.postures[k] - postures[k]
        # the teacher sees the whole posture: small errors count, or the presses for the large ones grow them
        instruction, strength, meant = teacher.choose(
            robot, desired, postures[k], gravity, watched, sorted(log.used)
        )
        reading = teacher.press(robot, instruction, strength, rng)
        proposal = editor.touch(float(start.times[k]), reading)
        if teacher.satisfied(proposal.prediction[watched], meant[watched]):
            edit = editor.accept()
            log.add(False, instruction, gaps.max(), reading, postures[k], gravity, meant, edit)
        else:
            edit = editor.correct(meant)
            log.add(True, instruction, gaps.max(), reading, postures[k], gravity, meant, edit)
    final = np.abs(target.postures[:, watched] - editor.motion.postures[:, watched]).max()
    reached = bool(final <= tolerance)
    why = "" if reached else why_not_reached(robot, teacher, editor, target, watched, tolerance, log)
    return replace(log.result(teacher.name, reached, editor.motion, robot), why=why)


def why_not_reached(
    robot: Robot,
    teacher: Teacher,
    editor: TouchEditor,
    target: KeyframeMotion,
    watched: np.ndarray,
    tolerance: float,
    log: SessionLog,
) -> str:
    """Why a session stopped short, at the first keyframe still off its target, from the linear program
    (``scipy.optimize.linprog``) over nonnegative strengths s of the teacher's presses, to first order at
    that keyframe's posture (their meanings M_k there): the smallest t with |Δ_w − Σ_k s_k M_k,w| ≤ t on
    every watched joint. If t > ``tolerance``, no combination of the teacher's presses reaches the target
    from there (the joint that stays t off is named); else the least total strength that does is given,
    with whether the touches ran out or progress stalled."""
    postures = editor.motion.postures
    gaps = np.abs(target.postures[:, watched] - postures[:, watched]).max(axis=1)
    k = int(np.flatnonzero(gaps > tolerance)[0])
    base = editor.base_poses[k]
    gravity = gravity_direction(robot, base) if robot.has_floating_base else WORLD_GRAVITY.copy()
    units = teacher.unit_touches(robot)
    meanings = teacher.convention.meaning(
        units, np.tile(postures[k], (len(units), 1)), np.tile(gravity, (len(units), 1))
    )[:, watched]
    desired = (target.postures[k] - postures[k])[watched]
    stop = "stalled (no 1 % progress in 100 touches)" if log.stalled() else "ran out of touches"
    best, strengths = closest_combination(meanings, desired)
    left = desired - meanings.T @ strengths
    if best > tolerance:
        j = int(np.argmax(np.abs(left)))
        return (
            f"{stop} at keyframe {k}, {np.abs(desired).max():.3f} rad off: no combination of the teacher's "
            f"presses (any strengths, first order at this posture) brings every watched joint within "
            f"{tolerance:g} rad; the best leaves {robot.joint_names[watched[j]]} {left[j]:+.3f} rad off: the "
            "target is out of the convention's reach from here"
        )
    total = least_total_strength(meanings, desired, tolerance)
    return (
        f"{stop} at keyframe {k}, {np.abs(desired).max():.3f} rad off: the target is within the reach of the "
        f"teacher's presses (first order at this posture), with a total strength of at least {total:.3g} "
        "full presses"
    )


def closest_combination(meanings: FloatArray, desired: FloatArray) -> tuple[float, FloatArray]:
    """min over s ≥ 0 of maxⱼ |desired_j − (Mᵀ s)_j| (a linear program in (s, t)), and that s."""
    count, joints = meanings.shape
    ones = np.ones((joints, 1))
    upper = np.block([[meanings.T, -ones], [-meanings.T, -ones]])
    cost = np.zeros(count + 1)
    cost[-1] = 1.0
    solution = linprog(cost, A_ub=upper, b_ub=np.concatenate([desired, -desired]), bounds=(0, None))
    return float(solution.x[-1]), solution.x[:-1]


def least_total_strength(meanings: FloatArray, desired: FloatArray, tolerance: float) -> float:
    """min Σ s over s ≥ 0 with |desired − Mᵀ s| ≤ ``tolerance`` on every joint (a linear program)."""
    upper = np.vstack([meanings.T, -meanings.T])
    bound = np.concatenate([desired + tolerance, tolerance - desired])
    return float(linprog(np.ones(len(meanings)), A_ub=upper, b_ub=bound, bounds=(0, None)).fun)


@dataclass
class SessionLog:
    """What ``run_session`` records touch by touch."""

    corrected: list[bool] = field(default_factory=list)
    taught: set[int] = field(default_factory=set)
    used: set[int] = field(default_factory=set)
    totals: list[float] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    readings: list[FloatArray] = field(default_factory=list)
    postures: list[FloatArray] = field(default_factory=list)
    gravity: list[FloatArray] = field(default_factory=list)
    responses: list[FloatArray] = field(default_factory=list)
    produced: list[tuple[FloatArray, FloatArray | None]] = field(default_factory=list)

    def add(
        self,
        corrected: bool,
        instruction: int,
        error: float,
        reading: FloatArray,
        posture: FloatArray,
        gravity: FloatArray,
        meant: FloatArray,
        edit: object,
    ) -> None:
        self.corrected.append(corrected)
        self.used.add(instruction)
        if corrected:
            self.taught.add(instruction)
        self.errors.append(error)
        self.readings.append(reading)
        self.postures.append(posture.copy())
        self.gravity.append(gravity)
        self.responses.append(meant)
        self.produced.append((edit.result.q.copy(), edit.result.base_pose))

    def stalled(self, window: int = 100) -> bool:
        """No progress over the last ``window`` touches (the summed error of the watched joints over the
        keyframes has not fallen by 1 %)."""
        t = self.totals
        return len(t) > window and min(t[-window:]) > 0.99 * t[-window - 1]

    def result(self, name: str, reached: bool, motion: KeyframeMotion, robot: Robot) -> SessionResult:
        touches, corrections = len(self.corrected), int(sum(self.corrected))
        n, s = robot.nq, len(robot.skin)
        return SessionResult(
            name,
            reached,
            touches,
            corrections,
            len(self.taught),
            touches * PER_TOUCH_SECONDS + corrections * PER_CORRECTION_SECONDS,
            np.array(self.corrected, dtype=bool),
            np.array(self.errors),
            np.array(self.readings).reshape(-1, s),
            np.array(self.postures).reshape(-1, n),
            np.array(self.gravity).reshape(-1, 3),
            np.array(self.responses).reshape(-1, n),
            tuple(self.produced),
            motion,
        )


# --------------------------------------------------------------------------------------- analyses
def gini_index(values: FloatArray) -> FloatArray:
    """The Gini index of sparsity (Hurley & Rickard 2009) of each row of ``values`` (..., N): with the
    magnitudes sorted ascending c_(1) ≤ … ≤ c_(N), G = 1 − 2 Σ_k (c_(k)/‖c‖₁)(N − k + ½)/N; 0 for a
    uniform vector, 1 − 1/N for a one-hot one (→ 1); rows of zeros get 0."""
    c = np.sort(np.abs(np.asarray(values, dtype=float)), axis=-1)
    n = c.shape[-1]
    total = c.sum(axis=-1, keepdims=True)
    weights = (n - np.arange(1, n + 1) + 0.5) / n
    shares = np.divide(c, total, out=np.zeros_like(c), where=total > 0)
    gini = 1.0 - 2.0 * (shares * weights).sum(axis=-1)
    return np.where(total[..., 0] > 0, gini, 0.0)


def teacher_distance(
    first: Convention,
    second: Convention,
    touches: FloatArray,
    postures: FloatArray,
    gravity: FloatArray,
    floor: float = 1e-2,
    rescaled: bool = False,
) -> tuple[float, float]:
    """(dist, mean cosine): dist(u1, u2) = −log(mean cosine similarity of the two conventions' responses
    to the same touches) (slide "User dependency"), over the touches both respond to. The formula has no
    value when the mean similarity is ≤ 0 (opposite conventions); the mean is floored at ``floor``, so a
    distance of −log(floor) is a lower bound of an infinite one. With ``rescaled`` the similarity is first
    mapped to [0, 1] as (1 + mean cosine) / 2, so that unrelated conventions (cosine 0) are log 2 apart and
    only exactly opposite ones are infinitely far (floored the same way)."""
    a = first.meaning(touches, postures, gravity)
    b = second.meaning(touches, postures, gravity)
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    both = (na > 1e-12) & (nb > 1e-12)
    if not both.any():
        raise InvalidInputError("no touch has a response under both conventions: the distance is undefined")
    cosine = float(np.mean(np.einsum("ij,ij->i", a[both], b[both]) / (na[both] * nb[both])))
    similarity = 0.5 * (1.0 + cosine) if rescaled else cosine
    return float(-np.log(max(similarity, floor))), cosine
