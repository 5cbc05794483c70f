"""``TouchInterpreter``: from a touch instruction and its context to a posture change Δq, learned from a
person's examples (slides "Interpretation: possible approaches", "Learning algorithm").

In scikit-learn style: ``fit`` replaces the taught examples, ``teach`` adds one online (amortised O(1)),
``predict`` and ``predict_many`` interpret touches. The methods:

- ``"kernel"``: instance-based kernel regression (``kinesynth.synthesis.touch.kernel``), with the passive
  convention as its prior where no example applies;
- ``"passive"``: the "pin and drag" convention of elastic joints, which needs no example
  (``kinesynth.synthesis.touch.passive``);
- ``"ridge"``, ``"tree"``, ``"elastic_net"``: the slides' baselines from scikit-learn
  (``kinesynth.synthesis.touch.learned``).

Every input is checked at this edge: touches (values in [0, 1], one per sensor of ``robot.skin``; errors
name the sensor and its link), postures (one value per joint), responses and gravity directions
(``None`` for the robot's default upright base; see ``kinesynth.synthesis.touch.data``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinesynth.errors import InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.data import (
    TouchDataset,
    check_gravity,
    check_touch,
    check_touches,
    gravity_direction,
    require_skin,
)
from kinesynth.synthesis.touch.kernel import KernelModel, KernelWeights
from kinesynth.synthesis.touch.learned import LEARNED_METHODS, LearnedModel
from kinesynth.synthesis.touch.passive import PassiveModel
from kinesynth.validation import FloatArray, check_array, check_choice, check_posture

__all__ = ["METHODS", "TouchInterpreter"]

METHODS = ("kernel", "passive", *LEARNED_METHODS)
PASSIVE_PARAMETERS = ("gain", "stiffness", "threshold")
KERNEL_PARAMETERS = (
    "threshold",
    "posture_scale",
    "gravity_scale",
    "profile_scale",
    "prior_weight",
    "gain",
    "stiffness",
)


def build_model(
    robot: Robot, method: str, params: dict[str, Any]
) -> KernelModel | PassiveModel | LearnedModel:
    if method in LEARNED_METHODS:
        return LearnedModel(robot, method, **params)
    allowed = KERNEL_PARAMETERS if method == "kernel" else PASSIVE_PARAMETERS
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise InvalidInputError(
            f"method {method!r} has no hyperparameter {unknown[0]!r}; its hyperparameters are: {', '.join(allowed)}"
        )
    return KernelModel(robot, **params) if method == "kernel" else PassiveModel(robot, **params)


def plain_vector(value: object, size: int) -> bool:
    """Whether ``value`` is already a float64 ndarray of shape (size,) (the checks' fast path)."""
    return type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,)


