"""Tactile skin: virtual touch sensors on the surfaces of the convex collision hulls.

The slides' robot carries 90 tactile sensors over its body; a touch instruction is the vector of their
readings. Sensors are spread over the collision shapes in proportion to their surface area, evenly on
each shape (farthest-point selection among area-weighted samples), from a fixed seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from kinesynth.robots.collision import shape_points

CANDIDATES_PER_SENSOR = 40


@dataclass(frozen=True)
class SurfaceSamples:
    """Points on a shape's surface with outward unit normals, in the shape's frame."""

    points: np.ndarray
    normals: np.ndarray
    area: float


def polyhedron_samples(vertices: np.ndarray, count: int, rng: np.random.Generator) -> SurfaceSamples:
    """Area-weighted uniform samples on the facets of the convex hull of ``vertices``."""
    hull = ConvexHull(vertices)
    triangles = vertices[hull.simplices]
    areas = 0.5 * np.linalg.norm(
        np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1
    )
    chosen = rng.choice(len(triangles), size=count, p=areas / areas.sum())
    u, v = rng.random((2, count))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = triangles[chosen]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return SurfaceSamples(points, hull.equations[chosen, :3], float(areas.sum()))


def round_samples(geometry: coal.CollisionGeometry, count: int, rng: np.random.Generator) -> SurfaceSamples:
    """Uniform samples on a sphere, cylinder or capsule (axis z, centred at the origin)."""
    radius = float(geometry.radius)
    half = 0.0 if isinstance(geometry, coal.Sphere) else float(geometry.halfLength)
    side = 4 * np.pi * radius * half
    ends = 2 * np.pi * radius**2 if isinstance(geometry, coal.Cylinder) else 4 * np.pi * radius**2
    on_side = rng.random(count) < side / (side + ends)
    angle = rng.uniform(0, 2 * np.pi, count)
    normals = np.stack([np.cos(angle), np.sin(angle), np.zeros(count)], axis=1)
    points = radius * normals + np.stack(
        [np.zeros(count), np.zeros(count), rng.uniform(-half, half, count)], 1
    )
    cap = ~on_side
    sign = np.where(rng.random(count) < 0.5, -1.0, 1.0)
    if isinstance(geometry, coal.Cylinder):
        rho = radius * np.sqrt(rng.random(count))
        disc = np.stack([rho * np.cos(angle), rho * np.sin(angle), sign * half], axis=1)
        points[cap], normals[cap] = disc[cap], np.stack([0 * sign, 0 * sign, sign], axis=1)[cap]
    else:
        direction = rng.normal(size=(count, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        direction[:, 2] = np.abs(direction[:, 2]) * sign
        points[cap] = radius * direction[cap] + np.outer(sign, [0, 0, half])[cap]
        normals[cap] = direction[cap]
    return SurfaceSamples(points, normals, float(side + ends))


def surface_samples(geometry: coal.CollisionGeometry, count: int, rng: np.random.Generator) -> SurfaceSamples:
    if isinstance(geometry, coal.Sphere | coal.Cylinder | coal.Capsule):
        return round_samples(geometry, count, rng)
    return polyhedron_samples(shape_points(geometry), count, rng)


def farthest_points(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` points chosen greedily, each farthest from those already chosen."""
    chosen = [0]
    gap = np.linalg.norm(points - points[0], axis=1)
    for _ in range(count - 1):
        chosen.append(int(np.argmax(gap)))
        gap = np.minimum(gap, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return np.array(chosen[:count], dtype=int)


def allocate(areas: np.ndarray, count: int) -> np.ndarray:
    """Split ``count`` sensors over shapes in proportion to area (largest remainder)."""
    share = areas / areas.sum() * count
    counts = np.floor(share).astype(int)
    counts[np.argsort(counts - share)[: count - counts.sum()]] += 1
    return counts


@dataclass(frozen=True)
class TactileSkin:
    """Sensors fixed on links: ``positions`` and outward unit ``normals`` in each link's frame."""

    links: tuple[str, ...]
    frame_ids: np.ndarray
    geometry_ids: np.ndarray
    positions: np.ndarray
    normals: np.ndarray

    def __len__(self) -> int:
        return len(self.links)

    @property
    def names(self) -> tuple[str, ...]:
        """One name per sensor, ``link/k`` for the k-th sensor on ``link`` (stable for a given skin)."""
        seen: dict[str, int] = {}
        names = []
        for link in self.links:
            names.append(f"{link}/{seen.get(link, 0)}")
            seen[link] = seen.get(link, 0) + 1
        return tuple(names)

    def world(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """World positions and normals (S, 3) for the frame placements already in ``data``."""
        placements = {int(f): data.oMf[int(f)] for f in np.unique(self.frame_ids)}
        rotations = np.array([placements[int(f)].rotation for f in self.frame_ids]).reshape(-1, 3, 3)
        translations = np.array([placements[int(f)].translation for f in self.frame_ids]).reshape(-1, 3)
        positions = np.einsum("sij,sj->si", rotations, self.positions) + translations
        return positions, np.einsum("sij,sj->si", rotations, self.normals)


def build_skin(model: pin.Model, geometry_model: pin.GeometryModel, count: int, seed: int = 0) -> TactileSkin:
    """Place ``count`` sensors over the collision shapes of a robot, deterministically for ``seed``."""
    rng = np.random.default_rng(seed)
    objects = list(geometry_model.geometryObjects)
    probes = [surface_samples(obj.geometry, 64, np.random.default_rng(seed)) for obj in objects]
    counts = allocate(np.array([p.area for p in probes]), count)
    links, frames, geometries, positions, normals = [], [], [], [], []
    for index, (obj, n) in enumerate(zip(objects, counts, strict=True)):
        if n == 0:
            continue
        samples = surface_samples(obj.geometry, CANDIDATES_PER_SENSOR * n, rng)
        keep = farthest_points(samples.points, n)
        to_link = model.frames[obj.parentFrame].placement.inverse() * obj.placement
        positions.append(samples.points[keep] @ to_link.rotation.T + to_link.translation)
        normals.append(samples.normals[keep] @ to_link.rotation.T)
        links += [model.frames[obj.parentFrame].name] * n
        frames += [obj.parentFrame] * n
        geometries += [index] * n
    return TactileSkin(
        tuple(links),
        np.array(frames, dtype=int),
        np.array(geometries, dtype=int),
        np.vstack(positions) if positions else np.zeros((0, 3)),
        np.vstack(normals) if normals else np.zeros((0, 3)),
    )
