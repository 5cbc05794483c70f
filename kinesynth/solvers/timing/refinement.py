"""Grid refinement: the limits enforced between TOPP-RA's grid points.

TOPP-RA constrains the motion at its grid points and at a few collocation points inside each interval
(step 3 of :mod:`kinesynth.solvers.timing`). Between them the path acceleration s̈ = u is constant and
x = ṡ² is linear in s, so the joint acceleration q̈ = p''(s) x + p'(s) u is a polynomial in s whose
coefficients change with the path's third derivative (and jump at waypoints inside the interval); where
the path bends quickly, or a waypoint lies inside an interval (a long dense path), it can exceed a
limit inside an interval whose constrained points are within it (TOPP-RA's discretisation error).

After the solve the motion is verified at the check points
(:func:`~kinesynth.solvers.timing.verification.check_times`, vectorised). Only when some point would
need a uniform slowdown of more than ``REFINE_RTOL`` do the failing grid intervals get new grid points
(the waypoints around the worst point, where p'' jumps, or else the worst point itself, and the
interval's midpoint) and TOPP-RA runs again on the refined grid: its controllable sets depend on every
later stage, so the solve is repeated, but the grid is made finer only where it failed. As an interval
shrinks, the excess inside it shrinks quadratically, so a round or two suffice; what remains (at most
``REFINE_RTOL``) is removed by the uniform slowdown. Refinement stops after ``REFINE_ROUNDS`` rounds
or at ``GRID_MAX_POINTS`` points; the caller warns if the remaining slowdown is large.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinesynth.errors import InfeasibleError
from kinesynth.solvers.timing.constraints import solve_toppra
from kinesynth.solvers.timing.laws import ConstAccelLaw
from kinesynth.solvers.timing.path import GRID_MAX_POINTS
from kinesynth.solvers.timing.problem import TimingProblem
from kinesynth.solvers.timing.verification import Checked, check_law

FloatArray = NDArray[np.float64]

#: Refine where removing the excess would need a uniform slowdown by more than this (relative); a smaller
#: one is applied silently (``REPAIR_WARNING`` of :mod:`kinesynth.solvers.timing.api`).
REFINE_RTOL = 3e-3
REFINE_ROUNDS = 8
#: A new grid point keeps at least this fraction of its interval from both ends.
MIN_SPLIT = 0.1


@dataclass(frozen=True)
class Refined:
    """The last TOPP-RA solution, its grid, its check, and the refinement rounds run."""

    law: ConstAccelLaw
    grid: FloatArray
    checked: Checked
    rounds: int
    #: The collocation rows of the last solve (inner points between grid points, :mod:`.collocation`).
    inner_rows: int
    #: Why refinement stopped with limits still exceeded ("" when they hold): "rounds", "size" or "solve".
    stopped: str


def limit_ratios(problem: TimingProblem, m: Checked) -> FloatArray:
    """Per check point, the uniform slowdown that would bring it within the limits: the largest of
    |q̇| / v_max and sqrt(|q̈| / a_max) over joints (velocities scale as 1/k, accelerations as 1/k²) and of
    |τ| / τ_max (a bound: torques scale as g + (τ − g)/k²)."""
    ratio = np.maximum(m.velocity, np.sqrt(m.acceleration))
    if m.gravity is not None and m.dynamic is not None and problem.effort is not None:
        ratio = np.maximum(ratio, np.max(np.abs(m.gravity + m.dynamic) / problem.effort, axis=1))
    return ratio


def refinement_points(
    path_knots: FloatArray, grid: FloatArray, s: FloatArray, ratio: FloatArray
) -> FloatArray:
    """New grid points: per grid interval holding a ratio over 1 + REFINE_RTOL, the waypoints bounding
    the waypoint interval of its worst point (where p'' jumps; those strictly inside the grid interval),
    else the worst point itself unless it is within MIN_SPLIT of an end, and the interval's midpoint."""
    over = np.flatnonzero(ratio > 1.0 + REFINE_RTOL)
    if over.size == 0:
        return np.empty(0)
    interval = np.clip(np.searchsorted(grid, s[over], side="right") - 1, 0, grid.size - 2)
    order = np.lexsort((-ratio[over], interval))  # by interval, worst first
    first = np.concatenate([[True], np.diff(interval[order]) != 0])
    worst, cells = s[over][order][first], interval[order][first]
    lo, hi = grid[cells], grid[cells + 1]
    k = np.clip(np.searchsorted(path_knots, worst, side="right") - 1, 0, path_knots.size - 2)
    below, above = path_knots[k], path_knots[k + 1]
    knots = np.concatenate([below[(below > lo) & (below < hi)], above[(above > lo) & (above < hi)]])
    # A point near an end of its interval that is no waypoint would leave a sliver on which TOPP-RA's
    # path accelerations (differences of ṡ² over 2Δs) are dominated by the solver's tolerance.
    inside = (below <= lo) & (above >= hi)  # the worst point's waypoint interval spans the grid interval
    width, mid = hi - lo, 0.5 * (lo + hi)
    clear = inside & (np.minimum(worst - lo, hi - worst) >= MIN_SPLIT * width)
    apart = ~clear | (np.abs(worst - mid) >= MIN_SPLIT * width)
    return np.concatenate([knots, worst[clear], mid[apart]])


def refine(problem: TimingProblem, grid: FloatArray) -> Refined:
    """TOPP-RA on ``grid``, refined until the limits hold between grid points (see the module docstring).

    The first solve's ``InfeasibleError`` propagates; a refined grid on which TOPP-RA fails (rare: the
    finer grid sees a constraint the coarse one missed) ends the refinement with the last solution.
    """
    law, rows = solve_toppra(problem, grid)
    measured = check_law(problem, law)
    for rounds in range(REFINE_ROUNDS + 1):
        points = refinement_points(problem.path.knots, grid, measured.s, limit_ratios(problem, measured))
        if points.size == 0:
            return Refined(law, grid, measured, rounds, rows.count, "")
        if rounds == REFINE_ROUNDS:
            return Refined(law, grid, measured, rounds, rows.count, "rounds")
        if grid.size + points.size > GRID_MAX_POINTS:
            return Refined(law, grid, measured, rounds, rows.count, "size")
        finer = np.unique(np.concatenate([grid, points]))
        try:
            law, rows = solve_toppra(problem, finer)
        except InfeasibleError:
            return Refined(law, grid, measured, rounds, rows.count, "solve")
        grid = finer
        measured = check_law(problem, law)
    raise AssertionError("unreachable")
