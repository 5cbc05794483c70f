"""Keytime correspondence across the examples of one verb: which keytimes every example shares.

The thesis (ch. III, "Motion Segmentation and KeyTimes") keeps "the most examples with the highest
number of KeyTimes" and names the cost in its conclusions: the segmentation "is extremely susceptible
to even minor fluctuations in the kinematic centroid trajectory that result in the detection of a
local maxima", so that "only minor deviations in structure" eliminate an example. It proposes to judge
a maximum by "its relative percent increase". Two alignments:

``alignment="thesis"``
    The thesis' selection (:func:`~kinesynth.synthesis.segmentation.select_examples`): the largest
    group of examples with equal keytime counts is kept, every other example dropped.

``alignment="matched"`` (the default)
    The keytime set is chosen jointly, by matching centroid maxima across the examples. A reference
    example is taken from the thesis' group (the one whose maxima lie nearest the group's mean phases).
    Every example's interior maxima are matched to the reference's by an order-preserving alignment
    (dynamic programming over the two sequences, maxima at phases ``t / duration``): a match costs the
    phase difference (at most ``MAX_PHASE_SHIFT``), leaving a maximum unmatched costs its prominence as a
    fraction of the centroid-distance range (the "relative percent increase").

    The *mismatch* of an example is the largest prominence left unmatched on either side, divided by the
    prominence of the reference's typical maximum (the median of its maxima's; the whole range, 1, when it
    has none). A maximum that stands out as much as the reference's own maxima is structure: an extra or
    a missing curl has a mismatch of about 1. An example whose mismatch exceeds ``MAX_MISMATCH`` cannot be
    registered and is dropped, the report giving that figure and the maximum concerned; every other
    example is kept. The keytimes are the reference's maxima matched in every kept example (first and last
    sample included), each example's keytime being its own matched maximum. A spurious maximum (a bump
    that makes one more peak, standing out by less than half a typical maximum) is thus left out of the
    keytime set instead of eliminating its example.

When every example has the same maxima at nearby phases, both alignments give the same keytimes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.segmentation import select_examples
from kinesynth.trajectory import FloatArray

__all__ = ["ALIGNMENTS", "MAX_MISMATCH", "MAX_PHASE_SHIFT", "Alignment", "Peaks", "align_examples"]

ALIGNMENTS = ("matched", "thesis")
#: largest relative prominence (fraction of the centroid-distance range) a maximum left unmatched may have
MAX_MISMATCH = 0.5
#: largest phase difference (fraction of the duration) between two matched maxima
MAX_PHASE_SHIFT = 0.2


@dataclass(frozen=True)
class Peaks:
    """One example's keytime instants (s from its start, first and last included) and the relative
    prominence of each interior one (fraction of its centroid-distance range)."""

    instants: FloatArray
    prominences: FloatArray

    @property
    def phases(self) -> FloatArray:
        """Interior keytimes as fractions of the duration."""
        return self.instants[1:-1] / self.instants[-1]


@dataclass(frozen=True)
class Alignment:
    """Which examples are kept, their keytime instants, and how well each matched the reference."""

    kept: tuple[int, ...]
    dropped: tuple[tuple[int, str], ...]
    keytimes: tuple[FloatArray, ...]  #: per example: kept examples' shared keytimes, else its own
    num_keytimes: int
    reference: int | None  #: the reference example (matched alignment)
    mismatch: tuple[float, ...]  #: per example: the largest relative prominence left unmatched


def align_examples(peaks: Sequence[Peaks], alignment: str) -> Alignment:
    """The keytime correspondence of ``peaks`` (one per example) by ``alignment`` (see the module notes)."""
    selection = select_examples([len(p.instants) for p in peaks])
    if alignment == "thesis":
        return Alignment(
            kept=selection.kept,
            dropped=selection.dropped,
            keytimes=tuple(p.instants for p in peaks),
            num_keytimes=selection.num_keytimes,
            reference=None,
            mismatch=tuple(0.0 if i in selection.kept else float("nan") for i in range(len(peaks))),
        )
    if alignment != "matched":
        raise InvalidInputError(
            f"alignment must be one of {', '.join(map(repr, ALIGNMENTS))}; got {alignment!r}"
        )
    return _matched(peaks, list(selection.kept))


def _reference(peaks: Sequence[Peaks], group: list[int]) -> int:
    phases = np.array([peaks[i].phases for i in group])
    if phases.shape[1] == 0:
        return group[0]
    return group[int(np.argmin(np.linalg.norm(phases - phases.mean(axis=0), axis=1)))]


def match_peaks(reference: Peaks, example: Peaks) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Order-preserving matching of interior maxima: (pairs (reference k, example k)), unmatched
    reference maxima, unmatched example maxima. Minimises the summed phase differences of the pairs plus
    the relative prominences left unmatched; pairs differ by at most ``MAX_PHASE_SHIFT`` in phase.

    Edit-distance dynamic programming over the two short sequences (a few maxima each), in plain floats."""
    r, p = reference.phases.tolist(), example.phases.tolist()
    a, b = reference.prominences.tolist(), example.prominences.tolist()
    m, n = len(r), len(p)
    cost = [[0.0] * (n + 1) for _ in range(m + 1)]
    step = [["example"] * (n + 1) for _ in range(m + 1)]  # the move that reached each cell
    for i in range(1, m + 1):
        cost[i][0], step[i][0] = cost[i - 1][0] + a[i - 1], "reference"
    for j in range(1, n + 1):
        cost[0][j] = cost[0][j - 1] + b[j - 1]
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            shift = abs(r[i - 1] - p[j - 1])
            options = [(cost[i - 1][j] + a[i - 1], "reference"), (cost[i][j - 1] + b[j - 1], "example")]
            if shift <= MAX_PHASE_SHIFT:
                options.insert(0, (cost[i - 1][j - 1] + shift, "pair"))
            cost[i][j], step[i][j] = min(options, key=lambda option: option[0])
    pairs, lone_reference, lone_example = [], [], []
    i, j = m, n
    while i > 0 or j > 0:
        move = step[i][j]
        if move == "pair":
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif move == "reference":
            lone_reference.append(i - 1)
            i -= 1
        else:
            lone_example.append(j - 1)
            j -= 1
    return pairs[::-1], lone_reference[::-1], lone_example[::-1]


