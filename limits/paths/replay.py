"""Replay of recorded leg lengths through a LimitGuard, sample by sample."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from powerhead.limits.guard.limit_guard import GuardResult, LimitGuard
from powerhead.types import FloatArray


@dataclass(frozen=True)
class Replay:
    """Guard verdicts of N samples: states (N,), reasons, smallest margins (N,)."""

    t: FloatArray
    q: FloatArray
    results: list[GuardResult]

    @property
    def states(self) -> list[str]:
        return [r.state for r in self.results]

    def counts(self) -> dict[str, int]:
        out = {s: 0 for s in ("OK", "WARN", "LIMIT", "FAULT")}
        for s in self.states:
            out[s] += 1
        return out


def replay(
    guard: LimitGuard,
    t: FloatArray,
    q: FloatArray,
    progress: Callable[[int], None] | None = None,
) -> Replay:
    """Feed samples (t (N,) s, q (N, 3) m) to ``guard`` in order; the guard is reset first.

    This is a loop over samples on purpose: it is what a controller does every servo cycle.
    """
    guard.reset()
    results = []
    for k in range(len(t)):
        results.append(guard.step(float(t[k]), float(q[k, 0]), float(q[k, 1]), float(q[k, 2])))
        if progress is not None:
            progress(1)
    return Replay(np.asarray(t, dtype=float), np.asarray(q, dtype=float), results)
