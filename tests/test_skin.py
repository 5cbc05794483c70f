"""Tactile skin: sensor counts, sensors on the surface of their collision shape with outward unit
normals (checked independently with coal's signed distance to a tiny probe ball), world placement and
determinism.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.robots.skin import build_skin, surface_samples

BUILTIN_ROBOTS = ("talos", "g1", "romeo", "icub", "ur5", "panda", "isac_arm")

PROBE_RADIUS = 1e-5
STEP = 1e-3
#: The probe ball. coal's specialised sphere-cylinder distance returns a wrong penetration depth for a
#: sphere inside a cylinder near its caps (it reports the depth below the side surface); an ellipsoid
#: with equal radii is the same ball but goes through GJK/EPA, which is exact here.
PROBE = coal.Ellipsoid(PROBE_RADIUS, PROBE_RADIUS, PROBE_RADIUS)


def signed_distance(shape: coal.CollisionGeometry, point: np.ndarray) -> float:
    """Signed distance from ``shape`` (at the identity) to the probe ball centred at ``point``."""
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-9
    request.epa_tolerance = 1e-9
    result = coal.DistanceResult()
    return coal.distance(
        shape, coal.Transform3s(), PROBE, coal.Transform3s(np.eye(3), point), request, result
    )


def check_on_surface(
    shape: coal.CollisionGeometry, point: np.ndarray, normal: np.ndarray, label: str
) -> None:
    """``point`` on the surface of ``shape``, ``normal`` its outward unit normal (shape frame)."""
    assert np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-9), label
    on = signed_distance(shape, point)
    assert abs(on + PROBE_RADIUS) < 1e-6, f"{label}: probe at the sensor is at signed distance {on}"
    outside = signed_distance(shape, point + STEP * normal)
    assert abs(outside - (STEP - PROBE_RADIUS)) < 1e-6, f"{label}: {STEP} m along the normal gives {outside}"
    inside = signed_distance(shape, point - STEP * normal)
    assert inside < 0, f"{label}: {STEP} m against the normal gives {inside} (not inside)"


@pytest.mark.parametrize(("name", "count"), [("talos", 90), ("isac_arm", 20)])
def test_default_sensor_counts(robots: dict[str, ks.Robot], name: str, count: int) -> None:
    assert len(robots[name].skin) == count


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_skin_arrays_are_consistent(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    skin = robot.skin
    n = robot.info.skin_count
    assert len(skin) == n > 0
    assert skin.positions.shape == skin.normals.shape == (n, 3)
    assert skin.frame_ids.shape == skin.geometry_ids.shape == (n,)
    assert len(skin.links) == n
    objects = robot.collision_model.geometryObjects
    for s in range(n):
        obj = objects[int(skin.geometry_ids[s])]
        assert skin.frame_ids[s] == obj.parentFrame
        assert skin.links[s] == robot.model.frames[int(skin.frame_ids[s])].name
    # Sensors are spread out: no two coincide.
    gaps = np.linalg.norm(skin.positions[:, None] - skin.positions[None], axis=2) + np.eye(n)
    assert gaps.min() > 1e-6


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_sensors_lie_on_their_shape_with_outward_normals(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    skin, model = robot.skin, robot.model
    for s in range(len(skin)):
        obj = robot.collision_model.geometryObjects[int(skin.geometry_ids[s])]
        frame = model.frames[obj.parentFrame]
        assert frame.parentJoint == obj.parentJoint
        # Link frame -> parent joint frame -> geometry frame.
        link_to_geometry = obj.placement.inverse() * frame.placement
        point = link_to_geometry.act(skin.positions[s])
        normal = link_to_geometry.rotation @ skin.normals[s]
        check_on_surface(obj.geometry, point, normal, f"{name} sensor {s} on {obj.name}")


@pytest.mark.parametrize(
    "shape",
    [coal.Sphere(0.05), coal.Cylinder(0.03, 0.2), coal.Capsule(0.04, 0.1), coal.Box(0.1, 0.2, 0.05)],
    ids=["sphere", "cylinder", "capsule", "box"],
)
def test_surface_samples_of_every_primitive(shape: coal.CollisionGeometry) -> None:
    samples = surface_samples(shape, 60, np.random.default_rng(4))
    assert samples.points.shape == samples.normals.shape == (60, 3)
    assert samples.area > 0
    for k, (point, normal) in enumerate(zip(samples.points, samples.normals, strict=True)):
        check_on_surface(shape, point, normal, f"{type(shape).__name__} sample {k}")


@pytest.mark.parametrize(
    ("shape", "area"),
    [
        (coal.Sphere(0.05), 4 * np.pi * 0.05**2),
        (coal.Cylinder(0.03, 0.2), 2 * np.pi * 0.03 * 0.2 + 2 * np.pi * 0.03**2),
        (coal.Capsule(0.04, 0.1), 2 * np.pi * 0.04 * 0.1 + 4 * np.pi * 0.04**2),
        (coal.Box(0.1, 0.2, 0.05), 2 * (0.1 * 0.2 + 0.1 * 0.05 + 0.2 * 0.05)),
    ],
    ids=["sphere", "cylinder", "capsule", "box"],
)
def test_surface_areas(shape: coal.CollisionGeometry, area: float) -> None:
    """Areas decide how many sensors a shape gets; coal's constructors take full lengths."""
    assert surface_samples(shape, 8, np.random.default_rng(0)).area == pytest.approx(area, rel=1e-9)


