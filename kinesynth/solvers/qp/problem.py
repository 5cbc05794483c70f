"""A QP made of named row blocks: min ½xᵀPx + qᵀx  s.t.  lower ≤ A x ≤ upper, and its elastic relaxation.

The blocks are stacked in the order given; each row keeps its block's name for it, so that active
constraints and the rows of an infeasibility certificate are reported by name.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from kinesynth.errors import InvalidInputError
from kinesynth.solvers.qp.blocks import Matrix, RowBlock, pattern_digest

#: A row is at a bound when within this of it (in the row's unit) ...
BOUND_TOLERANCE = 1e-6
#: ... and active when, in addition, its multiplier exceeds this.
MULTIPLIER_TOLERANCE = 1e-9


class cached:
    """``functools.cached_property`` without the lock Python 3.11 takes on every first read: a problem
    is made and read by one thread, and its stacked data are read once or twice per SQP step."""

    def __init__(self, function) -> None:
        self.function = function
        self.name = function.__name__
        self.__doc__ = function.__doc__

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        value = instance.__dict__[self.name] = self.function(instance)
        return value


class QPProblem:
    """``min ½xᵀPx + qᵀx`` subject to the stacked ``blocks``; ``P`` dense or sparse (n, n).

    ``relaxed`` and ``primal`` are set by :meth:`elastic`: the names of the rows given slacks (in slack
    order) and the number of variables before the slacks.
    """

    def __init__(
        self,
        P: Matrix,
        q: np.ndarray,
        blocks: Sequence[RowBlock],
        *,
        relaxed: tuple[str, ...] = (),
        primal: int | None = None,
    ) -> None:
        dense_P = type(P) is np.ndarray and P.dtype == np.float64
        self.P = P if dense_P else P.tocsc() if sp.issparse(P) else np.asarray(P, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.blocks = tuple(blocks)
        n = self.q.shape[0]
        if self.P.shape != (n, n):
            raise InvalidInputError(f"P must be ({n}, {n}) for {n} variables, got {self.P.shape}")
        for block in self.blocks:
            if block.shape[1] != n:
                raise InvalidInputError(
                    f"row block {block.names[:1]} has {block.shape[1]} columns; the problem has {n} variables"
                )
        self.relaxed = relaxed
        self.primal = n if primal is None else primal
        #: Whether any block (or P) is sparse: the stacked A is then a CSC matrix.
        self.sparse = (not dense_P and sp.issparse(self.P)) or any(block.sparse for block in self.blocks)

    # ------------------------------------------------------------------------------ stacked data
    @property
    def n(self) -> int:
        return self.q.shape[0]

    @cached
    def m(self) -> int:
        return sum(block.shape[0] for block in self.blocks)

    @property
    def shape(self) -> tuple[int, int]:
        return self.m, self.n

    @cached
    def A(self) -> Matrix:
        """The stacked constraint matrix: dense, or CSC with every pattern entry stored."""
        if not self.sparse:
            if len(self.blocks) == 1:  # blocks are immutable: no copy
                return self.blocks[0].A
            return np.vstack([b.A for b in self.blocks]) if self.blocks else np.zeros((0, self.n))
        parts = [b.A if b.sparse else dense_as_sparse(b.A, b.mask()) for b in self.blocks]
        matrix = sp.vstack(parts, format="csc") if parts else sp.csc_matrix((0, self.n))
        return canonical(matrix)

    @cached
    def A_mask(self) -> np.ndarray:
        """Where the dense stacked A may be nonzero (dense problems)."""
        return np.vstack([b.mask() for b in self.blocks]) if self.blocks else np.zeros((0, self.n), bool)

    @cached
    def lower(self) -> np.ndarray:
        return stacked([b.lower for b in self.blocks])

    @cached
    def upper(self) -> np.ndarray:
        return stacked([b.upper for b in self.blocks])

    @cached
    def names(self) -> tuple[str, ...]:
        if len(self.blocks) == 1:
            return self.blocks[0].names
        return tuple(itertools.chain.from_iterable(b.names for b in self.blocks))

    @cached
    def soft(self) -> np.ndarray:
        """True at the rows of soft blocks."""
        return np.repeat([b.soft for b in self.blocks], [b.shape[0] for b in self.blocks]).astype(bool)

    @cached
    def P_upper(self) -> Matrix:
        """The upper triangle of P (what OSQP reads): CSC with its pattern stored (sparse problems), or dense."""
        if self.sparse:
            return canonical(sp.triu(sp.csc_matrix(self.P), format="csc"))
        return np.triu(self.P)

    @cached
    def P_mask(self) -> np.ndarray:
        """Where a dense P's upper triangle may be nonzero: its nonzeros and the diagonal."""
        return np.triu(self.P != 0) | np.eye(self.n, dtype=bool)

    def key(self, patterns: bool = True) -> tuple:
        """A workspace key: the blocks' shapes and softness and, with ``patterns`` (for backends whose
        workspace is set up for a sparsity pattern), the blocks' and P's patterns."""
        form = "elastic" if self.primal != self.n else "exact"
        if not patterns:
            return (form, self.n, self.sparse, tuple((block.shape, block.soft) for block in self.blocks))
        if self.sparse:
            p_key = pattern_digest(self.P_upper.indptr, self.P_upper.indices)
        else:
            p_key = pattern_digest(self.P_mask)
        return (form, self.n, p_key, self.sparse, tuple(block.key() for block in self.blocks))

    # ------------------------------------------------------------------------------ evaluation
    def objective(self, x: np.ndarray) -> float:
        return float(0.5 * x @ (self.P @ x) + self.q @ x)

    def active(self, x: np.ndarray, y: np.ndarray) -> tuple[str, ...]:
        """Names of the rows at a bound with a nonzero multiplier, each once, in row order."""
        if not self.m:
            return ()
        rows = np.flatnonzero(np.abs(y) > MULTIPLIER_TOLERANCE)  # first the rows with a multiplier,
        values = (self.A @ x)[rows] if self.sparse else self.A[rows] @ x  # then those of them at a bound
        gap = np.minimum(np.abs(values - self.lower[rows]), np.abs(values - self.upper[rows]))
        names = self.names
        return tuple(dict.fromkeys([names[r] for r in rows[gap < BOUND_TOLERANCE].tolist()]))

    @cached
    def block_starts(self) -> list[int]:
        """The first row of each block."""
        return np.cumsum([0] + [block.shape[0] for block in self.blocks]).tolist()

    def dense_elastic(
        self,
        soft_rows: np.ndarray,
        sign: np.ndarray,
        penalty: float,
        curvature: float,
        relaxed: tuple[str, ...],
    ) -> QPProblem:
        """:meth:`elastic` of a dense problem, as one dense block [[A, C], [0, I]] (C: the slack coupling),
        written into arrays allocated once (the pattern is made only for backends that ask for it)."""
        (m, n), k = self.shape, len(soft_rows)
        slacks = n + np.arange(k)
        A = np.zeros((m + k, n + k))
        A[:m, :n] = self.A
        A[soft_rows, slacks] = sign
        A[m + np.arange(k), slacks] = 1.0
        P = np.zeros((n + k, n + k))
        P[:n, :n] = self.P
        P[slacks, slacks] = curvature
        lower, upper = np.empty(m + k), np.empty(m + k)
        lower[:m], lower[m:] = self.lower, 0.0
        upper[:m], upper[m:] = self.upper, np.inf
        q = np.empty(n + k)
        q[:n], q[n:] = self.q, penalty
        names = self.names + slack_names(relaxed)
        block = RowBlock(A, lower, upper, names, pattern=functools.partial(elastic_mask, self, soft_rows))
        return QPProblem(P, q, [block], relaxed=relaxed, primal=n)

    def certificate_rows(self, certificate: np.ndarray, relative: float = 1e-6) -> tuple[str, ...]:
        """Names of the rows a Farkas certificate of primal infeasibility puts weight on."""
        certificate = np.asarray(certificate, dtype=float)
        scale = np.abs(certificate).max(initial=0.0)
        if certificate.shape != (self.m,) or not np.isfinite(scale) or scale == 0.0:
            return ()
        return tuple(
            dict.fromkeys(self.names[i] for i in np.flatnonzero(np.abs(certificate) > relative * scale))
        )

    def stretched(self, x: np.ndarray, tolerance: float = 1e-6) -> tuple[str, ...]:
        """For an elastic problem's solution: the relaxed rows whose slack is used."""
        slack = x[self.primal : self.primal + len(self.relaxed)]
        return tuple(dict.fromkeys(self.relaxed[i] for i in np.flatnonzero(slack > tolerance)))

    # ------------------------------------------------------------------------------ relaxation
    def elastic(self, penalty: float, curvature: float) -> QPProblem:
        """The elastic relaxation: each soft row gets a slack s ≥ 0 priced ``penalty``·s + ½``curvature``·s²
        (the quadratic part keeps ADMM well conditioned).

        Variables become [x, s]; a soft row l ≤ a·x becomes l ≤ a·x + s and a·x ≤ u becomes a·x − s ≤ u
        (a soft row must be one-sided). The relaxation is feasible whenever the hard rows are.
        """
        soft_rows = np.flatnonzero(self.soft)
        k, n = len(soft_rows), self.n
        finite_lower = np.isfinite(self.lower[soft_rows])
        two_sided = finite_lower & np.isfinite(self.upper[soft_rows])
        if two_sided.any():
            raise InvalidInputError(f"soft row {self.names[soft_rows[two_sided][0]]!r} must be one-sided")
        sign = np.where(finite_lower, 1.0, -1.0)
        names = self.names
        relaxed = tuple([names[i] for i in soft_rows.tolist()])
        if not self.sparse:
            return self.dense_elastic(soft_rows, sign, float(penalty), float(curvature), relaxed)
        blocks, used = [], 0
        for block in self.blocks:
            m = block.shape[0] if block.soft else 0
            blocks.append(widened(block, k, used, sign[used : used + m]))
            used += m
        identity = sp.hstack([sp.csr_matrix((k, n)), sp.identity(k, format="csr")], format="csr")
        blocks.append(RowBlock(identity, 0.0, np.inf, slack_names(relaxed)))
        if sp.issparse(self.P):
            P = sp.block_diag([self.P, curvature * sp.identity(k)], format="csc")
        else:
            P = np.zeros((n + k, n + k))
            P[:n, :n] = self.P
            P[n + np.arange(k), n + np.arange(k)] = curvature
        q = np.concatenate([self.q, np.full(k, float(penalty))])
        return QPProblem(P, q, blocks, relaxed=relaxed, primal=n)


