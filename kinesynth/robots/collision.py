"""Convex collision model: hulls of link meshes, filtered pairs, distances behind a broad phase.

Each link's collision meshes are replaced by their convex hull ("enclosing convex polyhedra");
primitives (boxes, cylinders, spheres, capsules) are kept. Distances between convex shapes come from
coal's GJK/EPA through Pinocchio; pairs that a proven lower bound (bounding spheres, enclosing boxes,
bounds carried from a nearby posture) places beyond the distance of interest skip it, and pairs whose
bodies have not moved relative to each other since a reference keep its distance.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from kinesynth.errors import RobotLoadError
from kinesynth.robots.native import native_call

#: Fraction of random postures in which a pair must collide to be called "always in collision"
#: (the default of MoveIt's setup assistant).
ALWAYS_COLLIDING_FRACTION = 0.95
#: Taken off the box bound of a pair (m), so that its rounding never places a pair beyond a distance it
#: is at (the bound is exact for touching boxes, where it differs from coal's distance by ~1e-12 m).
BOX_ROUNDING = 1e-9
#: Largest change (rotation entries, and metres) of a pair's relative placement that counts as none: a
#: pair within it keeps the distance and witness points computed at its reference (``rigid_since``).
RIGID_TOLERANCE = 1e-12


def convexify(geometry_model: pin.GeometryModel) -> None:
    """Replace every mesh of ``geometry_model`` by its convex hull (coal's qhull), in place.

    Each hull is re-expressed about the centre of its bounding box (the geometry placement moves by
    the same offset), so that a geometry's origin is the centre of its bounding sphere.
    """
    for obj in geometry_model.geometryObjects:
        if isinstance(obj.geometry, coal.BVHModelBase):
            obj.geometry.buildConvexHull(True, "Qt")
            points = np.asarray(obj.geometry.convex.points(), dtype=float)
            centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
            obj.geometry = hull_of(points - centre)
            obj.placement = obj.placement * pin.SE3(np.eye(3), centre)


def hull_of(points: np.ndarray) -> coal.ConvexBase:
    """coal convex hull of a point set."""
    cloud = coal.BVHModelOBBRSS()
    cloud.beginModel(0, len(points))
    cloud.addVertices(np.ascontiguousarray(points))
    cloud.endModel()
    cloud.buildConvexHull(True, "Qt")
    return cloud.convex


def shape_points(geometry: coal.CollisionGeometry) -> np.ndarray:
    """Vertices of a convex hull or a box, in the geometry's own frame."""
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float)
    if isinstance(geometry, coal.Box):
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        return corners * np.asarray(geometry.halfSide, dtype=float)
    raise RobotLoadError(f"unsupported collision geometry type {type(geometry).__name__}")


def half_extents(geometry: coal.CollisionGeometry) -> np.ndarray:
    """Half side lengths (3,) of a box about the geometry's origin, on its own axes, that encloses it."""
    if isinstance(geometry, coal.Sphere):
        return np.full(3, float(geometry.radius))
    if isinstance(geometry, coal.Cylinder | coal.Capsule):
        cap = float(geometry.radius) if isinstance(geometry, coal.Capsule) else 0.0
        return np.array([geometry.radius, geometry.radius, geometry.halfLength + cap], dtype=float)
    return np.abs(shape_points(geometry)).max(axis=0)


#: Rows of a flattened 4×4 placement (row-major) that hold the rotation (3×3, row-major) and the
#: translation.
ROTATION_ENTRIES = np.array([0, 1, 2, 4, 5, 6, 8, 9, 10])
TRANSLATION_ENTRIES = np.array([3, 7, 11])


