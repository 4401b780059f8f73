"""The benchmarks' one timer: the best of several trials, so that a busy host's pauses drop out."""
from __future__ import annotations

import time


def best_of(fn, repeat=5, number=1):
    """Smallest mean wall time [s] of ``number`` calls of ``fn`` over ``repeat`` trials, and its last result.

    Returns
    -------
    seconds : float
        Wall time of one call, the least over the trials.
    result
        What the last call returned.
    """
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            out = fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best, out
