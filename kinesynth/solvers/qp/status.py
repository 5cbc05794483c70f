"""The one status vocabulary of kinesynth's solvers: QP solves, posture and trajectory projections."""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """What a solve ended with; each member equals its string (``Status.SOLVED == "solved"``)."""

    #: A solution that meets every constraint the solver was given (to its tolerance).
    SOLVED = "solved"
    #: The constraints cannot all hold; the result names the conflicting ones.
    INFEASIBLE = "infeasible"
    #: The solver stopped without an answer either way (iteration limit, numerical failure).
    FAILED = "failed"
    #: An iterative projection stopped at its iteration limit with a verified feasible iterate.
    MAX_ITERATIONS = "max_iterations"