def _matched(peaks: Sequence[Peaks], group: list[int]) -> Alignment:
    ref = _reference(peaks, group)
    reference = peaks[ref]
    # the prominence of a typical maximum of the reference: what a maximum that is structure stands out by
    typical = float(np.median(reference.prominences)) if reference.prominences.size else 1.0
    kept, dropped, mismatch, matches = [], [], [], {}
    for e, example in enumerate(peaks):
        pairs, lone_ref, lone_ex = match_peaks(reference, example)
        lone = [float(reference.prominences[k]) for k in lone_ref] + [
            float(example.prominences[k]) for k in lone_ex
        ]
        worst = max(lone, default=0.0) / typical
        mismatch.append(worst)
        if worst > MAX_MISMATCH:
            dropped.append((e, _reason(e, ref, reference, example, lone_ref, lone_ex, worst, typical)))
            continue
        kept.append(e)
        matches[e] = dict(pairs)
    shared = [k for k in range(len(reference.phases)) if all(k in matches[e] for e in kept)]
    keytimes = []
    for e, example in enumerate(peaks):
        if e in matches:
            interior = [example.instants[1 + matches[e][k]] for k in shared]
            keytimes.append(np.array([0.0, *interior, example.instants[-1]]))
        else:
            keytimes.append(example.instants)
    return Alignment(
        kept=tuple(kept),
        dropped=tuple(dropped),
        keytimes=tuple(keytimes),
        num_keytimes=len(shared) + 2,
        reference=ref,
        mismatch=tuple(mismatch),
    )


def _reason(
    e: int,
    ref: int,
    reference: Peaks,
    example: Peaks,
    lone_ref: list[int],
    lone_ex: list[int],
    worst: float,
    typical: float,
) -> str:
    candidates = [(float(reference.prominences[k]), "ref", k) for k in lone_ref]
    candidates += [(float(example.prominences[k]), "ex", k) for k in lone_ex]
    _, side, k = max(candidates)
    if side == "ex":
        what = (
            f"its centroid maximum at {example.instants[1 + k]:.3f} s ({example.prominences[k]:.0%} of its "
            f"centroid range) has no counterpart in reference example {ref}"
        )
    else:
        what = (
            f"reference example {ref}'s centroid maximum at {reference.instants[1 + k]:.3f} s "
            f"({reference.prominences[k]:.0%} of its centroid range) has no counterpart in it"
        )
    return (
        f"example {e} cannot be registered ({len(example.instants)} keytimes, reference example {ref} has "
        f"{len(reference.instants)}): {what}; mismatch {worst:.2f} (that prominence over the reference's typical "
        f"{typical:.0%}) > {MAX_MISMATCH:.2f} allowed: its structure differs"
    )
