"""Touch interpreters: the kernel's three properties, the passive prior's direction, each method
recovering a known synthetic convention, online teaching equal to fitting, vectorised prediction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import kinesynth as ks
from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.touch import TouchInterpreter, gravity_direction


@pytest.fixture(scope="module")
def talos() -> ks.Robot:
    return ks.load_robot("talos")


def press(robot: ks.Robot, sensors: list[int], values: list[float] | float) -> np.ndarray:
    touch = np.zeros(len(robot.skin))
    touch[sensors] = values
    return touch


def sensor_world(robot: ks.Robot, q: np.ndarray, sensor: int) -> tuple[np.ndarray, np.ndarray]:
    """World position and outward normal of one sensor, by Pinocchio's frame placement (independent of the
    interpreter's joint-frame bookkeeping)."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.to_configuration(q))
    placement = data.oMf[int(robot.skin.frame_ids[sensor])]
    return placement.act(robot.skin.positions[sensor]), placement.rotation @ robot.skin.normals[sensor]


# ------------------------------------------------------------------------------------ kernel properties
def test_kernel_weights_gate_on_the_same_sensor_set(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    a, b = press(talos, [60, 61], [0.5, 0.4]), press(talos, [60], 0.5)
    interp = TouchInterpreter(talos, "kernel").fit(
        [a, b, a], [q, q, q + 0.05], [np.full(talos.nq, 0.1), np.full(talos.nq, -0.2), np.full(talos.nq, 0.3)]
    )
    weights = interp.kernel_weights(a, q)
    assert weights.examples[1] == 0.0 and weights.examples[0] > 0.0 and weights.examples[2] > 0.0
    only_b = interp.kernel_weights(b, q)
    assert only_b.examples[0] == only_b.examples[2] == 0.0 and only_b.examples[1] > 0.0
    # A superset of an example's sensors is another instruction: no example applies, the prior answers.
    superset = press(talos, [60, 61, 62], [0.5, 0.4, 0.3])
    none = interp.kernel_weights(superset, q)
    assert not np.any(none.examples) and none.prior == 1.0
    passive = TouchInterpreter(talos, "passive", threshold=0.05)
    np.testing.assert_allclose(interp.predict(superset, q), passive.predict(superset, q), atol=1e-15)


def test_kernel_weights_scale_with_the_push(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    rng = np.random.default_rng(0)
    touch = press(talos, [70, 71], [0.3, 0.2])
    interp = TouchInterpreter(talos, "kernel").fit(
        [touch] * 5, q + rng.normal(0, 0.1, (5, talos.nq)), rng.normal(0, 0.1, (5, talos.nq))
    )
    soft, hard = interp.kernel_weights(touch, q), interp.kernel_weights(2 * touch, q)
    np.testing.assert_allclose(hard.examples, 2 * soft.examples, rtol=1e-12)
    assert hard.prior == pytest.approx(soft.prior, rel=1e-12)
    # The passive prior is linear in the push too, so the whole prediction doubles.
    np.testing.assert_allclose(
        interp.predict(2 * touch, q), 2 * interp.predict(touch, q), rtol=1e-10, atol=1e-14
    )


def test_kernel_weights_decay_with_context_distance(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    touch = press(talos, [80], 0.6)
    interp = TouchInterpreter(talos, "kernel").fit([touch], [q], [np.full(talos.nq, 0.1)])
    direction = np.random.default_rng(1).normal(size=talos.nq)
    by_posture = [interp.kernel_weights(touch, q + s * direction).examples[0] for s in np.linspace(0, 1, 8)]
    assert np.all(np.diff(by_posture) < 0), by_posture
    tilted = [gravity_direction(talos)]
    for angle in np.linspace(0.1, 1.5, 6):
        tilted.append(np.array([np.sin(angle), 0.0, -np.cos(angle)]))
    by_gravity = [interp.kernel_weights(touch, q, g).examples[0] for g in tilted]
    assert np.all(np.diff(by_gravity) < 0), by_gravity
    # Far from every example the prediction is the passive prior's.
    far = q + 5.0 * direction
    far_weights = interp.kernel_weights(touch, far)
    assert far_weights.examples[0] < 1e-12 and far_weights.prior > 1 - 1e-10
    np.testing.assert_allclose(
        interp.predict(touch, far),
        TouchInterpreter(talos, "passive", threshold=0.05).predict(touch, far),
        atol=1e-10,
    )


def reference_kernel(
    data: tuple[np.ndarray, ...], query: tuple[np.ndarray, ...], scales: tuple[float, ...], a0: float
) -> tuple[np.ndarray, float]:
    """The kernel of ``kinesynth.synthesis.touch.kernel``'s docstring, written out example by example:
    γ_i, ρ_i = σ*/σ_i, d_i² from the differences of the contexts, w_i = γ_i a_i ρ_i / (a_0 + Σ γ_j a_j)."""
    touches, postures, gravity = data
    touch, posture, g = query
    threshold, lq, lg, lu = scales
    n = len(posture)
    pressed = touch > threshold
    sigma = touch[pressed].sum()
    affinity, ratio = np.zeros(len(touches)), np.zeros(len(touches))
    for i in range(len(touches)):
        if not np.array_equal(touches[i] > threshold, pressed) or not pressed.any():
            continue
        sigma_i = touches[i][pressed].sum()
        d2 = (
            np.sum((posture - postures[i]) ** 2) / (n * lq**2)
            + np.sum((g - gravity[i]) ** 2) / lg**2
            + np.sum((touch[pressed] / sigma - touches[i][pressed] / sigma_i) ** 2) / lu**2
        )
        affinity[i], ratio[i] = np.exp(-0.5 * d2), sigma / sigma_i
    total = a0 + affinity.sum()
    return affinity * ratio / total, a0 / total


def random_examples(robot: ks.Robot, count: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Touches on three sensor sets (and some on none), with sub-threshold noise on other sensors."""
    sets = [[3], [10, 11], [20, 21, 22], []]
    touches = np.zeros((count, len(robot.skin)))
    touches[:, 40:50] = rng.uniform(0.0, 0.05, (count, 10))  # below the threshold: not pressed
    for row in touches:
        chosen = sets[int(rng.integers(len(sets)))]
        row[chosen] = rng.uniform(0.06, 1.0, len(chosen))
    postures = robot.posture("standing") + rng.normal(0, 0.15, (count, robot.nq))
    gravity = rng.normal(size=(count, 3)) * [0.3, 0.3, 1.0] - [0.0, 0.0, 1.0]
    gravity /= np.linalg.norm(gravity, axis=1)[:, None]
    return touches, postures, gravity, rng.normal(0, 0.1, (count, robot.nq))


def test_kernel_equals_the_documented_kernel_written_out(talos: ks.Robot) -> None:
    """Weights and predictions, fitted and then taught one by one (the group tables grow several times),
    against the docstring's formula evaluated example by example on random data."""
    rng = np.random.default_rng(12)
    touches, postures, gravity, responses = random_examples(talos, 240, rng)
    params = {"threshold": 0.05, "posture_scale": 0.3, "gravity_scale": 0.4, "profile_scale": 0.2}
    interp = TouchInterpreter(talos, "kernel", prior_weight=0.05, **params)
    interp.fit(touches[:40], postures[:40], responses[:40], gravity[:40])
    for row in range(40, 240):
        interp.teach(touches[row], postures[row], responses[row], gravity[row])
    passive = TouchInterpreter(talos, "passive", threshold=0.05)
    scales = tuple(params.values())
    queries = random_examples(talos, 30, rng)
    queries[1][:10] = postures[:10] + rng.normal(0, 0.02, (10, talos.nq))  # some near taught examples
    predicted = interp.predict_many(queries[0], queries[1], queries[2])
    for j in range(30):
        query = (queries[0][j], queries[1][j], queries[2][j])
        weights = interp.kernel_weights(*query)
        expected, prior = reference_kernel((touches, postures, gravity), query, scales, 0.05)
        if not (query[0] > 0.05).any():
            expected, prior = expected * 0.0, 0.0  # nothing pressed: no change, no prior
        np.testing.assert_allclose(weights.examples, expected, rtol=1e-10, atol=1e-300)
        assert weights.prior == pytest.approx(prior, rel=1e-10)
        change = expected @ responses + prior * passive.predict(query[0], query[1])
        np.testing.assert_allclose(interp.predict(*query), change, rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(predicted[j], change, rtol=1e-10, atol=1e-15)
    near = [interp.kernel_weights(*q).examples.max() for q in zip(*queries[:3], strict=True)]
    assert sum(w > 1e-3 for w in near) >= 8


# --------------------------------------------------------------------------------------- passive prior
@pytest.mark.parametrize("name", ["talos", "ur5", "isac_arm"])
def test_passive_prior_moves_the_touched_point_along_the_push(name: str) -> None:
    robot = ks.load_robot(name)
    q = robot.posture("standing" if robot.has_floating_base else robot.posture_names[0])
    interp = TouchInterpreter(robot, "passive")
    root = 1 if robot.has_floating_base else 0
    moved = 0
    for sensor in range(len(robot.skin)):
        touch = press(robot, [sensor], 0.8)
        dq = interp.predict(touch, q)
        p0, n0 = sensor_world(robot, q, sensor)
        eps = 1e-6
        p1, _ = sensor_world(robot, q + eps * dq, sensor)
        along = float((p1 - p0) @ -n0) / eps
        on_base = robot.model.frames[int(robot.skin.frame_ids[sensor])].parentJoint <= root
        if on_base:  # a sensor on the pinned base: no joint moves it
            assert not np.any(dq) and abs(along) < 1e-9
            continue
        assert along > 0.0, (sensor, robot.skin.links[sensor], along)
        moved += 1
    assert moved >= 2


def test_passive_prior_is_the_elastic_joint_formula(talos: ks.Robot) -> None:
    """Δq = k K⁻¹ Σ_s J_sᵀ(−n_s) I_s with J_s from Pinocchio's frame Jacobian at the sensor point."""
    q = talos.posture("standing")
    sensors, values = [64, 65, 30], [0.4, 0.9, 0.5]
    stiffness = np.linspace(10, 40, talos.nq)
    interp = TouchInterpreter(talos, "passive", gain=7.0, stiffness=stiffness)
    expected = np.zeros(talos.nq)
    model, data = talos.model, talos.model.createData()
    configuration = talos.to_configuration(q)
    for s, value in zip(sensors, values, strict=True):
        frame = int(talos.skin.frame_ids[s])
        jacobian = pin.computeFrameJacobian(model, data, configuration, frame, pin.LOCAL)[:, talos.v_index]
        local_point, local_normal = talos.skin.positions[s], talos.skin.normals[s]
        point_jacobian = jacobian[:3] - pin.skew(local_point) @ jacobian[3:]  # local axes, at the point
        expected += 7.0 / stiffness * (point_jacobian.T @ -local_normal) * value
    np.testing.assert_allclose(interp.predict(press(talos, sensors, values), q), expected, atol=1e-12)


# -------------------------------------------------------------------------------- synthetic conventions
def context_convention(robot: ks.Robot, count: int, seed: int) -> tuple[np.ndarray, ...]:
    """A context-dependent convention: pressing sensor s with strength I asks I·v_s when the robot stands
    (gravity along −z of the torso) and −I·v_s when it lies on its back (gravity along +x)."""
    sensors = [55, 60, 65, 70, 75, 80]
    convention = np.random.default_rng(0)
    directions = {s: convention.normal(0, 0.3, robot.nq) for s in sensors}
    rng = np.random.default_rng(seed)
    q0 = robot.posture("standing")
    touches, postures, gravity, responses = [], [], [], []
    for _ in range(count):
        s = int(rng.choice(sensors))
        strength = rng.uniform(0.2, 1.0)
        lying = rng.random() < 0.5
        touches.append(press(robot, [s], strength))
        postures.append(q0 + rng.normal(0, 0.05, robot.nq))
        gravity.append([1.0, 0.0, 0.0] if lying else [0.0, 0.0, -1.0])
        responses.append((-1.0 if lying else 1.0) * strength * directions[s])
    return tuple(np.array(a) for a in (touches, postures, gravity, responses))


def relative_error(predicted: np.ndarray, truth: np.ndarray) -> float:
    return float(np.linalg.norm(predicted - truth) / np.linalg.norm(truth))


@pytest.mark.parametrize(("method", "limit"), [("kernel", 0.005), ("tree", 0.15)])
def test_kernel_and_tree_recover_a_context_dependent_convention(
    talos: ks.Robot, method: str, limit: float
) -> None:
    touches, postures, gravity, responses = context_convention(talos, 600, seed=3)
    test = context_convention(talos, 100, seed=4)
    interp = TouchInterpreter(talos, method).fit(touches, postures, responses, gravity)
    error = relative_error(interp.predict_many(test[0], test[1], test[2]), test[3])
    ridge = TouchInterpreter(talos, "ridge").fit(touches, postures, responses, gravity)
    ridge_error = relative_error(ridge.predict_many(test[0], test[1], test[2]), test[3])
    assert error < limit, error
    assert ridge_error > 0.7, ridge_error  # the linear map cannot express the context: it averages it out


def linear_convention(robot: ks.Robot, count: int, seed: int) -> tuple[np.ndarray, ...]:
    """Δq = B I + β with a sparse B (each of 8 sensors drives two joints), one to three sensors pressed."""
    rng = np.random.default_rng(seed)
    sensors = np.array([50, 52, 54, 58, 62, 66, 68, 72])
    B = np.zeros((robot.nq, len(robot.skin)))
    for s in sensors:
        B[rng.choice(robot.nq, 2, replace=False), s] = rng.normal(0, 0.4, 2)
    beta = np.zeros(robot.nq)
    beta[3] = 0.02
    touches = np.zeros((count, len(robot.skin)))
    for row in touches:
        chosen = rng.choice(sensors, rng.integers(1, 4), replace=False)
        row[chosen] = rng.uniform(0.1, 1.0, len(chosen))
    postures = robot.posture("standing") + rng.normal(0, 0.05, (count, robot.nq))
    return touches, postures, touches @ B.T + beta, B


@pytest.mark.parametrize(
    ("method", "params"), [("ridge", {"alpha": 1e-6}), ("elastic_net", {"alpha": 1e-5, "l1_ratio": 0.9})]
)
def test_ridge_and_elastic_net_recover_a_linear_convention(
    talos: ks.Robot, method: str, params: dict
) -> None:
    touches, postures, responses, _ = linear_convention(talos, 350, seed=5)  # the last 50 held out
    interp = TouchInterpreter(talos, method, **params).fit(touches[:300], postures[:300], responses[:300])
    assert relative_error(interp.predict_many(touches[300:], postures[300:]), responses[300:]) < 0.005
    kernel = TouchInterpreter(talos, "kernel").fit(touches[:300], postures[:300], responses[:300])
    assert relative_error(kernel.predict_many(touches[300:], postures[300:]), responses[300:]) > 0.1


def test_elastic_net_map_is_sparse(talos: ks.Robot) -> None:
    """The slide's M = B [I; 1]: with a sparse true map, most of the learned B is exactly zero."""
    touches, postures, responses, truth = linear_convention(talos, 300, seed=6)
    interp = TouchInterpreter(talos, "elastic_net", alpha=1e-4, l1_ratio=0.9).fit(
        touches, postures, responses
    )
    learned = np.column_stack(
        [interp.predict(np.eye(len(talos.skin))[s], postures[0]) for s in range(len(talos.skin))]
    )
    learned -= interp.predict(np.zeros(len(talos.skin)), postures[0])[:, None]
    assert np.count_nonzero(np.abs(learned) > 1e-9) <= 2 * np.count_nonzero(truth)
    np.testing.assert_allclose(learned, truth, atol=0.02)


# ------------------------------------------------------------------------------------- online & vectors
@pytest.mark.parametrize("method", ["kernel", "ridge", "tree", "elastic_net"])
def test_teaching_one_by_one_equals_fitting(talos: ks.Robot, method: str) -> None:
    touches, postures, gravity, responses = context_convention(talos, 60, seed=8)
    fitted = TouchInterpreter(talos, method).fit(touches, postures, responses, gravity)
    taught = TouchInterpreter(talos, method)
    for t, q, g, r in zip(touches, postures, gravity, responses, strict=True):
        taught.teach(t, q, r, g)
    test = context_convention(talos, 20, seed=9)
    np.testing.assert_allclose(
        taught.predict_many(test[0], test[1], test[2]),
        fitted.predict_many(test[0], test[1], test[2]),
        atol=1e-12,
    )
    assert taught.n_examples == fitted.n_examples == 60


@pytest.mark.parametrize("method", ["kernel", "passive", "tree"])
def test_predict_many_equals_predict(talos: ks.Robot, method: str) -> None:
    touches, postures, gravity, responses = context_convention(talos, 80, seed=10)
    interp = TouchInterpreter(talos, method).fit(touches, postures, responses, gravity)
    test = context_convention(talos, 15, seed=11)
    many = interp.predict_many(test[0], test[1], test[2])
    for i in range(15):
        np.testing.assert_allclose(many[i], interp.predict(test[0][i], test[1][i], test[2][i]), atol=1e-13)


def test_nothing_pressed_means_no_change(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    for method in ("kernel", "passive"):
        assert not np.any(TouchInterpreter(talos, method).predict(np.zeros(len(talos.skin)), q))


def test_learned_methods_need_examples_and_known_hyperparameters(talos: ks.Robot) -> None:
    q = talos.posture("standing")
    with pytest.raises(InvalidInputError, match="no examples yet"):
        TouchInterpreter(talos, "ridge").predict(press(talos, [3], 0.5), q)
    with pytest.raises(InvalidInputError, match=r"no hyperparameter 'depth'.*max_depth"):
        TouchInterpreter(talos, "tree", depth=3)
    with pytest.raises(InvalidInputError, match="method must be one of"):
        TouchInterpreter(talos, "svm")
    with pytest.raises(InvalidInputError, match="posture_scale"):
        TouchInterpreter(talos, "kernel", posture_scale=-1.0)
    with pytest.raises(InvalidInputError, match="kernel_weights needs method='kernel'"):
        TouchInterpreter(talos, "passive").kernel_weights(press(talos, [3], 0.5), q)
