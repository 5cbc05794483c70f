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
DAQP_EQUALITY, DAQP_ACTIVE = 5, 1
DAQP_INFEASIBLE = -1
INFINITE = 1e30


class DAQPWorkspace:
    """The warm-start state (active set) of DAQP for one problem shape."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        self._active = np.zeros(problem.m, dtype=bool)
        self.solves = 0

    def solve(self, problem: QPProblem) -> RawSolution:
        lower = np.maximum(problem.lower, -INFINITE)
        upper = np.minimum(problem.upper, INFINITE)
        equality = np.abs(upper - lower) <= 1e-12
        sense = np.zeros(len(lower), dtype=ctypes.c_int)
        sense[equality] = DAQP_EQUALITY
        sense[~equality & self._active] = DAQP_ACTIVE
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
            self._active = np.abs(y) > 0
            return RawSolution(np.asarray(x, dtype=float).copy(), y, Status.SOLVED, iterations)
        self._active[:] = False
        status = Status.INFEASIBLE if exitflag == DAQP_INFEASIBLE else Status.FAILED
        return RawSolution.unsolved(self.shape, status, iterations)
