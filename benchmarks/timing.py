"""Wall-clock timing of a call over repeats, shared by the benchmarks.

Not a benchmark itself (``run_all.py`` runs ``bench_*.py`` only).
"""
from __future__ import annotations

import statistics
import time
from typing import Any, Callable

__all__ = ["best_of", "median_of"]


def _times(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    times, out = [], None
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def best_of(fn: Callable[[], Any], repeats: int = 3) -> tuple[float, Any]:
    """The fastest of ``repeats`` calls of ``fn`` (seconds) and the last call's result.

    Examples
    --------
    >>> seconds, out = best_of(lambda: sum(range(10)), repeats=2)
    >>> out, seconds >= 0
    (45, True)
    """
    times, out = _times(fn, repeats)
    return min(times), out


def median_of(fn: Callable[[], Any], repeats: int = 3) -> tuple[float, Any]:
    """The median of ``repeats`` calls of ``fn`` (seconds) and the last call's result.

    Examples
    --------
    >>> seconds, out = median_of(lambda: "x", repeats=3)
    >>> out, seconds >= 0
    ('x', True)
    """
    times, out = _times(fn, repeats)
    return statistics.median(times), out
