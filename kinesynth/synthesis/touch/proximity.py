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

Every shape also has the half extents of its box in its own frame, a cheap lower bound of the distance
(the shape lies inside the box) used to skip far points: ‖max(|x| − e, 0)‖.

The environment: a floor plane z = h (distance z − h, surface normal e_z) and boxes with centre c and half
extents e (signed distance as above, with the outward normal of the nearest face or corner).
"""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial import ConvexHull

from kinesynth.robots.collision import shape_points
from kinesynth.validation import FloatArray

__all__ = ["CYLINDER", "POLYHEDRON", "ROUND", "ShapeSet", "box_distance", "box_gap", "polyhedron_planes"]

#: Hull facets whose planes agree to this (unit normal and offset, m) are one plane.
PLANE_ROUNDING = 9
#: Planes of the coarse polyhedron of each hull (a subset of its facets: it contains the hull).
COARSE_PLANES = 48


def box_gap(local: FloatArray, half_extents: FloatArray) -> FloatArray:
    """Euclidean distance from points (m, 3) to the box |y| ≤ e (0 inside): a lower bound for any shape
    inside the box."""
    return np.linalg.norm(np.maximum(np.abs(local) - half_extents, 0.0), axis=-1)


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
    ``radius`` and ``half_length`` (G,) of round shapes, the polyhedra's planes concatenated."""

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
        self.plane_counts = np.array([len(p) for p in planes], dtype=int)
        self.plane_starts = np.cumsum(self.plane_counts) - self.plane_counts
        self.planes = np.vstack(planes)
        self.coarse = np.array([coarse_planes(p) for p in planes])

    def __len__(self) -> int:
        return len(self.kinds)

    def signed(self, shapes: np.ndarray, local: FloatArray, cutoff: float = np.inf) -> FloatArray:
        """Signed distances (m,) of points ``local`` (m, 3), each in the frame of its shape ``shapes`` (m,).
        Polyhedron rows at least ``cutoff`` away may get a lower bound (still ≥ ``cutoff``) instead."""
        out = np.empty(len(shapes))
        kinds = self.kinds[shapes]
        rows = np.flatnonzero(kinds == POLYHEDRON)
        if len(rows):
            out[rows] = self.polyhedra(shapes[rows], local[rows], cutoff)
        for kind, function in ((ROUND, self.rounds), (CYLINDER, self.cylinders)):
            rows = np.flatnonzero(kinds == kind)
            if len(rows):
                out[rows] = function(shapes[rows], local[rows])
        return out

    def polyhedra(self, shapes: np.ndarray, local: FloatArray, cutoff: float = np.inf) -> FloatArray:
        """maxₖ (Aₖ x + bₖ) of each row over its own polyhedron's planes. First over the coarse subset of
        each polyhedron's planes (a lower bound: its polyhedron contains the hull); rows whose bound is
        below ``cutoff`` then get the maximum over every plane (a segmented maximum)."""
        coarse = self.coarse[shapes]
        out = (np.einsum("mkj,mj->mk", coarse[:, :, :3], local) + coarse[:, :, 3]).max(axis=1)
        near = np.flatnonzero(out < cutoff)
        if len(near):
            out[near] = self.all_planes(shapes[near], local[near])
        return out

    def all_planes(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """maxₖ (Aₖ x + bₖ) of each row over every plane of its polyhedron (segmented maximum)."""
        counts = self.plane_counts[shapes]
        ends = np.cumsum(counts)
        starts = ends - counts
        owner = np.repeat(np.arange(len(shapes)), counts)
        plane = np.arange(ends[-1]) + np.repeat(self.plane_starts[shapes] - starts, counts)
        rows = self.planes[plane]
        values = np.einsum("ij,ij->i", rows[:, :3], local[owner]) + rows[:, 3]
        return np.maximum.reduceat(values, starts)

    def rounds(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        """|x − clamp(x_z, −h, h) e_z| − r: spheres (h = 0) and capsules."""
        half = self.half_length[shapes]
        axial = np.clip(local[:, 2], -half, half)
        offset = local.copy()
        offset[:, 2] -= axial
        return np.linalg.norm(offset, axis=1) - self.radius[shapes]

    def cylinders(self, shapes: np.ndarray, local: FloatArray) -> FloatArray:
        radial = np.hypot(local[:, 0], local[:, 1]) - self.radius[shapes]
        axial = np.abs(local[:, 2]) - self.half_length[shapes]
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return np.where((radial > 0.0) | (axial > 0.0), outside, np.maximum(radial, axial))
