"""The broad phase of the touch classifier's self-contact evidence (slides part 1, "Research topic 1"):
which (sensor, collision shape) pairs may be within a cutoff distance at a posture, with two levels of
bounding balls, so that the exact distances go to a few pairs only.

The sensors carried by one joint move together: each such group has a ball (centre c_k in the joint's
frame, the mean of its sensor points; radius ρ_k, the farthest of its points), and each shape a bounding
ball about its origin o_h (radius r_h). A pair (sensor s of group k, shape h) is within d of the shape only
if

    ‖c_k − o_h‖ − ρ_k − r_h ≤ d     (group level: one test for all the sensors of a group),
    ‖p_s − o_h‖ − r_h ≤ d           (sensor level),

both lower bounds of the distance from p_s to the shape (the triangle inequality). The candidate pairs are
the active collision pairs of the sensor's shape (adjacent links and pairs in contact by design left out).
"""

from __future__ import annotations

import numpy as np

from kinesynth.validation import FloatArray

__all__ = ["SensorShapePairs"]


class SensorShapePairs:
    """The candidate (sensor, shape) pairs of ``candidates`` (S, G), grouped by the joint row of each sensor
    (``sensor_rows`` (S,)); ``sensor_points`` (S, 3) in their joints' frames; ``shape_radii`` (G,)."""

    def __init__(
        self,
        candidates: np.ndarray,
        sensor_rows: np.ndarray,
        sensor_points: FloatArray,
        shape_radii: FloatArray,
    ) -> None:
        self.group_rows, group_of = np.unique(sensor_rows, return_inverse=True)
        count = len(self.group_rows)
        self.group_centers = np.array([sensor_points[group_of == k].mean(axis=0) for k in range(count)])
        spread = np.linalg.norm(sensor_points - self.group_centers[group_of], axis=1)
        self.group_radii = np.zeros(count)
        np.maximum.at(self.group_radii, group_of, spread)
        sensors, shapes = np.nonzero(candidates)
        order = np.lexsort((sensors, shapes, group_of[sensors]))  # by group, then shape
        self.sensors, self.shapes = sensors[order], shapes[order]
        self.shape_radii = shape_radii[self.shapes]
        keys = group_of[self.sensors] * candidates.shape[1] + self.shapes
        first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        self.block_starts = first
        self.block_counts = np.diff(np.r_[first, len(keys)])
        self.block_groups = group_of[self.sensors[first]]
        self.block_shapes = self.shapes[first]
        self.block_radii = self.group_radii[self.block_groups] + shape_radii[self.block_shapes]
        by_sensor = np.argsort(self.sensors, kind="stable")
        counts = np.bincount(self.sensors, minlength=len(sensor_rows))
        #: Each sensor's pairs (indices into ``sensors`` and ``shapes``).
        self.sensor_pairs = np.split(by_sensor, np.cumsum(counts)[:-1])

    def __len__(self) -> int:
        return len(self.sensors)

    def near(
        self,
        group_centers: FloatArray,
        points: FloatArray,
        shape_centers: FloatArray,
        distance: float,
        sensors: np.ndarray | None = None,
    ) -> tuple[np.ndarray, FloatArray]:
        """The indices (P,) into ``self.sensors`` and ``self.shapes`` of the pairs that pass the ball tests
        at ``distance`` (module docstring), and their offsets p_s − o_h (P, 3) in the world; from the world
        ``group_centers`` (K, 3), sensor ``points`` (S, 3) and shape origins ``shape_centers`` (G, 3).
        ``sensors`` (indices) restricts the pairs to those sensors (default all); when they have fewer
        pairs than there are group tests, their pairs are tested directly."""
        if sensors is None or len(sensors) * len(self) >= len(self.block_starts) * len(points):
            rows = self.rows_of_blocks(group_centers, shape_centers, distance)
            if sensors is not None:
                wanted = np.zeros(len(points), dtype=bool)
                wanted[sensors] = True
                rows = rows.take(np.flatnonzero(wanted.take(self.sensors.take(rows))))
        else:
            rows = np.concatenate([self.sensor_pairs[s] for s in sensors.tolist()])
        offsets = points.take(self.sensors.take(rows), axis=0) - shape_centers.take(
            self.shapes.take(rows), axis=0
        )
        keep = np.flatnonzero(
            np.sqrt(np.einsum("ij,ij->i", offsets, offsets)) - self.shape_radii.take(rows) <= distance
        )
        return rows.take(keep), offsets.take(keep, axis=0)

    def rows_of_blocks(
        self, group_centers: FloatArray, shape_centers: FloatArray, distance: float
    ) -> np.ndarray:
        """The pairs of the (group, shape) blocks whose balls are within ``distance``."""
        gaps = group_centers.take(self.block_groups, axis=0) - shape_centers.take(self.block_shapes, axis=0)
        alive = np.flatnonzero(np.sqrt(np.einsum("ij,ij->i", gaps, gaps)) - self.block_radii <= distance)
        return ranges(self.block_starts.take(alive), self.block_counts.take(alive))


def ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The concatenation of the integer ranges [start, start + count)."""
    if not len(counts):
        return np.zeros(0, dtype=int)
    ends = np.cumsum(counts)
    return np.arange(ends[-1]) + np.repeat(starts - (ends - counts), counts)
