"""The one-bit rule and its Markov chain of directions (slides, part 2)."""

from __future__ import annotations

import numpy as np
import pytest

import kinesynth as ks
from kinesynth.solvers.klinokinesis import (
    direction_angles,
    direction_distribution,
    fredholm_stationary,
    good_states,
    nu_for_eta,
    second_eigenvalue,
    stationary_distribution,
    transition_matrix,
)
from kinesynth.synthesis.klinokinesis_experiments import gradient_travel

CASES = [(n, nu) for n in (4, 8, 12, 20, 64, 128) for nu in (1 / 64, 0.1, 0.25, 0.5)]


@pytest.mark.parametrize(("n", "nu"), CASES)
def test_closed_form_matches_numeric_eigenvector(n: int, nu: float) -> None:
    closed = stationary_distribution(n, nu)
    numeric = stationary_distribution(n, nu, method="numeric")
    assert np.max(np.abs(closed - numeric)) < 1e-9
    assert abs(closed.sum() - 1.0) < 1e-12
    assert np.max(np.abs(closed @ transition_matrix(n, nu) - closed)) < 1e-12


@pytest.mark.parametrize(("n", "nu"), [(8, 0.3), (16, 1 / 64), (40, 0.5)])
def test_numeric_eigenvector_has_the_slides_legible_form(n: int, nu: float) -> None:
    """The slide's denominator, its boundary case at i = N/4 and 3N/4 + 1, and the quadratic in i."""
    p = stationary_distribution(n, nu, method="numeric")
    denominator = n * (8 + 6 * n + n**2 + 96 * nu)
    i = np.arange(1, n + 1)
    assert p[n // 4 - 1] == pytest.approx(24 * (n + 4) * nu / denominator, abs=1e-12)
    assert p[3 * n // 4] == pytest.approx(24 * (n + 4) * nu / denominator, abs=1e-12)
    inside = (i > n // 4) & (i <= 3 * n // 4)
    quadratic = (-48 * i**2 + 48 * i * (n + 1) - 12 * n - 9 * n**2) / denominator
    np.testing.assert_allclose(p[inside], quadratic[inside], atol=1e-12)
    rest = ~inside & (i != n // 4) & (i != 3 * n // 4 + 1)
    np.testing.assert_allclose(p[rest], 96 * nu / denominator, atol=1e-12)


@pytest.mark.parametrize(("n", "nu"), CASES)
def test_transition_rows_sum_to_one(n: int, nu: float) -> None:
    p = transition_matrix(n, nu)
    assert p.shape == (n, n)
    assert np.all(p >= 0.0)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-14)
    bad = ~good_states(n)
    np.testing.assert_allclose(p[bad], 1.0 / n)  # bad directions are redrawn uniformly
    good = np.flatnonzero(good_states(n))
    assert np.all(p[good, good] == pytest.approx(1 - 2 * nu))
    assert np.all(np.abs(direction_angles(n)[good]) < np.pi / 2)
    assert np.all(np.abs(direction_angles(n)[bad]) > np.pi / 2)


@pytest.mark.parametrize(("n", "nu"), [(6, 0.1), (0, 0.1), (8, 0.0), (8, 0.6), (8, float("nan")), (8.5, 0.1)])
def test_chain_rejects_bad_arguments(n: object, nu: object) -> None:
    with pytest.raises(ks.InvalidInputError, match=r"N must|nu must"):
        transition_matrix(n, nu)  # type: ignore[arg-type]


def test_unknown_method_is_named() -> None:
    with pytest.raises(ks.InvalidInputError, match="method must be 'closed' or 'numeric'"):
        stationary_distribution(8, 0.1, method="exact")


def test_second_eigenvalue_is_the_rate_of_convergence() -> None:
    n, nu = 16, 0.25
    lam = second_eigenvalue(n, nu)
    stationary = stationary_distribution(n, nu)
    start = np.eye(n)[n // 4]  # all mass on the first good direction: the asymmetric modes are excited
    errors = [np.abs(direction_distribution(n, nu, t, start) - stationary).sum() for t in (60, 61)]
    assert errors[1] / errors[0] == pytest.approx(lam, rel=1e-2)
    assert direction_distribution(n, nu, 0) == pytest.approx(np.full(n, 1 / n))
    # convergence speeds up with ν over the low range (slide "Short-term behavior")
    assert second_eigenvalue(64, 1 / 64) > second_eigenvalue(64, 1 / 8) > second_eigenvalue(64, 1 / 4)


def test_fredholm_nystrom_approaches_the_chain_as_n_grows() -> None:
    """Bad-direction mass of the continuous rule (Gaussian noise, std matched to the chain's drift)."""
    gaps = []
    for n in (16, 32, 64):
        eta = 2 * np.pi / n * np.sqrt(2 * 0.25)
        assert nu_for_eta(eta, n) == pytest.approx(0.25)
        theta, density = fredholm_stationary(eta, points=1200)
        h = theta[1] - theta[0]
        assert density.sum() * h == pytest.approx(1.0, abs=1e-9)
        continuous = density[np.abs(theta) > np.pi / 2].sum() * h
        discrete = stationary_distribution(n, 0.25)[~good_states(n)].sum()
        gaps.append(abs(continuous - discrete) / discrete)
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.02


def test_rule_improves_a_10d_quadratic_from_one_bit() -> None:
    """Budget 1000 evaluations from x0 = 1 (f = 10): f falls below 1 % of f(x0) for 9 of 10 seeds."""

    def f(x: np.ndarray) -> float:
        return float(x @ x)

    results = [
        ks.klinokinesis_minimize(f, np.ones(10), eta=0.3, step=0.05, budget=1000, seed=s) for s in range(10)
    ]
    assert all(r.history[0] == 10.0 for r in results)
    assert sum(r.value < 0.1 for r in results) >= 9
    for r in results:
        assert r.evaluations == 1000 == r.history.size
        assert r.value == pytest.approx(f(r.x)) == pytest.approx(r.history.min())
        np.testing.assert_allclose(r.path[0], np.ones(10))
    up = ks.klinokinesis_maximize(lambda x: -f(x), np.ones(10), eta=0.3, step=0.05, budget=1000, seed=0)
    assert up.value == pytest.approx(-results[0].value)


def test_efficiency_on_a_gradient_peaks_at_an_interior_eta() -> None:
    etas = [0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 1.0]
    efficiency = [gradient_travel(eta, steps=200, runs=400, seed=3).mean_efficiency for eta in etas]
    peak = int(np.argmax(efficiency))
    assert 0 < peak < len(etas) - 1
    assert efficiency[peak] > efficiency[0] + 0.05
    assert efficiency[peak] > efficiency[-1] + 0.05


def test_same_seed_same_run_and_batch_shapes() -> None:
    def run(seed: int) -> np.ndarray:
        k = ks.Klinokinesis(3, 0.2, step=0.5, seed=seed)
        commands = []
        for t in range(50):
            commands.append(k.ask())
            k.tell(t % 3 != 0)
        return np.array(commands)

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))
    np.testing.assert_allclose(np.linalg.norm(run(7), axis=1), 0.5)
    batch = ks.Klinokinesis(4, 0.1, step=2.0, seed=0, batch=5)
    before = batch.ask()
    assert before.shape == (5, 4)
    batch.tell(delta_E=np.array([1.0, -1.0, 0.0, 2.0, -3.0]))
    after = batch.ask()
    # kept directions move by about η; redrawn ones are independent of the old ones
    assert np.all(np.linalg.norm(after[[0, 3]] - before[[0, 3]], axis=1) < 2.0 * 0.1 * 4 * 2.0)
    assert batch.steps == 1


def test_eta_zero_keeps_the_command_exactly() -> None:
    k = ks.Klinokinesis(5, 0.0, step=1.0, seed=1)
    u = k.ask()
    for _ in range(10):
        k.tell(True)
    np.testing.assert_array_equal(k.ask(), u)
    k.tell(delta_E=-1.0)
    assert not np.allclose(k.ask(), u)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dim": 0, "eta": 0.1}, "dim must"),
        ({"dim": 2, "eta": -0.1}, "eta must"),
        ({"dim": 2, "eta": float("inf")}, "eta must"),
        ({"dim": 2, "eta": 0.1, "step": 0.0}, "step must"),
        ({"dim": 2, "eta": 0.1, "seed": -1}, "seed must"),
        ({"dim": 2, "eta": 0.1, "batch": 0}, "batch must"),
    ],
)
def test_rule_rejects_bad_arguments(kwargs: dict, message: str) -> None:
    with pytest.raises(ks.InvalidInputError, match=message):
        ks.Klinokinesis(**kwargs)