class TouchInterpreter:
    """Interprets touches on ``robot`` as posture changes; ``method`` and its hyperparameters as above.

    ``dataset`` holds the taught examples (a ``TouchDataset``, saved and loaded as NPZ).
    """

    def __init__(self, robot: Robot, method: str = "kernel", **hyperparameters: Any) -> None:
        require_skin(robot)
        self.robot = robot
        self.method = check_choice(method, "method", METHODS)
        self.hyperparameters = dict(hyperparameters)
        self._model = build_model(robot, self.method, dict(hyperparameters))
        self.dataset = TouchDataset.for_robot(robot)

    def __repr__(self) -> str:
        return f"TouchInterpreter({self.robot.name!r}, method={self.method!r}, {len(self.dataset)} examples)"

    @property
    def n_examples(self) -> int:
        return len(self.dataset)

    # ------------------------------------------------------------------------------------- checks
    def _postures(self, postures: ArrayLike, count: int, name: str) -> FloatArray:
        return check_array(postures, name, shape=(count, self.robot.nq), labels=self.robot.joint_names)

    def _one(self, posture: ArrayLike, name: str) -> FloatArray:
        return check_posture(posture, self.robot.joint_names, name, self.robot.name)

    def _query(
        self, touch: ArrayLike, posture: ArrayLike, gravity: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """One checked query: touch (S,), posture (n,), gravity direction (3,). A float64 vector that
        already holds valid values is taken as it is (a few vector comparisons); anything else goes through
        the full checks, whose errors name the bad entry."""
        robot = self.robot
        if not (plain_vector(touch, len(robot.skin)) and bool(((touch >= 0.0) & (touch <= 1.0)).all())):
            touch = check_touch(robot, touch)
        if not (plain_vector(posture, robot.nq) and bool(np.isfinite(posture).all())):
            posture = self._one(posture, "posture")
        direction = gravity_direction(robot) if gravity is None else check_gravity(robot, gravity, 1)[0]
        return touch, posture, direction

    # ----------------------------------------------------------------------------------- learning
    def fit(
        self, touches: ArrayLike, postures: ArrayLike, responses: ArrayLike, gravity: ArrayLike | None = None
    ) -> TouchInterpreter:
        """Replace the taught examples by touches (E, S), postures (E, n), responses Δq (E, n) and gravity
        directions (E, 3) or (3,) or None; returns ``self``."""
        touches = check_touches(self.robot, touches)
        count = len(touches)
        postures = self._postures(postures, count, "postures")
        responses = self._postures(responses, count, "responses")
        dataset = TouchDataset.for_robot(self.robot)
        dataset.append(touches, postures, check_gravity(self.robot, gravity, count), responses)
        return self.fit_dataset(dataset)

    def fit_dataset(self, dataset: TouchDataset) -> TouchInterpreter:
        """Use the examples of ``dataset`` (refused when taught on another robot); returns ``self``."""
        if not isinstance(dataset, TouchDataset):
            raise InvalidInputError(f"dataset must be a TouchDataset, got {type(dataset).__name__}")
        dataset.check_robot(self.robot)
        self.dataset = dataset
        if not isinstance(self._model, PassiveModel):
            self._model.clear()
            self._model.add(dataset, 0)
        return self

    def teach(
        self, touch: ArrayLike, posture: ArrayLike, response: ArrayLike, gravity: ArrayLike | None = None
    ) -> TouchInterpreter:
        """Add one example online (amortised O(1)); returns ``self``."""
        touch, posture, direction = self._query(touch, posture, gravity)
        response = self._one(response, "response")
        start = len(self.dataset)
        self.dataset.append(touch[None], posture[None], direction[None], response[None])
        if not isinstance(self._model, PassiveModel):
            self._model.add(self.dataset, start)
        return self

    # --------------------------------------------------------------------------------- predicting
    def predict(self, touch: ArrayLike, posture: ArrayLike, gravity: ArrayLike | None = None) -> FloatArray:
        """Δq (n,) for one touch (S,) at posture (n,) and gravity direction (3,) or None."""
        touch, posture, direction = self._query(touch, posture, gravity)
        if isinstance(self._model, KernelModel):  # the single-query path, without batching overhead
            return self._model.predict_one(touch, posture, direction)
        return self._model.predict(touch[None], posture[None], direction[None])[0]

    def predict_many(
        self, touches: ArrayLike, postures: ArrayLike, gravity: ArrayLike | None = None
    ) -> FloatArray:
        """Δq (M, n) for touches (M, S) at postures (M, n) (or one posture (n,) for all)."""
        touches = check_touches(self.robot, touches)
        count = len(touches)
        array = np.asarray(postures)
        if array.ndim == 1:
            postures = np.tile(self._one(array, "postures"), (count, 1))
        postures = self._postures(postures, count, "postures")
        return self._model.predict(touches, postures, check_gravity(self.robot, gravity, count))

    def kernel_weights(
        self, touch: ArrayLike, posture: ArrayLike, gravity: ArrayLike | None = None
    ) -> KernelWeights:
        """The kernel method's weights of one query: w_i over ``dataset`` and the passive prior's w_0."""
        if not isinstance(self._model, KernelModel):
            raise InvalidInputError(
                f"kernel_weights needs method='kernel', this interpreter uses {self.method!r}"
            )
        touch, posture, direction = self._query(touch, posture, gravity)
        return self._model.weights(touch, posture, direction, len(self.dataset))
