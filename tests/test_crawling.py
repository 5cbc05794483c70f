"""Crawling in MuJoCo: the model built from g1, its stillness under hold commands, tuning by klinokinesis."""

from __future__ import annotations

import base64
import re

import mujoco
import numpy as np
import pytest
import umsgpack

import kinesynth as ks
from kinesynth.scenario.animation import animation_page
from kinesynth.synthesis.crawling import CrawlingObjective, tune_gait

#: Largest torso drift (m) over 1.5 s of holding the crawling posture, after 0.5 s of settling.
HOLD_DRIFT = 0.01


@pytest.fixture(scope="module")
def objective() -> CrawlingObjective:
    return CrawlingObjective(ks.load_robot("g1"), horizon=1.5, settle=0.3, project=False)


def test_model_has_the_robots_joints_limits_and_actuators(objective: CrawlingObjective) -> None:
    sim = objective.simulation
    robot = sim.robot
    model = sim.model
    assert model.nu == robot.nq and model.njnt == robot.nq + 1  # plus the free joint
    assert model.jnt_type[sim.root] == mujoco.mjtJoint.mjJNT_FREE
    for i, name in enumerate(robot.joint_names):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert np.allclose(model.jnt_range[joint], [robot.lower[i], robot.upper[i]])
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert model.actuator_trnid[actuator, 0] == joint
        assert np.allclose(
            model.actuator_forcerange[actuator], [-robot.effort_limit[i], robot.effort_limit[i]]
        )
    assert model.body_mass.sum() == pytest.approx(
        sum(inertia.mass for inertia in robot.model.inertias), rel=1e-3
    )
    assert model.ngeom == len(robot.collision_model.geometryObjects) + 1  # hulls and the floor


def test_crawling_posture_is_feasible_and_on_the_floor(objective: CrawlingObjective) -> None:
    sim = objective.simulation
    robot = sim.robot
    assert robot.within_limits(sim.q0)
    assert np.all(robot.collision_distances(sim.q0).distance >= robot.pair_margins(0.01) - 1e-4)
    sim.reset()
    lowest = min(sim.data.geom_xpos[g, 2] - sim.model.geom_rbound[g] for g in range(1, sim.model.ngeom))
    assert lowest < 0.05  # something is near the floor
    mujoco.mj_forward(sim.model, sim.data)
    hands = [sim.robot.frame_position(sim.q0, f, sim.base0)[2] for f in sim.preset.hands]
    assert (
        max(hands) < 0.1 and abs(sim.forward[2]) == 0.0 and np.linalg.norm(sim.forward) == pytest.approx(1.0)
    )


def test_it_lies_still_under_gravity_with_hold_commands(objective: CrawlingObjective) -> None:
    sim = objective.simulation
    steps = round(2.0 / sim.timestep)
    rollout = sim.run(np.repeat(sim.q0[None, :], steps, axis=0), start=round(0.5 / sim.timestep))
    drift = np.linalg.norm(rollout.base[-1, :3] - rollout.base[rollout.start, :3])
    assert drift < HOLD_DRIFT
    assert np.abs(rollout.joints[-1] - sim.q0).max() < 0.15  # the servos hold the posture
    assert rollout.base[-1, 2] > 0.2  # it rests on hands and knees, not flat on the floor


def test_objective_is_deterministic_and_reacts_to_the_gait(objective: CrawlingObjective) -> None:
    p = objective.gait.initial_parameters()
    first = objective(p)
    assert objective(p) == first
    still = p.copy()
    still[1 : 1 + objective.gait.n] = 0.0  # no amplitude: no crawling
    assert abs(objective(still)) < 0.02 < abs(first)


def test_tuning_improves_the_crawling_speed(objective: CrawlingObjective) -> None:
    gains = []
    for seed in range(3):
        tuning = tune_gait(objective, budget=10, seed=seed)
        assert tuning.evaluations == 10 and tuning.history[0] == tuning.initial_speed
        assert tuning.speed == pytest.approx(objective(tuning.parameters))
        gains.append(tuning.speed - tuning.initial_speed)
    assert tuning.initial_speed > 0.05  # the untuned gait crawls forward
    assert sum(gain > 0.005 for gain in gains) >= 2  # most seeds gain more than 5 mm/s


def test_animation_page_follows_the_simulated_base(objective: CrawlingObjective) -> None:
    """The page's frames place the root's hulls at the simulated base poses, so the robot travels."""
    robot = objective.simulation.robot
    rollout = objective.rollout(objective.gait.initial_parameters(), record_every=50)
    traj = ks.Trajectory(rollout.times, rollout.joints, robot.joint_names)
    page = animation_page(robot, traj, geometry="collision", base=rollout.base, fps=1.0 / rollout.times[1])
    commands = [
        umsgpack.unpackb(base64.b64decode(c)) for c in re.findall(r'^"([A-Za-z0-9+/=]+)"', page, re.M)
    ]
    (clips,) = [c["animations"] for c in commands if c.get("type") == "set_animation"]
    index, root = next(
        (k, obj) for k, obj in enumerate(robot.collision_model.geometryObjects) if obj.parentJoint == 1
    )
    (clip,) = [a["clip"] for a in clips if a["path"].endswith(f"/{root.name}")]
    positions = np.array([key["value"] for key in clip["tracks"][0]["keys"]])
    assert len(positions) == len(rollout.times)
    for k in (0, len(positions) - 1):  # forward kinematics at the simulated base pose
        data = robot.update_kinematics(rollout.joints[k], rollout.base[k])
        expected = (data.oMi[1] * root.placement).translation
        assert np.allclose(positions[k], expected, atol=1e-6), index
    travel = positions[-1] - positions[0]
    assert np.allclose(travel, rollout.base[-1, :3] - rollout.base[0, :3], atol=0.05)
    assert np.linalg.norm(travel[:2]) > 0.03  # it moved on the page
    with pytest.raises(ks.InvalidInputError, match="base"):
        animation_page(robot, traj, base=rollout.base[:-1])
