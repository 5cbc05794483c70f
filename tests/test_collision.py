"""Convex collision model: named postures are collision-free, distances are coal's narrow phase
(computed here independently with ``pinocchio.computeDistances``), the broad phase only skips pairs
that are certainly far, and collision-pair filtering removes what it says it removes.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.robots.collision import CollisionDistances, box_gap

BUILTIN_ROBOTS = ("talos", "g1", "romeo", "icub", "ur5", "panda", "isac_arm")
HUMANOIDS = ("talos", "g1", "romeo", "icub")
REFERENCE_POSTURES = [(name, "neutral") for name in BUILTIN_ROBOTS] + [
    (name, "standing") for name in HUMANOIDS
]
#: Robots compared with the narrow phase, at their reference posture and a few random in-limit postures.
NARROW_PHASE_ROBOTS = ("talos", "g1", "ur5")
RANDOM_SEEDS = (11, 12, 13)


def reference_posture(robot: ks.Robot) -> str:
    return "standing" if robot.has_floating_base else "neutral"


def postures(robot: ks.Robot) -> list[np.ndarray]:
    """The reference posture and seeded random postures within the limits."""
    out = [robot.posture(reference_posture(robot))]
    out += [np.random.default_rng(seed).uniform(robot.lower, robot.upper) for seed in RANDOM_SEEDS]
    return out


def narrow_phase(robot: ks.Robot, q: np.ndarray) -> dict[str, np.ndarray]:
    """coal's distances over the robot's active pairs, from fresh Pinocchio data (no broad phase)."""
    data = robot.model.createData()
    geometry_data = pin.GeometryData(robot.collision_model)
    pin.computeDistances(robot.model, data, robot.collision_model, geometry_data, robot.to_configuration(q))
    results = geometry_data.distanceResults
    return {
        "distance": np.array([r.min_distance for r in results]),
        "point1": np.array([r.getNearestPoint1() for r in results]).reshape(-1, 3),
        "point2": np.array([r.getNearestPoint2() for r in results]).reshape(-1, 3),
        "normal": np.array([r.normal for r in results]).reshape(-1, 3),
    }


# ------------------------------------------------------------------------------ reference postures
@pytest.mark.parametrize(("name", "posture"), REFERENCE_POSTURES)
def test_reference_posture_is_collision_free(
    robots: dict[str, ks.Robot], name: str, posture: str, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = robots[name]
    distances = robot.collision_distances(robot.posture(posture))
    report = f"{name} {posture}: min distance {distances.min_distance:.6f} m between {distances.closest_pair}"
    with capsys.disabled():
        print(f"\n  {report}")
    assert len(distances) == len(robot.collision_pairs) > 0
    assert distances.min_distance > 0, report


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_every_named_posture_is_collision_free(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    for posture in robot.posture_names:
        distances = robot.collision_distances(robot.posture(posture))
        assert distances.min_distance > 0, (
            f"{name} {posture}: min distance {distances.min_distance} between {distances.closest_pair}"
        )


# ---------------------------------------------------------------------------------- narrow phase
@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
def test_pairs_and_names_follow_the_collision_model(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    model, geometry = robot.model, robot.collision_model
    distances = robot.collision_distances(robot.posture("neutral"))
    expected = np.array([(p.first, p.second) for p in geometry.collisionPairs]).reshape(-1, 2)
    np.testing.assert_array_equal(distances.pairs, expected)
    links = [model.frames[obj.parentFrame].name for obj in geometry.geometryObjects]
    names = tuple((links[a], links[b]) for a, b in expected.tolist())
    assert distances.pair_names == robot.collision_pairs == names
    for array in (distances.point1, distances.point2, distances.normal):
        assert array.shape == (len(expected), 3)


@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
def test_without_broad_phase_distances_are_the_narrow_phase(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    for k, q in enumerate(postures(robot)):
        ours = robot.collision_distances(q, max_distance=None)
        theirs = narrow_phase(robot, q)
        assert ours.exact.all()
        for key in ("distance", "point1", "point2", "normal"):
            np.testing.assert_allclose(
                getattr(ours, key), theirs[key], rtol=0, atol=1e-9, err_msg=f"{name} #{k} {key}"
            )


@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
def test_distances_depend_on_the_posture_only(robots: dict[str, ks.Robot], name: str) -> None:
    """The same posture gives the same result whatever was computed before (robots are shared)."""
    robot = robots[name]
    first, second, third = postures(robot)[1:]
    before = robot.collision_distances(first)
    robot.collision_distances(second)
    robot.collision_distances(third)
    after = robot.collision_distances(first)
    for key in ("distance", "point1", "point2", "normal"):
        np.testing.assert_array_equal(getattr(before, key), getattr(after, key), err_msg=key)


@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
def test_witness_points_and_normal_conventions(robots: dict[str, ks.Robot], name: str) -> None:
    """For separated pairs: |p2 - p1| = d and the normal points from body 1 to body 2."""
    robot = robots[name]
    for q in postures(robot):
        distances = robot.collision_distances(q)
        separated = distances.distance > 1e-4
        assert separated.any()
        gap = distances.point2[separated] - distances.point1[separated]
        np.testing.assert_allclose(np.linalg.norm(gap, axis=1), distances.distance[separated], atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(distances.normal, axis=1), 1.0, atol=1e-9)
        np.testing.assert_allclose(
            np.einsum("ij,ij->i", gap, distances.normal[separated]), distances.distance[separated], atol=1e-6
        )


@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
@pytest.mark.parametrize("max_distance", [0.02, 0.1])
def test_broad_phase_skips_only_far_pairs(
    robots: dict[str, ks.Robot], name: str, max_distance: float
) -> None:
    robot = robots[name]
    skipped_somewhere = computed_somewhere = near_somewhere = False
    for k, q in enumerate(postures(robot)):
        true = narrow_phase(robot, q)
        ours = robot.collision_distances(q, max_distance=max_distance)
        skipped = ~ours.exact
        skipped_somewhere |= bool(skipped.any())
        computed_somewhere |= bool(ours.exact.any())
        near_somewhere |= bool(np.any(true["distance"] < max_distance))
        # Skipped pairs carry a lower bound of their true distance, and it is at least max_distance.
        assert np.all(ours.distance[skipped] >= max_distance), f"{name} #{k}"
        assert np.all(ours.distance[skipped] <= true["distance"][skipped] + 1e-12), f"{name} #{k}"
        # Every pair truly closer than max_distance went through the narrow phase.
        near = true["distance"] < max_distance
        assert ours.exact[near].all(), f"{name} #{k}: pairs closer than {max_distance} were skipped"
        # coal's witnesses are kept for the pairs closer than max_distance (the ones linearised).
        witnessed = ours.exact & (ours.distance < max_distance)
        np.testing.assert_array_equal(ours.witnessed, witnessed)
        for key, rows in (
            ("distance", ours.exact),
            ("point1", witnessed),
            ("point2", witnessed),
            ("normal", witnessed),
        ):
            np.testing.assert_allclose(
                getattr(ours, key)[rows],
                true[key][rows],
                rtol=0,
                atol=1e-9,
                err_msg=f"{name} #{k} {key}",
            )
        # Callers select pairs by threshold: the near ones are all there.
        assert set(np.flatnonzero(near)) <= set(ours.within(max_distance))
    # The narrow phase must have run whenever a pair was near (the bounding boxes may clear them all).
    assert skipped_somewhere and (computed_somewhere or not near_somewhere), "broad phase not exercised"
    assert near_somewhere or max_distance < 0.1, f"{name}: no pair within {max_distance} m in any posture"


@pytest.mark.parametrize("name", NARROW_PHASE_ROBOTS)
def test_broad_phase_results_are_the_fresh_narrow_phase_bit_for_bit_whatever_came_before(
    robots: dict[str, ks.Robot], name: str
) -> None:
    """Each pair's narrow phase starts from the guess of fresh data (its request reset), so the pairs
    computed behind the broad phase are exactly what fresh Pinocchio data gives, whatever postures
    the shared robot went through first (warm-started GJK differs by up to its tolerance, and witness
    points of parallel faces by centimetres)."""
    robot = robots[name]
    rng = np.random.default_rng(5)
    for q in postures(robot) + [rng.uniform(robot.lower, robot.upper) for _ in range(4)]:
        for other in rng.uniform(robot.lower, robot.upper, size=(2, robot.nq)):
            robot.collision_distances(other, max_distance=0.05)  # other pairs' GJK state in between
        ours = robot.collision_distances(q, max_distance=0.05)
        true = narrow_phase(robot, q)
        np.testing.assert_array_equal(ours.distance[ours.exact], true["distance"][ours.exact])
        for key in ("point1", "point2", "normal"):
            np.testing.assert_array_equal(getattr(ours, key)[ours.witnessed], true[key][ours.witnessed])


def test_box_bound_is_the_seven_axis_bound() -> None:
    """The component-first ``box_gap`` gives, to rounding, the seven-axis bound written with matrix
    products (centre line, the axes of each box), on random boxes in random placements."""
    rng = np.random.default_rng(8)
    count = 40
    placements = np.tile(np.eye(4), (count, 1, 1))
    for k in range(count):
        placements[k, :3, :3] = pin.exp3(rng.normal(0.0, 2.0, 3))
        placements[k, :3, 3] = rng.uniform(-0.5, 0.5, 3)
    extents = rng.uniform(0.01, 0.3, size=(count, 3))
    pairs = np.array(list(itertools.combinations(range(count), 2)))
    expected = []
    for a, b in pairs:
        R1, R2, e1, e2 = placements[a, :3, :3], placements[b, :3, :3], extents[a], extents[b]
        gap = placements[b, :3, 3] - placements[a, :3, 3]
        M = np.abs(R1.T @ R2)
        on_first = np.max(np.abs(R1.T @ gap) - e1 - M @ e2)
        on_second = np.max(np.abs(R2.T @ gap) - e2 - M.T @ e1)
        u = gap / np.linalg.norm(gap)
        on_line = gap @ u - np.abs(R1.T @ u) @ e1 - np.abs(R2.T @ u) @ e2
        expected.append(max(on_first, on_second, on_line))
    np.testing.assert_allclose(box_gap(placements, pairs, extents), expected, rtol=0, atol=1e-12)


def test_closest_pair_is_the_exact_one_on_a_tie_and_else_the_smallest() -> None:
    names = (("a", "b"), ("c", "d"), ("e", "f"))
    points = (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)))

    def result(distance: list[float], exact: list[bool]) -> CollisionDistances:
        return CollisionDistances(
            np.array(distance), names, np.zeros((3, 2), dtype=int), np.array(exact), points
        )

    assert result([0.3, 0.2, 0.2], [True, False, True]).closest_pair == ("e", "f")
    assert result([0.3, 0.2, 0.2], [True, True, False]).closest_pair == ("c", "d")
    assert result([0.3, 0.1, 0.2], [True, False, True]).closest_pair == ("c", "d")
    assert result([0.3, 0.1, 0.2], [True, False, True]).min_distance == 0.1


@pytest.mark.parametrize("name", ["talos", "isac_arm"])
@pytest.mark.parametrize("bound", ["known_bounds", "reference"])
def test_bounds_from_a_nearby_posture_spare_only_pairs_they_prove_far(
    robots: dict[str, ks.Robot], name: str, bound: str
) -> None:
    """Sweep bounds (``known_bounds``) or the distances at a nearby posture less each pair's relative
    motion (``reference``) skip pairs they prove far; skipped pairs keep valid lower bounds and the
    others stay exact."""
    robot, max_distance = robots[name], 0.02
    rng = np.random.default_rng(4)  # a posture where the bounding boxes leave isac_arm a pair to spare
    before = np.clip(robot.posture("neutral") + rng.normal(0.0, 0.3, robot.nq), robot.lower, robot.upper)
    after = np.clip(before + rng.normal(0.0, 0.01, robot.nq), robot.lower, robot.upper)
    earlier = robot.collision_distances(before)
    options = (
        {"known_bounds": earlier.distance - np.abs(after - before) @ robot.pair_sweep}
        if bound == "known_bounds"
        else {"reference": earlier}
    )
    plain = robot.collision_distances(after, max_distance=max_distance)
    bounded = robot.collision_distances(after, max_distance=max_distance, **options)
    true = robot.collision_distances(after).distance
    spared = plain.exact & ~bounded.exact
    assert spared.any(), "no pair was spared"
    assert np.all(bounded.distance[~bounded.exact] <= true[~bounded.exact] + 1e-12)  # still lower bounds
    assert np.all(bounded.distance[~bounded.exact] >= max_distance)
    np.testing.assert_array_equal(bounded.distance[bounded.exact], plain.distance[bounded.exact])


def test_known_bounds_and_reference_are_checked(robots: dict[str, ks.Robot]) -> None:
    robot = robots["isac_arm"]
    q = robot.posture("neutral")
    with pytest.raises(ks.InvalidInputError, match="known_bounds"):
        robot.collision_distances(q, 0.02, known_bounds=np.zeros(1))
    with pytest.raises(ks.InvalidInputError, match="no NaN"):
        robot.collision_distances(q, 0.02, known_bounds=np.full(len(robot.collision_pairs), np.nan))
    other = robots["ur5"].collision_distances(robots["ur5"].posture("neutral"))
    with pytest.raises(ks.InvalidInputError, match="reference must be distances of robot 'isac_arm'"):
        robot.collision_distances(q, 0.02, reference=other)


def test_a_common_motion_of_both_bodies_leaves_the_reference_bound_intact(
    robots: dict[str, ks.Robot],
) -> None:
    """Moving the floating base moves every body rigidly together: no pair's distance can change."""
    robot = robots["talos"]
    q = robot.posture("standing")
    earlier = robot.collision_distances(q)
    shifted = robot.base_pose.copy()
    shifted[:3] += [0.3, -0.2, 0.1]
    moved = robot.collision_distances(q, max_distance=0.02, base_pose=shifted, reference=earlier)
    # Only the pairs already within max_distance go through the narrow phase again.
    np.testing.assert_array_equal(moved.exact, earlier.distance < 0.02)
    np.testing.assert_allclose(moved.distance[moved.exact], earlier.distance[moved.exact], atol=1e-9)
    assert np.all(moved.distance <= earlier.distance + 1e-9)


