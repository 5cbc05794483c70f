"""Klinokinesis: the one-bit improvement rule and its Markov-chain analysis (slides, part 2).

The rule (slide "A minimalistic behavioral rule", after Dusenbery 2001: "if conditions are improving,
keep on in the same direction, otherwise try a new direction")::

    u_{t+1} = step · normalise(d_t + η ξ_t)   if ΔE_t > 0,   ξ_t ~ N(0, I_n)
    u_{t+1} = step · r_t                      otherwise,     r_t uniform on the unit sphere S^{n-1}

where d_t = u_t / step is the current direction. The controller sees one bit a step (did the objective
improve?) and keeps one direction in memory. :class:`Klinokinesis` is the ask/tell form (one run, or a
batch of independent runs advanced together with NumPy), :func:`klinokinesis_minimize` and
:func:`klinokinesis_maximize` drive it on a function ``x_{t+1} = x_t + u_t``.

The analysis (slides "Analysis of the effect of η" and "η tradeoff") is the discretised chain of
directions relative to the gradient: :func:`transition_matrix`, its closed-form stationary distribution
:func:`stationary_distribution` (derivation in its docstring), the speed of convergence
:func:`second_eigenvalue`, the distribution after t steps :func:`direction_distribution`, and the
continuous Fredholm equation of the second kind solved by Nyström's method, :func:`fredholm_stationary`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinesynth.errors import InvalidInputError
from kinesynth.validation import check_count, check_real

__all__ = [
    "Klinokinesis",
    "KlinokinesisResult",
    "direction_angles",
    "direction_distribution",
    "fredholm_stationary",
    "good_states",
    "klinokinesis_maximize",
    "klinokinesis_minimize",
    "nu_for_eta",
    "second_eigenvalue",
    "stationary_distribution",
    "transition_matrix",
]

FloatArray = NDArray[np.float64]
SeedLike = int | np.random.Generator

#: Largest budget the conveniences accept (a guard against a mistyped budget allocating gigabytes).
MAX_BUDGET = 100_000_000


# ----------------------------------------------------------------------------------------------------
# Argument checks
# ----------------------------------------------------------------------------------------------------
def check_states(n_states: object) -> int:
    """The number of discretised directions N: an integer >= 4 divisible by 4."""
    n = check_count(n_states, "N", minimum=4)
    if n % 4:
        raise InvalidInputError(f"N must be divisible by 4 (so that |θ| < π/2 is whole states), got {n}")
    return n


def check_nu(nu: object) -> float:
    """The drift probability ν of the chain: 0 < ν <= 1/2 (a good state keeps 1 - 2ν)."""
    return check_real(nu, "nu", minimum=0.0, maximum=0.5, include_minimum=False)


def generator(seed: SeedLike) -> np.random.Generator:
    """A NumPy Generator from an explicit integer seed (or the Generator itself)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InvalidInputError(f"seed must be an integer >= 0 or a numpy Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


# ----------------------------------------------------------------------------------------------------
# The rule
# ----------------------------------------------------------------------------------------------------
def row_norms(d: FloatArray) -> FloatArray:
    """Euclidean norm of each row of ``d``, as a column (B, 1)."""
    return np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]


def random_directions(rng: np.random.Generator, count: int, dim: int) -> FloatArray:
    """``count`` directions uniform on the unit sphere in ``dim`` dimensions (normalised Gaussians)."""
    d = rng.standard_normal((count, dim))
    norm = row_norms(d)
    while norm.min() <= 0.0:  # probability zero; redraw rather than divide by 0
        bad = norm[:, 0] <= 0.0
        d[bad] = rng.standard_normal((int(bad.sum()), dim))
        norm = row_norms(d)
    return d / norm


