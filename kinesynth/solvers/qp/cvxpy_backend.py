"""The readable reference: the same QP written in cvxpy and solved by Clarabel (interior point)."""

from __future__ import annotations

import warnings

import numpy as np

from kinesynth.solvers.qp.problem import QPProblem
from kinesynth.solvers.qp.raw import RawSolution
from kinesynth.solvers.qp.status import Status

#: Clarabel's tolerances: far tighter than its defaults, so that it can serve as the reference.
CLARABEL_SETTINGS = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "tol_ktratio": 1e-9}


class CvxpyWorkspace:
    """Stateless: each solve formulates the problem afresh (the reference is for reading, not speed)."""

    def __init__(self, problem: QPProblem) -> None:
        self.shape = problem.shape
        self.solves = 0

    def forget(self) -> None:
        """Nothing to forget: every solve is formulated afresh."""

    def solve(self, problem: QPProblem) -> RawSolution:
        import cvxpy as cp

        self.solves += 1
        x = cp.Variable(problem.n)
        P = problem.P.toarray() if hasattr(problem.P, "toarray") else problem.P
        P = 0.5 * (P + P.T)
        A = problem.A
        lower_rows = np.flatnonzero(np.isfinite(problem.lower))
        upper_rows = np.flatnonzero(np.isfinite(problem.upper))
        constraints = [
            A[lower_rows] @ x >= problem.lower[lower_rows],
            A[upper_rows] @ x <= problem.upper[upper_rows],
        ]
        objective = 0.5 * cp.quad_form(x, cp.psd_wrap(P)) + problem.q @ x
        cvx = cp.Problem(cp.Minimize(objective), constraints)
        try:
            with warnings.catch_warnings():  # cvxpy's accuracy chatter; the status says what happened
                warnings.simplefilter("ignore")
                cvx.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
        except cp.error.SolverError:
            return RawSolution.unsolved(problem.shape, Status.FAILED, 0)
        iterations = int(cvx.solver_stats.num_iters or 0) if cvx.solver_stats else 0
        y = np.zeros(problem.m)
        if cvx.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            y[lower_rows] -= constraints[0].dual_value
            y[upper_rows] += constraints[1].dual_value
            return RawSolution(np.asarray(x.value, dtype=float).copy(), y, Status.SOLVED, iterations)
        if cvx.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            certificate = None
            if constraints[0].dual_value is not None and constraints[1].dual_value is not None:
                y[lower_rows] -= np.asarray(constraints[0].dual_value, dtype=float)
                y[upper_rows] += np.asarray(constraints[1].dual_value, dtype=float)
                certificate = y
            return RawSolution.unsolved(problem.shape, Status.INFEASIBLE, iterations, certificate)
        return RawSolution.unsolved(problem.shape, Status.FAILED, iterations)
