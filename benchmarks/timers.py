"""Timing helpers the benchmark scripts share (a module, not a benchmark: ``run_all.py`` skips it)."""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable, Sequence


def median_seconds(calls: Sequence[Callable[[], object]], repeats: int, block: int = 1) -> list[float]:
    """Median wall time of each call: ``repeats`` rounds; in each round every call runs ``block``
    times in a row (each run timed), the calls taking turns from round to round (garbage collection
    off, one untimed warm-up call each). Runs in a row measure a warm call, as in a loop that
    generates motion after motion."""
    samples: list[list[float]] = [[] for _ in calls]
    for call in calls:
        call()  # warm up (imports, caches)
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            for k, call in enumerate(calls):
                for _ in range(block):
                    start = time.perf_counter()
                    call()
                    samples[k].append(time.perf_counter() - start)
    finally:
        if enabled:
            gc.enable()
    return [statistics.median(s) for s in samples]