def test_tell_and_minimize_reject_bad_input() -> None:
    k = ks.Klinokinesis(2, 0.1, batch=3)
    with pytest.raises(ks.InvalidInputError, match="exactly one of"):
        k.tell()
    with pytest.raises(ks.InvalidInputError, match=r"improved must be an array of shape \(3,\)"):
        k.tell([True, False])
    with pytest.raises(ks.InvalidInputError, match="delta_E must be finite"):
        k.tell(delta_E=[1.0, np.nan, 0.0])
    with pytest.raises(ks.InvalidInputError, match="budget must"):
        ks.klinokinesis_minimize(np.sum, np.zeros(2), 0.1, 0.1, budget=0)
    with pytest.raises(ks.InvalidInputError, match="f returned nan"):
        ks.klinokinesis_minimize(lambda x: float("nan"), np.zeros(2), 0.1, 0.1, budget=5)
    with pytest.raises(ks.InvalidInputError, match="x0 must be a finite 1-D array"):
        ks.klinokinesis_minimize(np.sum, np.zeros((2, 2)), 0.1, 0.1, budget=5)


def test_batched_rule_is_one_gaussian_row_per_run_a_step() -> None:
    """The documented update, written out: kept runs normalise(d + η ξ), the others normalise(ξ), with ξ
    the Generator's next (B, n) normals; drawing them in blocks changes nothing."""
    dim, runs, eta = 3, 6, 0.25
    rule = ks.Klinokinesis(dim, eta, step=2.0, seed=11, batch=runs)
    rng = np.random.default_rng(11)
    d = rng.standard_normal((runs, dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    bits = np.random.default_rng(0).random((40, runs)) < 0.6
    for flags in bits:
        np.testing.assert_allclose(rule.ask(), 2.0 * d, rtol=0, atol=1e-12)
        rule.tell(flags)
        xi = rng.standard_normal((runs, dim))
        d = np.where(flags[:, None], d + eta * xi, xi)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert rule.normals.per_block > 1, "the test must cover more than one step per block"


def test_block_size_does_not_change_a_run() -> None:
    from kinesynth.solvers.klinokinesis import NormalBlocks

    def commands(numbers: int | None) -> np.ndarray:
        rule = ks.Klinokinesis(4, 0.3, seed=2, batch=3)
        if numbers is not None:
            rule.normals = NormalBlocks(rule.rng, rule.direction.shape, numbers)
        out = []
        for t in range(30):
            out.append(rule.ask())
            rule.tell(np.array([t % 2 == 0, True, t % 3 == 0]))
        return np.array(out)

    np.testing.assert_array_equal(commands(None), commands(1))
    np.testing.assert_array_equal(commands(None), commands(12 * 7))
