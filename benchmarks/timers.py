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


def median_cpu_seconds(calls: Sequence[Callable[[], object]], repeats: int) -> list[tuple[float, float]]:
    """Median (wall, CPU) time of each call over ``repeats`` rounds, the calls alternating within a round.
    CPU time (this process) is the steadier figure on a shared machine: other processes' load barely
    moves it, while it stretches the wall time of long and short calls differently."""
    wall: list[list[float]] = [[] for _ in calls]
    cpu: list[list[float]] = [[] for _ in calls]
    for call in calls:
        call()  # warm up (imports, caches)
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            for k, call in enumerate(calls):
                start, start_cpu = time.perf_counter(), time.process_time()
                call()
                cpu[k].append(time.process_time() - start_cpu)
                wall[k].append(time.perf_counter() - start)
    finally:
        if gc_was_enabled:
            gc.enable()
    return [(statistics.median(w), statistics.median(c)) for w, c in zip(wall, cpu, strict=True)]
