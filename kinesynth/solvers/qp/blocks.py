"""Named row blocks: ``lower ≤ A x ≤ upper`` with one name a row, dense or sparse.

A block's *pattern* (the positions where A may be nonzero) is what a persistent solver workspace is set
up for; it is the block's own, so the workspace key of a problem is derived from its blocks' shapes and
patterns, never from where a caller put them.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from kinesynth.errors import InvalidInputError

Matrix = np.ndarray | sp.spmatrix | sp.sparray


def expand_names(names: str | Sequence[str], rows: int) -> tuple[str, ...]:
    """One name a row: a sequence of ``rows`` names, or one family name expanded to ``name[i]``."""
    if isinstance(names, str):
        return family_names(names, rows)
    out = names if type(names) is tuple else tuple(names)
    if len(out) != rows:
        raise InvalidInputError(f"a row block of {rows} rows needs {rows} names, got {len(out)}")
    return out


@functools.lru_cache(maxsize=256)
def family_names(family: str, rows: int) -> tuple[str, ...]:
    """``family[0]``, ``family[1]``, ... (made once per family and size)."""
    return tuple(f"{family}[{i}]" for i in range(rows))


def bounds_vector(value: float | np.ndarray, rows: int, name: str) -> np.ndarray:
    """A row block's ``lower`` or ``upper``: one number a row (a scalar applies to every row)."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (rows,):
        return value  # the common case, checked without a copy
    if np.ndim(value) == 0:
        return np.full(rows, float(value))
    vector = np.asarray(value, dtype=float)
    if vector.shape != (rows,):
        raise InvalidInputError(f"a row block's {name} must have shape ({rows},), got {vector.shape}")
    return vector


def pattern_digest(*arrays: np.ndarray) -> bytes:
    """The bytes of index or mask arrays, joined: an exact (collision-free) part of a workspace key."""
    return b"|".join(np.ascontiguousarray(array).tobytes() for array in arrays)


#: Digests of the patterns given to :func:`frozen_pattern`, each kept with its mask (so that its id stays
#: its own).
_FROZEN_DIGESTS: dict[int, tuple[np.ndarray, bytes]] = {}


def frozen_pattern(mask: np.ndarray) -> np.ndarray:
    """``mask`` made read-only, its digest worked out once: for a pattern that every block of one
    layout shares (a row family's, made once per layout). The caller must not write to it again."""
    mask.flags.writeable = False
    if len(_FROZEN_DIGESTS) >= 1024:
        _FROZEN_DIGESTS.clear()
    _FROZEN_DIGESTS[id(mask)] = (mask, pattern_digest(mask))
    return mask


def mask_digest(mask: np.ndarray) -> bytes:
    """:func:`pattern_digest` of one mask (looked up for a :func:`frozen_pattern`)."""
    found = _FROZEN_DIGESTS.get(id(mask))
    return found[1] if found is not None and found[0] is mask else pattern_digest(mask)


