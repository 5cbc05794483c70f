"""Support polygon: the convex hull, on the floor plane, of the contact points of the supporting links."""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from kinesynth.errors import InvalidInputError
from kinesynth.robots.collision import shape_points

#: Vertices within this height of a supporting link's lowest point count as its contact points (m).
CONTACT_BAND = 0.005
RIM_POINTS = 32


@dataclass(frozen=True)
class SupportPolygon:
    """Half-planes ``normals @ xy <= offsets`` (unit normals) and the polygon's vertices (V, 2)."""

    normals: np.ndarray
    offsets: np.ndarray
    vertices: np.ndarray

    def shrunk(self, margin: float) -> SupportPolygon:
        """The polygon moved inwards by ``margin`` on every edge."""
        return SupportPolygon(self.normals, self.offsets - margin, self.vertices)

    def slack(self, xy: np.ndarray) -> np.ndarray:
        """Distance inside each edge (negative outside)."""
        return self.offsets - self.normals @ np.asarray(xy, dtype=float)

    def contains(self, xy: np.ndarray, tolerance: float = 0.0) -> bool:
        return bool(np.all(self.slack(xy) >= -tolerance))


def lowest_points(geometry: coal.CollisionGeometry, placement: pin.SE3) -> np.ndarray:
    """World points of a shape that include its lowest ones (exactly for polyhedra and round shapes)."""
    if isinstance(geometry, coal.Sphere | coal.Capsule):
        half = 0.0 if isinstance(geometry, coal.Sphere) else geometry.halfLength
        ends = np.array([placement.act(np.array([0.0, 0.0, s * half])) for s in (-1.0, 1.0)])
        return ends - [0.0, 0.0, geometry.radius]
    if isinstance(geometry, coal.Cylinder):
        angle = np.linspace(0, 2 * np.pi, RIM_POINTS, endpoint=False)
        rim = geometry.radius * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
        local = np.vstack([rim + np.array([0.0, 0.0, s * geometry.halfLength]) for s in (-1.0, 1.0)])
        return local @ placement.rotation.T + placement.translation
    return shape_points(geometry) @ placement.rotation.T + placement.translation


def contact_points(
    model: pin.Model, geometry_model: pin.GeometryModel, data: pin.Data, frame_id: int
) -> np.ndarray:
    """World vertices of the collision shapes rigidly attached to ``frame_id``, lowest band only."""
    joint = model.frames[frame_id].parentJoint
    points = []
    for obj in geometry_model.geometryObjects:
        if obj.parentJoint != joint:
            continue
        points.append(lowest_points(obj.geometry, data.oMi[joint] * obj.placement))
    if not points:
        raise InvalidInputError(
            f"frame {model.frames[frame_id].name!r} carries no collision shape to stand on"
        )
    cloud = np.vstack(points)
    return cloud[cloud[:, 2] <= cloud[:, 2].min() + CONTACT_BAND]


def support_polygon(
    model: pin.Model, geometry_model: pin.GeometryModel, data: pin.Data, frame_ids: list[int]
) -> SupportPolygon:
    """Support polygon of the supporting frames for the placements in ``data`` (kinematics done)."""
    xy = np.vstack([contact_points(model, geometry_model, data, f)[:, :2] for f in frame_ids])
    try:
        hull = ConvexHull(xy)
    except QhullError:
        names = [model.frames[f].name for f in frame_ids]
        raise InvalidInputError(f"the contact points of {names} span no area: no support polygon") from None
    normals, offsets = hull.equations[:, :2], -hull.equations[:, 2]
    return SupportPolygon(normals, offsets, xy[hull.vertices])