# -------------------------------------------------------------------------------- pair filtering
def urdf_adjacent_links(path: str) -> set[frozenset[str]]:
    root = ET.parse(path).getroot()
    return {
        frozenset((joint.find("parent").get("link"), joint.find("child").get("link")))
        for joint in root.findall("joint")
    }


def srdf_disabled_links(path: str) -> set[frozenset[str]]:
    root = ET.parse(path).getroot()
    return {frozenset((d.get("link1"), d.get("link2"))) for d in root.iter("disable_collisions")}


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_pair_filter_report_adds_up(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    report = robot.info.pair_filter
    objects = robot.collision_model.geometryObjects
    # Pinocchio never pairs two geometries of the same rigid body (same joint).
    different_bodies = sum(1 for a, b in itertools.combinations(objects, 2) if a.parentJoint != b.parentJoint)
    assert report.all_pairs == different_bodies
    removed = report.adjacent + report.srdf_disabled + report.touching_reference + report.always_colliding
    assert min(report.adjacent, report.srdf_disabled, report.touching_reference, report.always_colliding) >= 0
    assert report.all_pairs - removed == report.active == len(robot.collision_pairs)
    assert len(robot.collision_model.collisionPairs) == report.active
    assert report.adjacent > 0


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_no_active_pair_is_adjacent_or_srdf_disabled(robots: dict[str, ks.Robot], name: str) -> None:
    robot = robots[name]
    active = {frozenset(pair) for pair in robot.collision_pairs}
    assert all(len(pair) == 2 for pair in active), "a pair within one link is active"
    adjacent = active & urdf_adjacent_links(robot.info.urdf_path)
    assert not adjacent, f"{name}: adjacent links in active pairs: {sorted(map(sorted, adjacent))}"
    if robot.info.srdf_path is not None:
        disabled = active & srdf_disabled_links(robot.info.srdf_path)
        assert not disabled, f"{name}: SRDF-disabled pairs still active: {sorted(map(sorted, disabled))}"


@pytest.mark.parametrize("name", ["talos", "ur5", "panda", "isac_arm"])
def test_srdf_disabled_pairs_were_removed(robots: dict[str, ks.Robot], name: str) -> None:
    assert robots[name].info.pair_filter.srdf_disabled > 0


def test_g1_has_no_srdf(robots: dict[str, ks.Robot]) -> None:
    g1 = robots["g1"]
    assert g1.info.srdf_path is None
    assert g1.info.pair_filter.srdf_disabled == 0


# A tiny robot: `base` carries a wide flat box A; `tip` (two revolute joints about z away, through the
# geometry-less `mid`) carries a small box B 0.5 m from the axis. At angle 0 (the neutral posture) B is
# 0.05 m from A; past about 0.09 rad of total rotation it overlaps A, which is almost every posture.
# A second branch, 3 m above, carries box D on `arm1` (adjacent to the base) and box C on `arm2`.
SYNTHETIC_URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0.55 0"/><geometry><box size="2.0 0.9 0.2"/></geometry></collision>
  </link>
  <link name="mid">
    <inertial><mass value="0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tip">
    <inertial><mass value="0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.5 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="arm1">
    <inertial><mass value="0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="arm2">
    <inertial><mass value="0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="mid"/><axis xyz="0 0 1"/>
    <limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="mid"/><child link="tip"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="base"/><child link="arm1"/><origin xyz="0 0 3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="arm1"/><child link="arm2"/><origin xyz="0 0 0.5"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""
SYNTHETIC_SRDF = """<?xml version="1.0"?>
<robot name="{name}">
  <disable_collisions link1="tip" link2="arm2" reason="Never"/>
</robot>
"""


def write_synthetic(directory: Path, name: str, lower: float = 0.0, upper: float = 1.0) -> Path:
    path = directory / f"{name}.urdf"
    path.write_text(SYNTHETIC_URDF.format(name=name, lower=lower, upper=upper))
    return path


def active_links(robot: ks.Robot) -> set[frozenset[str]]:
    return {frozenset(pair) for pair in robot.collision_pairs}


def test_random_sample_rule_removes_an_almost_always_colliding_pair(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path, "synthetic_random_rule")
    robot = ks.load_robot(path)
    assert ks.load_robot(str(path)) is robot
    assert robot.info.srdf_path is None
    # The pair is apart in the neutral posture and overlaps almost everywhere else.
    neutral = robot.collision_distances(robot.posture("neutral"))
    assert neutral.min_distance > 0.04
    report = robot.info.pair_filter
    assert report.all_pairs == 6
    assert report.adjacent == 2  # base-arm1, arm1-arm2
    assert report.srdf_disabled == 0
    assert report.touching_reference == 0
    assert report.always_colliding == 1
    assert report.active == 3
    assert active_links(robot) == {
        frozenset(("base", "arm2")),
        frozenset(("tip", "arm1")),
        frozenset(("tip", "arm2")),
    }


def test_random_sample_rule_is_skipped_when_the_srdf_disables_pairs(tmp_path: Path) -> None:
    urdf = write_synthetic(tmp_path, "synthetic_with_srdf")
    srdf = tmp_path / "synthetic_with_srdf.srdf"
    srdf.write_text(SYNTHETIC_SRDF.format(name="synthetic_with_srdf"))
    robot = ks.load_robot(urdf, srdf=srdf)
    report = robot.info.pair_filter
    assert (report.adjacent, report.srdf_disabled, report.touching_reference, report.always_colliding) == (
        2,
        1,
        0,
        0,
    )
    assert active_links(robot) == {
        frozenset(("base", "tip")),
        frozenset(("base", "arm2")),
        frozenset(("tip", "arm1")),
    }


def test_pair_touching_in_the_neutral_posture_is_removed(tmp_path: Path) -> None:
    # j1 limited to [0.5, 1.5]: the neutral posture (0 clipped to 0.5) already has B inside A.
    robot = ks.load_robot(write_synthetic(tmp_path, "synthetic_touching", lower=0.5, upper=1.5))
    report = robot.info.pair_filter
    assert (report.adjacent, report.touching_reference, report.always_colliding, report.active) == (
        2,
        1,
        0,
        3,
    )
    assert frozenset(("base", "tip")) not in active_links(robot)
    assert robot.collision_distances(robot.posture("neutral")).min_distance > 0


# ------------------------------------------------------------------- issue 12: hostile input, robot side
def test_nan_base_pose_gives_no_distance(robots: dict[str, ks.Robot]) -> None:
    """Issue 12, item 1: ``collision_distances(st, base_pose=NaN)`` reported min_distance 0.0."""
    robot = robots["talos"]
    q = robot.posture("standing")
    for bad in (np.full(7, np.nan), [0, 0, 1, 0, 0, 0, 5], np.zeros(7)):
        with pytest.raises(ks.InvalidInputError, match="base_pose"):
            robot.collision_distances(q, base_pose=bad)
    # A valid base pose gives the same distances as the default one moved rigidly (self-collision only).
    moved = robot.base_pose.copy()
    moved[:3] += [1.0, -2.0, 0.5]
    np.testing.assert_allclose(
        robot.collision_distances(q, base_pose=moved).distance,
        robot.collision_distances(q).distance,
        atol=1e-9,
    )


@pytest.mark.parametrize("bad", ["0.1", [0.1], np.array([0.1, 0.2]), np.nan, -np.inf, True, object()])
def test_max_distance_of_wrong_type_is_named(robots: dict[str, ks.Robot], bad: object) -> None:
    """Issue 12, item 10: ``max_distance="0.1"`` gave a raw TypeError from np.isfinite."""
    robot = robots["isac_arm"]
    with pytest.raises(ks.InvalidInputError, match="max_distance") as error:
        robot.collision_distances(robot.posture("rest"), max_distance=bad)  # type: ignore[arg-type]
    assert "finite number" in str(error.value)


def test_max_distance_as_numpy_scalar_or_int_is_accepted(robots: dict[str, ks.Robot]) -> None:
    robot = robots["isac_arm"]
    q = robot.posture("rest")
    exact = robot.collision_distances(q)
    for value in (np.float64(10.0), 10, np.int32(10)):
        np.testing.assert_array_equal(
            robot.collision_distances(q, max_distance=value).distance, exact.distance
        )


@pytest.mark.parametrize("bad", [["a"] * 3, "bounds", np.full(3, np.inf)])
def test_known_bounds_of_wrong_kind_are_named(robots: dict[str, ks.Robot], bad: object) -> None:
    robot = robots["isac_arm"]
    if isinstance(bad, np.ndarray):
        bad = np.full(len(robot.collision_pairs), np.inf)  # +inf is no lower bound
    with pytest.raises(ks.InvalidInputError, match="known_bounds"):
        robot.collision_distances(robot.posture("rest"), 0.02, known_bounds=bad)


def test_reference_of_wrong_type_is_named(robots: dict[str, ks.Robot]) -> None:
    robot = robots["isac_arm"]
    with pytest.raises(ks.InvalidInputError, match="reference must be a CollisionDistances"):
        robot.collision_distances(robot.posture("rest"), 0.02, reference=np.zeros(3))  # type: ignore[arg-type]
