"""One ``solve`` over a registry of backends, with workspaces cached by problem pattern."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import InitVar, dataclass, field

import numpy as np

from kinesynth.solvers.qp.cvxpy_backend import CvxpyWorkspace
from kinesynth.solvers.qp.daqp_backend import DAQPWorkspace
from kinesynth.solvers.qp.osqp_backend import OSQPWorkspace
from kinesynth.solvers.qp.problem import QPProblem
from kinesynth.solvers.qp.raw import RawSolution
from kinesynth.solvers.qp.status import Status
from kinesynth.validation import check_choice

Workspace = OSQPWorkspace | DAQPWorkspace | CvxpyWorkspace

#: The backends by name: each makes a workspace for a problem's pattern. OSQP (ADMM, sparse, persistent
#: factorisation), DAQP (dual active set, dense, warm active set), cvxpy with Clarabel (the reference).
BACKENDS: dict[str, Callable[[QPProblem], Workspace]] = {
    "daqp": DAQPWorkspace,
    "osqp": OSQPWorkspace,
    "cvxpy": CvxpyWorkspace,
}

#: Backends whose workspace is set up for a sparsity pattern (the others need only the block shapes).
PATTERN_BACKENDS = (OSQPWorkspace,)

#: The backend that certifies infeasibility for backends that give no certificate (DAQP).
CERTIFYING_BACKEND = "osqp"


@dataclass
class QPResult:
    """One solve: ``x`` (NaN unless solved), ``status``, the backend's ``iterations``, the ``objective``
    ½xᵀPx + qᵀx, the ``active`` rows (at a bound with a nonzero multiplier) by name, and when infeasible
    the ``conflicts``: the rows a Farkas certificate puts weight on. ``y``: one multiplier a row.

    ``active`` is worked out from ``problem`` when first read (most SQP steps never ask for it), or
    given explicitly.
    """

    x: np.ndarray
    status: Status
    iterations: int
    objective: float
    active_rows: InitVar[tuple[str, ...] | None]
    conflicts: tuple[str, ...]
    y: np.ndarray
    problem: QPProblem | None = field(default=None, repr=False, compare=False)
    _active: tuple[str, ...] | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self, active_rows: tuple[str, ...] | None) -> None:
        self._active = None if active_rows is None else tuple(active_rows)

    @property
    def active(self) -> tuple[str, ...]:
        if self._active is None:
            solved = self.problem is not None and self.status == Status.SOLVED
            self._active = self.problem.active(self.x, self.y) if solved else ()  # type: ignore[union-attr]
        return self._active

    @property
    def solved(self) -> bool:
        return self.status == Status.SOLVED


class WorkspaceCache:
    """Solver workspaces by (backend, problem key), least recently used dropped beyond ``capacity``."""

    def __init__(self, capacity: int = 64) -> None:
        self.capacity = capacity
        self._workspaces: OrderedDict[tuple, Workspace] = OrderedDict()

    def workspace(self, backend: str, problem: QPProblem) -> Workspace:
        key = (backend, problem.key(patterns=BACKENDS[backend] in PATTERN_BACKENDS))
        found = self._workspaces.get(key)
        if found is None:
            found = self._workspaces[key] = BACKENDS[backend](problem)
            while len(self._workspaces) > self.capacity:
                self._workspaces.popitem(last=False)
        else:
            self._workspaces.move_to_end(key)
        return found

    def forget_warm_starts(self) -> None:
        """Make the next solve of every workspace start cold, as a fresh workspace would (DAQP keeps its
        allocations; OSQP is set up again, since its adapted step size carries over too). A request that starts here gets the same result whatever was solved
        before it: warm-started solvers may otherwise end a degenerate QP on another of its solutions."""
        for workspace in self._workspaces.values():
            workspace.forget()

    def items(self) -> list[tuple[tuple, Workspace]]:
        """(key, workspace) pairs, oldest first; a key is (backend, problem key)."""
        return list(self._workspaces.items())

    def __len__(self) -> int:
        return len(self._workspaces)


def solve(
    problem: QPProblem, backend: str = "daqp", cache: WorkspaceCache | None = None, *, certify: bool = True
) -> QPResult:
    """Solve ``problem`` with ``backend`` ("daqp", "osqp" or "cvxpy"), through ``cache``'s workspace for
    its pattern (a fresh workspace without one). An infeasible result names its conflicting rows from
    the backend's certificate; with ``certify``, from OSQP's when the backend gives none (DAQP)."""
    check_choice(backend, "backend", tuple(BACKENDS))
    workspace = cache.workspace(backend, problem) if cache is not None else BACKENDS[backend](problem)
    raw = workspace.solve(problem)
    return result_of(problem, raw, backend, cache, certify)


def result_of(
    problem: QPProblem, raw: RawSolution, backend: str, cache: WorkspaceCache | None, certify: bool
) -> QPResult:
    if raw.status == Status.SOLVED:
        return QPResult(raw.x, raw.status, raw.iterations, problem.objective(raw.x), None, (), raw.y, problem)
    conflicts: tuple[str, ...] = ()
    if raw.certificate is not None:
        conflicts = problem.certificate_rows(raw.certificate)
    elif raw.status == Status.INFEASIBLE and certify and backend != CERTIFYING_BACKEND:
        conflicts = solve(problem, CERTIFYING_BACKEND, cache).conflicts
    return QPResult(raw.x, raw.status, raw.iterations, np.nan, (), conflicts, raw.y)