def box_gap(placements: np.ndarray, pairs: np.ndarray, extents: np.ndarray) -> np.ndarray:
    """``box_bound`` of the ``pairs`` (P, 2) of geometries at ``placements`` (G, 4, 4) with half
    ``extents`` (G, 3)."""
    flat = placements.reshape(-1, 16).T
    gap = flat[TRANSLATION_ENTRIES][:, pairs[:, 1]] - flat[TRANSLATION_ENTRIES][:, pairs[:, 0]]
    length = np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
    rotations = (flat[ROTATION_ENTRIES][:, pairs[:, 0]], flat[ROTATION_ENTRIES][:, pairs[:, 1]])
    return box_bound(rotations, gap, length, extents[pairs[:, 0]].T, extents[pairs[:, 1]].T)


def box_bound(
    rotations: tuple[np.ndarray, np.ndarray],
    gap: np.ndarray,
    length: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
) -> np.ndarray:
    """A lower bound on the distance of each of K pairs from the boxes that enclose its bodies.

    Arrays are laid out component first, pair last: ``rotations`` the two bodies' axes (9, K) each, the
    entries of R row-major; ``gap`` (3, K) centre 2 − centre 1, of length ``length`` (K,); ``e1``,
    ``e2`` (3, K) the boxes' half extents. For any direction u, two convex bodies are at least
    u·(c₂ − c₁) − h₁(u) − h₂(u) apart, h the support of each body along ±u; a box of half extents e with
    axes R has support Σᵢ |u·Rᵢ| eᵢ. The bound is the largest over seven separating axes: the centre
    line and the three axes of each box (a subset of the separating-axis test's fifteen, so it is a
    lower bound, not the boxes' distance). Sums over components are written out: NumPy's reductions
    and stacked matrix products cost microseconds a call or a pair, elementwise operations on K-vectors
    a fraction of that.
    """
    K = gap.shape[1]
    R1, R2 = rotations[0].reshape(3, 3, K), rotations[1].reshape(3, 3, K)
    column = gap[:, None, :]
    t = R1 * column  # the centre gap on the axes of box 1 (Σᵢ R1ᵢⱼ gᵢ), and of box 2
    t = np.abs(t[0] + t[1] + t[2])
    s = R2 * column
    s = np.abs(s[0] + s[1] + s[2])
    M = R1[:, :, None, :] * R2[:, None, :, :]  # |R1ᵀR2|ₐᵦ = |Σᵢ R1ᵢₐ R2ᵢᵦ|
    M = np.abs(M[0] + M[1] + M[2])
    reach2 = M * e2[None, :, :]
    first = t - e1 - (reach2[:, 0] + reach2[:, 1] + reach2[:, 2])
    reach1 = M * e1[:, None, :]
    second = s - e2 - (reach1[0] + reach1[1] + reach1[2])
    on_axes = np.maximum(first, second)
    on_axes = np.maximum(np.maximum(on_axes[0], on_axes[1]), on_axes[2])
    length = np.maximum(length, 1e-12)
    spread = t * e1 + s * e2
    on_line = length - (spread[0] + spread[1] + spread[2]) / length
    return np.maximum(on_axes, on_line)