@pytest.mark.parametrize("name", ["talos", "g1", "isac_arm"])
@pytest.mark.parametrize("seed", range(2))
def test_skin_world_is_frame_placement_times_local(robots: dict[str, ks.Robot], name: str, seed: int) -> None:
    robot = robots[name]
    q = np.random.default_rng(seed).uniform(robot.lower, robot.upper)
    positions, normals = robot.skin_world(q)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_configuration(q))
    skin = robot.skin
    assert positions.shape == normals.shape == (len(skin), 3)
    for s in range(len(skin)):
        placement = data.oMf[int(skin.frame_ids[s])]
        np.testing.assert_allclose(positions[s], placement.act(skin.positions[s]), atol=1e-12)
        np.testing.assert_allclose(normals[s], placement.rotation @ skin.normals[s], atol=1e-12)


@pytest.mark.parametrize("name", ["talos", "g1", "isac_arm"])
def test_world_sensors_lie_on_the_posed_collision_shapes(robots: dict[str, ks.Robot], name: str) -> None:
    """Through the whole chain (kinematics, geometry placements): sensors stay on their shapes."""
    robot = robots[name]
    q = np.random.default_rng(7).uniform(robot.lower, robot.upper)
    positions, normals = robot.skin_world(q)
    data = robot.model.createData()
    geometry_data = pin.GeometryData(robot.collision_model)
    pin.framesForwardKinematics(robot.model, data, robot.to_configuration(q))
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, geometry_data)
    for s, g in enumerate(robot.skin.geometry_ids.tolist()):
        to_geometry = geometry_data.oMg[g].inverse()
        point, normal = to_geometry.act(positions[s]), to_geometry.rotation @ normals[s]
        check_on_surface(
            robot.collision_model.geometryObjects[g].geometry, point, normal, f"{name} sensor {s}"
        )


@pytest.mark.parametrize("name", ["talos", "isac_arm"])
def test_skin_is_deterministic(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    first = build_skin(robot.model, robot.collision_model, robot.info.skin_count)
    second = build_skin(robot.model, robot.collision_model, robot.info.skin_count)
    assert first.links == second.links == robot.skin.links
    for key in ("frame_ids", "geometry_ids", "positions", "normals"):
        np.testing.assert_array_equal(getattr(first, key), getattr(second, key), err_msg=key)
        np.testing.assert_array_equal(getattr(first, key), getattr(robot.skin, key), err_msg=key)
    other = build_skin(robot.model, robot.collision_model, robot.info.skin_count, seed=1)
    assert not np.array_equal(other.positions, first.positions)


def test_sensor_count_is_a_parameter(robots: dict[str, ks.Robot]) -> None:
    robot = robots["talos"]
    for count in (1, 7, 150):
        assert len(build_skin(robot.model, robot.collision_model, count)) == count
