"""Central pattern generators: networks of Hopf oscillators, their joint trajectories, closed projected cycles.

The neuron model of the slides' "System setup" (part 1), after Righetti et al. 2006:

    ẋᵢ = γ(μᵢ − rᵢ²) xᵢ − ωᵢ yᵢ + Σⱼ wᵢⱼ xⱼ,        ẏᵢ = γ(μᵢ − rᵢ²) yᵢ + ωᵢ xᵢ,        rᵢ² = xᵢ² + yᵢ².

Uncoupled, every oscillator has the stable limit cycle rᵢ = √μᵢ, θᵢ = atan2(yᵢ, xᵢ) advancing at ωᵢ
rad/s. The coupling matrix W comes from one of the five network structures of the slide "Generality of
generable movements" (chain, tree, star with a "clock" oscillator, full connections, homologous joints) or
is given explicitly. Averaged over one cycle, the x-coupling acts on the phases as
ψ̇ᵢ ≈ ωᵢ − Σⱼ (wᵢⱼ/2)(rⱼ/rᵢ) sin(θᵢ − θⱼ − Δᵢⱼ): positive weights lock neighbours in phase, negative ones in
anti-phase. Wanted phase offsets φ (Δᵢⱼ = φᵢ − φⱼ) enter by coupling to the partner's state rotated by Δᵢⱼ,
wᵢⱼ (xⱼ cos Δᵢⱼ − yⱼ sin Δᵢⱼ) in place of wᵢⱼ xⱼ (Righetti & Ijspeert's phase-biased coupling); with φ = 0
this is the slide's equation exactly.

Outputs become joint angles qᵢ = offsetᵢ + amplitudeᵢ · xᵢ (``CPGStates.to_trajectory``). The slide's
"collision prevention: enclosing convex polyhedra" is ``project_cycle``: one period of the motion goes
through the trajectory projection (joint limits, velocity bounds, self-collision with a margin between the
links' convex hulls) and comes back as a cycle that closes exactly (see ``project_cycle``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot
from kinesynth.solvers.linearisation import DISTANCE_TOLERANCE
from kinesynth.solvers.trajectory_projection import TrajectoryResult, project_trajectory
from kinesynth.trajectory import Trajectory
from kinesynth.validation import (
    check_array,
    check_choice,
    check_count,
    check_names,
    check_nonnegative,
    check_positive,
    check_real,
)

__all__ = ["STRUCTURES", "CPGStates", "HopfNetwork", "PeriodicProjection", "coupling_matrix", "project_cycle"]

FloatArray = NDArray[np.float64]

STRUCTURES = ("chain", "tree", "star", "full", "homologous")
METHODS = ("rk4", "solve_ivp")
MODES = ("x", "state")
#: Cap on integration steps of one ``simulate`` call (a mistyped dt would allocate gigabytes).
MAX_STEPS = 20_000_000
#: Samples per period below which a projected cycle is refused (its velocity rows would be meaningless).
MIN_CYCLE_SAMPLES = 8
#: First and last sample of a cycle given to ``project_cycle`` may differ by this much (rad) at most.
CLOSURE_TOLERANCE = 1e-6
#: Passes of ``project_cycle`` (each moves the seam of the cycle half a period away from the last one).
MAX_PASSES = 4


# ------------------------------------------------------------------------------------- structures
def coupling_matrix(structure: str, n: int, coupling: float, limbs: int = 2) -> FloatArray:
    """The (n, n) matrix W (row i: the weights wᵢⱼ of the inputs to oscillator i) of a named structure.

    - ``chain``: i ↔ i+1 (both ways);
    - ``tree``: a binary tree, parent (i − 1) // 2 ↔ child i;
    - ``star``: oscillator 0 is the "clock": it drives every other one (wᵢ₀ = coupling), nothing drives it;
    - ``full``: every pair, both ways;
    - ``homologous``: the oscillators form ``limbs`` equal groups (one limb's joints in the same order in
      each group); each limb is a chain, and every joint is coupled to the homologous joint (same place in
      its group) of every other limb.
    """
    structure = check_choice(structure, "structure", STRUCTURES)
    n = check_count(n, "n", maximum=10_000)
    c = check_real(coupling, "coupling")
    W = np.zeros((n, n))
    if structure == "chain":
        for i in range(n - 1):
            W[i, i + 1] = W[i + 1, i] = c
    elif structure == "tree":
        for i in range(1, n):
            W[i, (i - 1) // 2] = W[(i - 1) // 2, i] = c
    elif structure == "star":
        W[1:, 0] = c
    elif structure == "full":
        W[:] = c
        np.fill_diagonal(W, 0.0)
    else:
        limbs = check_count(limbs, "limbs", minimum=2, maximum=n)
        if n % limbs:
            raise InvalidInputError(
                f"structure 'homologous' splits the n = {n} oscillators into limbs = {limbs} equal groups; "
                f"n must be a multiple of limbs"
            )
        size = n // limbs
        for limb in range(limbs):
            for k in range(size - 1):
                a = limb * size + k
                W[a, a + 1] = W[a + 1, a] = c
        for k in range(size):
            members = np.arange(limbs) * size + k
            W[np.ix_(members, members)] = c
            W[members, members] = 0.0
    return W


def per_oscillator(value: ArrayLike, name: str, n: int, positive: bool) -> FloatArray:
    """A scalar broadcast to (n,), or an (n,) array; finite (and > 0 if ``positive``)."""
    array = check_array(value, name)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise InvalidInputError(
            f"{name} must be a number or one value per oscillator, shape ({n},); got {array.shape}"
        )
    if positive and np.any(array <= 0):
        i = int(np.flatnonzero(array <= 0)[0])
        raise InvalidInputError(f"{name}[{i}] is {array[i]!r}; {name} must be > 0")
    return array


def wrap(angle: ArrayLike) -> FloatArray:
    """Angles wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


