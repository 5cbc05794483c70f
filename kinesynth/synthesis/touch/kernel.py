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
gate. Each group keeps its examples in contiguous preallocated tables that double when full (teaching one
example is an amortised O(1) append): the scaled contexts z_i with −½‖z_i‖² beside them, the responses over
their push strength M_i / σ_i, σ_i and the dataset row. The squared distance is expanded through the
stored norms, −½d_i² = z*·z_i − ½‖z_i‖² − ½‖z*‖², so that a prediction over E examples is one
matrix-vector product for the exponents, one in-place exp, and one matrix-vector product for
Σ_i a_i M_i / σ_i (clamping −½d_i² at 0 removes the rounding of the expansion at d_i = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinesynth.robots.model import Robot
from kinesynth.synthesis.touch.data import INITIAL_CAPACITY, TouchDataset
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


def grown(array: np.ndarray, size: int, capacity: int, axis: int) -> np.ndarray:
    """``array`` with room for ``capacity`` entries along ``axis``, its first ``size`` kept."""
    shape = list(array.shape)
    shape[axis] = capacity
    out = np.empty(shape, dtype=array.dtype)
    kept = (slice(None),) * axis + (slice(0, size),)
    out[kept] = array[kept]
    return out


class Group:
    """The examples that press one set of sensors, in contiguous preallocated tables (the module
    docstring's last paragraph), the first ``size`` entries filled: ``table`` (D + 1, capacity) has the
    columns [z_i; −½‖z_i‖²], ``responses`` (capacity, n) the rows M_i / σ_i, ``strengths`` σ_i and
    ``rows`` the examples' rows in the dataset."""

    __slots__ = ("responses", "rows", "sensors", "size", "strengths", "table")

    def __init__(self, sensors: np.ndarray, width: int, n: int) -> None:
        self.sensors = sensors
        self.size = 0
        self.table = np.empty((width + 1, INITIAL_CAPACITY))
        self.responses = np.empty((INITIAL_CAPACITY, n))
        self.strengths = np.empty(INITIAL_CAPACITY)
        self.rows = np.empty(INITIAL_CAPACITY, dtype=np.intp)

    def __len__(self) -> int:
        return self.size

    def reserve(self, count: int) -> None:
        """Room for ``count`` more examples: the capacity at least doubles when it grows."""
        need, capacity = self.size + count, len(self.strengths)
        if need <= capacity:
            return
        capacity = max(need, 2 * capacity)
        self.table = grown(self.table, self.size, capacity, 1)
        self.responses = grown(self.responses, self.size, capacity, 0)
        self.strengths = grown(self.strengths, self.size, capacity, 0)
        self.rows = grown(self.rows, self.size, capacity, 0)

    def append(self, z: FloatArray, responses: FloatArray, strengths: FloatArray, rows: np.ndarray) -> None:
        """Add examples: features z (m, D), responses M (m, n), push strengths σ (m,), dataset rows (m,)."""
        self.reserve(len(rows))
        filled = slice(self.size, self.size + len(rows))
        self.table[:-1, filled] = z.T
        self.table[-1, filled] = -0.5 * np.einsum("ij,ij->i", z, z)
        self.responses[filled] = responses / strengths[:, None]
        self.strengths[filled] = strengths
        self.rows[filled] = rows
        self.size += len(rows)

    def affinities(self, z: FloatArray) -> FloatArray:
        """a_i = exp(−½d_i²) between queries z (D,) or (m, D) and the examples, (E_g,) or (m, E_g), from
        −½d_i² = z*·z_i − ½‖z_i‖² − ½‖z*‖² (clamped at 0 against rounding)."""
        augmented = np.empty((*z.shape[:-1], z.shape[-1] + 1))
        augmented[..., :-1] = z
        augmented[..., -1] = 1.0
        exponent = augmented @ self.table[:, : self.size]
        exponent -= 0.5 * np.einsum("...i,...i->...", z, z)[..., None] if z.ndim > 1 else 0.5 * float(z @ z)
        np.minimum(exponent, 0.0, out=exponent)
        return np.exp(exponent, out=exponent)

    def weighted_responses(self, affinity: FloatArray) -> FloatArray:
        """Σ_i a_i M_i / σ_i, (n,) or (m, n), for affinities (E_g,) or (m, E_g)."""
        return affinity @ self.responses[: self.size]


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

    def pressed_sets(self, touches: FloatArray) -> list[tuple[bytes, np.ndarray, np.ndarray]]:
        """(key, sensors, rows) for each distinct non-empty pressed set among ``touches`` (E, S), rows in
        increasing order."""
        masks = touches > self.threshold
        rows_of: dict[bytes, list[int]] = {}
        for row, packed in enumerate(np.packbits(masks, axis=1)):
            rows_of.setdefault(packed.tobytes(), []).append(row)
        out = []
        for rows in rows_of.values():
            sensors = np.flatnonzero(masks[rows[0]])
            if len(sensors):  # nothing pressed: no instruction
                out.append((sensors.tobytes(), sensors, np.array(rows)))
        return out

    def features(
        self, touches: FloatArray, postures: FloatArray, gravity: FloatArray, sensors: np.ndarray
    ) -> tuple[FloatArray, FloatArray]:
        """Scaled context features z (so that d² = ‖z* − z_i‖²) and push strengths σ, for rows (or one
        row) that all press ``sensors``."""
        pushed = touches[..., sensors]
        strength = pushed.sum(axis=-1)
        profile = pushed / strength[..., None]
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
        touches = dataset.touches[start:]
        for key, sensors, picked in self.pressed_sets(touches):
            group = self._groups.get(key)
            if group is None:
                group = self._groups[key] = Group(sensors, self.robot.nq + 3 + len(sensors), self.robot.nq)
            rows = start + picked
            z, strength = self.features(
                touches[picked], dataset.postures[rows], dataset.gravity[rows], sensors
            )
            group.append(z, dataset.responses[rows], strength, rows)

    # ---------------------------------------------------------------------------------- predicting
    def predict_one(self, touch: FloatArray, posture: FloatArray, gravity: FloatArray) -> FloatArray:
        """Δq (n,) for one checked query (touch (S,), posture (n,), gravity (3,)): the weighted responses
        of the examples pressing the same sensors, plus the passive prior's share."""
        key, sensors = self.key(touch)
        if not len(sensors):
            return np.zeros(self.robot.nq)  # nothing pressed: no change
        prior = self.prior.predict_one(touch, posture)
        group = self._groups.get(key)
        if group is None:
            return prior
        z, strength = self.features(touch, posture, gravity, sensors)
        affinity = group.affinities(z)
        total = self.prior_weight + float(affinity.sum())
        if total <= 0.0:  # every affinity underflowed and the prior weight is 0: the prior answers
            return prior
        # Σ_i a_i ρ_i M_i / total = (σ* / total) Σ_i a_i (M_i / σ_i).
        out = (float(strength) / total) * group.weighted_responses(affinity)
        out += (self.prior_weight / total) * prior
        return out

    def predict(self, touches: FloatArray, postures: FloatArray, gravity: FloatArray) -> FloatArray:
        """Δq (M, n) for checked queries, each as ``predict_one``, vectorised per pressed set."""
        out = np.zeros((len(touches), self.robot.nq))
        prior_share = np.zeros(len(touches))
        for key, sensors, rows in self.pressed_sets(touches):
            prior_share[rows] = 1.0
            group = self._groups.get(key)
            if group is None:
                continue
            block = max(1, BLOCK_ENTRIES // len(group))
            for start in range(0, len(rows), block):
                picked = rows[start : start + block]
                z, strength = self.features(touches[picked], postures[picked], gravity[picked], sensors)
                affinity = group.affinities(z)
                total = self.prior_weight + affinity.sum(axis=1)
                vanished = total <= 0.0  # every affinity underflowed and the prior weight is 0
                total[vanished] = 1.0
                out[picked] = (strength / total)[:, None] * group.weighted_responses(affinity)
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
        z, strength = self.features(touch, posture, gravity, sensors)
        affinity = group.affinities(z)
        total = self.prior_weight + float(affinity.sum())
        if total <= 0.0:
            return KernelWeights(examples, 1.0)
        examples[group.rows[: group.size]] = (
            affinity * (float(strength) / total) / group.strengths[: group.size]
        )
        return KernelWeights(examples, self.prior_weight / total)
