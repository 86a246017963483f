"""Wall-clock timing for the benchmark and the evaluation: best of a few runs after a warm-up."""

from __future__ import annotations

import math
import time
from collections.abc import Callable


def best_seconds(fn: Callable[[], object], repeat: int = 3) -> float:
    """Shortest of ``repeat`` timed calls of ``fn``, after one untimed call that pays for
    compilation (numba kernels) and first-touch memory, in s."""
    fn()
    best = math.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