def relative(placements: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Placements (K, 3, 4) of the ``second`` geometries in the frames of the ``first`` (M₁⁻¹M₂)."""
    R1T = placements[first, :3, :3].swapaxes(1, 2)
    rotation = R1T @ placements[second, :3, :3]
    offset = R1T @ (placements[second, :3, 3] - placements[first, :3, 3])[:, :, None]
    return np.concatenate([rotation, offset], axis=2)


def moved_points(
    reference: CollisionDistances, rows: np.ndarray, before: np.ndarray, after: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``reference``'s witness points and normals of ``rows`` carried by the world displacement
    W = M_after M_before⁻¹ of each pair's first body (the second moved with it)."""
    first = reference.pairs[rows, 0]
    turn = after[first, :3, :3] @ before[first, :3, :3].swapaxes(1, 2)
    shift = after[first, :3, 3] - np.einsum("kij,kj->ki", turn, before[first, :3, 3])
    point1, point2, normal = (array[rows] for array in reference.coal_points)
    return (
        np.einsum("kij,kj->ki", turn, point1) + shift,
        np.einsum("kij,kj->ki", turn, point2) + shift,
        np.einsum("kij,kj->ki", turn, normal),
    )


def bounding_radius(geometry: coal.CollisionGeometry) -> float:
    """Radius of a sphere about the geometry's origin that encloses it."""
    if isinstance(geometry, coal.Sphere):
        return float(geometry.radius)
    if isinstance(geometry, coal.Cylinder):
        return float(np.hypot(geometry.radius, geometry.halfLength))
    if isinstance(geometry, coal.Capsule):
        return float(geometry.radius + geometry.halfLength)
    return float(np.linalg.norm(shape_points(geometry), axis=1).max())


@dataclass(frozen=True)
class SphereWitnesses:
    """What it takes to place witness points on the bounding spheres of broad-phase-skipped pairs."""

    centres: np.ndarray
    pairs: np.ndarray
    radii: np.ndarray

    def fill(self, rows: np.ndarray, point1: np.ndarray, point2: np.ndarray, normal: np.ndarray) -> None:
        c1, c2 = self.centres[self.pairs[rows, 0]], self.centres[self.pairs[rows, 1]]
        gap = c2 - c1
        gap /= np.maximum(np.linalg.norm(gap, axis=1), 1e-12)[:, None]
        point1[rows] = c1 + gap * self.radii[rows, :1]
        point2[rows] = c2 - gap * self.radii[rows, 1:]
        normal[rows] = gap


@dataclass(frozen=True)
class CollisionDistances:
    """Signed distances of the active collision pairs at one posture (world frame, metres).

    ``normal`` points from body 1 to body 2, so that the distance grows along ``normal`` applied to
    ``point2``. Pairs that skipped the narrow phase (``exact`` False) carry the largest proven lower
    bound of their distance (bounding-sphere gap, enclosing-box gap, known bounds, a reference distance
    less the motion since), which is at least the ``max_distance`` asked for. ``exact`` pairs carry coal's
    distance: computed now, or at a reference placement where the pair's relative placement was the same
    (within 1e-12). Witness points and normals are coal's for
    the ``witnessed`` pairs (the exact pairs closer than ``max_distance``, or every pair without one);
    every other pair, exact or not, gets points on its bounding spheres (computed when first asked
    for), whose gap is not its distance.
    """

    distance: np.ndarray
    pair_names: tuple[tuple[str, str], ...]
    pairs: np.ndarray
    exact: np.ndarray = field(repr=False)
    coal_points: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False)
    spheres: SphereWitnesses | None = field(default=None, repr=False)
    witnessed: np.ndarray | None = field(default=None, repr=False)
    placements: np.ndarray | None = field(default=None, repr=False)  # (G, 4, 4) geometry placements

    @cached_property
    def _witnessed(self) -> np.ndarray:
        return self.exact if self.witnessed is None else self.witnessed

    @cached_property
    def _witnesses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        point1, point2, normal = (array.copy() for array in self.coal_points)
        skipped = np.flatnonzero(~self._witnessed)
        if len(skipped) and self.spheres is not None:
            self.spheres.fill(skipped, point1, point2, normal)
        return point1, point2, normal

    @property
    def point1(self) -> np.ndarray:
        return self._witnesses[0]

    @property
    def point2(self) -> np.ndarray:
        return self._witnesses[1]

    @property
    def normal(self) -> np.ndarray:
        return self._witnesses[2]

    def witnesses(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``point1``, ``point2``, ``normal`` of the given pairs (cheap when coal witnessed them all)."""
        if np.all(self._witnessed[rows]):
            return tuple(array[rows] for array in self.coal_points)  # type: ignore[return-value]
        return tuple(array[rows] for array in self._witnesses)  # type: ignore[return-value]

    def __len__(self) -> int:
        return len(self.distance)

    @property
    def min_distance(self) -> float:
        """The smallest distance: exact when an exact pair is the closest, else the smallest lower bound."""
        return float(self.distance[self._closest()]) if len(self.distance) else float("inf")

    @property
    def closest_pair(self) -> tuple[str, str] | None:
        return self.pair_names[self._closest()] if len(self.distance) else None

    def _closest(self) -> int:
        """The pair of smallest distance, an exact one where an exact pair and a bound tie."""
        ties = np.flatnonzero(self.distance == self.distance.min())
        if not len(ties):  # NaN distances
            return int(np.argmin(self.distance))
        exact = ties[self.exact[ties]]
        return int(exact[0] if len(exact) else ties[0])

    def within(self, threshold: float) -> np.ndarray:
        """Indices of the pairs closer than ``threshold``."""
        return np.flatnonzero(self.distance < threshold)


def link_name(model: pin.Model, geometry_model: pin.GeometryModel, index: int) -> str:
    """The link (body frame) name a geometry object is attached to."""
    return model.frames[geometry_model.geometryObjects[index].parentFrame].name


def adjacent(model: pin.Model, geometry_model: pin.GeometryModel, first: int, second: int) -> bool:
    """True when two geometries sit on the same joint or on joints that are parent and child."""
    a = geometry_model.geometryObjects[first].parentJoint
    b = geometry_model.geometryObjects[second].parentJoint
    return a == b or model.parents[a] == b or model.parents[b] == a


def set_pairs(geometry_model: pin.GeometryModel, pairs: Iterable[tuple[int, int]]) -> None:
    geometry_model.removeAllCollisionPairs()
    for first, second in pairs:
        geometry_model.addCollisionPair(pin.CollisionPair(int(first), int(second)))


def current_pairs(geometry_model: pin.GeometryModel) -> list[tuple[int, int]]:
    return [(p.first, p.second) for p in geometry_model.collisionPairs]


def pair_collisions(
    model: pin.Model, geometry_model: pin.GeometryModel, configurations: Sequence[np.ndarray]
) -> np.ndarray:
    """Whether each current pair touches (C, P) at each full configuration (coal collision test)."""
    data = model.createData()
    geometry_data = pin.GeometryData(geometry_model)
    out = np.empty((len(configurations), len(geometry_model.collisionPairs)), dtype=bool)
    for row, configuration in enumerate(configurations):
        pin.computeCollisions(model, data, geometry_model, geometry_data, configuration, False)
        out[row] = [result.isCollision() for result in geometry_data.collisionResults]
    return out


@dataclass(frozen=True)
class PairFilterReport:
    """How many pairs each filtering rule removed (all pairs -> active pairs)."""

    all_pairs: int
    adjacent: int
    srdf_disabled: int
    touching_reference: int
    always_colliding: int
    active: int


def filter_pairs(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    srdf_path: str | None,
    reference_configurations: Sequence[np.ndarray],
    random_configurations: Callable[[], Sequence[np.ndarray]],
) -> PairFilterReport:
    """Keep the pairs worth checking; the others are removed from ``geometry_model`` in place.

    Removed: pairs of adjacent links, pairs disabled by the SRDF, pairs already touching in a reference
    posture (neutral, standing) and, when the SRDF disables no pair, pairs colliding in at least 95 % of
    the postures ``random_configurations()`` returns, as MoveIt's setup assistant does.
    """
    geometry_model.addAllCollisionPairs()
    total = len(geometry_model.collisionPairs)
    set_pairs(
        geometry_model, [p for p in current_pairs(geometry_model) if not adjacent(model, geometry_model, *p)]
    )
    after_adjacent = len(geometry_model.collisionPairs)
    if srdf_path is not None:
        native_call(
            f"SRDF file {srdf_path}",
            lambda: pin.removeCollisionPairs(model, geometry_model, srdf_path, False),
        )
    after_srdf = len(geometry_model.collisionPairs)
    touching = pair_collisions(model, geometry_model, reference_configurations).any(axis=0)
    set_pairs(
        geometry_model, [p for p, t in zip(current_pairs(geometry_model), touching, strict=True) if not t]
    )
    after_touching = len(geometry_model.collisionPairs)
    if after_srdf == after_adjacent:
        colliding = pair_collisions(model, geometry_model, random_configurations())
        always = colliding.mean(axis=0) >= ALWAYS_COLLIDING_FRACTION
        set_pairs(
            geometry_model, [p for p, a in zip(current_pairs(geometry_model), always, strict=True) if not a]
        )
    active = len(geometry_model.collisionPairs)
    return PairFilterReport(
        all_pairs=total,
        adjacent=total - after_adjacent,
        srdf_disabled=after_adjacent - after_srdf,
        touching_reference=after_srdf - after_touching,
        always_colliding=after_touching - active,
        active=active,
    )


def sweep_radii(
    model: pin.Model, geometry_model: pin.GeometryModel, radii: np.ndarray, joint_ids: np.ndarray
) -> np.ndarray:
    """(J, G): how far any point of geometry g can move per radian (or metre) of joint j.

    A point turning about joint j's axis moves at most its distance from the joint origin per radian;
    that distance is bounded, whatever the posture, by the lengths of the links from j down to the
    geometry plus the geometry's own offset and radius. Zero where g does not hang below j.
    """
    out = np.zeros((len(joint_ids), len(geometry_model.geometryObjects)))
    for g, obj in enumerate(geometry_model.geometryObjects):
        reach = float(np.linalg.norm(obj.placement.translation)) + float(radii[g])
        joint = obj.parentJoint
        while joint > 0:
            rows = np.flatnonzero(joint_ids == joint)
            if len(rows):
                prismatic = model.joints[joint].shortname().startswith("JointModelP")
                out[rows[0], g] = 1.0 if prismatic else reach
            reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
            joint = model.parents[joint]
    return out


class CollisionChecker:
    """Distances of the active pairs of a convex collision model, with a bounding-sphere broad phase.

    Geometry origins are the centres of their bounding spheres (see ``convexify``).
    """

    def __init__(self, model: pin.Model, geometry_model: pin.GeometryModel) -> None:
        self.model = model
        self.geometry_model = geometry_model
        self.geometry_data = pin.GeometryData(geometry_model)
        self.pairs = np.array(current_pairs(geometry_model), dtype=int).reshape(-1, 2)
        self.pair_names = tuple(
            (link_name(model, geometry_model, int(a)), link_name(model, geometry_model, int(b)))
            for a, b in self.pairs
        )
        self.radii = np.array([bounding_radius(obj.geometry) for obj in geometry_model.geometryObjects])
        self.extents = np.array([half_extents(obj.geometry) for obj in geometry_model.geometryObjects])
        self.pair_radii = self.radii[self.pairs].reshape(-1, 2)
        self.pair_reach = self.pair_radii.sum(axis=1)
        self.first, self.second = self.pairs[:, 0].copy(), self.pairs[:, 1].copy()
        self.extents_by_axis = np.ascontiguousarray(self.extents.T)
        # Pinocchio's distance requests warm-start GJK from the previous call on the same pair, so that
        # results would depend on what was computed before (distances by up to GJK's tolerance, witness
        # points of parallel faces by centimetres). Every call starts from the fresh-data guess instead,
        # copied into the pair's request from one result that holds it (``updateGuess``).
        self.requests = list(self.geometry_data.distanceRequests)  # handles on the C++ objects
        self.results = list(self.geometry_data.distanceResults)
        self.cold = coal.DistanceResult()
        fresh = pin.GeometryData(geometry_model).distanceRequests
        if len(fresh):
            self.cold.cached_gjk_guess = fresh[0].cached_gjk_guess.copy()
            self.cold.cached_support_func_guess = fresh[0].cached_support_func_guess.copy()
        self.placements = list(self.geometry_data.oMg)  # handles on the C++ placements

    def geometry_placements(self) -> np.ndarray:
        """World placements (G, 4, 4) of the geometries; their origins are the bounding-sphere centres."""
        return np.concatenate([placement.homogeneous for placement in self.placements]).reshape(-1, 4, 4)

    def distances(
        self,
        data: pin.Data,
        max_distance: float | None = None,
        known_bounds: np.ndarray | None = None,
        reference: CollisionDistances | None = None,
    ) -> CollisionDistances:
        """Distances for the joint placements already in ``data`` (forward kinematics done).

        With ``max_distance`` None every pair goes through the narrow phase. Otherwise a pair goes
        through it only when every lower bound of its distance known without it is below
        ``max_distance``: its bounding spheres' gap and enclosing boxes' gap (``box_bound``), its
        ``known_bounds`` entry (proven lower bounds, one per pair) and, from ``reference`` (distances at
        other placements), that distance less how far the pair has moved since (``motion_bound``). The
        others get the largest of these bounds. A pair whose bodies have not moved relative to each
        other since ``reference`` (``rigid_since``), and that it computed exactly, keeps its distance
        and its witness points moved with the bodies: coal's result for the same relative placement.
        """
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, self.geometry_data)
        n = len(self.pairs)
        placements, spheres = self.geometry_placements(), None
        rigid = np.zeros(0, dtype=int)
        if max_distance is None:
            distance, exact = np.empty(n), np.ones(n, dtype=bool)
        else:
            distance, rigid = self.bounds(placements, max_distance, known_bounds, reference)
            exact = distance < max_distance
            spheres = SphereWitnesses(placements[:, :3, 3], self.pairs, self.pair_radii)
        exact[rigid] = False
        near = np.flatnonzero(exact)
        distance[near] = self.narrow_phase(near)
        witness_rows = near if max_distance is None else near[distance[near] < max_distance]
        points = self.witness_points(witness_rows)
        if len(rigid):
            assert reference is not None and reference.placements is not None and max_distance is not None
            distance[rigid], exact[rigid] = reference.distance[rigid], True
            rigid = rigid[distance[rigid] < max_distance]
            moved = moved_points(reference, rigid, reference.placements, placements)
            for array, values in zip(points, moved, strict=True):
                array[rigid] = values
            witness_rows = np.concatenate([witness_rows, rigid])
        witnessed = np.zeros(n, dtype=bool)
        witnessed[witness_rows] = True
        return CollisionDistances(
            distance, self.pair_names, self.pairs, exact, points, spheres, witnessed, placements
        )

    def bounds(
        self,
        placements: np.ndarray,
        max_distance: float,
        known_bounds: np.ndarray | None,
        reference: CollisionDistances | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The largest known lower bound of every pair's distance (see ``distances``), and the pairs
        below ``max_distance`` that ``reference`` computed exactly at the same relative placement."""
        distance = self.box_bounds(placements, max_distance)
        if known_bounds is not None:
            distance = np.maximum(distance, known_bounds)
        rigid = np.zeros(0, dtype=int)
        if reference is not None and reference.placements is not None:
            rows = np.flatnonzero(distance < max_distance)
            moved = self.motion_bound(rows, reference.placements, placements)
            distance[rows] = np.maximum(distance[rows], reference.distance[rows] - moved)
            rows = rows[distance[rows] < max_distance]
            # Reusable: computed exactly, with witness points wherever they are needed.
            usable = reference.exact[rows] & (
                reference._witnessed[rows] | (reference.distance[rows] >= max_distance)
            )
            rows = rows[usable]
            rigid = rows[self.rigid_since(rows, reference.placements, placements)]
        return distance, rigid

    def box_bounds(self, placements: np.ndarray, max_distance: float) -> np.ndarray:
        """Every pair's bounding-sphere gap, raised to its enclosing-box bound (``box_bound``, less
        ``BOX_ROUNDING``) for the pairs whose spheres are closer than ``max_distance``."""
        flat = np.ascontiguousarray(placements.reshape(-1, 16).T)  # (16, G): one row per entry
        centres = flat[TRANSLATION_ENTRIES]
        gap = centres.take(self.second, axis=1) - centres.take(self.first, axis=1)
        length = np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
        distance = length - self.pair_reach
        rows = np.flatnonzero(distance < max_distance)
        if len(rows):
            first, second = self.first.take(rows), self.second.take(rows)
            rotations = flat[ROTATION_ENTRIES]
            boxed = box_bound(
                (rotations.take(first, axis=1), rotations.take(second, axis=1)),
                gap.take(rows, axis=1),
                length.take(rows),
                self.extents_by_axis.take(first, axis=1),
                self.extents_by_axis.take(second, axis=1),
            )
            distance[rows] = np.maximum(distance.take(rows), boxed - BOX_ROUNDING)
        return distance

    def rigid_since(self, rows: np.ndarray, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """Whether each pair's relative placement M₁⁻¹M₂ is the same (within ``RIGID_TOLERANCE``) in both
        sets of placements (G, 4, 4): no joint between its bodies has moved."""
        first, second = self.pairs[rows, 0], self.pairs[rows, 1]
        change = relative(after, first, second) - relative(before, first, second)
        return np.abs(change).reshape(len(rows), 12).max(axis=1, initial=0.0) <= RIGID_TOLERANCE

    def motion_bound(self, rows: np.ndarray, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """How far any point of the second body of each pair in ``rows`` has moved relative to the first
        between two sets of placements (G, 4, 4), or the first relative to the second, whichever bound
        is smaller: a bound on the change of the pair's distance.

        With W_g = M_g,after M_g,before⁻¹ the world displacement of body g, a point y of body 2 (|y − c₂| ≤ r₂
        about its centre before) moves relative to body 1 by |W₂y − W₁y| ≤ |Δc − R_W₁ Δc₀| + ‖R_W₂ − R_W₁‖ r₂,
        Δc₀, Δc the centre gaps c₂ − c₁ before and after, ‖R_W₂ − R_W₁‖ = √(3 − tr(R_W₁ᵀR_W₂)).
        """
        turned = after[:, :3, :3] @ before[:, :3, :3].swapaxes(1, 2)  # R_W of every geometry
        first, second = self.pairs[rows, 0], self.pairs[rows, 1]
        R1, R2 = turned[first], turned[second]
        gap_before = before[second, :3, 3] - before[first, :3, 3]
        gap_after = after[second, :3, 3] - after[first, :3, 3]
        turn = np.sqrt(np.maximum(3.0 - np.einsum("kij,kij->k", R1, R2), 0.0))
        second_moves = np.linalg.norm(gap_after - np.einsum("kij,kj->ki", R1, gap_before), axis=1)
        # The same argument with the roles swapped (body 1 relative to body 2, the same turn).
        first_moves = np.linalg.norm(gap_after - np.einsum("kij,kj->ki", R2, gap_before), axis=1)
        radii = self.pair_radii[rows]
        return np.minimum(second_moves + turn * radii[:, 1], first_moves + turn * radii[:, 0])

    def narrow_phase(self, pairs: np.ndarray) -> np.ndarray:
        """coal's distances of the given pairs, computed in one Pinocchio call over just those pairs, each
        from the cold guess (at the placements of the last ``updateGeometryPlacements``).

        This checker's ``GeometryData`` is its own: it is left with only ``pairs`` active.
        """
        if not len(pairs):
            return np.zeros(0)
        data, requests, results, cold = self.geometry_data, self.requests, self.results, self.cold
        data.deactivateAllCollisionPairs()
        rows = pairs.tolist()
        for k in rows:
            data.activateCollisionPair(k)
            requests[k].updateGuess(cold)
        pin.computeDistances(self.geometry_model, data)
        return np.array([results[k].min_distance for k in rows], dtype=float)

    def witness_points(self, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, 3) arrays of coal's witness points and normals from the last ``narrow_phase``, filled at
        ``pairs`` (zero elsewhere)."""
        found = np.zeros((3, len(self.pairs), 3))
        if len(pairs):
            results, flat = self.results, []
            for k in pairs.tolist():
                result = results[k]
                flat += (result.getNearestPoint1(), result.getNearestPoint2(), result.normal)
            found[:, pairs] = np.concatenate(flat).reshape(len(pairs), 3, 3).swapaxes(0, 1)
        return found[0], found[1], found[2]
