"""``TouchEditor``: editing a keyframe motion by touching the robot (slides "Tactile protocol", "Motion
development", "Teaching a new instruction").

The teacher watches the motion, touches the robot at a moment of it, and the robot changes the posture
of that moment:

1. ``touch(time, touch)`` picks the keyframe nearest ``time`` (or, with ``insert=True``, inserts a
   keyframe at ``time`` with the motion's posture there), reads the context (the keyframe's posture and
   the gravity direction of its base pose), and asks the interpreter for Δq;
2. with ``sparse`` settings, Δq is replaced by its sparse projection F ρ on motion primitives (keyframe
   differences and previous responses; slide "Keyframes selection"), under the joint limits and the
   linearised collision rows at the keyframe;
3. the edited posture is projected onto the feasible set (``apply_edit``: limits, self-collision at the
   margin, the fixed frames held, for a standing humanoid both feet and balance), and every posture is
   verified there against the true limits, distances and frame placements.

The result is a proposal: ``accept()`` applies it; ``correct(response)`` applies the teacher's own
Δq instead (projected the same way) and teaches it to the interpreter, so that the next touch of that
kind is understood ("the user needs to teach less and less"). ``undo()`` and ``redo()`` step through the
applied edits and restore the motion exactly; what the interpreter learned stays learned.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.errors import InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers.posture import PostureResult, apply_edit
from kinesynth.solvers.sparse_projection import SparseProjection, sparse_posture_edit
from kinesynth.synthesis.keyframes import KeyframeMotion
from kinesynth.synthesis.touch.classifier import TouchClassifier
from kinesynth.synthesis.touch.data import check_touch, gravity_direction
from kinesynth.synthesis.touch.interpreters import TouchInterpreter
from kinesynth.synthesis.touch.primitives import MotionPrimitives, motion_primitives
from kinesynth.validation import (
    FloatArray,
    check_base_pose,
    check_bool,
    check_count,
    check_nonnegative,
    check_posture,
    check_real,
)

__all__ = ["SparseSettings", "TouchEdit", "TouchEditor"]

#: Kinds of an edit: a proposal not yet applied, an accepted proposal, a teacher's correction.
PROPOSAL, ACCEPTED, CORRECTED = "proposal", "accepted", "corrected"


@dataclass(frozen=True)
class SparseSettings:
    """Sparse keyframe projection of each prediction: weight ``lam`` of ‖ρ‖₁, and which primitives."""

    lam: float
    from_keyframes: bool = True
    from_responses: bool = True
    max_responses: int = 50
    backend: str = "daqp"

    @classmethod
    def parse(cls, value: object) -> SparseSettings | None:
        """``None``, a λ, a mapping of the fields, or settings."""
        if value is None or isinstance(value, SparseSettings):
            return value
        fields = {"lam": value} if isinstance(value, int | float) and not isinstance(value, bool) else value
        if not isinstance(fields, Mapping):
            raise InvalidInputError(
                f"sparse must be None, a λ ≥ 0 or a mapping of SparseSettings fields, got {value!r}"
            )
        unknown = sorted(
            set(fields) - {"lam", "from_keyframes", "from_responses", "max_responses", "backend"}
        )
        if unknown:
            raise InvalidInputError(
                f"sparse has no field {unknown[0]!r}; fields: lam, from_keyframes, from_responses, max_responses, backend"
            )
        settings = cls(**fields)
        check_nonnegative(settings.lam, "sparse.lam")
        check_bool(settings.from_keyframes, "sparse.from_keyframes")
        check_bool(settings.from_responses, "sparse.from_responses")
        check_count(settings.max_responses, "sparse.max_responses", minimum=0)
        return settings


@dataclass(frozen=True)
class TouchEdit:
    """One edit: where (keyframe index and time, whether it was inserted), what was touched and the
    context, the interpreter's ``prediction`` Δq, the ``sparse`` projection (if any), the ``requested``
    Δq sent to the feasibility projection and its verified ``result`` (``result.q`` the new posture).
    ``response`` is the teacher's Δq for a correction."""

    kind: str
    keyframe: int
    time: float
    inserted: bool
    touch: FloatArray
    posture: FloatArray
    base_pose: FloatArray | None
    gravity: FloatArray
    prediction: FloatArray
    sparse: SparseProjection | None
    requested: FloatArray
    result: PostureResult
    response: FloatArray | None = None
    primitives: MotionPrimitives | None = None

    @property
    def delta(self) -> FloatArray:
        """The applied change of the keyframe's posture (feasible)."""
        return self.result.q - self.posture


@dataclass(frozen=True)
class EditorState:
    """A motion and the base pose of each of its keyframes (None for a fixed base)."""

    motion: KeyframeMotion
    base_poses: tuple[FloatArray | None, ...]


