"""Evaluation in chunks: bounded memory, and temporaries small enough to stay in cache.

Large numpy temporaries are fresh pages from the kernel on every allocation (page faults and
zeroing dominate); chunks of ~16k samples reuse the allocator's memory and run 5-10x faster
on this kind of machine, with memory bounded by the chunk, not by N.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from powerhead.types import FloatArray

#: Samples per chunk.
CHUNK = 16384


def map_chunks(
    fn: Callable[..., FloatArray], *arrays: FloatArray, rows: int, chunk: int = CHUNK
) -> FloatArray:
    """Apply ``fn`` to aligned slices of 1-D ``arrays``; ``fn`` returns (rows, n) or (n,).

    Returns the concatenation along the sample axis: (rows, N), or (N,) when rows == 0.
    """
    n = arrays[0].shape[0]
    out = np.empty((rows, n) if rows else n, dtype=float)
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        part = fn(*(a[start:stop] for a in arrays))
        if rows:
            out[:, start:stop] = part
        else:
            out[start:stop] = part
    return out
