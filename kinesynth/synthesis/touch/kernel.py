"""Kernel regression of touch instructions (slides "Learning algorithm" and "Kernel function").

The slides' learner is instance based: the posture change for the current touch I* in context C* is
a kernel-weighted sum of the stored responses, M* = Σ_i w(I*, I_i) M_i. The slide's kernel formula is
garbled in the source; its three stated properties, and the fragments that survive (a product of a
same-sensor indicator, a ratio I*(s)/I_i(s) of push values, and a factor that decays with the distance
between contexts), are what the kernel below implements:

**Same-sensor gate.** Let Ψ(I) = {s : I(s) > θ} be the sensors pressed above a threshold θ. An example
contributes only when exactly the same sensors are pressed: γ_i = [Ψ(I*) = Ψ(I_i)]. Pressing a subset or
a superset of an example's sensors is another instruction ("only a subset of sensors is pushed: ignore").

**Push scaling** ("stronger push = bigger effect"). With the push strength σ(I) = Σ_{s∈Ψ} I(s), an example
is scaled by the ratio ρ_i = σ(I*) / σ(I_i): the same touch pressed twice as hard gives twice the response.

**Context decay** ("closer context = stronger contribution"). The context is the posture q and the gravity
direction g; the push profile u(I) = I_Ψ / σ(I) (how the push is shared among the pressed sensors) is
compared alongside it. The squared distance

    d_i² = ‖q* − q_i‖² / (n ℓ_q²) + ‖g* − g_i‖² / ℓ_g² + ‖u* − u_i‖² / ℓ_u²

(the posture term is the mean squared joint difference, so ℓ_q is an RMS joint angle) gives the
affinity a_i = exp(−d_i² / 2).

**Weights and the prior.** The affinities are normalised Nadaraya-Watson style, with the passive
("pin and drag") interpretation M_0(I*, q*) as a prior of constant affinity a_0 (``prior_weight``):

    w_i = γ_i a_i ρ_i / (a_0 + Σ_j γ_j a_j),      w_0 = a_0 / (a_0 + Σ_j γ_j a_j),
    M*  = Σ_i w_i M_i + w_0 M_0(I*, q*).

Normalising keeps the answer on the scale of the taught responses however many examples agree (the
slide's unnormalised sum would double a response taught twice). Because a_0 > 0, a single example's weight
a_i ρ_i / (a_0 + a_i) still falls as its context moves away, and where no taught example applies (no
example with the same sensors, or every one many length scales away) the prediction is the passive prior.
Near a taught example (d_i ≈ 0) the prior's share is a_0 / (1 + a_0).

Examples are grouped by their pressed set, so a prediction only looks at the examples that pass the
gate, and teaching one example is an amortised O(1) append to its group.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.data import GrowableArray, TouchDataset
from kinesynth.synthesis.touch.passive import DEFAULT_GAIN, DEFAULT_STIFFNESS, PassiveModel
from kinesynth.validation import FloatArray, check_nonnegative, check_positive, check_real

__all__ = ["KernelModel", "KernelWeights"]

#: Query rows × examples per block of the distance matrix in ``predict`` (bounds its memory).
BLOCK_ENTRIES = 2_000_000


@dataclass(frozen=True)
class KernelWeights:
    """The kernel weights of one query: ``examples`` (E,) over the dataset's examples and ``prior`` w_0."""

    examples: FloatArray
    prior: float


class Group:
    """The examples that press one set of sensors, in contiguous growable tables arranged so that a
    prediction is two matrix-vector products: the augmented features [z_i, −½‖z_i‖²] (E, D + 1), the
    responses divided by their push strength M_i / σ_i (E, n), and per example σ_i and its dataset row."""

    def __init__(self, sensors: np.ndarray, width: int, n: int) -> None:
        self.sensors = sensors
        self.features = GrowableArray(width + 1)
        self.scaled_responses = GrowableArray(n)
        self.scalars = GrowableArray(2)

    def __len__(self) -> int:
        return len(self.scalars)

    def append(self, z: FloatArray, response: FloatArray, strength: float, row: int) -> None:
        self.features.append(np.append(z, -0.5 * float(z @ z)))
        self.scaled_responses.append(response / strength)
        self.scalars.append(np.array([strength, float(row)]))


