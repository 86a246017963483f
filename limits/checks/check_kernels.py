"""Compiled kernels of the two cheap checks, so that their costs compare like for like.

The certified check's arithmetic is written here once for both the scalar path
(:func:`certified_one`, behind ``CertifiedCheck.evaluate``, one sample per servo cycle) and the
batch (:func:`certified_batch`, a parallel loop on both cores). The numpy form the proof scores
(``CertifiedCheck.score``) and the generated C (:mod:`powerhead.limits.controller.codegen`)
follow the same operations in the same order; the tests compare all three decision for
decision, including samples within 1e-9 m of the boundary.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from powerhead.limits.checks.leg_space import INV_SQRT_3_2, SQRT_3_2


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


@njit(cache=True, inline="always")
def _in_range(q1, q2, q3, q_min, q_max, knots):  # type: ignore[no-untyped-def]
    """Conditions 1 and 2: every leg in the stroke and s in the knots' span (NaN: False)."""
    if not (
        q_min <= q1 and q1 <= q_max and q_min <= q2 and q2 <= q_max and q_min <= q3 and q3 <= q_max
    ):
        return False
    s = (q1 + q2 + q3) / 3.0
    return knots[0] <= s and s <= knots[-1]


@njit(cache=True, inline="always")
def _certified_pieces(q1, q2, q3, inv_step, knots, s0, inv_w, ri0, dri, cc, dc):  # type: ignore[no-untyped-def]
    """(r, r² , R(s, cos 3γ), R_in(s)) of one sample, with s clamped to the knots for the bounds.

    The knot interval comes from an index guess (the knots are near-uniform), corrected by the
    comparison chain's own comparisons, so it is the interval the chain of the generated code
    finds; ``inv_step`` = segments / (s_hi − s_lo) makes the guess."""
    n_seg = s0.shape[0]
    degree = cc.shape[1] - 1
    s = (q1 + q2 + q3) / 3.0
    s_in = min(max(s, knots[0]), knots[-1])
    j = min(max(int((s_in - knots[0]) * inv_step), 0), n_seg - 1)
    while j > 0 and s_in < knots[j]:
        j -= 1
    while j < n_seg - 1 and s_in >= knots[j + 1]:
        j += 1
    t = (s_in - s0[j]) * inv_w[j]
    ri = ri0[j] + t * dri[j]
    d1, d2, d3 = q1 - s, q2 - s, q3 - s
    rho2 = d1 * d1 + d2 * d2 + d3 * d3
    r2 = rho2 / 1.5
    rho = math.sqrt(rho2)
    c3 = 0.0
    if rho > 0.0:
        x = SQRT_3_2 * d1
        c3 = x * (4.0 * x * x - 3.0 * rho2) / (rho2 * rho)
    bound = cc[j, degree] + t * dc[j, degree]
    for m in range(degree - 1, -1, -1):
        bound = (cc[j, m] + t * dc[j, m]) + c3 * bound
    return rho * INV_SQRT_3_2, r2, bound, ri


@njit(cache=True)
def certified_one(q, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, margins):  # type: ignore[no-untyped-def]
    """Decision of one sample ``q`` (3,) in m; margins (m) into ``margins`` (4,): stroke,
    s range, outer (R − r) and inner (r − R_in, NaN where R_in ≤ 0). NaN legs are outside."""
    q1, q2, q3 = q[0], q[1], q[2]
    s = (q1 + q2 + q3) / 3.0
    margins[0] = min(q1 - q_min, q2 - q_min, q3 - q_min, q_max - q1, q_max - q2, q_max - q3)
    margins[1] = min(s - knots[0], knots[-1] - s)
    if not math.isfinite(s):
        margins[2] = math.nan
        margins[3] = math.nan
        return False
    inv_step = s0.shape[0] / (knots[-1] - knots[0])
    r, r2, bound, ri = _certified_pieces(q1, q2, q3, inv_step, knots, s0, inv_w, ri0, dri, cc, dc)
    margins[2] = bound - r
    margins[3] = r - ri if ri > 0.0 else math.nan
    inside = _in_range(q1, q2, q3, q_min, q_max, knots)
    if ri > 0.0 and r2 < ri * ri:
        inside = False
    return inside and r <= bound


@njit(cache=True, parallel=True)
def certified_batch(q, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, out):  # type: ignore[no-untyped-def]
    """Decisions of N samples (N, 3) into ``out`` (N,): :func:`certified_one`'s, with early exits."""
    inv_step = s0.shape[0] / (knots[-1] - knots[0])
    for k in prange(q.shape[0]):
        q1, q2, q3 = q[k, 0], q[k, 1], q[k, 2]
        if not _in_range(q1, q2, q3, q_min, q_max, knots):
            out[k] = False
            continue
        r, r2, bound, ri = _certified_pieces(
            q1, q2, q3, inv_step, knots, s0, inv_w, ri0, dri, cc, dc
        )
        if ri > 0.0 and r2 < ri * ri:
            out[k] = False
            continue
        out[k] = r <= bound


@njit(cache=True)
def _smallest4(m):  # type: ignore[no-untyped-def]
    """The smallest margin as ``CertifiedCheck.evaluate`` lists them (stroke, s range, outer,
    then inner where it is not NaN); the first kept where they tie."""
    best = m[0]
    for j in range(1, 4):
        if j == 3 and math.isnan(m[3]):
            continue
        if m[j] < best:
            best = m[j]
    return best


@njit(cache=True)
def certified_judge(  # type: ignore[no-untyped-def]
    q1, q2, q3, q, h, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, first, inside, smallest
):
    """:func:`certified_one` of (q1, q2, q3) with its margins into ``first``, then for a few
    samples q (N, 3), serially: the decision and the smallest margin (:func:`_smallest4`).
    Returns the sample's decision (0 or 1) plus 2 × its direction bits when h > 0: each leg
    moved by ±h (m) is free when it is inside or has a larger smallest margin, bit 2i for leg
    i+1 lengthening, 2i+1 shortening (the guard's probe rule, evaluated exactly)."""
    m = np.empty(4)
    one = np.empty(3)
    one[0], one[1], one[2] = q1, q2, q3
    decision = certified_one(one, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, first)
    for k in range(q.shape[0]):
        inside[k] = certified_one(q[k], q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, m)
        smallest[k] = _smallest4(m)
    bits = 0
    if h > 0.0:
        margin = _smallest4(first)
        bit = 1
        for i in range(3):
            for sgn in range(2):
                one[0], one[1], one[2] = q1, q2, q3
                one[i] = one[i] + (h if sgn == 0 else -h)
                ok = certified_one(one, q_min, q_max, knots, s0, inv_w, ri0, dri, cc, dc, m)
                if ok or _smallest4(m) > margin:
                    bits += bit
                bit *= 2
    return (1 if decision else 0) + 2 * bits
