"""OSQP (ADMM) with a persistent workspace per problem pattern, updated in place and warm-started.

ADMM stops at ``OSQP_SETTINGS``' 1e-5 and polishing then solves the equality system of the active set
it found, which is exact to rounding when it succeeds; when polishing fails, the solve is resumed to
``TIGHT_EPS``, tight enough for verified limits (OSQP's defaults stop at 1e-3). OSQP writes some
messages (for example "Polishing not needed") whatever ``verbose`` says: every call into it runs with
Python's standard streams redirected, so that the library prints nothing.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator

import numpy as np
import osqp
import scipy.sparse as sp

from kinesynth.solvers.qp.problem import QPProblem
from kinesynth.solvers.qp.raw import RawSolution
from kinesynth.solvers.qp.status import Status

OSQP_SETTINGS = {
    "eps_abs": 1e-5,
    "eps_rel": 1e-5,
    "eps_prim_inf": 1e-4,
    "eps_dual_inf": 1e-4,
    "max_iter": 10000,
    "polishing": True,
    "polish_refine_iter": 5,
    "verbose": False,
    "check_termination": 5,
}
TIGHT_EPS = 1e-7
#: OSQP's status values: solved (1), solved inaccurate (2), primal infeasible (3, inaccurate -3 in some
#: versions, 4 is "primal infeasible inaccurate" in 1.x).
SOLVED_VALUES = (1, 2)
INFEASIBLE_VALUES = (3, 4)


class NullStream(io.TextIOBase):
    """A text stream that discards what is written to it."""

    def write(self, text: str) -> int:
        return len(text)


NULL = NullStream()


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Discard what OSQP writes to Python's stdout and stderr during the block."""
    with contextlib.redirect_stdout(NULL), contextlib.redirect_stderr(NULL):
        yield


class OSQPWorkspace:
    """An OSQP solver kept alive for one problem pattern (the possible nonzeros of P and A)."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        self.sparse = problem.sparse
        if not self.sparse:  # column-major order matches CSC storage of the values
            self._P_index = np.nonzero(problem.P_mask.T)
            self._A_index = np.nonzero(problem.A_mask.T)
        self._solver: osqp.OSQP | None = None
        self.solves = 0

    def _values(self, problem: QPProblem) -> tuple[np.ndarray, np.ndarray]:
        if self.sparse:
            return problem.P_upper.data, problem.A.data
        return problem.P.T[self._P_index], problem.A.T[self._A_index]

    def _matrices(self, problem: QPProblem) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        if self.sparse:
            return problem.P_upper, problem.A
        Px, Ax = self._values(problem)
        n, m = problem.n, problem.m
        return csc_with_pattern(Px, self._P_index, (n, n)), csc_with_pattern(Ax, self._A_index, (m, n))

    def forget(self) -> None:
        """Start the next solve cold, as a fresh workspace: OSQP's iterates and its adapted step size ρ
        both carry over between solves, so the solver is set up again at the next solve."""
        self._solver = None

    def solve(self, problem: QPProblem) -> RawSolution:
        """Solve ``problem`` (whose pattern is this workspace's), warm-started from the last solve."""
        with quiet():
            if self._solver is None:
                P, A = self._matrices(problem)
                self._solver = osqp.OSQP()
                self._solver.setup(P=P, q=problem.q, A=A, l=problem.lower, u=problem.upper, **OSQP_SETTINGS)
            else:
                Px, Ax = self._values(problem)
                self._solver.update(q=problem.q, l=problem.lower, u=problem.upper, Px=Px, Ax=Ax)
            result = self._solver.solve(raise_error=False)
            if result.info.status_val in SOLVED_VALUES and result.info.status_polish != 1:  # polish failed
                self._solver.update_settings(eps_abs=TIGHT_EPS, eps_rel=TIGHT_EPS)
                result = self._solver.solve(raise_error=False)
                self._solver.update_settings(
                    eps_abs=OSQP_SETTINGS["eps_abs"], eps_rel=OSQP_SETTINGS["eps_rel"]
                )
        self.solves += 1
        status_value, iterations = result.info.status_val, int(result.info.iter)
        if status_value in SOLVED_VALUES:
            return RawSolution(result.x.copy(), result.y.copy(), Status.SOLVED, iterations)
        if status_value in INFEASIBLE_VALUES:
            certificate = np.asarray(result.prim_inf_cert, dtype=float).copy()
            return RawSolution.unsolved(self.shape, Status.INFEASIBLE, iterations, certificate)
        return RawSolution.unsolved(self.shape, Status.FAILED, iterations)


def csc_with_pattern(values: np.ndarray, index: tuple[np.ndarray, np.ndarray], shape: tuple[int, int]):
    """CSC matrix that stores every pattern entry, zeros included (``index`` = nonzero(pattern.T))."""
    columns, rows = index
    indptr = np.concatenate([[0], np.cumsum(np.bincount(columns, minlength=shape[1]))])
    return sp.csc_matrix((values, rows, indptr), shape=shape)
