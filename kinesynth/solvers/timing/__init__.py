"""Time parameterisation: TOPP-RA along a no-overshoot path, verified against the robot's limits.

``time_parameterize(robot, motion)`` returns a :class:`~kinesynth.trajectory.Trajectory` sampled at
``rate_hz``; ``time_parameterize_detailed`` takes the same arguments and returns a :class:`TimingResult`
(the trajectory plus what happened: method, duration, worst limit ratios, jerk, grid size).

Method (Pham & Pham, "A new approach to time-optimal path parameterization based on reachability
analysis", IEEE T-RO 34(3), 2018, through the ``toppra`` package):

1. **Path.** The waypoints q_k (a trajectory's samples, a keyframe motion's keyframes or an array)
   are joined by p(s) = PCHIP (Fritsch-Carlson monotone cubic Hermite, SciPy ``PchipInterpolator``) per
   joint over the chord-length parameter s_k = Σ‖q_k − q_{k−1}‖ (joint-space arc length). PCHIP is C¹,
   passes through every waypoint and is monotone between consecutive waypoints in every joint, so it
   never overshoots (and stays within the position limits when the waypoints do); a cubic spline through
   the same points would ring. Its p'' jumps at the waypoints; see the grid. Repeated waypoints are merged.
2. **Grid.** By default every waypoint is a grid point and each interval is split so that
   ½·max|p''|·Δs² <= 1e-3 (toppra's own criterion) and Δs <= 0.05, with at least 100 points: the grid
   is densest where the path bends. ``grid_points=N``: exactly N points, the waypoints and the rest
   spread in proportion to length (``make_grid``).
3. **Constraints.** toppra's ``JointVelocityConstraint``; joint accelerations q̈ = p'(s) s̈ + p''(s) ṡ²
   with toppra's interpolation discretisation (each grid interval checked at both ends, with
   x_{i+1} = x_i + 2Δs_i u_i), but each end evaluated with the p'' of that interval: toppra takes one
   p'' per grid point, and at a waypoint PCHIP's p'' jumps, so the arrival there would go unchecked
   (raw TOPP-RA on such a path exceeds the acceleration limits at the waypoints). Between grid points
   x = ṡ² is linear in s, so q̈ and q̇² at any s of interval i are linear in (u_i, x_i) too, and
   polynomials in s whose deviation from the line through their end values is bounded by the path's
   derivatives, the stage's velocity bound and the path acceleration its own rows allow
   (:mod:`.collocation`). Where that bound lets a joint exceed a limit by more than
   ``COLLOCATION_TOL`` (0.1 %), the stage also constrains it at 1 or 3 inner points (collocation,
   packed into as few LP rows as the busiest stage needs); elsewhere the rows at the grid points
   suffice. That leaves an excess between grid points of the order of the variation between constrained
   points (a 0.2 % slowdown removes it at 100 grid points on a 6-waypoint path, 0.02 % at 500) instead
   of raw toppra's 2 %. Intervals holding a waypoint (a long densely sampled path) are constrained at
   their ends only. Limits are the
   robot's × ``velocity_scale`` / ``acceleration_scale``. With ``torque=True`` (fixed-base robots
   only) the torques of all actuated joints τ = A(s) s̈ + B(s) ṡ² + g(s), computed as toppra's
   ``SecondOrderConstraint`` does from Pinocchio's RNEA (joints not in the motion held at the neutral
   posture), within effort_limit × ``effort_scale``, discretised the same way. TOPP-RA (seidel
   solver) computes the controllable sets and the time-optimal rest-to-rest path velocities ṡ_i; its
   two passes are driven directly over toppra's solver wrapper (:mod:`.passes`: toppra's steps and
   safeguards, the same result to the last bit, without its per-stage bookkeeping).
4. **Parametrisation.** Constant path acceleration between grid points, toppra's
   ``ParametrizeConstAccel`` (evaluated here vectorised): t_{i+1} = t_i + 2Δs_i / (ṡ_i + ṡ_{i+1}),
   s̈ = (ṡ_{i+1}² − ṡ_i²) / (2Δs_i); q̇ = p'(s) ṡ, q̈ = p''(s) ṡ² + p'(s) s̈.
5. **Verification.** Velocities, accelerations (and torques, by RNEA) are evaluated analytically at
   the output samples, at the grid points, at eighths between them and on both sides of every
   waypoint crossed between grid points (vectorised, reduced over the joints block by block). Where
   removing an excess would need a slowdown of more than ``REFINE_RTOL`` (0.3 %), the failing grid intervals get new points and TOPP-RA
   runs again (:mod:`.refinement`; rare once the collocation holds); what remains is removed by a
   uniform slowdown t → k·t (velocities scale by 1/k, accelerations by 1/k², torques as
   g + (τ − g)/k²), with a warning above ``REPAIR_WARNING``. The duration is also rounded up to a
   whole number of output periods, so the samples are exactly uniform and the last one is the end at
   rest. The result must then be within the limits with a relative tolerance of 1e-3
   (``VERIFY_RTOL``), otherwise ``InfeasibleError`` is raised rather than a bad trajectory. TOPP-RA
   runs with BLAS limited to one thread: its small matrix products gain nothing from threads, and
   waking them costs tens of milliseconds on a busy machine.
6. **Keep timing** (``mode="keep_timing"``). The demonstrated time law s_d(t) (a monotone cubic
   Hermite through (t_k, s_k), zero slope at both ends: robots start and stop at rest) gives a speed
   profile ṡ_d(s). TOPP-RA then runs with the extra bound ṡ <= ṡ_d(s): its result is the
   fastest feasible timing that is nowhere faster than the demonstration. Where the demonstration is
   within the limits it is followed (to the grid resolution); where it is not, the motion is slowed
   there, with the braking and speeding up the acceleration limits need just before and after.
7. **Failure.** When TOPP-RA fails (an empty controllable set, or an infeasible start: the set at
   the first grid point), ``InfeasibleError`` names the path position, the grid point, the waypoints
   around it and the binding limits (the constraints with a non-zero multiplier in the smallest uniform
   relaxation of the stage that makes it feasible, an elastic LP solved by the shared QP layer), and where gravity alone exceeds the
   torque limits. ``fallback="scale"`` instead slows a reference timing down uniformly until it is
   within the limits (the demonstration in keep-timing mode, else a minimum-jerk time law
   s = L(10τ³ − 15τ⁴ + 6τ⁵) over the whole path) and warns; when no uniform slowdown can help (gravity)
   it raises too.
8. **Jerk.** TOPP-RA has no jerk limit. ``max_jerk`` adds a smoothing pass after timing
   (:mod:`kinesynth.solvers.jerk`: a moving average that provably bounds the jerk and keeps velocity
   and acceleration within their limits); torques are verified again and slowed down if needed.

Jerk in the report is measured by finite differences of the output samples
(:func:`kinesynth.solvers.jerk.finite_difference_jerk`).

The package holds these steps one module each: :mod:`.path` (1, 2), :mod:`.laws` (4, 6),
:mod:`.problem` (the checked arguments, the limits and the RNEA dynamics), :mod:`.constraints`,
:mod:`.collocation` and :mod:`.passes` (3),
:mod:`.verification` (5), :mod:`.diagnosis` (7) and :mod:`.api` (the public functions, 8).
"""

from kinesynth.solvers.timing.api import (
    FALLBACKS,
    REPAIR_WARNING,
    TimingResult,
    time_parameterize,
    time_parameterize_detailed,
)
from kinesynth.solvers.timing.path import GRID_MAX_POINTS, GRID_MIN_POINTS, JointPath, make_grid
from kinesynth.solvers.timing.problem import MODES
from kinesynth.solvers.timing.verification import VERIFY_RTOL, LimitCheck

__all__ = [
    "FALLBACKS",
    "GRID_MAX_POINTS",
    "GRID_MIN_POINTS",
    "MODES",
    "REPAIR_WARNING",
    "VERIFY_RTOL",
    "JointPath",
    "LimitCheck",
    "TimingResult",
    "make_grid",
    "time_parameterize",
    "time_parameterize_detailed",
]