class NormalBlocks:
    """Standard normal rows of shape ``shape`` drawn from ``rng`` in blocks of several steps at once.

    One NumPy call fills ``per_block`` steps (about 2^16 numbers), so a small rule does not pay the
    Generator's call overhead every step. A block holds exactly the numbers that ``per_block`` successive
    ``rng.standard_normal(shape)`` calls would give (the Generator fills arrays in order), so the block
    size changes nothing but speed; the Generator's state runs up to one block ahead of what was used.
    """

    def __init__(self, rng: np.random.Generator, shape: tuple[int, int], numbers: int = 1 << 16) -> None:
        self.rng = rng
        self.per_block = int(min(1024, max(1, numbers // (shape[0] * shape[1]))))
        self.block = np.empty((self.per_block, *shape))
        self.used = self.per_block

    def next(self) -> FloatArray:
        """The next (B, n) rows of normals: a view into the current block, the caller may overwrite it."""
        if self.used == self.per_block:
            self.rng.standard_normal(out=self.block)
            self.used = 0
        self.used += 1
        return self.block[self.used - 1]


class Klinokinesis:
    """The one-bit rule in ask/tell form: ``u = k.ask()``, act, then ``k.tell(improved)``.

    ``dim``: dimension n of the motor command; ``eta``: noise η >= 0 added to the kept direction (a
    standard deviation per component, relative to the unit direction: the slide's noise-to-signal ratio);
    ``step``: the command's length (``ask`` returns ``step`` times a unit direction); ``seed``: an
    integer or a numpy Generator (the only source of randomness). ``batch``: ``None`` for one run (``ask``
    returns shape (n,), ``tell`` takes one bool), or B for B independent runs advanced together (``ask``
    returns (B, n), ``tell`` takes B bools); the B runs share one Generator, so run b of a batch is not
    the single run with another seed. The first direction is uniform on the sphere.

    Every ``tell`` uses one Gaussian row ξ_t ~ N(0, I_n) per run (module docstring): an improved run
    takes normalise(d_t + η ξ_t), any other run normalise(ξ_t), which is uniform on the sphere. The rows
    come from :class:`NormalBlocks` and ``tell`` updates the directions in place, allocating only (B,)
    arrays. A Generator given as ``seed`` is drawn from up to one block ahead of what the rule has used.
    """

    def __init__(
        self, dim: int, eta: float, step: float = 1.0, seed: SeedLike = 0, batch: int | None = None
    ) -> None:
        self.dim = check_count(dim, "dim")
        self.eta = check_real(eta, "eta", minimum=0.0)
        self.step = check_real(step, "step", minimum=0.0, include_minimum=False)
        self.batch = None if batch is None else check_count(batch, "batch")
        self.rng = generator(seed)
        self.direction = random_directions(self.rng, self.batch or 1, self.dim)
        self.normals = NormalBlocks(self.rng, self.direction.shape)
        self.steps = 0

    def ask(self) -> FloatArray:
        """The motor command to apply next: ``step`` × direction, shape (n,) or (B, n) (a new array)."""
        command = self.step * self.direction
        return command[0] if self.batch is None else command

    def tell(
        self, improved: bool | ArrayLike | None = None, *, delta_E: float | ArrayLike | None = None
    ) -> None:
        """Report whether the last command improved things (``improved``, or ``delta_E > 0``).

        Improved runs keep their direction perturbed by η; the others draw a new uniform direction.
        """
        flags = self.improvement(improved, delta_E)
        noise = self.normals.next()
        direction = self.direction
        noise *= np.where(flags, self.eta, 1.0)[:, None]  # η ξ for kept runs, ξ for redrawn ones
        direction *= flags[:, None]
        direction += noise
        norm = row_norms(direction)
        if not self.eta:
            norm[flags] = 1.0  # η = 0: a kept direction stays exactly as it was
        if norm.min() <= 0.0:  # probability zero: a direction cancelled by its noise is redrawn
            zero = norm[:, 0] <= 0.0
            direction[zero] = random_directions(self.rng, int(zero.sum()), self.dim)
            norm[zero] = 1.0
        direction /= norm
        self.steps += 1

    def improvement(
        self, improved: bool | ArrayLike | None, delta_E: float | ArrayLike | None
    ) -> NDArray[np.bool_]:
        """The improvement bits as a (B,) bool array, from exactly one of ``improved`` and ``delta_E``."""
        if self.batch is None and delta_E is None and isinstance(improved, bool | np.bool_):
            return np.array([bool(improved)])
        if (improved is None) == (delta_E is None):
            raise InvalidInputError("tell needs exactly one of improved (bool) and delta_E (number)")
        count = self.direction.shape[0]
        field = "improved" if delta_E is None else "delta_E"
        raw = np.asarray(improved if delta_E is None else delta_E)
        if (
            raw.dtype.kind not in "biuf"
            or raw.size != count
            or (self.batch is not None and raw.shape != (count,))
        ):
            shape = "one bool or number" if self.batch is None else f"an array of shape ({count},)"
            raise InvalidInputError(f"{field} must be {shape}, got {raw!r}")
        raw = raw.reshape(count)
        if delta_E is None:
            return raw.astype(bool)
        if not np.all(np.isfinite(raw)):
            raise InvalidInputError(f"delta_E must be finite, got {raw!r}")
        return raw > 0.0


@dataclass(frozen=True)
class KlinokinesisResult:
    """What :func:`klinokinesis_minimize` (or ``_maximize``) did.

    ``x``, ``value``: the best point evaluated and its objective value; ``evaluations``: how many times
    the objective was called (``budget``); ``history``: the objective value of every evaluation, in
    order (evaluations,); ``path``: every point evaluated (evaluations, n), ``path[0]`` being ``x0``;
    ``improvements``: how many steps reported an improvement.
    """

    x: FloatArray
    value: float
    evaluations: int
    history: FloatArray
    path: FloatArray
    improvements: int


def klinokinesis_minimize(
    f: Callable[[FloatArray], float], x0: ArrayLike, eta: float, step: float, budget: int, seed: SeedLike = 0
) -> KlinokinesisResult:
    """Minimise ``f`` with the one-bit rule: ``x_{t+1} = x_t + u_t``, improved iff ``f`` decreased.

    The walker always moves (klinokinesis does not reject steps); only the bit "f(x_{t+1}) < f(x_t)"
    reaches the rule. ``budget`` counts every evaluation of ``f``, including the one at ``x0``.
    """
    return run(f, x0, eta, step, budget, seed, sign=1.0)


def klinokinesis_maximize(
    f: Callable[[FloatArray], float], x0: ArrayLike, eta: float, step: float, budget: int, seed: SeedLike = 0
) -> KlinokinesisResult:
    """Maximise ``f`` with the one-bit rule (improved iff ``f`` increased); as :func:`klinokinesis_minimize`."""
    return run(f, x0, eta, step, budget, seed, sign=-1.0)


def run(
    f: Callable[[FloatArray], float],
    x0: ArrayLike,
    eta: float,
    step: float,
    budget: int,
    seed: SeedLike,
    sign: float,
) -> KlinokinesisResult:
    """The loop behind the two conveniences: minimise ``sign * f``."""
    if not callable(f):
        raise InvalidInputError(f"f must be a callable taking an array of shape (n,), got {f!r}")
    x = np.array(x0, dtype=float, ndmin=1)
    if x.ndim != 1 or not np.all(np.isfinite(x)):
        raise InvalidInputError(f"x0 must be a finite 1-D array, got shape {x.shape}")
    budget = check_count(budget, "budget", minimum=1, maximum=MAX_BUDGET)
    rule = Klinokinesis(x.size, eta, step=step, seed=seed)
    path = np.empty((budget, x.size))
    history = np.empty(budget)
    path[0], history[0] = x, evaluate(f, x)
    improvements = 0
    for t in range(1, budget):
        path[t] = path[t - 1] + rule.ask()
        history[t] = evaluate(f, path[t])
        improved = sign * (history[t] - history[t - 1]) < 0.0
        improvements += int(improved)
        rule.tell(bool(improved))
    best = int(np.argmin(sign * history))
    return KlinokinesisResult(path[best].copy(), float(history[best]), budget, history, path, improvements)


def evaluate(f: Callable[[FloatArray], float], x: FloatArray) -> float:
    """``f(x)`` as a float; a non-finite or non-scalar value is an ``InvalidInputError``."""
    try:
        value = float(f(x.copy()))
    except (TypeError, ValueError) as err:
        raise InvalidInputError(f"f must return one real number, got an error at x={x!r}: {err}") from None
    if not math.isfinite(value):
        raise InvalidInputError(f"f returned {value!r} at x={x!r}; the objective must be finite")
    return value


# ----------------------------------------------------------------------------------------------------
# The discretised chain of directions (slide "Analysis of the effect of η")
# ----------------------------------------------------------------------------------------------------
def direction_angles(n_states: int) -> FloatArray:
    """Angle θ_i (rad) to the optimal direction of each state: bin centres ``-π + (i - ½)·2π/N``, i = 1..N."""
    n = check_states(n_states)
    return -np.pi + (np.arange(n) + 0.5) * (2.0 * np.pi / n)


def good_states(n_states: int) -> NDArray[np.bool_]:
    """Which states are good (|θ| < π/2): slide indices N/4 < i <= 3N/4 (0-based N/4 .. 3N/4 - 1)."""
    n = check_states(n_states)
    index = np.arange(1, n + 1)
    return (index > n // 4) & (index <= 3 * n // 4)


def transition_matrix(n_states: int, nu: float) -> FloatArray:
    """The chain's transition matrix P (N, N), ``P[from, to]``; every row sums to 1.

    A good state (|θ| < π/2: the step improved) moves to each neighbour with probability ν and stays with
    1 - 2ν (the noise η of the rule, discretised); a bad state draws its next state uniformly among all
    N (probability 1/N each, itself included). Good states never neighbour the wrap-around at ±π, so
    "neighbour" needs no modular arithmetic.
    """
    n, nu = check_states(n_states), check_nu(nu)
    good = np.flatnonzero(good_states(n))
    p = np.full((n, n), 1.0 / n)
    p[good] = 0.0
    p[good, good] = 1.0 - 2.0 * nu
    p[good, good - 1] += nu
    p[good, good + 1] += nu
    return p


def stationary_distribution(n_states: int, nu: float, method: str = "closed") -> FloatArray:
    """The chain's stationary distribution p_∞ (N,), over slide indices i = 1..N (array index i - 1).

    ``method="closed"`` is the closed form below; ``method="numeric"`` is the left eigenvector of
    :func:`transition_matrix` for the eigenvalue 1 (normalised to sum 1).

    Derivation. Write a = N/4, b = 3N/4; the good states are a < i <= b (N/2 of them). Every bad state
    sends 1/N of its probability to every state, so each state receives the same g = B/N per step, B
    being the total probability of the bad states. In the stationary regime:

    * interior good states: p_i = (1 - 2ν) p_i + ν (p_{i-1} + p_{i+1}) + g, and at the two ends of the
      good run the outer neighbour (a bad state) sends nothing by drift, so with the convention
      p_a = p_{b+1} = 0 *inside these equations* every good state satisfies
      ν (2 p_i - p_{i-1} - p_{i+1}) = g. The second difference of (i - a)(b + 1 - i) is -2, and it
      vanishes at i = a and i = b + 1, so  p_i = (g / 2ν) (i - a)(b + 1 - i)   for a < i <= b;
    * the two bad states next to the good run get drift from one good neighbour:
      p_a = ν p_{a+1} + g = g (N/4 + 1) = g (N + 4) / 4, and likewise p_{b+1} = ν p_b + g (= p_a, by
      symmetry, since p_{a+1} = p_b = g N / (4ν));
    * every other bad state gets only the uniform share: p_i = g.

    Normalisation. With M = N/2, Σ_good (i - a)(b + 1 - i) = Σ_{k=1}^{M} k (M + 1 - k) = M(M+1)(M+2)/6 =
    N(N+2)(N+4)/48, so the good mass is g N (N+2)(N+4) / (96ν); the bad mass is N g by definition of g.
    Hence 1 = g N (96ν + N² + 6N + 8) / (96ν), i.e.  g = 96ν / (N (8 + 6N + N² + 96ν)), and

    * p_i = 24 (N + 4) ν / (N (8 + 6N + N² + 96ν))                           if i = N/4 or i = 3N/4 + 1,
    * p_i = (-48 i² + 48 i (N + 1) - 12 N - 9 N²) / (N (8 + 6N + N² + 96ν))  if N/4 < i <= 3N/4,
    * p_i = 96 ν / (N (8 + 6N + N² + 96ν))                                    otherwise,

    using 48 (i - N/4)(3N/4 + 1 - i) = -48 i² + 48 i (N + 1) - 12 N - 9 N².

    Against the slide ("η tradeoff", long-term behaviour; its text is partly garbled in the source): the
    denominator N(8 + 6N + N² + 96ν) and the first case 24(N + 4)ν / (…) with its split at i = N/4 and
    i = 3N/4 + 1 are legible and equal the above exactly. The second case reads "48 448i(N+1)-12N-ON²":
    its fragments "48", "48i(N+1)", "-12N" and "N²" match -48 i² + 48 i (N + 1) - 12 N - 9 N² if the
    leading minus is lost, the garbled "4" stands for "i² +" and "O" for 9; its range is garbled
    ("Trl<is=f") where N/4 < i <= 3N/4 is expected. The third
    numerator is illegible ("o"); 96ν is what the chain gives. The chain itself is the one of the slide's
    difference equations (legible): a good state stays with 1 - 2ν and moves to each neighbour with ν,
    the end states N/4 and 3N/4 + 1 get ν from their good neighbour, and every state gets g (the slide
    does not define g legibly; here it is P(bad) / N, what uniform redrawing gives). The tests
    check the closed form against the numeric eigenvector (to 1e-9) and the eigenvector against the
    legible formulas written out independently.
    """
    n, nu = check_states(n_states), check_nu(nu)
    method = check_method(method)
    if method == "numeric":
        return numeric_stationary(transition_matrix(n, nu))
    i = np.arange(1, n + 1, dtype=float)
    denominator = n * (8.0 + 6.0 * n + n * n + 96.0 * nu)
    p = np.full(n, 96.0 * nu / denominator)
    good = good_states(n)
    p[good] = (-48.0 * i[good] ** 2 + 48.0 * i[good] * (n + 1) - 12.0 * n - 9.0 * n * n) / denominator
    p[[n // 4 - 1, 3 * n // 4]] = 24.0 * (n + 4) * nu / denominator
    return p


def check_method(method: object) -> str:
    """``method`` if it is "closed" or "numeric"."""
    if method not in ("closed", "numeric"):
        raise InvalidInputError(f"method must be 'closed' or 'numeric', got {method!r}")
    return str(method)


def numeric_stationary(p: FloatArray) -> FloatArray:
    """Left eigenvector of ``p`` for its eigenvalue closest to 1, normalised to sum 1."""
    values, vectors = np.linalg.eig(p.T)
    k = int(np.argmin(np.abs(values - 1.0)))
    v = np.real(vectors[:, k])
    return v / v.sum()


def second_eigenvalue(n_states: int, nu: float) -> float:
    """Modulus |λ₂| of the chain's second largest eigenvalue: p_t → p_∞ like |λ₂|^t.

    The time constant of the convergence (slide "Short-term behavior") is -1 / ln |λ₂| steps.
    """
    moduli = np.sort(np.abs(np.linalg.eigvals(transition_matrix(n_states, nu))))[::-1]
    return float(moduli[1])


def direction_distribution(n_states: int, nu: float, t: int, initial: ArrayLike | None = None) -> FloatArray:
    """The distribution of directions after ``t`` steps, p_t = p_0 Pᵗ (p_0 uniform unless given)."""
    n = check_states(n_states)
    t = check_count(t, "t", minimum=0)
    p0 = np.full(n, 1.0 / n) if initial is None else np.asarray(initial, dtype=float)
    if p0.shape != (n,) or not np.all(p0 >= 0.0) or not math.isclose(float(p0.sum()), 1.0, abs_tol=1e-9):
        raise InvalidInputError(f"initial must be a probability vector of shape ({n},) summing to 1")
    return p0 @ np.linalg.matrix_power(transition_matrix(n, nu), t)


def nu_for_eta(eta: float, n_states: int) -> float:
    """The ν whose one-state drift has the variance of an angle noise of standard deviation ``eta``.

    A good state moves ±2π/N with probability ν each: variance 2ν (2π/N)² = η², so ν = η² N² / (8π²).
    Valid while ν <= 1/2, i.e. η <= 2π/N.
    """
    n = check_states(n_states)
    eta = check_real(eta, "eta", minimum=0.0, include_minimum=False)
    nu = eta * eta * n * n / (8.0 * np.pi**2)
    if nu > 0.5:
        raise InvalidInputError(
            f"eta={eta!r} needs ν = {nu:.3g} > 1/2 with N={n}; use eta <= 2π/N = {2 * np.pi / n:.4g}"
        )
    return nu


# ----------------------------------------------------------------------------------------------------
# The continuous form (Fredholm equation of the second kind), solved by Nyström's method
# ----------------------------------------------------------------------------------------------------
def fredholm_stationary(eta: float, points: int = 2000) -> tuple[FloatArray, FloatArray]:
    """Stationary density p(θ) of directions for the continuous rule, by Nyström's method.

    The slide's equation, with K(θ, φ) the density of the next direction θ given a good direction φ
    (here a Gaussian of standard deviation ``eta`` wrapped on the circle, the 2-D rule's angle noise for
    small η)::

        p(θ) = ∫_{-π/2}^{π/2} K(θ, φ) p(φ) dφ + (1/2π) ∫_{|φ|>π/2} p(φ) dφ
             = 1/(2π) + ∫_{-π/2}^{π/2} [K(θ, φ) - 1/(2π)] p(φ) dφ          (using ∫ p = 1).

    The second form is discretised with the midpoint rule on ``points`` nodes over [-π, π) and solved as
    one linear system. Returns the nodes θ (points,) and the density p (points,) in 1/rad.
    """
    eta = check_real(eta, "eta", minimum=0.0, include_minimum=False)
    m = check_count(points, "points", minimum=8, maximum=20_000)
    h = 2.0 * np.pi / m
    theta = -np.pi + (np.arange(m) + 0.5) * h
    good = np.abs(theta) < np.pi / 2
    diff = theta[:, None] - theta[None, good]
    kernel = np.zeros_like(diff)
    reach = 1 + math.ceil(6.0 * eta / (2.0 * np.pi))  # images of the Gaussian that reach [-π, π)
    for wrap in range(-reach, reach + 1):
        kernel += np.exp(-0.5 * ((diff + 2.0 * np.pi * wrap) / eta) ** 2)
    kernel /= eta * math.sqrt(2.0 * np.pi)
    a = np.zeros((m, m))
    a[:, good] = h * (kernel - 1.0 / (2.0 * np.pi))
    density = np.linalg.solve(np.eye(m) - a, np.full(m, 1.0 / (2.0 * np.pi)))
    return theta, density
