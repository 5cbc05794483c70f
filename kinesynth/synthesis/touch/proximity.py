"""Signed distances from points (the tactile sensors) to the robot's convex collision shapes and to a
described environment (a floor plane, axis-aligned boxes), vectorised over the points.

A point x in a shape's own frame is at signed distance (negative inside)

- convex polyhedron {y : A y + b ≤ 0} (coal hull or box; unit rows of A):  d(x) = maxₖ (Aₖ x + bₖ).
  Inside, and outside over a face, this is the Euclidean distance exactly; outside near an edge or a
  vertex it is a lower bound of it (a point there is at least this far from the hull), which errs
  towards "in contact";
- sphere of radius r:  |x| − r;   capsule (axis z, half length h):  |x − clamp(x_z, −h, h) e_z| − r;
- cylinder (axis z):  with ρ = √(x² + y²) − r and ζ = |z| − h, ‖(max(ρ, 0), max(ζ, 0))‖ outside and
  max(ρ, ζ) inside (exact).

Every shape also has a coarse polyhedron that contains it: ``COARSE_PLANES`` of a hull's facet planes
(spread out), or the faces of a round shape's box (half extents e in its own frame). The maximum over its
planes is a lower bound of the signed distance above (fewer planes, a larger polyhedron), one product for
any mix of shapes, used to skip far points (``ShapeSet.bound``).

The environment: a floor plane z = h (distance z − h, surface normal e_z) and boxes with centre c and half
extents e (signed distance as above, with the outward normal of the nearest face or corner).
"""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial import ConvexHull

from kinesynth.robots.collision import shape_points
from kinesynth.validation import FloatArray

__all__ = ["CYLINDER", "POLYHEDRON", "ROUND", "ShapeSet", "box_distance", "box_planes", "polyhedron_planes"]

#: Hull facets whose planes agree to this (unit normal and offset, m) are one plane.
PLANE_ROUNDING = 9
#: Planes of the coarse polyhedron of each hull (a subset of its facets: it contains the hull).
COARSE_PLANES = 48


