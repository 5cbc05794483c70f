"""TOPP-RA's two passes, driving toppra's solver wrapper directly (step 3 of :mod:`kinesynth.solvers.timing`).

Pham & Pham (2018), Algorithm 1: the backward pass computes the controllable sets K_i = [lo_i, hi_i] of
x = ṡ² from K_N = [0, 0] (two stage LPs per grid point: the smallest and the largest x from which K_{i+1}
is reachable), the forward pass picks at each grid point the largest path acceleration u that keeps
x_{i+1} = x_i + 2Δ_i u within K_{i+1}. The LPs are toppra's own (the seidel wrapper's
``solve_stagewise_optim``: Seidel's 2-D LP over the stage's constraint rows); this loop replaces
``ReachabilityAlgorithm.compute_parameterization(0, 0)`` step for step, with the same numerical safeguards
(lo_i clipped at 0, x_{i+1} shrunk by toppra's TINY / 0.01 % and clipped into K_{i+1}, up to MAX_TRIES
retries with x_i reduced by 0.1 % where a forward LP is infeasible), so that its result is the same to
the last bit. It skips toppra's per-stage bookkeeping (new arrays, NaN scans, logging checks), which
costs more than the LPs themselves on a 6-joint path. A failure returns None: the caller runs toppra's
own passes for the diagnosis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from toppra.constants import MAX_TRIES, SMALL, TINY

FloatArray = NDArray[np.float64]


def controllable_sets(wrapper: Any, stages: int) -> FloatArray | None:
    """K (N+1, 2) for a rest-to-rest motion (K_N = [0, 0]), or None where a stage LP is infeasible."""
    sets = np.zeros((stages + 1, 2))
    upper, lower = np.array([1e-9, -1.0]), np.array([-1e-9, 1.0])
    solve, nan = wrapper.solve_stagewise_optim, math.nan
    lo = hi = 0.0
    for i in range(stages - 1, -1, -1):
        x_hi = solve(i, None, upper, nan, nan, lo, hi)[1]
        x_lo = solve(i, None, lower, nan, nan, lo, hi)[1]
        if math.isnan(x_lo) or math.isnan(x_hi):
            return None
        lo, hi = max(x_lo, 0.0), x_hi
        sets[i, 0], sets[i, 1] = lo, hi
    return sets


def forward_pass(wrapper: Any, sets: FloatArray) -> FloatArray | None:
    """The path velocities ṡ_i (N+1,) from rest, greedy within the controllable sets, or None."""
    stages = sets.shape[0] - 1
    if sets[0, 0] > SMALL or sets[0, 1] + SMALL < 0.0:
        return None  # rest is not controllable
    deltas = [float(d) for d in np.asarray(wrapper.get_deltas())]
    low, high = sets[:, 0].tolist(), sets[:, 1].tolist()
    xs = [0.0] * (stages + 1)
    objective = np.array([0.0, -1.0])
    solve = wrapper.solve_stagewise_optim
    i = tries = 0
    while i < stages:
        objective[0] = -2.0 * deltas[i]
        u = solve(i, None, objective, xs[i], xs[i], low[i + 1], high[i + 1])[0]
        if math.isnan(u):
            if tries == MAX_TRIES:
                return None
            xs[i] = max(xs[i] - TINY, 0.999 * xs[i])
            tries += 1
            continue
        tries = 0
        x_next = xs[i] + 2 * deltas[i] * u
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(high[i + 1], max(low[i + 1], x_next))
        i += 1
    return np.sqrt(np.array(xs))
