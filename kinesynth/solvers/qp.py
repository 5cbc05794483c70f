"""Small convex QPs: min ½xᵀPx + qᵀx  s.t.  l ≤ Ax ≤ u, solved by OSQP with a persistent workspace.

A workspace is set up once per sparsity pattern and reused: only the values of P, A and the vectors
are updated in place, and each solve is warm-started from the previous solution. The same problem
can be solved through cvxpy (Clarabel) as a readable reference.
"""

from __future__ import annotations

import ctypes
import warnings
from dataclasses import dataclass

import daqp
import numpy as np
import osqp
import scipy.sparse as sp

from kinesynth.errors import InvalidInputError

#: OSQP settings. ADMM stops at 1e-5 and polishing then solves the equality system of the active set
#: it found, which is exact to rounding when it succeeds; when polishing fails, the solve is resumed to
#: ``TIGHT_EPS``, tight enough for verified limits (OSQP's defaults stop at 1e-3).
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
SOLVED = "solved"
INFEASIBLE = "infeasible"
FAILED = "failed"


@dataclass
class QP:
    """Problem data: P (n, n) and A (m, n) dense, with a name per constraint row."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    row_names: list[str]

    @property
    def shape(self) -> tuple[int, int]:
        return self.A.shape


@dataclass
class QPSolution:
    """``x`` primal, ``y`` dual (one per row); ``conflicts`` are rows of an infeasibility certificate."""

    x: np.ndarray
    y: np.ndarray
    status: str
    iterations: int
    conflicts: tuple[str, ...] = ()


def certificate_rows(certificate: np.ndarray, names: list[str], relative: float = 1e-6) -> tuple[str, ...]:
    """Names of the rows a Farkas certificate of primal infeasibility puts weight on."""
    scale = np.abs(certificate).max(initial=0.0)
    if not np.isfinite(scale) or scale == 0.0:
        return ()
    return tuple(dict.fromkeys(names[i] for i in np.flatnonzero(np.abs(certificate) > relative * scale)))


def csc_with_pattern(values: np.ndarray, index: tuple[np.ndarray, np.ndarray], shape: tuple[int, int]):
    """CSC matrix that stores every pattern entry, zeros included (``index`` = nonzero(pattern.T))."""
    columns, rows = index
    indptr = np.concatenate([[0], np.cumsum(np.bincount(columns, minlength=shape[1]))])
    return sp.csc_matrix((values, rows, indptr), shape=shape)


class OSQPWorkspace:
    """An OSQP solver kept alive for one pattern: the positions of possible nonzeros of P and A.

    ``P_pattern`` and ``A_pattern`` are boolean masks; values outside them must be zero.
    """

    def __init__(self, P_pattern: np.ndarray, A_pattern: np.ndarray) -> None:
        self.P_pattern = np.triu(P_pattern)
        self.A_pattern = A_pattern
        # Column-major order matches CSC storage of the values.
        self._P_index = np.nonzero(self.P_pattern.T)
        self._A_index = np.nonzero(self.A_pattern.T)
        self._solver: osqp.OSQP | None = None
        self.solves = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.A_pattern.shape

    def _values(self, P: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return P.T[self._P_index], A.T[self._A_index]

    def _setup(self, qp: QP) -> None:
        Px, Ax = self._values(qp.P, qp.A)
        P = csc_with_pattern(Px, self._P_index, self.P_pattern.shape)
        A = csc_with_pattern(Ax, self._A_index, self.A_pattern.shape)
        self._solver = osqp.OSQP()
        self._solver.setup(P=P, q=qp.q, A=A, l=qp.lower, u=qp.upper, **OSQP_SETTINGS)

    def solve(self, qp: QP) -> QPSolution:
        """Solve ``qp`` (whose shape and pattern are this workspace's), warm-started."""
        if qp.shape != self.shape:
            raise InvalidInputError(f"QP shape {qp.shape} does not match the workspace shape {self.shape}")
        if self._solver is None:
            self._setup(qp)
        else:
            Px, Ax = self._values(qp.P, qp.A)
            self._solver.update(q=qp.q, l=qp.lower, u=qp.upper, Px=Px, Ax=Ax)
        assert self._solver is not None
        result = self._solver.solve(raise_error=False)
        if result.info.status_val in (1, 2) and result.info.status_polish != 1:  # polishing failed
            self._solver.update_settings(eps_abs=TIGHT_EPS, eps_rel=TIGHT_EPS)
            result = self._solver.solve(raise_error=False)
            self._solver.update_settings(eps_abs=OSQP_SETTINGS["eps_abs"], eps_rel=OSQP_SETTINGS["eps_rel"])
        self.solves += 1
        status_value = result.info.status_val
        if status_value in (1, 2):
            return QPSolution(result.x.copy(), result.y.copy(), SOLVED, result.info.iter)
        if status_value in (3, 4):
            conflicts = certificate_rows(np.asarray(result.prim_inf_cert), qp.row_names)
            return QPSolution(
                np.full(qp.shape[1], np.nan), np.zeros(qp.shape[0]), INFEASIBLE, result.info.iter, conflicts
            )
        return QPSolution(np.full(qp.shape[1], np.nan), np.zeros(qp.shape[0]), FAILED, result.info.iter)


#: DAQP's primal feasibility tolerance (its default, 1e-6, is looser than the verified limits need).
DAQP_PRIMAL_TOLERANCE = 1e-9
DAQP_EQUALITY, DAQP_ACTIVE = 5, 1
INFINITE = 1e30


class DAQPWorkspace:
    """The same problems solved by DAQP, a dual active-set method: exact active sets, no iterations
    to a tolerance, fast on the small dense QPs of posture projection. Each solve is warm-started
    with the active set of the previous solve of this shape."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape = shape
        self._active = np.zeros(shape[0], dtype=bool)
        self.solves = 0

    def solve(self, qp: QP) -> QPSolution:
        if qp.shape != self.shape:
            raise InvalidInputError(f"QP shape {qp.shape} does not match the workspace shape {self.shape}")
        lower = np.maximum(qp.lower, -INFINITE)
        upper = np.minimum(qp.upper, INFINITE)
        equality = np.abs(upper - lower) <= 1e-12
        sense = np.zeros(len(lower), dtype=ctypes.c_int)
        sense[equality] = DAQP_EQUALITY
        sense[~equality & self._active] = DAQP_ACTIVE
        x, _, exitflag, info = daqp.solve(
            np.ascontiguousarray(qp.P),
            np.ascontiguousarray(qp.q),
            np.ascontiguousarray(qp.A),
            np.ascontiguousarray(upper),
            np.ascontiguousarray(lower),
            sense,
            primal_tol=DAQP_PRIMAL_TOLERANCE,
        )
        self.solves += 1
        if exitflag > 0:
            y = np.asarray(info["lam"], dtype=float)
            self._active = np.abs(y) > 0
            return QPSolution(np.asarray(x, dtype=float), y, SOLVED, int(info["iterations"]))
        self._active[:] = False
        status = INFEASIBLE if exitflag == -1 else FAILED
        return QPSolution(
            np.full(qp.shape[1], np.nan), np.zeros(qp.shape[0]), status, int(info["iterations"])
        )


def elastic(qp: QP, soft: np.ndarray, penalty: float, curvature: float) -> QP:
    """The elastic relaxation of ``qp``: each ``soft`` row gets a slack s ≥ 0 priced
    ``penalty``·s + ½``curvature``·s² (the quadratic part keeps ADMM well conditioned).

    Variables become [x, s]; a soft row l ≤ a·x becomes l ≤ a·x + s and a·x ≤ u becomes a·x − s ≤ u
    (a soft row must be one-sided). The relaxation is always feasible when the hard rows are.
    """
    soft_rows = np.flatnonzero(soft)
    (m, n), k = qp.shape, len(soft_rows)
    A = np.zeros((m + k, n + k))
    A[:m, :n] = qp.A
    A[soft_rows, n + np.arange(k)] = np.where(np.isfinite(qp.lower[soft_rows]), 1.0, -1.0)
    A[m + np.arange(k), n + np.arange(k)] = 1.0
    P = np.zeros((n + k, n + k))
    P[:n, :n] = qp.P
    P[n + np.arange(k), n + np.arange(k)] = curvature
    names = qp.row_names + [f"slack:{qp.row_names[i]}" for i in soft_rows]
    return QP(
        P,
        np.concatenate([qp.q, np.full(k, penalty)]),
        A,
        np.concatenate([qp.lower, np.zeros(k)]),
        np.concatenate([qp.upper, np.full(k, np.inf)]),
        names,
    )


def elastic_pattern(A_pattern: np.ndarray, soft: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sparsity patterns (P, A) of ``elastic`` applied to a QP with pattern ``A_pattern``."""
    m, n = A_pattern.shape
    k = int(soft.sum())
    coupling = np.zeros((m, k), dtype=bool)
    coupling[np.flatnonzero(soft), np.arange(k)] = True
    A = np.block([[A_pattern, coupling], [np.zeros((k, n), dtype=bool), np.eye(k, dtype=bool)]])
    return np.eye(n + k, dtype=bool), A


def solve_cvxpy(qp: QP) -> QPSolution:
    """Reference solve of the same QP with cvxpy (Clarabel interior point)."""
    import cvxpy as cp

    x = cp.Variable(qp.shape[1])
    P = 0.5 * (qp.P + qp.P.T)
    lower_rows = np.flatnonzero(np.isfinite(qp.lower))
    upper_rows = np.flatnonzero(np.isfinite(qp.upper))
    constraints = [qp.A[lower_rows] @ x >= qp.lower[lower_rows], qp.A[upper_rows] @ x <= qp.upper[upper_rows]]
    problem = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(P)) + qp.q @ x), constraints)
    try:
        with warnings.catch_warnings():  # cvxpy's accuracy chatter; the status says what happened
            warnings.simplefilter("ignore")
            problem.solve(
                solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, tol_ktratio=1e-9
            )
    except cp.error.SolverError:
        return QPSolution(np.full(qp.shape[1], np.nan), np.zeros(qp.shape[0]), FAILED, 0)
    if problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        y = np.zeros(qp.shape[0])
        y[lower_rows] -= constraints[0].dual_value
        y[upper_rows] += constraints[1].dual_value
        return QPSolution(np.asarray(x.value).copy(), y, SOLVED, int(problem.solver_stats.num_iters or 0))
    status = INFEASIBLE if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) else FAILED
    return QPSolution(np.full(qp.shape[1], np.nan), np.zeros(qp.shape[0]), status, 0)