# ------------------------------------------------------------------------------------------ states
@dataclass(frozen=True)
class CPGStates:
    """Oscillator states over time: ``times`` (T,) in s, ``x`` and ``y`` (T, n)."""

    times: FloatArray
    x: FloatArray
    y: FloatArray

    @property
    def n(self) -> int:
        return int(self.x.shape[1])

    @property
    def radius(self) -> FloatArray:
        """rᵢ = √(xᵢ² + yᵢ²), (T, n)."""
        return np.hypot(self.x, self.y)

    @property
    def phase(self) -> FloatArray:
        """θᵢ = atan2(yᵢ, xᵢ), unwrapped over time, (T, n) rad."""
        return np.unwrap(np.arctan2(self.y, self.x), axis=0)

    def phase_difference(self, i: int, j: int) -> FloatArray:
        """θᵢ − θⱼ wrapped to (−π, π], (T,)."""
        i = check_count(i, "i", minimum=0, maximum=self.n - 1)
        j = check_count(j, "j", minimum=0, maximum=self.n - 1)
        return wrap(np.arctan2(self.y[:, i], self.x[:, i]) - np.arctan2(self.y[:, j], self.x[:, j]))

    def angular_frequency(self, since: float = 0.0) -> FloatArray:
        """Mean dθᵢ/dt (rad/s) over the samples at or after ``since`` (a least-squares slope), (n,)."""
        keep = self.times >= since
        if keep.sum() < 2:
            raise InvalidInputError(
                f"since = {since!r} leaves fewer than 2 samples of t in [{self.times[0]}, {self.times[-1]}]"
            )
        t = self.times[keep]
        return np.polyfit(t - t[0], self.phase[keep], 1)[0]

    def to_trajectory(
        self,
        robot: Robot,
        joints: ArrayLike,
        offsets: ArrayLike,
        amplitudes: ArrayLike,
        rate_hz: float,
        rest: ArrayLike | None = None,
    ) -> Trajectory:
        """Joint angles qᵢ = offsetᵢ + amplitudeᵢ · xᵢ, sampled at ``rate_hz`` from the first state time.

        ``joints`` names one robot joint per oscillator; the returned trajectory names every joint of the
        robot, the others held at ``rest`` (default: the robot's neutral posture). The states are linearly
        interpolated between integration steps. Positions are not clipped: ``project_cycle`` (or
        ``project_trajectory``) makes them feasible.
        """
        names = check_names(joints, "joints", valid=robot.joint_names, allow_empty=False)
        if len(names) != self.n:
            raise InvalidInputError(f"joints must name one joint per oscillator ({self.n}), got {len(names)}")
        offset = per_oscillator(offsets, "offsets", self.n, positive=False)
        amplitude = per_oscillator(amplitudes, "amplitudes", self.n, positive=False)
        rate = check_positive(rate_hz, "rate_hz", unit="Hz")
        duration = self.times[-1] - self.times[0]
        count = math.floor(duration * rate + 1e-9) + 1
        if count > MAX_STEPS:
            raise InvalidInputError(f"rate_hz = {rate!r} gives {count:,} samples; at most {MAX_STEPS:,}")
        times = self.times[0] + np.arange(count) / rate
        x = np.column_stack([np.interp(times, self.times, self.x[:, i]) for i in range(self.n)])
        base = robot.posture("neutral") if rest is None else robot.check_posture(rest, "rest")
        positions = np.repeat(base[None, :], count, axis=0)
        positions[:, [robot.joint_index(name) for name in names]] = offset + amplitude * x
        return Trajectory(times, positions, robot.joint_names)