class KernelModel:
    """The kernel of the module docstring over a ``TouchDataset``; see there for each hyperparameter."""

    def __init__(
        self,
        robot: Robot,
        threshold: float = 0.05,
        posture_scale: float = 0.25,
        gravity_scale: float = 0.25,
        profile_scale: float = 0.25,
        prior_weight: float = 1e-2,
        gain: float = DEFAULT_GAIN,
        stiffness: float | FloatArray = DEFAULT_STIFFNESS,
    ) -> None:
        self.robot = robot
        self.threshold = check_real(threshold, "threshold", minimum=0.0, maximum=1.0, include_maximum=False)
        self.posture_scale = check_positive(posture_scale, "posture_scale", unit="rad")
        self.gravity_scale = check_positive(gravity_scale, "gravity_scale")
        self.profile_scale = check_positive(profile_scale, "profile_scale")
        self.prior_weight = check_nonnegative(prior_weight, "prior_weight")
        self.prior = PassiveModel(robot, gain, stiffness, self.threshold)
        self._posture_factor = 1.0 / (self.posture_scale * np.sqrt(robot.nq))
        self._groups: dict[bytes, Group] = {}

    # ------------------------------------------------------------------------------------ features
    def key(self, touch: FloatArray) -> tuple[bytes, np.ndarray]:
        """The pressed set Ψ of one touch, as a dictionary key and as sensor indices."""
        sensors = np.flatnonzero(touch > self.threshold)
        return sensors.tobytes(), sensors

    def features(
        self, touches: FloatArray, postures: FloatArray, gravity: FloatArray, sensors: np.ndarray
    ) -> tuple[FloatArray, FloatArray]:
        """Scaled context features z (so that d² = ‖z* − z_i‖²) and push strengths σ, for rows (or one
        row) that all press ``sensors``."""
        pushed = touches[..., sensors]
        strength = pushed.sum(axis=-1)
        profile = pushed / np.expand_dims(strength, -1)
        parts = (
            postures * self._posture_factor,
            gravity * (1.0 / self.gravity_scale),
            profile * (1.0 / self.profile_scale),
        )
        return np.concatenate(parts, axis=-1), strength

    # ------------------------------------------------------------------------------------- storing
    def clear(self) -> None:
        self._groups = {}

    def add(self, dataset: TouchDataset, start: int) -> None:
        """Index the dataset's examples from row ``start`` on (amortised O(1) each)."""
        touches, postures = dataset.touches, dataset.postures
        gravity, responses = dataset.gravity, dataset.responses
        for row in range(start, len(dataset)):
            key, sensors = self.key(touches[row])
            if not len(sensors):
                continue  # nothing pressed: no instruction to learn
            group = self._groups.get(key)
            if group is None:
                group = self._groups[key] = Group(sensors, self.robot.nq + 3 + len(sensors), self.robot.nq)
            z, strength = self.features(touches[row], postures[row], gravity[row], sensors)
            group.append(z, responses[row], float(strength), row)

    # ---------------------------------------------------------------------------------- predicting
    def affinities(self, group: Group, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """exp(−½ d²) (m, E_g) between m queries (rows of ``z``) and the group's examples, computed in
        place as exp(z*·z_i − ½‖z_i‖² − ½‖z*‖²), and the normaliser a_0 + Σ_i a_i (m,)."""
        augmented = np.hstack([z, np.ones((len(z), 1))])
        exponent = augmented @ group.features.view.T
        # Rounding can leave −½d² a few ulps above 0 for a query at an example: exp gives 1 + O(1e-15).
        exponent -= 0.5 * np.sum(z * z, axis=1)[:, None]
        affinity = np.exp(exponent, out=exponent)
        return affinity, self.prior_weight + affinity.sum(axis=1)

    def group_weights(
        self, group: Group, z: FloatArray, strength: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Weights w_i (m, E_g) of the group's examples and the prior's w_0 (m,) for m queries."""
        affinity, total = self.affinities(group, z)
        vanished = total <= 0.0  # every affinity underflowed and the prior weight is 0: the prior answers
        total[vanished] = 1.0
        affinity *= (strength / total)[:, None]
        affinity /= group.scalars.view[:, 0]
        return affinity, np.where(vanished, 1.0, self.prior_weight / total)

    def predict(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        """Δq (M, n) for checked queries: the weighted responses of the examples pressing the same
        sensors, plus the passive prior's share."""
        out = np.zeros((len(touches), self.robot.nq))
        prior_share = np.ones(len(touches))
        by_key: dict[bytes, list[int]] = {}
        for i, touch in enumerate(touches):
            key, sensors = self.key(touch)
            if len(sensors):
                by_key.setdefault(key, []).append(i)
            else:
                prior_share[i] = 0.0  # nothing pressed: no change
        for key, rows in by_key.items():
            group = self._groups.get(key)
            if group is None:
                continue
            block = max(1, BLOCK_ENTRIES // len(group))
            for start in range(0, len(rows), block):
                picked = np.array(rows[start : start + block])
                z, strength = self.features(touches[picked], postures[picked], gravity[picked], group.sensors)
                affinity, total = self.affinities(group, z)
                vanished = total <= 0.0  # every affinity underflowed and the prior weight is 0
                total[vanished] = 1.0
                # Σ_i a_i ρ_i M_i / total = (σ* / total) Σ_i a_i (M_i / σ_i).
                out[picked] = (strength / total)[:, None] * (affinity @ group.scaled_responses.view)
                prior_share[picked] = np.where(vanished, 1.0, self.prior_weight / total)
        for i in np.flatnonzero(prior_share > 0.0):
            out[i] += prior_share[i] * self.prior.predict_one(touches[i], postures[i])
        return out

    def weights(
        self, touch: FloatArray, posture: FloatArray, gravity: FloatArray, size: int
    ) -> KernelWeights:
        """The weights w_i over a dataset of ``size`` examples, and w_0, for one checked query."""
        examples = np.zeros(size)
        key, sensors = self.key(touch)
        group = self._groups.get(key) if len(sensors) else None
        if group is None:
            return KernelWeights(examples, 1.0 if len(sensors) else 0.0)
        z, strength = self.features(touch[None], posture[None], gravity[None], sensors)
        weights, prior = self.group_weights(group, z, strength)
        examples[group.scalars.view[:, 1].astype(int)] = weights[0]
        return KernelWeights(examples, float(prior[0]))
