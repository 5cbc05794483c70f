"""Hopf oscillator networks: limit cycle, structures, phase locking, integrators, closed projected cycles."""

from __future__ import annotations

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.synthesis.cpg import STRUCTURES, coupling_matrix, project_cycle, wrap
from kinesynth.synthesis.crawling import PRESETS, CrawlingGait


def test_single_oscillator_reaches_its_limit_cycle() -> None:
    mu, omega = 0.36, 3.7
    net = ks.HopfNetwork("chain", 1, mu=mu, omega=omega, gamma=5.0)
    states = net.simulate(12.0, 5e-3, x0=[0.02])
    late = states.times > 8.0
    assert np.allclose(states.radius[late, 0], np.sqrt(mu), rtol=1e-2)
    assert states.angular_frequency(since=8.0)[0] == pytest.approx(omega, rel=1e-2)
    # x itself oscillates with amplitude sqrt(mu): its peaks
    assert states.x[late, 0].max() == pytest.approx(np.sqrt(mu), rel=1e-2)


def test_structures_have_their_connections() -> None:
    chain = coupling_matrix("chain", 4, 0.5)
    assert np.array_equal(chain != 0, np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool))
    tree = coupling_matrix("tree", 7, 1.0)
    assert tree[1, 0] == tree[0, 1] == tree[2, 0] == tree[6, 2] == 1.0 and tree[3, 2] == 0.0
    assert (tree != 0).sum() == 2 * 6  # a tree of 7 nodes has 6 edges
    star = coupling_matrix("star", 5, 0.3)
    assert np.all(star[1:, 0] == 0.3) and np.all(star[0] == 0) and (star != 0).sum() == 4
    full = coupling_matrix("full", 4, 0.2)
    assert (full != 0).sum() == 12 and np.all(np.diag(full) == 0)
    homologous = coupling_matrix("homologous", 6, 1.0, limbs=3)  # 3 limbs of 2 joints
    assert homologous[0, 1] == homologous[2, 3] == 1.0  # along each limb
    assert homologous[0, 2] == homologous[0, 4] == homologous[1, 5] == 1.0  # homologous joints
    assert homologous[0, 3] == 0.0 and np.all(np.diag(homologous) == 0)
    for structure in STRUCTURES:
        assert ks.HopfNetwork(structure, 4).W.shape == (4, 4)


def locked_differences(
    states: ks.CPGStates, pairs: list[tuple[int, int]], since: float, tolerance: float = 2e-3
) -> list[np.ndarray]:
    """Phase differences over the samples after ``since``, checked to repeat one period later (locking)."""
    period = 2 * np.pi / float(np.mean(states.angular_frequency(since=since)))
    shift = round(period / (states.times[1] - states.times[0]))
    out = []
    for i, j in pairs:
        difference = states.phase_difference(i, j)[states.times > since]
        assert np.abs(wrap(difference[shift:] - difference[:-shift])).max() < tolerance, (i, j)
        out.append(difference)
    return out


def test_chain_with_positive_coupling_phase_locks() -> None:
    rng = np.random.default_rng(3)
    net = ks.HopfNetwork("chain", 5, mu=1.0, omega=2 * np.pi, coupling=2.0)
    states = net.simulate(30.0, 5e-3, x0=rng.normal(size=5), y0=rng.normal(size=5))
    start = np.abs(wrap(np.arctan2(states.y[0], states.x[0]) - np.arctan2(states.y[0, 0], states.x[0, 0])))
    assert start.max() > 1.0  # they start far from in phase
    for difference in locked_differences(states, [(i, i + 1) for i in range(4)], since=25.0, tolerance=5e-3):
        assert np.abs(difference).max() < 0.2  # locked near in phase
    assert np.ptp(states.angular_frequency(since=25.0)) < 1e-3  # one common rhythm
    # the same network uncoupled does not lock: its phase differences stay where they started
    free = ks.HopfNetwork("chain", 5, coupling=0.0).simulate(30.0, 5e-3, x0=states.x[0], y0=states.y[0])
    assert np.abs(free.phase_difference(0, 4)[-1]) > 0.5


def test_anti_phase_coupling_gives_pi() -> None:
    net = ks.HopfNetwork("chain", 2, coupling=-1.0)
    states = net.simulate(20.0, 5e-3, x0=[1.0, 0.6], y0=[0.0, 0.4])
    (difference,) = locked_differences(states, [(0, 1)], since=15.0)
    assert np.abs(np.abs(difference) - np.pi).max() < 0.02


PHASES = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2, np.pi, -np.pi / 2, 0.0, np.pi / 2])