class RowBlock:
    """Rows ``lower ≤ A x ≤ upper`` (±inf allowed), named; ``soft`` rows are relaxed by the elastic QP.

    ``A`` is a dense ndarray or a scipy.sparse matrix (m, n). For a dense ``A``, ``pattern`` (a boolean
    (m, n) mask, default all True) says where its entries may be nonzero on any call with this shape;
    it may be given as a function that makes the mask, called when a backend first needs it (DAQP
    never does). A sparse ``A``'s pattern is its stored structure (explicit zeros included). Treat a
    block as immutable once made.
    """

    __slots__ = ("A", "_key", "_pattern", "lower", "names", "shape", "soft", "sparse", "upper")

    def __init__(
        self,
        A: Matrix,
        lower: float | np.ndarray,
        upper: float | np.ndarray,
        names: str | Sequence[str],
        soft: bool = False,
        pattern: np.ndarray | Callable[[], np.ndarray] | None = None,
    ) -> None:
        if type(A) is np.ndarray and A.dtype == np.float64:
            matrix, sparse = A, False
        elif sp.issparse(A):
            matrix, sparse = A.tocsr(), True
        else:
            matrix, sparse = np.asarray(A, dtype=float), False
        if matrix.ndim != 2:
            raise InvalidInputError(f"a row block's A must be 2-D, got shape {matrix.shape}")
        m = matrix.shape[0]
        if pattern is not None and sparse:
            raise InvalidInputError("a pattern is given for dense blocks only, with the shape of A")
        self.A = matrix
        #: (m, n), and whether A is a scipy.sparse matrix (set once: blocks are immutable).
        self.shape: tuple[int, int] = matrix.shape
        self.sparse = sparse
        self.lower = bounds_vector(lower, m, "lower")
        self.upper = bounds_vector(upper, m, "upper")
        self.names = expand_names(names, m)
        self.soft = bool(soft)
        self._pattern = pattern if pattern is None or callable(pattern) else self.checked_pattern(pattern)
        self._key: bytes | None = None

    def checked_pattern(self, pattern: np.ndarray) -> np.ndarray:
        """``pattern`` as a boolean mask of A's shape."""
        mask = pattern if type(pattern) is np.ndarray and pattern.dtype == bool else np.asarray(pattern, bool)
        if mask.shape != self.A.shape:
            raise InvalidInputError("a pattern is given for dense blocks only, with the shape of A")
        return mask

    @property
    def pattern(self) -> np.ndarray | None:
        """Where a dense A may be nonzero (None: everywhere)."""
        if callable(self._pattern):
            self._pattern = self.checked_pattern(self._pattern())
        return self._pattern

    def __repr__(self) -> str:
        kind = "sparse" if self.sparse else "dense"
        return f"RowBlock({self.shape[0]}×{self.shape[1]} {kind}, {'soft' if self.soft else 'hard'}, {self.names[:2]}...)"

    def mask(self) -> np.ndarray:
        """The dense pattern as a boolean (m, n) array (all True when none was given)."""
        if self.sparse:
            return self.A.toarray() != 0 if self.A.nnz else np.zeros(self.shape, dtype=bool)
        return np.ones(self.shape, dtype=bool) if self.pattern is None else self.pattern

    def key(self) -> tuple:
        """This block's part of a workspace key: its shape, softness and pattern."""
        if self._key is None:
            if self.sparse:
                self._key = pattern_digest(self.A.indptr, self.A.indices)
            else:
                self._key = b"dense" if self.pattern is None else mask_digest(self.pattern)
        return (self.shape, self.soft, self._key)

    def padded(self, rows: int, name: str = "unused", row_pattern: np.ndarray | None = None) -> RowBlock:
        """This block with zero rows (bounds ±inf, named ``name``) appended up to ``rows``: a shape that
        changes less often, so that workspaces and warm starts carry over between calls. ``row_pattern``
        (n,) is where the appended rows may be nonzero on later calls (default everywhere)."""
        m, n = self.shape
        extra = rows - m
        if extra < 0:
            raise InvalidInputError(f"cannot pad a block of {m} rows to {rows}")
        if not extra or self.sparse:
            return self if not extra else self.stacked_with_zero_rows(extra, name)
        pattern = None
        if self.pattern is not None or row_pattern is not None:
            row = np.ones(n, dtype=bool) if row_pattern is None else np.asarray(row_pattern, dtype=bool)
            pattern = np.vstack([self.mask(), np.broadcast_to(row, (extra, n))])
        return RowBlock(
            np.vstack([self.A, np.zeros((extra, n))]),
            np.concatenate([self.lower, np.full(extra, -np.inf)]),
            np.concatenate([self.upper, np.full(extra, np.inf)]),
            self.names + (name,) * extra,
            self.soft,
            pattern,
        )

    def stacked_with_zero_rows(self, extra: int, name: str) -> RowBlock:
        """A sparse block with ``extra`` empty rows appended."""
        return RowBlock(
            sp.vstack([self.A, sp.csr_matrix((extra, self.shape[1]))], format="csr"),
            np.concatenate([self.lower, np.full(extra, -np.inf)]),
            np.concatenate([self.upper, np.full(extra, np.inf)]),
            self.names + (name,) * extra,
            self.soft,
        )
