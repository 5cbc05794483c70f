"""The one QP layer of kinesynth's solvers (DESIGN.md, "Feasibility by QP").

A :class:`QPProblem` is ``min ½xᵀPx + qᵀx`` over named :class:`RowBlock` s (dense or sparse; soft
blocks are relaxed by :meth:`QPProblem.elastic`); :func:`solve` runs it on one of the ``BACKENDS``
(DAQP, OSQP, cvxpy) through a :class:`WorkspaceCache` keyed by the blocks' shapes and patterns, and
returns a :class:`QPResult` with the active rows and, when infeasible, the conflicting rows by name.
"""

from kinesynth.solvers.qp.blocks import RowBlock, frozen_pattern
from kinesynth.solvers.qp.osqp_backend import OSQP_SETTINGS, quiet
from kinesynth.solvers.qp.problem import QPProblem
from kinesynth.solvers.qp.solve import BACKENDS, QPResult, WorkspaceCache, solve
from kinesynth.solvers.qp.status import Status

__all__ = [
    "BACKENDS",
    "OSQP_SETTINGS",
    "QPProblem",
    "QPResult",
    "RowBlock",
    "Status",
    "WorkspaceCache",
    "frozen_pattern",
    "quiet",
    "solve",
]