def box_distance(
    points: FloatArray, center: FloatArray, half_extents: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Signed distances (m,) from world points (m, 3) to an axis-aligned box and the outward unit normal
    (m, 3) of the box at the nearest surface point."""
    local = points - center
    excess = np.abs(local) - half_extents
    outside = np.maximum(excess, 0.0)
    gap = np.linalg.norm(outside, axis=1)
    inside = gap == 0.0
    distance = np.where(inside, excess.max(axis=1), gap)
    normal = np.sign(local) * outside
    face = np.argmax(excess, axis=1)
    normal[inside] = 0.0
    normal[inside, face[inside]] = np.sign(local[inside, face[inside]])
    norms = np.linalg.norm(normal, axis=1, keepdims=True)
    return distance, normal / np.where(norms > 0.0, norms, 1.0)


#: Shape kinds: a polyhedron (half-spaces), a sphere or capsule (a radius about a segment), a cylinder.
POLYHEDRON, ROUND, CYLINDER = range(3)


def polyhedron_planes(geometry: coal.CollisionGeometry) -> FloatArray:
    """The facet planes (k, 4) [Aₖ, bₖ] of a convex hull or box, A y + b ≤ 0 inside, coplanar ones merged."""
    return np.unique(np.round(ConvexHull(shape_points(geometry)).equations, PLANE_ROUNDING), axis=0)


def box_planes(half_extents: FloatArray) -> FloatArray:
    """The six face planes (6, 4) [Aₖ, bₖ] of the box |y| ≤ e, A y + b ≤ 0 inside."""
    normals = np.vstack([np.eye(3), -np.eye(3)])
    return np.hstack([normals, -np.tile(half_extents, 2)[:, None]])


def coarse_planes(planes: FloatArray, count: int = COARSE_PLANES) -> FloatArray:
    """``count`` of a polyhedron's planes (k, 4) whose normals are spread out (greedy farthest-point
    selection from the first), repeated to ``count`` rows when it has fewer; an empty set stays open
    (a plane that no point exceeds)."""
    if not len(planes):
        return np.tile([0.0, 0.0, 0.0, -np.inf], (count, 1))
    chosen = [0]
    gap = np.linalg.norm(planes[:, :3] - planes[0, :3], axis=1)
    while len(chosen) < min(count, len(planes)):
        chosen.append(int(np.argmax(gap)))
        gap = np.minimum(gap, np.linalg.norm(planes[:, :3] - planes[chosen[-1], :3], axis=1))
    return planes[np.resize(np.array(chosen), count)]


class ShapeSet:
    """Signed distances of points to a list of coal shapes (module docstring), for many (shape, point)
    rows in a fixed number of NumPy calls: ``kinds``, ``half_extents`` (G, 3) of their boxes,
    ``radius`` and ``half_length`` (G,) of round shapes, each polyhedron's planes (``plane_blocks``) and a
    coarse subset of them (``coarse`` (G, COARSE_PLANES, 4))."""

    def __init__(self, geometries: list[coal.CollisionGeometry]) -> None:
        count = len(geometries)
        self.kinds = np.full(count, POLYHEDRON, dtype=int)
        self.radius, self.half_length = np.zeros(count), np.zeros(count)
        self.half_extents = np.zeros((count, 3))
        planes = []
        for g, geometry in enumerate(geometries):
            if isinstance(geometry, coal.Sphere | coal.Capsule | coal.Cylinder):
                r = float(geometry.radius)
                h = 0.0 if isinstance(geometry, coal.Sphere) else float(geometry.halfLength)
                cylinder = isinstance(geometry, coal.Cylinder)
                self.kinds[g] = CYLINDER if cylinder else ROUND
                self.radius[g], self.half_length[g] = r, h
                self.half_extents[g] = (r, r, h if cylinder else h + r)
                planes.append(np.zeros((0, 4)))
            else:
                self.half_extents[g] = np.abs(shape_points(geometry)).max(axis=0)
                planes.append(polyhedron_planes(geometry))
        #: Each polyhedron's planes as (normals (3, k), offsets (k,)), for one product per polyhedron.
        self.plane_blocks = [(np.ascontiguousarray(p[:, :3].T), p[:, 3].copy()) for p in planes]
        self.coarse = np.array(
            [
                coarse_planes(p if len(p) else box_planes(e))
                for p, e in zip(planes, self.half_extents, strict=True)
            ]
        )

    def __len__(self) -> int:
        return len(self.kinds)

    def bound(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """A lower bound (m,) of the signed distance of points ``local`` (m, 3), each in the frame of its
        shape ``shapes`` (m,), in one product: maxₖ (Aₖ x + bₖ) over the ``coarse`` planes of each shape (a
        subset of a polyhedron's facets, or the faces of a round shape's box: a polyhedron that contains
        the shape)."""
        coarse = self.coarse.take(shapes, axis=0)
        return ((coarse[:, :, :3] @ local[:, :, None])[:, :, 0] + coarse[:, :, 3]).max(axis=1)

    def signed(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """Signed distances (m,) of points ``local`` (m, 3), each in the frame of its shape ``shapes`` (m,)
        (module docstring)."""
        out = np.empty(len(shapes))
        kinds = self.kinds.take(shapes)
        for kind, function in (
            (POLYHEDRON, self.all_planes),
            (ROUND, self.rounds),
            (CYLINDER, self.cylinders),
        ):
            rows = np.flatnonzero(kinds == kind)
            if len(rows) == len(shapes):
                return function(shapes, local)
            if len(rows):
                out[rows] = function(shapes.take(rows), local.take(rows, axis=0))
        return out

    def all_planes(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """maxₖ (Aₖ x + bₖ) of each row over every plane of its polyhedron: one matrix product for the
        rows of each polyhedron (the rows of a reading fall on a few shapes)."""
        out = np.empty(len(shapes))
        for g in set(shapes.tolist()):
            rows = np.flatnonzero(shapes == g)
            normals, offsets = self.plane_blocks[g]
            out[rows] = (local.take(rows, axis=0) @ normals + offsets).max(axis=1)
        return out

    def rounds(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """|x − clamp(x_z, −h, h) e_z| − r: spheres (h = 0) and capsules."""
        half = self.half_length[shapes]
        axial = np.clip(local[:, 2], -half, half)
        offset = local.copy()
        offset[:, 2] -= axial
        return np.linalg.norm(offset, axis=1) - self.radius[shapes]

    def cylinders(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """The cylinder's signed distance of the module docstring."""
        radial = np.hypot(local[:, 0], local[:, 1]) - self.radius[shapes]
        axial = np.abs(local[:, 2]) - self.half_length[shapes]
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return np.where((radial > 0.0) | (axial > 0.0), outside, np.maximum(radial, axial))