class TouchEditor:
    """Edits ``motion`` (a ``KeyframeMotion`` over ``robot.joint_names``) by touches interpreted by
    ``interpreter``; see the module docstring. ``fixed_frames`` (``"feet"`` for the soles), ``balance``
    and ``margin`` are those of ``project_posture``; ``sparse`` (None, λ, or ``SparseSettings`` fields)
    turns the sparse keyframe projection on; ``insert`` is the default of ``touch``'s option;
    ``base_poses`` gives the base pose of each keyframe (floating base; default ``robot.base_pose``);
    with a ``classifier`` (``TouchClassifier``), the presses it does not attribute to the user (self- and
    environment contact at the posture being played) are left out of each touch, so that a robot sitting
    on the floor or touching its own arm does not edit its motion."""

    def __init__(
        self,
        robot: Robot,
        motion: KeyframeMotion,
        interpreter: TouchInterpreter,
        fixed_frames: str | Sequence[str] = (),
        balance: bool = False,
        sparse: object = None,
        *,
        margin: float = 0.01,
        insert: bool = False,
        backend: str = "osqp",
        base_poses: Sequence[ArrayLike] | None = None,
        classifier: TouchClassifier | None = None,
    ) -> None:
        if not isinstance(motion, KeyframeMotion):
            raise InvalidInputError(f"motion must be a KeyframeMotion, got {type(motion).__name__}")
        if motion.joint_names != robot.joint_names:
            raise InvalidInputError(
                f"motion's joints must be robot {robot.name!r}'s joints in order (robot.joint_names); "
                f"got {motion.n_joints} joints starting {motion.joint_names[:3]}"
            )
        if not isinstance(interpreter, TouchInterpreter) or interpreter.robot is not robot:
            raise InvalidInputError(f"interpreter must be a TouchInterpreter of robot {robot.name!r}")
        self.robot = robot
        self.interpreter = interpreter
        self.fixed_frames = fixed_frames
        self.balance = check_bool(balance, "balance")
        self.sparse = SparseSettings.parse(sparse)
        self.margin = check_nonnegative(margin, "margin", unit="m")
        self.insert = check_bool(insert, "insert")
        self.backend = backend
        if classifier is not None and (
            not isinstance(classifier, TouchClassifier) or classifier.robot is not robot
        ):
            raise InvalidInputError(f"classifier must be None or a TouchClassifier of robot {robot.name!r}")
        self.classifier = classifier
        self._states = [EditorState(motion, self._base_poses(motion, base_poses))]
        self._edits: list[TouchEdit] = []
        self._position = 0  # the current state is _states[_position]; _edits[:_position] are applied
        self._pending: TouchEdit | None = None

    def _base_poses(
        self, motion: KeyframeMotion, poses: Sequence[ArrayLike] | None
    ) -> tuple[FloatArray | None, ...]:
        if not self.robot.has_floating_base:
            if poses is not None:
                raise InvalidInputError(
                    f"robot {self.robot.name!r} has a fixed base; base_poses must be None"
                )
            return (None,) * motion.n_keyframes
        if poses is None:
            return tuple(self.robot.base_pose.copy() for _ in range(motion.n_keyframes))
        if len(poses) != motion.n_keyframes:
            raise InvalidInputError(
                f"base_poses must give one pose per keyframe ({motion.n_keyframes}), got {len(poses)}"
            )
        return tuple(check_base_pose(p, f"base_poses[{i}]") for i, p in enumerate(poses))

    # ------------------------------------------------------------------------------------- state
    @property
    def motion(self) -> KeyframeMotion:
        """The current motion (every edit so far applied, less the undone ones)."""
        return self._states[self._position].motion

    @property
    def base_poses(self) -> tuple[FloatArray | None, ...]:
        return self._states[self._position].base_poses

    @property
    def history(self) -> tuple[TouchEdit, ...]:
        """The applied edits, oldest first, with their results (undone edits are not listed)."""
        return tuple(self._edits[: self._position])

    @property
    def pending(self) -> TouchEdit | None:
        """The proposal of the last ``touch``, until it is accepted, corrected or replaced."""
        return self._pending

    # ----------------------------------------------------------------------------------- editing
    def touch(self, time: float, touch: ArrayLike, insert: bool | None = None) -> TouchEdit:
        """Propose the edit of the keyframe nearest ``time`` for ``touch`` (S,); with ``insert`` a keyframe
        is inserted at ``time`` first (unless one is there). Returns the proposal (also ``pending``)."""
        touch = check_touch(self.robot, touch)
        motion = self.motion
        time = check_real(time, "time", minimum=motion.start_time, maximum=motion.end_time, unit="s")
        insert = self.insert if insert is None else check_bool(insert, "insert")
        times, postures = motion.times, motion.postures
        index = int(np.argmin(np.abs(times - time)))
        inserted = bool(insert and times[index] != time)
        base = self.base_poses[index]
        if self.classifier is not None:  # only the user's presses are instructions
            touch = self.classifier.classify_checked(touch, motion.at(time), base).user_touch(touch)
        if inserted:
            posture = motion.at(time)
            index = int(np.searchsorted(times, time))
        else:
            posture = postures[index].copy()
        gravity = gravity_direction(self.robot, base)
        prediction = self.interpreter.predict(touch, posture, gravity)
        sparse, primitives, result, requested = self._project(
            index, inserted, posture, base, prediction, True
        )
        self._pending = TouchEdit(
            PROPOSAL,
            index,
            time if inserted else float(times[index]),
            inserted,
            touch,
            posture,
            base,
            gravity,
            prediction,
            sparse,
            requested,
            result,
            primitives=primitives,
        )
        return self._pending

    def _project(
        self,
        index: int,
        inserted: bool,
        posture: FloatArray,
        base: FloatArray | None,
        wanted: FloatArray,
        sparse: bool,
    ) -> tuple[SparseProjection | None, MotionPrimitives | None, PostureResult, FloatArray]:
        """The sparse projection of ``wanted`` (when ``sparse`` and the editor asks for it) and the verified
        feasibility projection: (projection, primitives, result, the Δq requested of the feasibility step)."""
        options: dict[str, Any] = {
            "margin": self.margin,
            "fixed_frames": self.fixed_frames,
            "balance": self.balance,
            "base_pose": base,
            "backend": self.backend,
        }
        if self.sparse is None or not sparse:
            return None, None, apply_edit(self.robot, posture, wanted, **options), wanted
        primitives = self._primitives(index, inserted, posture)
        edit = sparse_posture_edit(
            self.robot,
            posture,
            wanted,
            primitives.matrix,
            self.sparse.lam,
            sparse_backend=self.sparse.backend,
            **options,
        )
        return edit.projection, primitives, edit.result, edit.projection.value

    def _primitives(self, index: int, inserted: bool, posture: FloatArray) -> MotionPrimitives:
        settings = self.sparse
        assert settings is not None
        keyframes = self.motion.postures
        if inserted:
            keyframes = np.insert(keyframes, index, posture, axis=0)
        responses = self.interpreter.dataset.responses if settings.from_responses else None
        return motion_primitives(keyframes, index, responses, settings.max_responses, settings.from_keyframes)

    def accept(self) -> TouchEdit:
        """Apply the pending proposal; returns the applied edit."""
        proposal = self._take_pending("accept")
        return self._apply(replace(proposal, kind=ACCEPTED))

    def correct(self, response: ArrayLike) -> TouchEdit:
        """Apply the teacher's Δq ``response`` (n,) for the pending touch instead of the proposal (projected
        onto the feasible set like any edit), and teach it to the interpreter."""
        proposal = self._take_pending("correct", keep=True)
        response = check_posture(response, self.robot.joint_names, "response", self.robot.name)
        _, _, result, requested = self._project(
            proposal.keyframe, proposal.inserted, proposal.posture, proposal.base_pose, response, False
        )
        edit = replace(
            proposal,
            kind=CORRECTED,
            sparse=None,
            primitives=None,
            requested=requested,
            result=result,
            response=response,
        )
        self.interpreter.teach(proposal.touch, proposal.posture, response, proposal.gravity)
        self._pending = None
        return self._apply(edit)

    def _take_pending(self, what: str, keep: bool = False) -> TouchEdit:
        proposal = self._pending
        if proposal is None:
            raise InvalidInputError(f"nothing to {what}: call touch(time, touch) first")
        if not keep:
            self._pending = None
        return proposal

    def _apply(self, edit: TouchEdit) -> TouchEdit:
        state = self._states[self._position]
        times, postures = state.motion.times, state.motion.postures
        poses = list(state.base_poses)
        if edit.inserted:
            times = np.insert(times, edit.keyframe, edit.time)
            postures = np.insert(postures, edit.keyframe, edit.result.q, axis=0)
            poses.insert(edit.keyframe, edit.result.base_pose)
        else:
            postures = postures.copy()
            postures[edit.keyframe] = edit.result.q
            poses[edit.keyframe] = edit.result.base_pose
        motion = KeyframeMotion(times, postures, state.motion.joint_names, state.motion.interpolation)
        del self._states[self._position + 1 :], self._edits[self._position :]
        self._states.append(EditorState(motion, tuple(poses)))
        self._edits.append(edit)
        self._position += 1
        return edit

    def undo(self) -> KeyframeMotion:
        """Step back over the last applied edit; returns the motion before it (exactly)."""
        if self._position == 0:
            raise InvalidInputError("nothing to undo: no edit has been applied")
        self._position -= 1
        self._pending = None
        return self.motion

    def redo(self) -> KeyframeMotion:
        """Re-apply the last undone edit; returns the motion after it (exactly)."""
        if self._position == len(self._edits):
            raise InvalidInputError("nothing to redo: no edit has been undone since the last one applied")
        self._position += 1
        self._pending = None
        return self.motion
