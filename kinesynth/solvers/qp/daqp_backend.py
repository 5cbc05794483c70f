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
#: The warm-start sense of a row by the sign of its multiplier (−1, 0, 1): at its lower bound, free, at
#: its upper bound.
WARM_SENSE = np.array([DAQP_ACTIVE | DAQP_LOWER, 0, DAQP_ACTIVE], dtype=SENSE_DTYPE)


class DAQPWorkspace:
    """The warm-start state of DAQP for one problem shape: the rows active at the last solve, and which of
    them at their lower bound (a negative multiplier, in DAQP's sign convention), as DAQP senses; and the
    bound arrays, allocated once and rewritten in place at every solve."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        m = problem.m
        #: The senses the next solve starts from: the last solve's active set, at which bound.
        self._warm = np.zeros(m, dtype=SENSE_DTYPE)
        self._bounds = np.empty((2, m))
        self.solves = 0

    def senses(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """DAQP's sense of each row: equalities, and the last solve's active set as the warm start."""
        sense = self._warm.copy()
        sense[np.abs(upper - lower) <= 1e-12] = DAQP_EQUALITY
        return sense

    def forget(self) -> None:
        """Start the next solve cold (no active set carried over)."""
        self._warm[:] = 0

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
            # active (y ≠ 0), and at the lower bound when y < 0: sign −1, 0, 1 -> sense 3, 0, 1
            self._warm = WARM_SENSE[np.sign(y).astype(np.intp) + 1]
            return RawSolution(np.asarray(x, dtype=float), y, Status.SOLVED, iterations)
        self._warm = np.zeros(self.shape[0], dtype=SENSE_DTYPE)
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
