"""Compiled kernel of the paper's check, a parallel loop on both cores, so that its cost
compares like for like with the certified check's kernel
(:mod:`powerhead.limits.checks.certified_kernel`)."""

from __future__ import annotations

from powerhead.kernels import kernel, prange


@kernel(cache=True, parallel=True)
def paper_batch(q, q_min, q_max, qp_max, out):  # type: ignore[no-untyped-def]
    for k in prange(q.shape[0]):
        q1, q2, q3 = q[k, 0], q[k, 1], q[k, 2]
        total = q1 + q2 + q3
        out[k] = (
            q_min <= total
            and total <= q_max
            and abs(q1 - q2) <= qp_max
            and abs(q2 - q3) <= qp_max
            and abs(q3 - q1) <= qp_max
        )