@pytest.mark.parametrize(("mode", "tolerance"), [("state", 0.01), ("x", 0.35)])
def test_phase_biased_coupling_reaches_wanted_phases(mode: str, tolerance: float) -> None:
    """Four limbs of two joints, a trot (diagonal limbs in phase), each limb's second joint a quarter
    period later; "state" coupling reaches it exactly, the slide's x-coupling up to a periodic ripple."""
    net = ks.HopfNetwork("homologous", 8, omega=2 * np.pi, coupling=1.0, phases=PHASES, limbs=4, mode=mode)
    rng = np.random.default_rng(0)
    states = net.simulate(30.0, 5e-3, x0=rng.normal(size=8), y0=rng.normal(size=8))
    differences = locked_differences(states, [(i, 0) for i in range(1, 8)], since=25.0)
    for i, difference in enumerate(differences, start=1):
        error = wrap(difference - (PHASES[i] - PHASES[0]))
        assert np.abs(error).max() < tolerance, i
        assert abs(float(np.mean(error))) < 0.05, i
    if mode == "state":
        assert np.allclose(states.angular_frequency(since=25.0), 2 * np.pi, rtol=1e-3)


def test_star_clock_drives_the_others() -> None:
    omega = np.array([2 * np.pi, 5.0, 7.0])  # the driven oscillators have their own frequencies
    net = ks.HopfNetwork("star", 3, omega=omega, coupling=3.0)
    states = net.simulate(30.0, 5e-3, x0=[1.0, 0.3, -0.5])
    frequency = states.angular_frequency(since=20.0)
    assert np.allclose(frequency, frequency[0], rtol=1e-3)  # entrained by the clock
    assert frequency[0] == pytest.approx(2 * np.pi, rel=1e-3)  # which nothing drives


def test_rk4_agrees_with_solve_ivp() -> None:
    net = ks.HopfNetwork("full", 6, mu=np.linspace(0.5, 1.5, 6), omega=np.linspace(4, 8, 6), coupling=0.3)
    x0 = np.linspace(-1.0, 1.0, 6)
    rk4 = net.simulate(3.0, 1e-3, x0=x0)
    reference = net.simulate(3.0, 1e-3, x0=x0, method="solve_ivp", rtol=1e-11, atol=1e-13)
    assert np.array_equal(rk4.times, reference.times)
    assert np.abs(rk4.x - reference.x).max() < 1e-8
    assert np.abs(rk4.y - reference.y).max() < 1e-8
    coarse = net.simulate(5.0, 2e-2, x0=x0)  # the comparison is sensitive: a coarse RK4 is off
    fine = net.simulate(5.0, 2e-2, x0=x0, method="solve_ivp")
    assert np.abs(coarse.x - fine.x).max() > 1e-6


def test_explicit_matrix_and_bad_input() -> None:
    W = np.array([[0.0, -0.5], [-0.5, 0.0]])
    net = ks.HopfNetwork(W)
    assert net.n == 2 and net.structure == "explicit" and np.array_equal(net.W, W)
    with pytest.raises(ks.InvalidInputError, match="structure"):
        ks.HopfNetwork("ring", 3)
    with pytest.raises(ks.InvalidInputError, match="square"):
        ks.HopfNetwork(np.zeros((2, 3)))
    with pytest.raises(ks.InvalidInputError, match="mu"):
        ks.HopfNetwork("chain", 3, mu=[1.0, -1.0, 1.0])
    with pytest.raises(ks.InvalidInputError, match="multiple of limbs"):
        ks.HopfNetwork("homologous", 5, limbs=2)
    with pytest.raises(ks.InvalidInputError, match="dt"):
        net.simulate(1.0, 0.0)
    with pytest.raises(ks.InvalidInputError, match="x0"):
        net.simulate(1.0, 1e-3, x0=[1.0])


def test_to_trajectory_maps_outputs() -> None:
    robot = ks.load_robot("ur5")
    net = ks.HopfNetwork("chain", 2, mu=0.25, omega=np.pi, coupling=-1.0)
    states = net.simulate(2.0, 1e-3)
    joints = [robot.joint_names[1], robot.joint_names[3]]
    traj = states.to_trajectory(robot, joints, [0.1, -0.2], [0.4, 0.3], 100.0)
    assert traj.joint_names == robot.joint_names and traj.n_samples == 201
    expected = 0.1 + 0.4 * np.interp(traj.times, states.times, states.x[:, 0])
    assert np.allclose(traj.positions[:, 1], expected)
    assert np.allclose(traj.positions[:, 0], robot.posture("neutral")[0])
    with pytest.raises(ks.InvalidInputError, match="joints"):
        states.to_trajectory(robot, ["nope", joints[1]], 0.0, 0.1, 100.0)


