"""Jerk-limited time-optimal timing on the path: a nonlinear program in casadi, solved with IPOPT.

TOPP-RA has no jerk limit (toppra issue #133). Here the path p(s) (:class:`JointPath` with
``smooth=True``: the C² cubic spline through the waypoints, since PCHIP's p'' jumps at every waypoint and
the joint acceleration with it, an unbounded jerk wherever the motion does not stop) is kept
exactly and the time law s(t) is chosen: N intervals of equal duration h (free), piecewise-constant path
jerk j_k on each, so that s is a C² piecewise cubic in t, integrated exactly between the nodes:

    s_{k+1} = s_k + v_k h + a_k h²/2 + j_k h³/6,   v_{k+1} = v_k + a_k h + j_k h²/2,   a_{k+1} = a_k + j_k h

(v = ṡ, a = s̈). The joint motion q(t) = p(s(t)) has (chain rule)

    q̇ = p'(s) v,   q̈ = p''(s) v² + p'(s) a,   q⃛ = p'''(s) v³ + 3 p''(s) v a + p'(s) j,

bounded by the velocity, acceleration and jerk limits at every node and at the midpoint of every
interval (the jerk at both ends of each interval too, with that interval's j_k). Rest to rest: s_0 = 0, s_N = L with
v = a = 0 at both ends (so the accelerations are continuous, zero at the ends, and the jerk bounded).
v >= 0 at nodes and inner points keeps the motion going forward. Objective: the duration N h.

p', p'' and p''' at the (variable) path positions are casadi expressions: the cubic of the spline piece
holding s, its coefficients selected by steps at the waypoints (:func:`_path_derivatives`), so that
casadi differentiates them exactly (IPOPT's exact Hessian) without calling back into Python. The number of intervals follows
the TOPP-RA duration; the start point is the TOPP-RA solution (the caller's) resampled on the N
intervals and slowed down uniformly until it is inside the limits. IPOPT runs silently (print_level 0,
print_time false, sb yes). The caller verifies the sampled result against all three limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InfeasibleError
from kinesynth.solvers.timing.path import JointPath
from kinesynth.solvers.timing.problem import TimingProblem
from kinesynth.solvers.timing.verification import where

FloatArray = NDArray[np.float64]

#: Intervals of the time law: about one per JERK_INTERVAL seconds of the TOPP-RA duration, within bounds.
JERK_INTERVAL = 0.02
JERK_MIN_INTERVALS = 30
JERK_MAX_INTERVALS = 120
#: IPOPT options: silent, and a tolerance well below the verification's.
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-8,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.max_iter": 500,
    "ipopt.mu_strategy": "adaptive",
}
#: The constraints hold with this margin (relative) in the NLP, so that the sampled motion between its
#: nodes and midpoints stays within the limits.
JERK_MARGIN = 1e-3
#: Where inside each interval the limits are imposed besides its ends (fractions of h).
#: (The midpoint only: the quarter points too tripled IPOPT's linear-algebra time for a 1.2 % → 0.8 %
#: smaller slowdown; what lies between is verified and removed by the uniform slowdown.)
FRACTIONS = (0.5,)
#: The warm start: TOPP-RA slowed down uniformly by at least this (a point inside the limits).
WARM_START_SLOWDOWN = 1.5


def _path_derivatives(path: JointPath, s: Any) -> tuple[Any, Any, Any]:
    """p', p'', p''' (m, n) at path positions ``s`` (m,) as casadi expressions of ``s``.

    On the spline piece holding s, p = c0 τ³ + c1 τ² + c2 τ + c3 with τ = s − s_k. The piece's
    coefficients and start are piecewise constant in s: the first piece's plus the jumps at every
    waypoint passed, (s >= s_k) @ jumps, steps whose derivative casadi takes as zero. So the derivatives
    are polynomials in s that casadi differentiates exactly (IPOPT's exact Hessian), with no Python
    callback in the solve.
    """
    c = path.spline.c  # (4, K - 1, n)
    n, pieces, m = path.dof, c.shape[1], s.numel()
    table = np.hstack([c[0], c[1], c[2], path.knots[:-1, None]])  # (K - 1, 3n + 1): c0, c1, c2, s_k
    local = ca.repmat(ca.DM(table[0]).T, m, 1)
    if pieces > 1:
        passed = ca.repmat(s, 1, pieces - 1) >= ca.repmat(ca.DM(path.knots[1:-1]).T, m, 1)
        local = local + ca.mtimes(passed, ca.DM(np.diff(table, axis=0)))
    c0, c1, c2, start = local[:, :n], local[:, n : 2 * n], local[:, 2 * n : 3 * n], local[:, 3 * n]
    tau = ca.repmat(s - start, 1, n)
    return (3.0 * c0 * tau + 2.0 * c1) * tau + c2, 6.0 * c0 * tau + 2.0 * c1, 6.0 * c0


@dataclass(frozen=True)
class JerkLaw:
    """The NLP's time law: nodes t_k = k h, states (s, v, a) there, path jerk j_k on each interval."""

    step: float
    s: FloatArray
    v: FloatArray
    a: FloatArray
    j: FloatArray
    knots: FloatArray

    @property
    def duration(self) -> float:
        return self.step * self.j.size

    @property
    def nodes(self) -> FloatArray:
        return np.arange(self.j.size + 1) * self.step

    @property
    def jumps(self) -> FloatArray:
        """Times at which s crosses the interior waypoints (p''' jumps there)."""
        inner = self.knots[1:-1]
        lo, hi = np.zeros_like(inner), np.full_like(inner, self.duration)
        for _ in range(60):  # bisection: s(t) is non-decreasing
            mid = 0.5 * (lo + hi)
            below = self.evaluate(mid)[0] < inner
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return 0.5 * (lo + hi)

    @property
    def breakpoints(self) -> FloatArray:
        return np.unique(np.concatenate([self.nodes, self.jumps]))

    def _segments(self, t: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        i = np.clip(np.floor(t / self.step).astype(np.intp), 0, self.j.size - 1)
        return i, t - i * self.step

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """s, ṡ, s̈ at times ``t``."""
        i, tau = self._segments(t)
        s0, v0, a0, j = self.s[i], self.v[i], self.a[i], self.j[i]
        s = s0 + tau * (v0 + tau * (a0 / 2.0 + tau * j / 6.0))
        v = v0 + tau * (a0 + tau * j / 2.0)
        a = a0 + tau * j
        return np.clip(s, 0.0, self.knots[-1]), np.maximum(v, 0.0), a

    def path_jerk(self, t: FloatArray) -> FloatArray:
        """s⃛ at times ``t`` (the interval's constant)."""
        return self.j[self._segments(t)[0]]


def joint_jerk(path: JointPath, law: Any, t: FloatArray, factor: float = 1.0) -> FloatArray:
    """q⃛ (len(t), n) of q = p(s(t)) for a jerk law slowed down uniformly by ``factor``."""
    s, v, a = law.evaluate(np.asarray(t) / factor)
    j = law.path_jerk(np.asarray(t) / factor)
    _, p1, p2 = path.evaluate(s)
    p3 = path.third(s)
    v, a, j = v[:, None] / factor, a[:, None] / factor**2, j[:, None] / factor**3
    return p3 * v**3 + 3.0 * p2 * v * a + p1 * j


def _warm_start(law: Any, intervals: int, path: JointPath, jerk: FloatArray) -> FloatArray:
    """h, then (s, v, a) at the nodes and j on the intervals: the TOPP-RA law slowed down uniformly by k
    (at least WARM_START_SLOWDOWN) so that the jerk of its N-interval resampling (j = Δa / h) is within
    1 / 1.2 of the limits: a point inside the limits for IPOPT to start from."""
    t = np.linspace(0.0, law.duration, intervals + 1)
    s, v, a = law.evaluate(t)
    s[0], s[-1] = 0.0, path.length
    v[[0, -1]] = a[[0, -1]] = 0.0
    h = law.duration / intervals
    j = np.diff(a) / h
    _, p1, p2 = path.evaluate(s[:-1])
    q3 = path.third(s[:-1]) * v[:-1, None] ** 3 + 3 * p2 * (v * a)[:-1, None] + p1 * j[:, None]
    k = max(WARM_START_SLOWDOWN, (1.2 * float(np.max(np.abs(q3) / jerk))) ** (1.0 / 3.0))
    return np.concatenate([[h * k], s, v / k, a / k**2, j / k**3])


def solve_jerk_limited(problem: TimingProblem, jerk: FloatArray, toppra_law: Any) -> JerkLaw:
    """The jerk-limited time-optimal law on ``problem.path`` (see the module docstring)."""
    path, n = problem.path, problem.path.dof
    N = int(np.clip(math.ceil(toppra_law.duration / JERK_INTERVAL), JERK_MIN_INTERVALS, JERK_MAX_INTERVALS))
    x0 = _warm_start(toppra_law, N, path, jerk)
    h0 = float(x0[0])
    # IPOPT works on y = x / D, each variable scaled by its warm start's magnitude.
    blocks = [x0[1 + k * (N + 1) : 1 + (k + 1) * (N + 1)] for k in range(3)] + [x0[1 + 3 * (N + 1) :]]
    D = np.concatenate([[h0], *(np.full(b.size, max(float(np.max(np.abs(b))), 1e-9)) for b in blocks)])
    y = ca.MX.sym("y", x0.size)
    x = ca.DM(D) * y
    h = x[0]
    s, v, a = (x[1 + k * (N + 1) : 1 + (k + 1) * (N + 1)] for k in range(3))
    j = x[1 + 3 * (N + 1) :]
    s0, v0, a0 = s[:-1], v[:-1], a[:-1]
    dynamics = ca.vertcat(
        (s[1:] - (s0 + v0 * h + a0 * h**2 / 2 + j * h**3 / 6)) / D[1],
        (v[1:] - (v0 + a0 * h + j * h**2 / 2)) / D[N + 2],
        (a[1:] - (a0 + j * h)) / D[2 * N + 3],
    )
    inner = [_inside(s0, v0, a0, j, f * h) for f in FRACTIONS]  # (s, v, a) inside every interval
    points_s = ca.vertcat(s, *(p[0] for p in inner))
    points_v = ca.vertcat(v, *(p[1] for p in inner))
    points_a = ca.vertcat(a, *(p[2] for p in inner))
    size = (N + 1) + len(FRACTIONS) * N
    p1, p2, p3 = _path_derivatives(path, ca.fmin(ca.fmax(points_s, 0.0), path.length))
    vel = p1 * ca.repmat(points_v, 1, n)
    acc = p2 * ca.repmat(points_v**2, 1, n) + p1 * ca.repmat(points_a, 1, n)
    jerk_points = _jerk_points(N)  # interval k's j at node k, at node k + 1 and inside
    path_jerk = ca.repmat(j, 2 + len(FRACTIONS), 1)
    rows = jerk_points.tolist()
    vv, aa = points_v[rows], points_a[rows]
    q3 = (
        p3[rows, :] * ca.repmat(vv**3, 1, n)
        + 3 * p2[rows, :] * ca.repmat(vv * aa, 1, n)
        + p1[rows, :] * ca.repmat(path_jerk, 1, n)
    )

    scale = 1.0 - JERK_MARGIN
    vlim, alim, jlim = (
        np.tile(limit * scale, (m, 1))
        for limit, m in ((problem.velocity, size), (problem.acceleration, size), (jerk, jerk_points.size))
    )
    limits = [ca.vec(vel / ca.DM(vlim)), ca.vec(acc / ca.DM(alim)), ca.vec(q3 / ca.DM(jlim))]
    forward = points_v[N + 1 :] / D[N + 2]  # v >= 0 inside the intervals too
    g = ca.vertcat(dynamics, forward, *limits)
    n_dyn, n_fwd, n_lim = 3 * N, len(FRACTIONS) * N, int(sum(item.numel() for item in limits))
    lbg = np.concatenate([np.zeros(n_dyn), np.zeros(n_fwd), -np.ones(n_lim)])
    ubg = np.concatenate([np.zeros(n_dyn), np.full(n_fwd, np.inf), np.ones(n_lim)])
    lbx = np.full(x0.size, -np.inf)
    ubx = np.full(x0.size, np.inf)
    lbx[0], ubx[0] = 1e-3 * h0, 100.0 * h0
    lbx[1 : N + 2], ubx[1 : N + 2] = 0.0, path.length  # s
    lbx[N + 2 : 2 * N + 3] = 0.0  # v >= 0
    for block in (1, N + 2, 2 * N + 3):  # s, v, a fixed at both ends (s: 0 and L; v, a: 0)
        lbx[block] = ubx[block] = 0.0
        lbx[block + N] = ubx[block + N] = path.length if block == 1 else 0.0
    solver = ca.nlpsol("jerk_limited", "ipopt", {"x": y, "f": N * h / h0, "g": g}, IPOPT_OPTIONS)
    result = solver(x0=x0 / D, lbx=lbx / D, ubx=ubx / D, lbg=lbg, ubg=ubg)
    status = solver.stats().get("return_status", "")
    xs = D * np.asarray(result["x"], dtype=np.float64).ravel()
    if not solver.stats().get("success", False):
        raise _failure(problem, xs, np.asarray(result["g"]).ravel(), lbg, ubg, n_dyn + n_fwd, N, status)
    step = float(xs[0])
    parts = [xs[1 + k * (N + 1) : 1 + (k + 1) * (N + 1)] for k in range(3)]
    return JerkLaw(step, parts[0], parts[1], parts[2], xs[1 + 3 * (N + 1) :], path.knots)


def _inside(s: Any, v: Any, a: Any, j: Any, tau: Any) -> tuple[Any, Any, Any]:
    """(s, v, a) a time ``tau`` into intervals starting at (s, v, a) with path jerk j (exact)."""
    return s + v * tau + a * tau**2 / 2 + j * tau**3 / 6, v + a * tau + j * tau**2 / 2, a + j * tau


def _jerk_points(N: int) -> NDArray[np.intp]:
    """Constraint point of each jerk row: interval k at node k, at node k + 1, then at its inner points."""
    return np.concatenate([np.arange(N), np.arange(1, N + 1), np.arange(N + 1, N + 1 + len(FRACTIONS) * N)])


def _point_positions(xs: FloatArray, N: int) -> FloatArray:
    """s at the constraint points of an iterate: the nodes, then the inner points (by fraction)."""
    s, v, a = (xs[1 + k * (N + 1) : 1 + (k + 1) * (N + 1)] for k in range(3))
    j = xs[1 + 3 * (N + 1) :]
    inner = [_inside(s[:-1], v[:-1], a[:-1], j, f * xs[0])[0] for f in FRACTIONS]
    return np.concatenate([s, *inner])


def _failure(
    problem: TimingProblem,
    xs: FloatArray,
    g: FloatArray,
    lbg: FloatArray,
    ubg: FloatArray,
    first_limit: int,
    N: int,
    status: str,
) -> InfeasibleError:
    """The InfeasibleError for a failed IPOPT solve: the most violated limit row of the last iterate."""
    rows = np.maximum(lbg - g, g - ubg)[first_limit:]
    n = len(problem.names)
    points = (N + 1) + len(FRACTIONS) * N
    sizes = {"velocity": points, "acceleration": points, "jerk": (2 + len(FRACTIONS)) * N}
    k = int(np.argmax(rows))
    offsets = np.cumsum([0, *(m * n for m in sizes.values())])
    block = int(np.searchsorted(offsets, k, side="right") - 1)
    kind, m = list(sizes.items())[block]
    point, joint = (k - offsets[block]) % m, (k - offsets[block]) // m
    positions = _point_positions(xs, N)
    if kind == "jerk":
        point = int(_jerk_points(N)[point])
    s = float(np.clip(positions[point], 0.0, problem.path.length))
    name = problem.names[joint]
    return InfeasibleError(
        f"the jerk-limited timing failed (IPOPT: {status}); the binding limit in its last iterate is the "
        f"{kind} limit of joint {name!r} at path position s={s:.6g} of {problem.path.length:.6g} "
        f"({where(problem, s)}), exceeded {1.0 + max(float(rows.max()), 0.0):.4g}×. Relax the limits "
        "(velocity_scale, acceleration_scale, max_jerk) or smooth the path there",
        conflicts=(f"{kind}:{name}",),
    )
