"""Motion primitives for the sparse keyframe projection (slides "Motion primitives", "Keyframes selection").

The slides found that "keyframe-derived" motion primitives (differences between the postures of the
whole motion) and "motor response-derived" ones (the posture changes taught so far) are very similar, so
that "seen keyframes" can improve the mapping: an initial prediction p is replaced by its sparse
projection F ρ on the span of a few primitives F = [F_1 … F_K]. The columns here are

- for the edited keyframe i, the differences q_j − q_i towards every other keyframe j (moving this
  keyframe towards a posture already seen in the motion);
- the differences q_{j+1} − q_j of consecutive keyframes (the motion's own changes);
- the most recent taught responses Δq.

Each column is scaled to unit Euclidean norm, so that λ‖ρ‖₁ prices every primitive alike and ρ is in
radians along it; zero columns and exact duplicates (up to sign) are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinesynth.errors import InvalidInputError
from kinesynth.validation import FloatArray, check_array

__all__ = ["MotionPrimitives", "motion_primitives"]

#: Columns shorter than this (rad) are dropped.
ZERO_NORM = 1e-9


@dataclass(frozen=True)
class MotionPrimitives:
    """Unit-norm primitives ``matrix`` (n, K), a ``label`` per column."""

    matrix: FloatArray
    labels: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.labels)


def motion_primitives(
    keyframes: FloatArray,
    keyframe: int,
    responses: FloatArray | None = None,
    max_responses: int = 50,
    from_keyframes: bool = True,
) -> MotionPrimitives:
    """The primitives of the module docstring for editing keyframe ``keyframe`` of ``keyframes`` (K, n),
    with up to ``max_responses`` of the most recent ``responses`` (E, n)."""
    keyframes = check_array(keyframes, "keyframes", shape=(None, None))
    count, n = keyframes.shape
    if not 0 <= keyframe < count:
        raise InvalidInputError(f"keyframe must be an index in [0, {count - 1}], got {keyframe}")
    columns: list[FloatArray] = []
    labels: list[str] = []
    if from_keyframes:
        for j in range(count):
            if j != keyframe:
                columns.append(keyframes[j] - keyframes[keyframe])
                labels.append(f"keyframe {j} - keyframe {keyframe}")
        for j in range(count - 1):
            columns.append(keyframes[j + 1] - keyframes[j])
            labels.append(f"keyframe {j + 1} - keyframe {j}")
    if responses is not None and max_responses > 0:
        responses = check_array(responses, "responses", shape=(None, n))
        first = max(0, len(responses) - max_responses)
        for e in range(first, len(responses)):
            columns.append(responses[e])
            labels.append(f"response {e}")
    return unique_unit_columns(columns, labels, n)


def unique_unit_columns(columns: list[FloatArray], labels: list[str], n: int) -> MotionPrimitives:
    """Columns scaled to unit norm; zero columns and repeats (either sign) left out, first kept."""
    kept: list[FloatArray] = []
    kept_labels: list[str] = []
    for column, label in zip(columns, labels, strict=True):
        norm = float(np.linalg.norm(column))
        if norm < ZERO_NORM:
            continue
        unit = column / norm
        if any(abs(float(unit @ other)) > 1.0 - 1e-12 for other in kept):
            continue
        kept.append(unit)
        kept_labels.append(label)
    matrix = np.column_stack(kept) if kept else np.zeros((n, 0))
    return MotionPrimitives(matrix, tuple(kept_labels))
