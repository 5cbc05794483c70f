"""The slides' baselines for the touch-to-posture mapping, from scikit-learn (slides "Mapping linearity"
and "Mapping sparsity").

- ``"ridge"``: linear (ridge) regression, Δq = b I + β, penalty ``alpha``‖b‖²; the slides found it
  generalises poorly, with errors up to two orders of magnitude above kernel regression.
- ``"tree"``: a regression tree (CART) over the touch and its context, which "can improve the situation,
  exploiting the context" (the slides' tree splits on joint angles and accelerometer values).
- ``"elastic_net"``: the sparse linear map of the slide "Mapping sparsity", M = B [I; 1] with rows
  B(k) = [b(k) β(k)], each output k chosen by

      min  1/(2e) Σ_i (M_i(k) − B(k)[I_i; 1])² + λ[(1 − α)/2 ‖b(k)‖₂² + α ‖b(k)‖₁]

  (Friedman, Hastie & Tibshirani 2010; scikit-learn's ``ElasticNet`` with ``alpha`` = λ and ``l1_ratio`` = α,
  the intercept being β).

Features: ``"touch"`` is I alone (the slides' linear maps), ``"context"`` is [I, q, g] (touch, posture and
gravity direction). Ridge and the elastic net default to ``"touch"``, the tree to ``"context"``.
scikit-learn refits from all examples; ``teach`` only appends and marks the model stale, and the next
prediction refits.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import ElasticNet, Ridge
from sklearn.tree import DecisionTreeRegressor

from kinesynth.errors import InvalidInputError, KinesynthWarning
from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.data import TouchDataset
from kinesynth.validation import (
    FloatArray,
    check_choice,
    check_count,
    check_nonnegative,
    check_positive,
    check_real,
)

__all__ = ["FEATURES", "LEARNED_METHODS", "LearnedModel"]

LEARNED_METHODS = ("ridge", "tree", "elastic_net")
FEATURES = ("touch", "context")
DEFAULT_FEATURES = {"ridge": "touch", "tree": "context", "elastic_net": "touch"}


def estimator(method: str, params: dict[str, Any]) -> Any:
    """The scikit-learn estimator of ``method`` with checked hyperparameters."""
    if method == "ridge":
        return Ridge(alpha=check_nonnegative(params.get("alpha", 1.0), "alpha"))
    if method == "tree":
        depth = params.get("max_depth")
        return DecisionTreeRegressor(
            max_depth=None if depth is None else check_count(depth, "max_depth"),
            min_samples_leaf=check_count(params.get("min_samples_leaf", 1), "min_samples_leaf"),
            random_state=check_count(params.get("seed", 0), "seed", minimum=0),
        )
    return ElasticNet(
        alpha=check_positive(params.get("alpha", 1e-3), "alpha"),
        l1_ratio=check_real(params.get("l1_ratio", 0.5), "l1_ratio", minimum=0.0, maximum=1.0),
        max_iter=check_count(params.get("max_iter", 10_000), "max_iter"),
        tol=check_positive(params.get("tol", 1e-6), "tol"),
    )


ALLOWED = {
    "ridge": ("alpha", "features"),
    "tree": ("max_depth", "min_samples_leaf", "seed", "features"),
    "elastic_net": ("alpha", "l1_ratio", "max_iter", "tol", "features"),
}


class LearnedModel:
    """A scikit-learn regressor from touch (and context) features to Δq, refitted lazily."""

    def __init__(self, robot: Robot, method: str, **params: Any) -> None:
        unknown = sorted(set(params) - set(ALLOWED[method]))
        if unknown:
            raise InvalidInputError(
                f"method {method!r} has no hyperparameter {unknown[0]!r}; its hyperparameters are: "
                f"{', '.join(ALLOWED[method])}"
            )
        self.robot = robot
        self.method = method
        self.features = check_choice(params.pop("features", DEFAULT_FEATURES[method]), "features", FEATURES)
        self.params = params
        self._estimator = estimator(method, params)
        self._dataset: TouchDataset | None = None
        self._fitted_size = 0

    def inputs(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        return touches if self.features == "touch" else np.hstack([touches, postures, gravity])

    def clear(self) -> None:
        self._fitted_size = 0

    def add(self, dataset: TouchDataset, start: int) -> None:
        """Note the examples from ``start`` on; the estimator is refitted at the next prediction."""
        self._dataset = dataset

    def refit(self) -> None:
        dataset = self._dataset
        if dataset is None or not len(dataset):
            raise InvalidInputError(
                f"the {self.method!r} interpreter has no examples yet: fit or teach it before predicting "
                "(the 'kernel' and 'passive' methods can predict without examples)"
            )
        x = self.inputs(dataset.touches, dataset.postures, dataset.gravity)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            self._estimator.fit(x, dataset.responses)
        if any(issubclass(w.category, ConvergenceWarning) for w in caught):
            warnings.warn(
                f"the {self.method!r} interpreter's fit did not converge on {len(dataset)} examples "
                "(scikit-learn's coordinate descent); raise max_iter or tol",
                KinesynthWarning,
                stacklevel=4,
            )
        self._fitted_size = len(dataset)

    def predict(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        if self._dataset is None or self._fitted_size != len(self._dataset):
            self.refit()
        out = self._estimator.predict(self.inputs(touches, postures, gravity))
        return np.asarray(out, dtype=float).reshape(len(touches), self.robot.nq)
