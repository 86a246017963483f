"""Compiled kernels of the two cheap checks, so that their costs compare like for like.

Both run the exact arithmetic of their Python scalar forms (``PaperCheck.inside_one`` and
``CertifiedCheck.evaluate_one``, which the generated C also follows), in a parallel loop over
samples. The tests compare them with the Python forms sample by sample.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from powerhead.kinematics.attitude import FloatArray
from powerhead.limits.certified_check import INV_SQRT_3_2, SQRT_3_2, CertifiedCheck


@njit(cache=True, parallel=True)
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


def certified_tables(check: CertifiedCheck) -> tuple[FloatArray, ...]:
    """(knots, s0, inv_w, ri, dri, c (S, D+1), dc (S, D+1)) of the check's segments."""
    segs = check.segments()
    return (
        np.asarray(check.s_knots, dtype=float),
        np.array([g["s0"] for g in segs]),
        np.array([g["inv_w"] for g in segs]),
        np.array([g["ri"] for g in segs]),
        np.array([g["dri"] for g in segs]),
        np.array([g["c"] for g in segs]),
        np.array([g["dc"] for g in segs]),
    )


@njit(cache=True, parallel=True)
def certified_batch(q, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, out):  # type: ignore[no-untyped-def]
    n_seg = s0.shape[0]
    degree = cc.shape[1] - 1
    inv_step = n_seg / (knots[-1] - knots[0])
    for k in prange(q.shape[0]):
        q1, q2, q3 = q[k, 0], q[k, 1], q[k, 2]
        if not (
            q_min <= q1
            and q1 <= q_max
            and q_min <= q2
            and q2 <= q_max
            and q_min <= q3
            and q3 <= q_max
        ):
            out[k] = False
            continue
        s = (q1 + q2 + q3) / 3.0
        if not (knots[0] <= s and s <= knots[-1]):
            out[k] = False
            continue
        # The knot interval of the comparison chain, found from an index guess (the knots are
        # near-uniform) and corrected by the chain's own comparisons.
        j = min(max(int((s - knots[0]) * inv_step), 0), n_seg - 1)
        while j > 0 and s < knots[j]:
            j -= 1
        while j < n_seg - 1 and s >= knots[j + 1]:
            j += 1
        t = (s - s0[j]) * inv_w[j]
        ri = ri0[j] + t * dri[j]
        d1, d2, d3 = q1 - s, q2 - s, q3 - s
        rho2 = d1 * d1 + d2 * d2 + d3 * d3
        r2 = rho2 / 1.5
        rho = math.sqrt(rho2)
        if ri > 0.0 and r2 < ri * ri:
            out[k] = False
            continue
        c3 = 0.0
        if rho > 0.0:
            x = SQRT_3_2 * d1
            c3 = x * (4.0 * x * x - 3.0 * rho2) / (rho2 * rho)
        bound = cc[j, degree] + t * dc[j, degree]
        for m in range(degree - 1, -1, -1):
            bound = (cc[j, m] + t * dc[j, m]) + c3 * bound
        out[k] = rho * INV_SQRT_3_2 <= bound
