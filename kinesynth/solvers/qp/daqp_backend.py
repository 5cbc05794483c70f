"""DAQP, a dual active-set method: exact active sets, no iterations to a tolerance, fast on small dense
QPs (posture projection). Each solve is warm-started with the active set of the previous solve in the
same workspace. DAQP gives no infeasibility certificate; :func:`kinesynth.solvers.qp.solve` asks OSQP
for one when it is wanted.
"""

from __future__ import annotations

import ctypes

import daqp
import numpy as np

from kinesynth.solvers.qp.problem import QPProblem
from kinesynth.solvers.qp.raw import RawSolution
from kinesynth.solvers.qp.status import Status

#: DAQP's primal feasibility tolerance (its default, 1e-6, is looser than the verified limits need).
DAQP_PRIMAL_TOLERANCE = 1e-9
#: DAQP's constraint sense bits: active (1), at its lower bound (2; without it an active row is at its upper
#: bound), immutable (4); an equality is active and immutable.
DAQP_ACTIVE, DAQP_LOWER, DAQP_EQUALITY = 1, 2, 5
DAQP_INFEASIBLE = -1
INFINITE = 1e30


class DAQPWorkspace:
    """The warm-start state of DAQP for one problem shape: the rows active at the last solve, and which of
    them at their lower bound (a negative multiplier, in DAQP's sign convention)."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        self._active = np.zeros(problem.m, dtype=bool)
        self._lower = np.zeros(problem.m, dtype=bool)
        self.solves = 0

    def solve(self, problem: QPProblem) -> RawSolution:
        lower = np.maximum(problem.lower, -INFINITE)
        upper = np.minimum(problem.upper, INFINITE)
        equality = np.abs(upper - lower) <= 1e-12
        sense = np.zeros(len(lower), dtype=ctypes.c_int)
        sense[equality] = DAQP_EQUALITY
        warm = ~equality & self._active
        sense[warm] = DAQP_ACTIVE
        sense[warm & self._lower] |= DAQP_LOWER
        P = problem.P.toarray() if problem.sparse and hasattr(problem.P, "toarray") else problem.P
        A = problem.A.toarray() if problem.sparse else problem.A
        x, _, exitflag, info = daqp.solve(
            np.ascontiguousarray(P, dtype=float),
            np.ascontiguousarray(problem.q),
            np.ascontiguousarray(A, dtype=float),
            np.ascontiguousarray(upper),
            np.ascontiguousarray(lower),
            sense,
            primal_tol=DAQP_PRIMAL_TOLERANCE,
        )
        self.solves += 1
        iterations = int(info["iterations"])
        if exitflag > 0:
            y = np.asarray(info["lam"], dtype=float).copy()
            self._active, self._lower = y != 0, y < 0
            return RawSolution(np.asarray(x, dtype=float).copy(), y, Status.SOLVED, iterations)
        self._active[:] = self._lower[:] = False
        status = Status.INFEASIBLE if exitflag == DAQP_INFEASIBLE else Status.FAILED
        return RawSolution.unsolved(self.shape, status, iterations)
