"""Run times of a callable, for benchmarks and the report's Table 4: wall-clock and process CPU seconds.

On a shared machine the wall clock includes waiting for a core; the CPU time
is what the call costs when it has one (summed over BLAS threads).  Each
measurement starts after a warm-up call; :func:`interleaved_times` calls
several functions in turn, so that a ratio of their times holds under load.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence

__all__ = ["run_times", "interleaved_times", "median_times"]


def run_times(function: Callable, repeats: int = 7) -> tuple[list[float], list[float]]:
    """Wall-clock and process CPU seconds of each of ``repeats`` calls, after a warm-up call."""
    function()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def interleaved_times(functions: Sequence[Callable], repeats: int) -> list[list[float]]:
    """Wall seconds of each function per round, the functions called in turn, after one warm-up round.

    Alternating the calls puts the functions under the same load, so their ratio holds on a busy machine.
    """
    for function in functions:
        function()
    times = [[] for _ in functions]
    for _ in range(repeats):
        for function, record in zip(functions, times):
            start = time.perf_counter()
            function()
            record.append(time.perf_counter() - start)
    return times


def median_times(function: Callable, repeats: int = 7) -> tuple[float, float]:
    """Median wall-clock and process CPU seconds of ``function()`` after a warm-up call.

    On a shared machine the wall clock includes waiting for a core; the CPU
    time is what the call costs when it has one (summed over BLAS threads).
    """
    wall, cpu = run_times(function, repeats)
    return statistics.median(wall), statistics.median(cpu)