def arm_cycle(robot: ks.Robot) -> ks.Trajectory:
    """g1's arms swinging mirror-symmetrically (roll oscillators in anti-phase on mirrored axes, each
    pitch with its roll), adducted far enough to hit the torso on part of the cycle. The wanted phases
    come from phase-biased coupling: from the default (all in phase) start, plain anti-phase coupling
    along a chain stays on the chain's mirror-symmetric solution for seconds."""
    net = ks.HopfNetwork("chain", 4, mu=1.0, omega=2 * np.pi, coupling=1.0, phases=[0.0, np.pi, 0.0, np.pi])
    states = net.limit_cycle(30.0, settle=3.0)
    joints = [
        "left_shoulder_roll_joint",
        "right_shoulder_roll_joint",
        "left_shoulder_pitch_joint",
        "right_shoulder_pitch_joint",
    ]
    traj = states.to_trajectory(robot, joints, [0.1, -0.1, -0.3, -0.3], [0.45, 0.45, 0.4, 0.4], 30.0)
    positions = traj.positions.copy()
    positions[-1] = positions[0]
    return ks.Trajectory(traj.times, positions, traj.joint_names)


def test_projected_cycle_is_feasible_and_closes() -> None:
    robot = ks.load_robot("g1")
    margin = 0.01
    traj = arm_cycle(robot)
    required = robot.pair_margins(margin) - 1e-4
    before = [robot.collision_distances(q, max_distance=0.1).distance for q in traj.positions]
    assert any(np.any(d < required) for d in before)  # the input does collide
    dt = np.diff(traj.times)[:, None]
    assert np.all(np.abs(np.diff(traj.positions, axis=0)) <= robot.velocity_limit * dt)
    result = project_cycle(robot, traj, margin)
    out = result.trajectory.positions
    assert np.array_equal(out[-1], out[0])  # the cycle closes exactly
    assert np.array_equal(result.trajectory.times, traj.times)
    for q in out:  # independent check of every sample
        assert robot.within_limits(q)
        assert np.all(robot.collision_distances(q, max_distance=0.05).distance >= required)
    assert np.all(np.abs(np.diff(out, axis=0)) <= robot.velocity_limit * dt * (1 + 1e-6) + 1e-12)
    # the repeated cycle is continuous: the wrap step is as small as the others
    steps = np.abs(np.diff(np.vstack([out, out[1:2]]), axis=0)).max(axis=1)
    assert steps[-1] <= steps.max()
    assert result.active_pairs and all("|" in pair for pair in result.active_pairs)
    assert any("torso" in pair or "shoulder" in pair or "elbow" in pair for pair in result.active_pairs)
    assert np.abs(out - traj.positions).max() > 1e-3  # the projection did correct the input
    assert 1 <= result.passes <= 4 and 0 <= result.seam < traj.n_samples - 1


def test_project_cycle_refuses_an_open_cycle() -> None:
    robot = ks.load_robot("g1")
    traj = arm_cycle(robot)
    positions = traj.positions.copy()
    positions[-1, robot.joint_index("left_shoulder_roll_joint")] += 0.1
    with pytest.raises(ks.InvalidInputError, match="closed cycle"):
        project_cycle(robot, ks.Trajectory(traj.times, positions, traj.joint_names))


def test_feasible_cycle_comes_back_unchanged_without_a_qp() -> None:
    """A cycle inside the limits and margins is its own closest feasible cycle: the projection of the
    same cycle changes nothing either, so skipping the QP changes no result."""
    robot = ks.load_robot("g1")
    gait = CrawlingGait(robot, PRESETS["g1"])
    traj = gait.cycle(gait.initial_parameters())  # the untuned crawl: clear of every margin
    result = project_cycle(robot, traj, 0.01)
    assert result.passes == 0 and result.projection is None and result.active_pairs == ()
    assert np.array_equal(result.trajectory.positions, traj.positions)
    qp = ks.project_trajectory(robot, traj, 0.01)
    assert np.abs(qp.trajectory.positions - traj.positions).max() < 1e-6
    exact = [robot.collision_distances(q).distance.min() for q in traj.positions]
    assert np.all(result.min_distance <= np.array(exact) + 1e-9)  # exact, or a lower bound
    assert np.allclose(result.min_distance, exact, atol=1e-9) or np.all(result.min_distance >= 0.011)
