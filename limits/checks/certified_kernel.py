"""The certified check's arithmetic, written once in the core subset (see
:mod:`powerhead.limits.controller.core`).

numba compiles these functions for Python (``CertifiedCheck.inside``, ``evaluate``, ``judge`` and
``pieces``, which the proof's repair reads), and the code generator translates the same functions
into C99 and Structured Text, with the check's table ``ct`` as a constant table. The proof's cell
test (:mod:`powerhead.limits.certificate.cell_kernel`) reads the same table with the same
interpolation (:func:`bilerp`). So the proven check, the check that runs in Python and the check
in the controller are one source.

The check, on legs q1, q2, q3 (m):

1. q_min ≤ q_i ≤ q_max for every leg (a NaN leg fails here);
2. s = (q1 + q2 + q3)/3, d_i = q_i − s, ρ² = Σ d_i², r = ρ/√(3/2); the phase γ of the
   deviations, through c = cos 3γ = 3√6·d1·d2·d3/ρ³;
3. u = (s − s_lo)/Δs must lie in [0, n_s]; v = (w + 1)/Δc ∈ [0, n_c], with the warped
   coordinate w = cos 3γ/(1 + |sin 3γ|) = 3√6·d1·d2·d3/(ρ³ + √2·|(d1 − d2)(d2 − d3)(d3 − d1)|)
   (0 at ρ = 0), clamped to [−1, 1];
4. R and R_in are the bilinear interpolants of two node tables on the uniform
   (n_s + 1) × (n_c + 1) grid in (s, w); the check accepts when R_in ≤ r ≤ R.

Why w: near c = cos 3γ = ±1 the phase is γ ≈ √(2(1 ∓ c))/3 (or 60° less), so a boundary smooth
in γ, and one with a kink at γ = 0 where the binding leg changes (legs 2 and 3 swap under the
mirror), rises like √(1 − c) in c: no line over a table interval in c follows it, and a table
uniform in c rejected up to 35 mm inside the boundary there (0.2 % of the clearly inside poses of
the a > b head of benchmarks/bench_heads.py). w = tan(45° − 3γ/2) falls from 1 to −1 as 3γ goes
from 0 to 180°, at a rate between 1/2 and 1 per radian of 3γ: a table uniform in w is nearly
uniform in the phase. It is a monotone function of c alone, w = c/(1 + √(1 − c²)) (the proof
maps its bounds of c through it), and (d1 − d2)(d2 − d3)(d3 − d1) = −ρ³·sin 3γ/√2 gives it
with the one division that c took.

Operations: +, −, ×, ÷ (two: s by 3 and w by its denominator; the grid steps are stored
inverted), one square root, comparisons, two truncations to an index and eight table look-ups; no iteration and
no trigonometry. ``int`` truncates toward zero (a C cast; ST ``TRUNC``), which is the floor here
since u, v ≥ 0 where it is taken.

The table vector ``ct``: [q_min, q_max, s_lo, 1/Δs, n_s, n_c, 1/Δc, offset of the inner table,
outer nodes ..., inner nodes ...], nodes row-major with the s index first.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.margin_rule import smallest_of

CT_QMIN, CT_QMAX, CT_SLO, CT_INVDS, CT_NS, CT_NC, CT_INVDC, CT_INNER = 0, 1, 2, 3, 4, 5, 6, 7
CT_HEAD = 8
#: cos 3γ = C3 · d1·d2·d3 / ρ³ (Σ d_i = 0 makes Σ d_i³ = 3·d1·d2·d3).
C3 = 3.0 * math.sqrt(6.0)
INV_SQRT_3_2 = 1.0 / math.sqrt(1.5)
SQRT_2 = math.sqrt(2.0)
#: The pieces certified_eval writes: s (m), r (m), w, R (m), R_in (m), u.
N_PIECES = 6
#: The margins certified_margins writes: stroke, s range, outer, inner (m).
N_MARGINS = 4
_BLOCK = 512


@kernel(cache=True, inline="always", error_model="numpy")
def bilerp(ct, node, stride, t, w):  # type: ignore[no-untyped-def]
    """Bilinear value at (t, w) ∈ [0, 1]² of the table cell whose first node is ct[node] (a
    row of the table is ``stride`` nodes long)."""
    a0 = ct[node] + w * (ct[node + 1] - ct[node])
    a1 = ct[node + stride] + w * (ct[node + stride + 1] - ct[node + stride])
    return a0 + t * (a1 - a0)


@kernel(cache=True, error_model="numpy")
def certified_eval(ct, q1, q2, q3, out):  # type: ignore[no-untyped-def]
    """The certified check of legs q1..q3 (m): 1 inside, 0 outside; out[0..5] get s, r, w,
    R, R_in and u (NaN where a step is not reached: a leg outside the stroke leaves all NaN,
    s outside the table leaves R and R_in NaN)."""
    for i in range(N_PIECES):
        out[i] = math.nan
    lo = ct[CT_QMIN]
    hi = ct[CT_QMAX]
    if not (lo <= q1 and q1 <= hi and lo <= q2 and q2 <= hi and lo <= q3 and q3 <= hi):
        return 0
    s = (q1 + q2 + q3) / 3.0
    d1 = q1 - s
    d2 = q2 - s
    d3 = q3 - s
    rho2 = d1 * d1 + d2 * d2 + d3 * d3
    rho = math.sqrt(rho2)
    w = 0.0
    if rho2 > 0.0:
        spread = (d1 - d2) * (d2 - d3) * (d3 - d1)
        w = C3 * (d1 * d2 * d3) / (rho2 * rho + SQRT_2 * abs(spread))
    if w > 1.0:
        w = 1.0
    if w < -1.0:
        w = -1.0
    r = rho * INV_SQRT_3_2
    u = (s - ct[CT_SLO]) * ct[CT_INVDS]
    out[0] = s
    out[1] = r
    out[2] = w
    out[5] = u
    if not (u >= 0.0 and u <= ct[CT_NS]):
        return 0
    n_s = int(ct[CT_NS])
    n_c = int(ct[CT_NC])
    j = int(u)
    if j > n_s - 1:
        j = n_s - 1
    v = (w + 1.0) * ct[CT_INVDC]
    k = int(v)
    if k > n_c - 1:
        k = n_c - 1
    row = n_c + 1
    o = CT_HEAD + j * row + k
    t = u - j
    f = v - k
    outer = bilerp(ct, o, row, t, f)
    inner = bilerp(ct, o + int(ct[CT_INNER]), row, t, f)
    out[3] = outer
    out[4] = inner
    if r > outer:
        return 0
    if r < inner:
        return 0
    return 1


@kernel(cache=True, error_model="numpy")
def certified_decide(ct, q1, q2, q3):  # type: ignore[no-untyped-def]
    """The decision alone: 1 inside, 0 outside."""
    out = np.empty(N_PIECES)
    return certified_eval(ct, q1, q2, q3, out)


# -- batch forms, for Python only ---------------------------------------------------------------


@kernel(cache=True, parallel=True, error_model="numpy")
def certified_batch(ct, q, inside):  # type: ignore[no-untyped-def]
    """Decisions of N samples (N, 3) into ``inside`` (N,), blocks in parallel."""
    n = q.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    for b in prange(n_blocks):
        out = np.empty(N_PIECES)
        for k in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            inside[k] = certified_eval(ct, q[k, 0], q[k, 1], q[k, 2], out) == 1


@kernel(cache=True, parallel=True, error_model="numpy")
def certified_pieces_batch(ct, q, inside, pieces):  # type: ignore[no-untyped-def]
    """Decisions and pieces (N, 6) of N samples (N, 3), as the proof's repair and the tests read
    them."""
    n = q.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    for b in prange(n_blocks):
        for k in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            inside[k] = certified_eval(ct, q[k, 0], q[k, 1], q[k, 2], pieces[k]) == 1


@kernel(cache=True, error_model="numpy")
def certified_margins(ct, q1, q2, q3, pieces, m):  # type: ignore[no-untyped-def]
    """The margins (m) of legs q1..q3 judged into ``pieces``, into m[0..3]: stroke, s range,
    outer (R − r) and inner (r − R_in, where R_in > 0); +inf where a step was not reached or
    does not apply (it bounds nothing), NaN for all four when a leg is NaN (unknown).
    Returns 1."""
    for i in range(N_MARGINS):
        m[i] = math.nan
    if not (q1 == q1 and q2 == q2 and q3 == q3):
        return 1
    for i in range(N_MARGINS):
        m[i] = math.inf
    lo = ct[CT_QMIN]
    hi = ct[CT_QMAX]
    m[0] = min(q1 - lo, q2 - lo, q3 - lo, hi - q1, hi - q2, hi - q3)
    s = pieces[0]
    if math.isfinite(s):
        m[1] = min(s - ct[CT_SLO], ct[CT_SLO] + ct[CT_NS] / ct[CT_INVDS] - s)
    if math.isfinite(pieces[3]):
        m[2] = pieces[3] - pieces[1]
        if pieces[4] > 0.0:
            m[3] = pieces[1] - pieces[4]
    return 1


@kernel(cache=True, error_model="numpy")
def certified_judge(ct, q1, q2, q3, q, h, first, inside, smallest):  # type: ignore[no-untyped-def]
    """:func:`certified_eval` of (q1, q2, q3) and its margins (:func:`certified_margins`) into
    ``first`` (pieces, then margins: 10 values); then for a few samples q (N, 3), serially, the
    decision and the smallest margin. Returns the decision (0 or 1) plus 2 × its direction bits
    when h > 0: leg i+1 moved by +h (bit 2i) or −h (bit 2i+1) is free when it is inside or has a
    larger smallest margin (the guard's probe rule, evaluated exactly)."""
    pieces = np.empty(N_PIECES)
    m = np.empty(N_MARGINS)
    decision = certified_eval(ct, q1, q2, q3, pieces)
    certified_margins(ct, q1, q2, q3, pieces, m)
    for i in range(N_PIECES):
        first[i] = pieces[i]
    for i in range(N_MARGINS):
        first[N_PIECES + i] = m[i]
    margin = smallest_of(m, N_MARGINS)
    for k in range(q.shape[0]):
        inside[k] = certified_eval(ct, q[k, 0], q[k, 1], q[k, 2], pieces) == 1
        certified_margins(ct, q[k, 0], q[k, 1], q[k, 2], pieces, m)
        smallest[k] = smallest_of(m, N_MARGINS)
    bits = 0
    if h > 0.0:
        bit = 1
        for i in range(3):
            for sgn in range(2):
                step = h if sgn == 0 else -h
                a = q1 + step if i == 0 else q1
                b = q2 + step if i == 1 else q2
                c = q3 + step if i == 2 else q3
                ok = certified_eval(ct, a, b, c, pieces)
                certified_margins(ct, a, b, c, pieces, m)
                if ok == 1 or smallest_of(m, N_MARGINS) > margin:
                    bits += bit
                bit *= 2
    return decision + 2 * bits


@kernel(cache=True, error_model="numpy")
def powerhead_check(ct, q1, q2, q3):  # type: ignore[no-untyped-def]
    """The certified check as export-check writes it: legs in m; 1 inside, 0 outside."""
    return certified_decide(ct, q1, q2, q3)
