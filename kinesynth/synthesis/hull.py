"""Convex hull of a set of points: inside tests, nearest points and distances (verbs: adverbs' hull).

A verb interpolates between its examples inside the convex hull of their adverbs and extrapolates
outside it (thesis ch. III, "the space of adverbs spanned by the examples"). :class:`PointHull` tells
the two apart: facet inequalities from Qhull (SciPy's ``ConvexHull``) certify points inside, and the
nearest point of the hull to an outside point is the convex combination of the vertices closest to it
(non-negative least squares, the weights summing to 1 by a heavily weighted extra row).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from kinesynth.trajectory import FloatArray

__all__ = ["Outside", "PointHull"]

#: facet slack (in the points' units) under which a point counts as on the hull
INSIDE_TOLERANCE = 1e-12
#: weight of the row that makes the NNLS weights sum to 1
SUM_WEIGHT = 1e4


@dataclass(frozen=True)
class Outside:
    """The farthest of some points from the hull: its row, the hull's nearest point, the distance."""

    index: int
    nearest: FloatArray
    distance: float
    count: int  #: how many of the points were not certified inside


class PointHull:
    """The convex hull of ``points`` (E, d): 1-D intervals, Qhull facets in d > 1 dimensions, and flat or
    too-small point sets (E <= d) handled by the nearest-point projection alone."""

    def __init__(self, points: FloatArray) -> None:
        self.points = np.asarray(points, dtype=float)
        self.low, self.high = float(self.points.min()), float(self.points.max())
        self.normals: FloatArray | None = None
        self.offsets: FloatArray | None = None
        count, dims = self.points.shape
        if dims > 1 and count > dims:
            try:
                equations = ConvexHull(self.points).equations
            except QhullError:  # a flat point set: the projection handles it
                equations = None
            if equations is not None:
                self.normals = np.ascontiguousarray(equations[:, :-1].T)
                self.offsets = equations[:, -1].copy()

    def inside(self, z: FloatArray) -> np.ndarray:
        """True for the rows of ``z`` certainly inside (or on) the hull; False means "look closer"."""
        if self.points.shape[1] == 1:
            return (z[:, 0] >= self.low - INSIDE_TOLERANCE) & (z[:, 0] <= self.high + INSIDE_TOLERANCE)
        if self.normals is None or self.offsets is None:
            return np.zeros(len(z), dtype=bool)
        return np.all(z @ self.normals + self.offsets <= INSIDE_TOLERANCE, axis=1)

    def nearest(self, z: FloatArray) -> FloatArray:
        """Nearest point (M, d) of the hull to each row of ``z`` (itself if inside)."""
        if self.points.shape[1] == 1:
            return np.clip(z, self.low, self.high)
        out = np.array(z, dtype=float)
        matrix = np.vstack([self.points.T, SUM_WEIGHT * np.ones(len(self.points))])
        for m in np.flatnonzero(~self.inside(z)):
            weights, _ = nnls(matrix, np.concatenate([z[m], [SUM_WEIGHT]]))
            out[m] = self.points.T @ (weights / weights.sum())
        return out

    def distance(self, z: FloatArray) -> FloatArray:
        """Distance (M,) of each row of ``z`` from the hull (0 inside; inf beyond float range)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return np.linalg.norm(z - self.nearest(z), axis=1)

    def farthest_outside(self, z: FloatArray, tolerance: float = 1e-6) -> Outside | None:
        """The row of ``z`` farthest outside the hull, or None when every row is within ``tolerance``.

        Only rows not certified inside are measured; among several, the one with the largest facet
        violation (a lower bound on its distance) stands for them, so a batch costs one projection.
        """
        candidates = np.flatnonzero(~self.inside(z))
        if not candidates.size:
            return None
        count = int(candidates.size)
        if count > 1 and self.normals is not None and self.offsets is not None:
            with np.errstate(over="ignore", invalid="ignore"):
                violation = (z[candidates] @ self.normals + self.offsets).max(axis=1)
            candidates = candidates[[int(np.argmax(violation))]]
        nearest = self.nearest(z[candidates])
        with np.errstate(over="ignore", invalid="ignore"):
            distance = np.linalg.norm(z[candidates] - nearest, axis=1)
        k = int(np.argmax(distance))
        if distance[k] <= tolerance:
            return None
        return Outside(int(candidates[k]), nearest[k], float(distance[k]), count)
