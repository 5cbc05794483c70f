"""DAQP, a dual active-set method: exact active sets, no iterations to a tolerance, fast on small dense
QPs (posture projection). Each solve is warm-started with the active set of the previous solve in the
same workspace. DAQP gives no infeasibility certificate; :func:`kinesynth.solvers.qp.solve` asks OSQP
for one when it is wanted.
"""

from __future__ import annotations

import ctypes

import daqp
import numpy as np
import scipy.sparse as sp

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
#: DAQP's integer type for the senses (a C int).
SENSE_DTYPE = np.dtype(ctypes.c_int)


class DAQPWorkspace:
    """The warm-start state of DAQP for one problem shape: the rows active at the last solve, and which of
    them at their lower bound (a negative multiplier, in DAQP's sign convention); and the bound and
    sense arrays, allocated once and rewritten in place at every solve."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        m = problem.m
        self._active = np.zeros(m, dtype=bool)
        self._lower = np.zeros(m, dtype=bool)
        self._bounds = np.empty((2, m))
        self._sense = np.empty(m, dtype=SENSE_DTYPE)
        self.solves = 0

    def senses(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """DAQP's sense of each row: equalities, and the last solve's active set as the warm start."""
        equality = np.abs(upper - lower) <= 1e-12
        sense = self._sense
        sense.fill(0)
        sense[equality] = DAQP_EQUALITY
        warm = self._active & ~equality
        sense[warm] = DAQP_ACTIVE
        sense[warm & self._lower] |= DAQP_LOWER
        return sense

    def solve(self, problem: QPProblem) -> RawSolution:
        lower = np.maximum(problem.lower, -INFINITE, out=self._bounds[0])
        upper = np.minimum(problem.upper, INFINITE, out=self._bounds[1])
        x, _, exitflag, info = daqp.solve(
            dense(problem.P),
            contiguous(problem.q),
            dense(problem.A),
            upper,
            lower,
            self.senses(lower, upper),
            primal_tol=DAQP_PRIMAL_TOLERANCE,
        )
        self.solves += 1
        iterations = int(info["iterations"])
        if exitflag > 0:  # daqp.solve returns arrays of its own: no copies needed
            y = np.asarray(info["lam"], dtype=float)
            self._active, self._lower = y != 0, y < 0
            return RawSolution(np.asarray(x, dtype=float), y, Status.SOLVED, iterations)
        self._active[:] = self._lower[:] = False
        status = Status.INFEASIBLE if exitflag == DAQP_INFEASIBLE else Status.FAILED
        return RawSolution.unsolved(self.shape, status, iterations)


def contiguous(array: np.ndarray) -> np.ndarray:
    """``array`` as writable C-contiguous float64 (DAQP's typed memoryviews refuse read-only buffers);
    itself when it already is."""
    flags = array.flags
    if array.dtype == np.float64 and flags.c_contiguous and flags.writeable:
        return array
    return np.array(array, dtype=float, order="C")


def dense(matrix) -> np.ndarray:
    """A dense or sparse matrix as a C-contiguous float64 array."""
    return contiguous(matrix.toarray() if sp.issparse(matrix) else matrix)