def stacked(vectors: list[np.ndarray]) -> np.ndarray:
    """The blocks' vectors end to end (a single block's own vector: blocks are immutable)."""
    if len(vectors) == 1:
        return vectors[0]
    return np.concatenate(vectors) if vectors else np.zeros(0)


def elastic_mask(problem: QPProblem, soft_rows: np.ndarray) -> np.ndarray:
    """Where the dense elastic block [[A, C], [0, I]] of ``problem`` may be nonzero."""
    (m, n), k = problem.shape, len(soft_rows)
    mask = np.zeros((m + k, n + k), dtype=bool)
    mask[:m, :n] = problem.A_mask
    mask[soft_rows, n + np.arange(k)] = True
    mask[m + np.arange(k), n + np.arange(k)] = True
    return mask


def slack_names(relaxed: tuple[str, ...]) -> tuple[str, ...]:
    """The names of the slack rows s ≥ 0 of the ``relaxed`` rows."""
    return tuple(["slack:" + name for name in relaxed])


def widened(block: RowBlock, k: int, first: int, signs: np.ndarray) -> RowBlock:
    """``block`` over [x, s] (``k`` slacks): its rows' slack coefficients ``signs`` sit at slacks
    ``first``, ``first + 1``, ... (none for a hard block)."""
    m = block.shape[0]
    rows, columns = np.arange(len(signs)), first + np.arange(len(signs))
    if block.sparse:
        coupling = sp.csr_matrix((signs, (rows, columns)), shape=(m, k))
        A = sp.hstack([block.A, coupling], format="csr")
        return RowBlock(A, block.lower, block.upper, block.names, block.soft)
    coupling = np.zeros((m, k))
    coupling[rows, columns] = signs
    pattern = np.hstack([block.mask(), coupling != 0]) if (block.pattern is not None or k) else None
    return RowBlock(
        np.hstack([block.A, coupling]), block.lower, block.upper, block.names, block.soft, pattern
    )


def dense_as_sparse(A: np.ndarray, mask: np.ndarray) -> sp.csr_matrix:
    """A dense block as a sparse matrix storing every entry of ``mask`` (zeros included)."""
    rows, columns = np.nonzero(mask)
    return sp.csr_matrix((A[rows, columns], (rows, columns)), shape=A.shape)


def canonical(matrix: sp.spmatrix) -> sp.csc_matrix:
    """CSC with sorted indices and no duplicates, explicit zeros kept (a stable pattern for OSQP)."""
    out = sp.csc_matrix(matrix)
    out.sum_duplicates()
    out.sort_indices()
    return out
