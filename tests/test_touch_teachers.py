"""Simulated teachers and their sessions (slides part 1, "Results", "Mapping linearity", "Mapping
sparsity", "User dependency"): a consistent teacher teaches less and less, ridge regression fails a
context-dependent convention that kernel regression learns, the Gini index, the teacher distance, and every
posture a session's editor produced is feasible (checked independently with Pinocchio and coal)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.robots.support import support_polygon
from kinesynth.synthesis.touch import TouchInterpreter
from kinesynth.synthesis.touch.teachers import (
    ActiveConvention,
    ContextSwitch,
    PassiveConvention,
    SymbolicConvention,
    Teacher,
    gini_index,
    run_session,
    target_motion,
    teacher_distance,
    watched_joints,
)

MARGIN = 0.01


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


@pytest.fixture(scope="module")
def motions(talos: ks.Robot) -> tuple[ks.KeyframeMotion, ks.KeyframeMotion]:
    return target_motion(talos, "greeting")


@pytest.fixture(scope="module")
def sessions(talos: ks.Robot, motions: tuple) -> list:
    """Sessions of a consistent (symbolic) teacher, three seeds."""
    start, target = motions
    out = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        convention = SymbolicConvention.random(talos, rng, watched_joints(talos))
        teacher = Teacher.create(talos, f"symbolic {seed}", convention, rng)
        out.append(run_session(talos, teacher, start, target, max_touches=400, seed=seed))
    return out


def test_a_consistent_teacher_teaches_less_and_less(sessions: list) -> None:
    for session in sessions:
        assert session.touches >= 50
        half = session.touches // 2
        first, second = session.corrected[:half].sum(), session.corrected[half:].sum()
        assert second < first, (session.teacher, session.corrected.astype(int).tolist())
        assert session.instructions <= session.corrections <= session.touches
        assert session.seconds == pytest.approx(20.0 * session.touches + 45.0 * session.corrections)


def verify(robot: ks.Robot, q: np.ndarray, base_pose: np.ndarray, feet: dict) -> None:
    """Limits, every active pair's distance (coal through Pinocchio), the soles where they were and the
    centre of mass over their support polygon."""
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    model, geometry = robot.model, robot.collision_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    configuration = robot.to_configuration(q, base_pose)
    pin.computeDistances(model, data, geometry, geometry_data, configuration)
    distances = np.array([r.min_distance for r in geometry_data.distanceResults])
    assert np.all(distances >= robot.pair_margins(MARGIN) - 1e-4)
    pin.framesForwardKinematics(model, data, configuration)
    for frame, placement in feet.items():
        error = pin.log6(placement.actInv(data.oMf[model.getFrameId(frame)])).vector
        assert np.linalg.norm(error[:3]) < 1e-4 and np.linalg.norm(error[3:]) < 1e-3
    polygon = support_polygon(model, geometry, data, [model.getFrameId(f) for f in feet])
    assert polygon.contains(pin.centerOfMass(model, data, configuration)[:2], 1e-4)


def test_every_posture_a_session_produced_is_feasible(talos: ks.Robot, sessions: list) -> None:
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, talos.to_configuration(talos.posture("standing")))
    feet = {f: data.oMf[talos.model.getFrameId(f)].copy() for f in talos.feet}
    produced = [p for session in sessions for p in session.produced]
    assert len(produced) == sum(s.touches for s in sessions)
    for q, base in produced:
        verify(talos, q, base, feet)


def context_data(robot: ks.Robot, convention, teacher: Teacher, count: int, rng: np.random.Generator):
    """Touches of the teacher's instructions at random strength, standing or lying (gravity along the
    torso or across it), around the standing posture."""
    units = teacher.unit_touches(robot)
    picks = rng.integers(0, len(units), count)
    touches = units[picks] * rng.uniform(0.3, 1.0, (count, 1))
    postures = robot.posture("standing") + rng.normal(0.0, 0.02, (count, robot.nq))
    lying = rng.random(count) < 0.5
    gravity = np.where(lying[:, None], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0])
    return touches, postures, gravity, convention.meaning(touches, postures, gravity)


def test_ridge_fails_a_context_dependent_convention_that_kernel_learns(talos: ks.Robot) -> None:
    rng = np.random.default_rng(7)
    joints = watched_joints(talos)
    standing_meaning = SymbolicConvention.random(talos, rng, joints)
    convention = ContextSwitch(
        standing_meaning, SymbolicConvention(-standing_meaning.associations), [0, 0, -1]
    )
    teacher = Teacher.create(talos, "context", convention, rng)
    train = context_data(talos, convention, teacher, 600, rng)
    test = context_data(talos, convention, teacher, 200, rng)
    errors = {}
    for method in ("ridge", "kernel"):
        interpreter = TouchInterpreter(talos, method).fit(train[0], train[1], train[3], train[2])
        predicted = interpreter.predict_many(test[0], test[1], test[2])
        errors[method] = float(np.mean(np.sum((predicted - test[3]) ** 2, axis=1)))
    assert errors["ridge"] >= 10.0 * errors["kernel"], errors


def test_gini_index_of_known_vectors() -> None:
    assert gini_index(np.ones(90)) == pytest.approx(0.0, abs=1e-12)
    one_hot = np.zeros(90)
    one_hot[17] = 0.4
    assert gini_index(one_hot) == pytest.approx(1.0 - 1.0 / 90.0)
    assert gini_index(np.zeros(5)) == 0.0
    # two equal non-zeros among four: sorted (0, 0, a, a), G = 1 - 2 * (0.5 * 1.5/4 + 0.5 * 0.5/4) = 0.5
    assert gini_index(np.array([0.0, 3.0, 0.0, -3.0])) == pytest.approx(0.5)
    rows = gini_index(np.array([[1.0, 1.0], [0.0, 2.0]]))
    np.testing.assert_allclose(rows, [0.0, 0.5])


def test_teacher_distance(talos: ks.Robot) -> None:
    rng = np.random.default_rng(2)
    teacher = Teacher.create(talos, "probe", PassiveConvention(talos), rng)
    touches = teacher.unit_touches(talos) * 0.8
    postures = np.tile(talos.posture("standing"), (len(touches), 1))
    gravity = np.tile([0.0, 0.0, -1.0], (len(touches), 1))
    passive = PassiveConvention(talos)
    noisy = PassiveConvention(talos, stiffness=20.0 * np.exp(rng.normal(0.0, 0.3, talos.nq)))
    same, cosine = teacher_distance(passive, PassiveConvention(talos), touches, postures, gravity)
    assert same == pytest.approx(0.0, abs=1e-12) and cosine == pytest.approx(1.0)
    near, _ = teacher_distance(passive, noisy, touches, postures, gravity)
    far, far_cosine = teacher_distance(passive, ActiveConvention(talos), touches, postures, gravity)
    assert 0.0 < near < far and far_cosine == pytest.approx(-1.0)


def test_the_teacher_presses_a_planned_instruction_that_brings_the_posture_closer(talos: ks.Robot) -> None:
    rng = np.random.default_rng(4)
    watched = watched_joints(talos)
    convention = SymbolicConvention.random(talos, rng, watched)
    teacher = Teacher.create(talos, "symbolic", convention, rng, sensors=range(30))
    standing, gravity = talos.posture("standing"), np.array([0.0, 0.0, -1.0])
    meanings = convention.meaning(
        teacher.unit_touches(talos), np.tile(standing, (30, 1)), np.tile(gravity, (30, 1))
    )
    desired = 0.4 * meanings[3] + 0.3 * meanings[17]  # a change two instructions make together
    k, strength, meant = teacher.choose(talos, desired, standing, gravity, watched)
    assert k in (3, 17)
    np.testing.assert_allclose(meant, strength * meanings[k])
    assert np.linalg.norm((desired - meant)[watched]) < np.linalg.norm(desired[watched])


def test_a_session_that_stops_short_says_why(talos: ks.Robot, motions: tuple) -> None:
    start, target = motions
    teacher = Teacher.create(talos, "passive", PassiveConvention(talos), np.random.default_rng(0))
    session = run_session(talos, teacher, start, target, max_touches=3, seed=0)
    assert not session.reached and session.touches == 3
    assert session.why.startswith("ran out of touches at keyframe 1")