# ----------------------------------------------------------------------------------------- network
class HopfNetwork:
    """A network of Hopf oscillators (slides, "System setup").

    ``structure``: one of ``STRUCTURES`` with strength ``coupling`` (see ``coupling_matrix``; ``limbs``
    for ``homologous``), or an explicit (n, n) matrix W of the weights wᵢⱼ (then ``n`` may be None).
    ``mu`` (rad² of the output x), ``omega`` (rad/s): a number or one per oscillator; ``gamma`` (1/s): the
    rate of convergence to the limit cycle; ``phases``: the wanted phase of each oscillator (rad, default
    zeros), reached through the phase-biased coupling. ``mode``: ``"x"`` couples into ẋ only, as on the
    slide; ``"state"`` couples the partner's whole rotated state into (ẋ, ẏ) (Righetti & Ijspeert 2006),
    which leaves the locked orbits circular, so that every wanted phase offset and the frequency ω are
    reached exactly (with ``"x"``, offsets other than 0 and π come with a periodic ripple of the
    instantaneous phase difference, and coupling shifts the frequency).
    """

    def __init__(
        self,
        structure: str | ArrayLike,
        n: int | None = None,
        mu: ArrayLike = 1.0,
        omega: ArrayLike = 2 * np.pi,
        *,
        gamma: float = 10.0,
        coupling: float = 1.0,
        phases: ArrayLike | None = None,
        limbs: int = 2,
        mode: str = "x",
    ) -> None:
        if isinstance(structure, str):
            if n is None:
                raise InvalidInputError(f"structure {structure!r} needs the number of oscillators n")
            W = coupling_matrix(structure, n, coupling, limbs)
            self.structure = structure
        else:
            W = check_array(structure, "structure (the coupling matrix W)")
            if W.ndim != 2 or W.shape[0] != W.shape[1] or W.shape[0] == 0:
                raise InvalidInputError(f"a coupling matrix W must be square (n, n), got shape {W.shape}")
            if n is not None and check_count(n, "n") != W.shape[0]:
                raise InvalidInputError(f"n = {n} does not match the coupling matrix's shape {W.shape}")
            self.structure = "explicit"
        self.n = int(W.shape[0])
        self.W = W
        self.mu = per_oscillator(mu, "mu", self.n, positive=True)
        self.omega = per_oscillator(omega, "omega", self.n, positive=False)
        self.gamma = check_positive(gamma, "gamma", unit="1/s")
        self.phases = np.zeros(self.n) if phases is None else per_oscillator(phases, "phases", self.n, False)
        self.mode = check_choice(mode, "mode", MODES)
        bias = self.phases[:, None] - self.phases[None, :]
        self.Wx, self.Wy = W * np.cos(bias), -W * np.sin(bias)  # rows of ẋ: (R(Δ) s_j)_x
        state = self.mode == "state"
        self.Vx, self.Vy = (W * np.sin(bias), W * np.cos(bias)) if state else (0 * W, 0 * W)  # rows of ẏ
        for array in (self.W, self.mu, self.omega, self.phases, self.Wx, self.Wy, self.Vx, self.Vy):
            array.setflags(write=False)

    def __repr__(self) -> str:
        return f"HopfNetwork({self.structure!r}, n={self.n})"

    def derivative(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(ẋ, ẏ) of the network at states x, y (..., n)."""
        growth = self.gamma * (self.mu - (x * x + y * y))
        dx = growth * x - self.omega * y + x @ self.Wx.T + y @ self.Wy.T
        dy = growth * y + self.omega * x + x @ self.Vx.T + y @ self.Vy.T
        return dx, dy

    def initial_state(self, x0: ArrayLike | None, y0: ArrayLike | None) -> tuple[FloatArray, FloatArray]:
        """Both None: on the limit cycles at the wanted phases (√μ cos φ, √μ sin φ); else y0 defaults to 0."""
        if x0 is None and y0 is None:
            radius = np.sqrt(self.mu)
            return radius * np.cos(self.phases), radius * np.sin(self.phases)
        if x0 is None:
            raise InvalidInputError("y0 was given without x0; give x0 (n,) too, or neither")
        x = check_array(x0, "x0", shape=(self.n,))
        y = np.zeros(self.n) if y0 is None else check_array(y0, "y0", shape=(self.n,))
        return x, y

    def simulate(
        self,
        duration: float,
        dt: float,
        x0: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        *,
        method: str = "rk4",
        rtol: float = 1e-10,
        atol: float = 1e-12,
    ) -> CPGStates:
        """States at t = 0, dt, 2 dt, ... ≤ ``duration``: classical fixed-step RK4 (``method="rk4"``) or
        SciPy's adaptive ``solve_ivp`` (DOP853 at ``rtol``/``atol``) evaluated at the same times."""
        duration = check_nonnegative(duration, "duration", unit="s")
        dt = check_positive(dt, "dt", unit="s")
        method = check_choice(method, "method", METHODS)
        steps = math.floor(duration / dt + 1e-9)
        if steps + 1 > MAX_STEPS:
            raise InvalidInputError(f"duration / dt = {steps:,} steps; at most {MAX_STEPS:,} (raise dt)")
        x, y = self.initial_state(x0, y0)
        times = np.arange(steps + 1) * dt
        if method == "rk4":
            return self.rk4(times, x, y)
        return self.reference(times, x, y, check_positive(rtol, "rtol"), check_positive(atol, "atol"))

    def rk4(self, times: FloatArray, x: FloatArray, y: FloatArray) -> CPGStates:
        """Classical RK4 on the stacked state s = [x, y]: ṡ = A s + (γμ − G (s ∘ s)) ∘ s, A the linear part
        and G the (2n, 2n) matrix summing γ(xᵢ² + yᵢ²) into both halves, so that one rate evaluation is
        six array operations whatever n (the integration is bound by the per-step interpreter cost)."""
        n = self.n
        A = np.block([[self.Wx, -np.diag(self.omega) + self.Wy], [np.diag(self.omega) + self.Vx, self.Vy]])
        At = A.T.copy()
        pair = np.vstack([np.eye(n), np.eye(n)])
        G = self.gamma * np.hstack([pair, pair])
        gmu = self.gamma * np.concatenate([self.mu, self.mu])

        def rate(s: FloatArray) -> FloatArray:
            return s @ At + (gmu - (s * s) @ G) * s

        out = np.empty((len(times), 2 * n))
        out[0] = s = np.concatenate([x, y])
        h = times[1] - times[0] if len(times) > 1 else 0.0
        half, sixth = 0.5 * h, h / 6.0
        for k in range(1, len(times)):
            k1 = rate(s)
            k2 = rate(s + half * k1)
            k3 = rate(s + half * k2)
            k4 = rate(s + h * k3)
            s = s + sixth * (k1 + k4 + 2.0 * (k2 + k3))
            out[k] = s
        return CPGStates(times, out[:, :n].copy(), out[:, n:].copy())

    def reference(
        self, times: FloatArray, x: FloatArray, y: FloatArray, rtol: float, atol: float
    ) -> CPGStates:
        def rhs(_t: float, state: FloatArray) -> FloatArray:
            return np.concatenate(self.derivative(state[: self.n], state[self.n :]))

        if len(times) == 1:
            return CPGStates(times, x[None, :], y[None, :])
        solution = solve_ivp(
            rhs, (0.0, times[-1]), np.concatenate([x, y]), method="DOP853", t_eval=times, rtol=rtol, atol=atol
        )
        if not solution.success:
            raise InfeasibleError(f"solve_ivp failed: {solution.message}")
        return CPGStates(times, solution.y[: self.n].T.copy(), solution.y[self.n :].T.copy())

    def limit_cycle(self, rate_hz: float, settle: float = 5.0, substeps: int = 10) -> CPGStates:
        """One period of the locked rhythm: after ``settle`` s from the default start, the period
        P = 2π / ω̄ (ω̄ the mean measured angular frequency over the last half of the settling), then
        N = round(P · rate_hz) samples per period plus the closing one, N + 1 states at t = kP/N
        (RK4 with ``substeps`` steps per sample). Its last state repeats its first up to the rhythm's
        locking error; ``project_cycle`` ties them."""
        rate = check_positive(rate_hz, "rate_hz", unit="Hz")
        settle = check_positive(settle, "settle", unit="s")
        substeps = check_count(substeps, "substeps", maximum=10_000)
        dt = 1.0 / (rate * substeps)
        warm = self.simulate(settle, dt)
        frequency = float(np.mean(warm.angular_frequency(since=settle / 2)))
        if frequency <= 0:
            raise InvalidInputError(
                f"the network does not oscillate (mean angular frequency {frequency:.3g} rad/s)"
            )
        period = 2 * np.pi / frequency
        samples = max(round(period * rate), MIN_CYCLE_SAMPLES)
        step = period / (samples * substeps)
        cycle = self.rk4(np.arange(samples * substeps + 1) * step, warm.x[-1], warm.y[-1])
        keep = slice(None, None, substeps)
        return CPGStates(cycle.times[keep].copy(), cycle.x[keep].copy(), cycle.y[keep].copy())


# ------------------------------------------------------------------------------- closed projection
@dataclass(frozen=True)
class PeriodicProjection:
    """A cycle made feasible by ``project_cycle``.

    ``trajectory``: the N + 1 samples of one period, the last exactly equal to the first, sample k at the
    same phase as the input's sample k; ``projection``: the last pass's ``TrajectoryResult`` (its samples
    start at input sample ``seam``), None when the input was feasible already (within the joint limits and
    every pair at least its margin away on every sample: the closest feasible cycle is then the input
    itself, and no QP is solved); ``passes``: how many projections it took (0 for a feasible input); ``active_pairs``: the
    collision pairs whose rows bind in any pass (link names ``a|b``); ``min_distance`` (N + 1,):
    each sample's smallest pair distance (m; exact, or a proven lower bound where the projection screened a
    sample); ``closure_error``: max |q_N − q_0| of the projection before the tie (0 when it closed alone).
    """

    trajectory: Trajectory
    projection: TrajectoryResult | None
    seam: int
    passes: int
    active_pairs: tuple[str, ...]
    min_distance: FloatArray
    closure_error: float


def violating_samples(robot: Robot, cycle: FloatArray, margin: float) -> tuple[FloatArray, FloatArray]:
    """Per sample of the (clipped) cycle, how far the worst pair is inside its margin (0 when clear), and
    its smallest pair distance (m; exact below the largest margin plus 1 mm, a proven lower bound above)."""
    required = robot.pair_margins(margin) - DISTANCE_TOLERANCE
    screen = float(required.max(initial=0.0)) + 1e-3
    violation, nearest = np.zeros(len(cycle)), np.full(len(cycle), np.inf)
    distances = None
    for k, q in enumerate(np.clip(cycle, robot.lower, robot.upper)):
        distances = robot.collision_distances(q, max_distance=screen, reference=distances)
        violation[k] = max(float(np.max(required - distances.distance, initial=0.0)), 0.0)
        nearest[k] = float(np.min(distances.distance, initial=np.inf))
    return violation, nearest


def quietest(violation: FloatArray) -> int:
    """The sample farthest (circularly) from every violating one; the least violating if all are."""
    bad = np.flatnonzero(violation > 0)
    if len(bad) == 0:
        return 0
    if len(bad) == len(violation):
        return int(np.argmin(violation))
    index = np.arange(len(violation))
    gap = np.abs(index[:, None] - bad[None, :])
    gap = np.minimum(gap, len(violation) - gap).min(axis=1)
    return int(np.argmax(gap))


def project_cycle(
    robot: Robot,
    traj: Trajectory,
    margin: float = 0.01,
    *,
    smoothness: float = 10.0,
    blend: int | None = None,
) -> PeriodicProjection:
    """The closest feasible cycle to ``traj``, one period whose last sample repeats its first.

    The cycle (samples 0..N−1; sample N must equal sample 0 within ``CLOSURE_TOLERANCE``) is cut at its
    quietest sample, the one farthest in phase from any sample closer than the margin, and projected from
    there with ``project_trajectory`` (closing sample tied to the first); a cycle that is feasible already
    (limits, margins; its steps bound the projection's own step bounds) comes back as it is, without a
    QP (``passes`` 0). The projection only corrects
    samples near violations, so the seam comes back unchanged and the cycle closes exactly. If it does not
    (corrections reached the seam), the projected samples become the next pass's input, the seam's jump
    spread linearly over the ``blend`` samples before it (default N / 4) and the cut moved half a period
    away, so that a pass corrects the old seam far from its own; at most ``MAX_PASSES`` passes, then
    ``InfeasibleError``. Every returned sample was verified by ``project_trajectory`` (limits, velocity
    bounds, distances); the steps across the seam are steps of the last projection.
    """
    margin = check_nonnegative(margin, "margin", unit="m")
    positions = traj.positions[
        :, [traj.joint_names.index(n) for n in robot.joint_names if n in traj.joint_names]
    ]
    if positions.shape[1] != robot.nq:
        missing = sorted(set(robot.joint_names) - set(traj.joint_names))
        raise InvalidInputError(
            f"traj lacks joints {missing[:5]} of robot {robot.name!r}; it must name all joints"
        )
    samples = traj.n_samples - 1
    if samples < MIN_CYCLE_SAMPLES:
        raise InvalidInputError(
            f"a cycle needs at least {MIN_CYCLE_SAMPLES + 1} samples, got {traj.n_samples}"
        )
    gap = float(np.abs(positions[-1] - positions[0]).max())
    if gap > CLOSURE_TOLERANCE:
        raise InvalidInputError(
            f"traj is not a closed cycle: its last sample differs from its first by {gap:.3g} rad "
            f"(at most {CLOSURE_TOLERANCE:g}); give exactly one period, the first sample repeated at the end"
        )
    steps = np.diff(traj.times)
    if np.ptp(steps) > 1e-9 * max(steps.max(), 1.0):
        raise InvalidInputError("traj must be uniformly sampled (one period at a constant rate)")
    blend = check_count(max(samples // 4, 1) if blend is None else blend, "blend", maximum=samples - 1)
    times = traj.times - traj.times[0]
    cycle = positions[:-1].copy()
    violation, nearest = violating_samples(robot, cycle, margin)
    if (
        not violation.any()
        and robot.within_limits(cycle.min(axis=0))
        and robot.within_limits(cycle.max(axis=0))
    ):
        closed = np.vstack([cycle, cycle[:1]])
        return PeriodicProjection(Trajectory(traj.times, closed, robot.joint_names), None, 0, 0, (),
                                  np.append(nearest, nearest[0]), gap)  # fmt: skip
    seam = quietest(violation)
    first_error = None
    active: set[str] = set()
    for passes in range(1, MAX_PASSES + 1):
        rotated = np.roll(cycle, -seam, axis=0)
        closed = np.vstack([rotated, rotated[:1]])
        result = project_trajectory(
            robot, Trajectory(times, closed, robot.joint_names), margin, smoothness=smoothness
        )
        active |= active_pairs(result)
        out = result.trajectory.positions
        error = float(np.abs(out[-1] - out[0]).max())
        first_error = error if first_error is None else first_error
        if error == 0.0:
            return finish(robot, traj, result, seam, passes, first_error, active)
        ramp = np.clip((np.arange(samples) - (samples - blend)) / blend + 1.0 / blend, 0.0, 1.0)
        spliced = out[:-1] + ramp[:, None] * (out[0] - out[-1])[None, :]
        cycle = np.roll(spliced, seam, axis=0)  # back to the input's phase
        seam = (seam + samples // 2) % samples
    raise InfeasibleError(
        f"robot {robot.name!r}: the projected cycle does not close after {MAX_PASSES} passes "
        f"(last and first samples differ by {error:.3g} rad); corrections span the whole period",
        ("cycle_closure",),
    )


def active_pairs(result: TrajectoryResult) -> set[str]:
    """Link pairs (``a|b``) of the collision rows active in a projection, any sample."""
    return {
        name.split(": ", 1)[1].removeprefix("collision:")
        for name in result.active_constraints
        if ": collision:" in name
    }


def finish(
    robot: Robot,
    traj: Trajectory,
    result: TrajectoryResult,
    seam: int,
    passes: int,
    closure_error: float,
    active: set[str],
) -> PeriodicProjection:
    samples = traj.n_samples - 1
    out = result.trajectory.positions
    order = (np.arange(samples + 1) - seam) % samples  # input phase k -> row of the projection
    positions = out[order]
    positions[-1] = positions[0]
    return PeriodicProjection(
        trajectory=Trajectory(traj.times, positions, robot.joint_names),
        projection=result,
        seam=seam,
        passes=passes,
        active_pairs=tuple(sorted(active)),
        min_distance=result.min_distance[order],
        closure_error=closure_error,
    )
