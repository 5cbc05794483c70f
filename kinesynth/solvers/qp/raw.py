"""What a backend's workspace returns for one solve, before names are attached."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinesynth.solvers.qp.status import Status


@dataclass
class RawSolution:
    """``x`` primal (NaN unless solved), ``y`` one multiplier a row; ``certificate`` a Farkas
    certificate of primal infeasibility (one weight a row) when the backend gives one."""

    x: np.ndarray
    y: np.ndarray
    status: Status
    iterations: int
    certificate: np.ndarray | None = None

    @classmethod
    def unsolved(
        cls, shape: tuple[int, int], status: Status, iterations: int, certificate=None
    ) -> RawSolution:
        return cls(np.full(shape[1], np.nan), np.zeros(shape[0]), status, iterations, certificate)
