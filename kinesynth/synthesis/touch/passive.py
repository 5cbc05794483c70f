"""The passive interpretation of a touch: the "pin and drag" convention (slide "Different levels of
abstraction": "imagine to have elastic joints").

The robot's joints are imagined elastic, with stiffness K (N·m/rad), the base pinned. A press of value
I_s on sensor s is a force of ``gain``·I_s newtons pushing into the surface, along −n_s (n_s the sensor's
outward normal) at the sensor point; through the Jacobian J_s (3, n) of that point over the actuated
joints it loads the joints with τ = Σ_s J_sᵀ(−n_s)·gain·I_s, and the elastic joints deflect statically by

    Δq = gain · K⁻¹ Σ_{s ∈ Ψ} J_sᵀ (−n_s) I_s,        Ψ the sensors pressed above ``threshold``.

To first order the sensor point moves by δp_s = J_s Δq. For a press on one sensor,
δp_s · (−n_s) = gain · I_s · (J_sᵀ n_s)ᵀ K⁻¹ (J_sᵀ n_s) ≥ 0, with equality only when no joint can move
the point along its normal: the surface yields along the push, as a pinned and dragged body would.
The model needs no taught example; kernel regression falls back on it where no example applies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from kinesynth.errors import InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers.rows import cross
from kinesynth.validation import FloatArray, as_float_array, check_nonnegative, check_positive

__all__ = ["DEFAULT_GAIN", "DEFAULT_STIFFNESS", "PassiveModel"]

#: Force of a full press (sensor value 1), N.
DEFAULT_GAIN = 10.0
#: Joint stiffness of the imagined elastic joints, N·m/rad (for prismatic joints N/m).
DEFAULT_STIFFNESS = 20.0


class PassiveModel:
    """Δq = gain · K⁻¹ Σ_s J_sᵀ(−n_s) I_s at the touched posture (the module docstring's equation)."""

    def __init__(
        self,
        robot: Robot,
        gain: float = DEFAULT_GAIN,
        stiffness: float | ArrayLike = DEFAULT_STIFFNESS,
        threshold: float = 0.0,
    ) -> None:
        self.robot = robot
        self.gain = check_positive(gain, "gain", unit="N")
        self.threshold = check_nonnegative(threshold, "threshold", maximum=1.0)
        k = as_float_array(stiffness, "stiffness")
        if k.ndim == 0:
            k = np.full(robot.nq, float(k))
        if k.shape != (robot.nq,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise InvalidInputError(
                f"stiffness must be a positive number or {robot.nq} positive numbers (N·m/rad, one per joint "
                f"of robot {robot.name!r}), got {np.asarray(stiffness).tolist()!r}"
            )
        self.compliance = 1.0 / k
        self._data = robot.model.createData()
        skin = robot.skin
        model = robot.model
        self._joints = np.array([model.frames[int(f)].parentJoint for f in skin.frame_ids], dtype=int)
        # Sensor positions and normals in their joint's frame.
        to_joint = [model.frames[int(f)].placement for f in skin.frame_ids]
        self._local_points = np.array(
            [m.rotation @ p + m.translation for m, p in zip(to_joint, skin.positions, strict=True)]
        ).reshape(-1, 3)
        self._local_normals = np.array(
            [m.rotation @ n for m, n in zip(to_joint, skin.normals, strict=True)]
        ).reshape(-1, 3)

    def normal_rows(self, q: FloatArray, sensors: np.ndarray) -> FloatArray:
        """Rows n_sᵀ J_s (len(sensors), n) at posture ``q``: how each joint moves each sensor point along
        its outward normal (m/rad), with the base pinned.

        In the frame of the sensor's joint, with its Jacobian [v; ω] (the velocity of the joint's origin and
        the angular velocity, local axes), a point p of the body moves at v + ω × p, so
        nᵀJ_p = nᵀv + (p × n)ᵀω; only the joints on the path to the root are walked.
        """
        robot, data = self.robot, self._data
        rows = np.zeros((len(sensors), robot.nq))
        if not len(sensors):
            return rows
        configuration = robot.to_configuration(q)
        joints = self._joints[sensors]
        for joint in np.unique(joints):
            picked = np.flatnonzero(joints == joint)
            jacobian = pin.computeJointJacobian(robot.model, data, configuration, int(joint))[
                :, robot.v_index
            ]
            points, normals = self._local_points[sensors[picked]], self._local_normals[sensors[picked]]
            rows[picked] = normals @ jacobian[:3] + cross(points, normals) @ jacobian[3:]
        return rows

    def predict_one(self, touch: FloatArray, q: FloatArray) -> FloatArray:
        """Δq (n,) for one checked touch (S,) at posture ``q`` (n,)."""
        sensors = np.flatnonzero(touch > self.threshold)
        rows = self.normal_rows(q, sensors)
        return -self.gain * self.compliance * (touch[sensors] @ rows)

    def predict(
        self, touches: FloatArray, postures: FloatArray, gravity: FloatArray | None = None
    ) -> FloatArray:
        """Δq (M, n) for checked touches (M, S) at postures (M, n); gravity plays no part (the base is pinned)."""
        return np.array([self.predict_one(t, q) for t, q in zip(touches, postures, strict=True)]).reshape(
            len(touches), self.robot.nq
        )
