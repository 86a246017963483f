"""The proof's cell test, compiled: is a box of poses proven feasible, proven rejected, or open?

A cell is the box |z − z_c| ≤ h_z, |θ − θ_c| ≤ h_θ, |ψ − ψ_c| ≤ h_ψ of poses (m, rad). Its
centre's legs and margins come from the exact check's own kernels
(:func:`~powerhead.kinematics.fk_kernel.legs_into`,
:func:`~powerhead.limits.checks.exact_kernel.margins_into`); the certified check's tables are
read from its table vector ``ct`` with the kernel's own interpolation
(:func:`~powerhead.limits.checks.certified_kernel.bilerp`). The change of every quantity over
the cell is bounded by the sup of its derivatives over the cell (θ⁺ = the cell's largest θ, h
the half-widths); :mod:`powerhead.limits.certificate.proof` gives the bounds and why they hold.
Code: 1 proven feasible, 2 proven rejected, 0 open.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.fk_kernel import (
    N_WORK,
    PG_A,
    PG_B,
    PG_E,
    PG_L,
    PG_RX,
    PG_RY,
    WK_LX,
    WK_LY,
    WK_LZ,
    WK_Q,
    legs_into,
)
from powerhead.kinematics.leg_formula import leg_xy, leg_z, tilt_x, tilt_y
from powerhead.limits.checks.certified_kernel import (
    CT_HEAD,
    CT_INNER,
    CT_INVDC,
    CT_INVDS,
    CT_NC,
    CT_NS,
    CT_QMAX,
    CT_QMIN,
    CT_SLO,
    INV_SQRT_3_2,
    N_PIECES,
    bilerp,
    certified_eval,
)
from powerhead.limits.checks.exact_kernel import N_MARGINS, margins_into

#: Geometry vector of the proof: a, e, l (m) and α_max (rad).
G_A, G_E, G_L, G_AMAX = 0, 1, 2, 3
N_GEO = 4
SQRT_3_2 = math.sqrt(1.5)
INV_SQRT_2 = 1.0 / math.sqrt(2.0)
#: How far (m) the measured legs may differ from the legs of the pose the proof speaks of
#: (the exact check's FK matches them to 1e-12 m).
LEG_SLOP = 1e-11
#: Rounding budget of the check's arithmetic on R, R_in and r (m), and on c where ρ ≥ RHO_C.
ROUND_R = 1e-9
ROUND_C = 1e-9
#: Rounding budget of the check's warped phase w where ρ ≥ RHO_C (and of the proof's own w of
#: its bounds of c): w = 3√6·d1d2d3/(ρ³ + √2·|Π|) is within 20u + 2e-15 m/ρ of the w of the
#: legs (tests/test_certified_one_source.py measures it against 40-digit arithmetic).
ROUND_W = 1e-9
RHO_C = 1e-5
#: Rounding budget of the proof's own centre margins (m or rad).
ROUND_M = 1e-12
_BLOCK = 256


@kernel(cache=True, inline="always", error_model="numpy")
def _rejects(r_lo, r_hi, r_max, i_min, d_max):  # type: ignore[no-untyped-def]
    """r > R, r < R_in or R < R_in throughout, from the extremes of R, R_in and R − R_in."""
    return r_lo > r_max + ROUND_R or r_hi < i_min - ROUND_R or d_max < -2.0 * ROUND_R


@kernel(cache=True, inline="always", error_model="numpy")
def _warped(c):  # type: ignore[no-untyped-def]
    """The check's warped phase w = c/(1 + √(1 − c²)) of c = cos 3γ ∈ [−1, 1]."""
    return c / (1.0 + math.sqrt(max(1.0 - c * c, 0.0)))


@kernel(cache=True, error_model="numpy")
def rect_rejected(ct, u_lo, u_hi, v_lo, v_hi, r_lo, r_hi):  # type: ignore[no-untyped-def]
    """True when the check rejects every (s, c, r) with (u, v) in [u_lo, u_hi] × [v_lo, v_hi]
    (table coordinates inside [0, n_s] × [0, n_c]) and r in [r_lo, r_hi]: in every table cell
    the rectangle touches, r > R, r < R_in or R < R_in holds throughout, by the extremes of R,
    R_in and R − R_in (bilinear on each table cell, so extreme at the clipped corners). Over
    many table cells, one of the three must hold over all of them, by the node columns
    interpolated in s at each table row's clipped ends."""
    n_s = int(ct[CT_NS])
    n_c = int(ct[CT_NC])
    row = n_c + 1
    inner = CT_HEAD + int(ct[CT_INNER])
    j0 = min(int(u_lo), n_s - 1)
    j1 = min(int(u_hi), n_s - 1)
    k0 = min(int(v_lo), n_c - 1)
    k1 = min(int(v_hi), n_c - 1)
    if (j1 - j0 + 1) * (k1 - k0 + 1) > 16:
        # On a table cell, at a fixed t the bilinear value is linear in w, so between its values
        # on the two node columns; at a fixed w it is linear in t, so extreme at the clipped
        # ends t0, t1. So the node columns k0 .. k1 + 1, each interpolated in s at t0 and t1,
        # bound R, R_in and R − R_in over every cell the rectangle touches. (The nodes alone
        # bound them too, but loosely where R_in rises steeply in s: there the cells of a
        # near-vertical pose, whose c is any, stayed open.)
        r_max = -math.inf
        i_min = math.inf
        d_max = -math.inf
        for j in range(j0, j1 + 1):
            t0 = max(u_lo - j, 0.0)
            t1 = min(u_hi - j, 1.0)
            for k in range(k0, k1 + 2):
                o = CT_HEAD + j * row + k
                o2 = inner + j * row + k
                for a in range(2):
                    t = t0 if a == 0 else t1
                    x = ct[o] + t * (ct[o + row] - ct[o])
                    y = ct[o2] + t * (ct[o2 + row] - ct[o2])
                    r_max = max(r_max, x)
                    i_min = min(i_min, y)
                    d_max = max(d_max, x - y)
        return _rejects(r_lo, r_hi, r_max, i_min, d_max)
    for j in range(j0, j1 + 1):
        t0 = max(u_lo - j, 0.0)
        t1 = min(u_hi - j, 1.0)
        for k in range(k0, k1 + 1):
            w0 = max(v_lo - k, 0.0)
            w1 = min(v_hi - k, 1.0)
            o = CT_HEAD + j * row + k
            o2 = inner + j * row + k
            r_max = -math.inf
            i_min = math.inf
            d_max = -math.inf
            for a in range(2):
                t = t0 if a == 0 else t1
                for b in range(2):
                    w = w0 if b == 0 else w1
                    x = bilerp(ct, o, row, t, w)
                    y = bilerp(ct, o2, row, t, w)
                    r_max = max(r_max, x)
                    i_min = min(i_min, y)
                    d_max = max(d_max, x - y)
            if not _rejects(r_lo, r_hi, r_max, i_min, d_max):
                return False
    return True


@kernel(cache=True, error_model="numpy")
def cos_bounds(centre, half, out):  # type: ignore[no-untyped-def]
    """out[0], out[1] = the min and max of cos over [centre − half, centre + half] (rad)."""
    if half >= math.pi:
        out[0] = -1.0
        out[1] = 1.0
        return 1
    a = centre - half
    b = centre + half
    ca = math.cos(a)
    cb = math.cos(b)
    lo = min(ca, cb)
    hi = max(ca, cb)
    two_pi = 2.0 * math.pi
    if math.floor(b / two_pi) > math.floor(a / two_pi) or a % two_pi == 0.0:
        hi = 1.0
    if (
        math.floor((b - math.pi) / two_pi) > math.floor((a - math.pi) / two_pi)
        or (a - math.pi) % two_pi == 0.0
    ):
        lo = -1.0
    out[0] = lo
    out[1] = hi
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def _leg_turn(wk, i, hz, move_a):  # type: ignore[no-untyped-def]
    """How far leg i's direction turns over the cell (rad): the z move's part across the leg
    (the leg is Θ_c from ez), then the rest: atan(h_z·sin Θ_c/(q − h_z)) + asin(move/(q − h_z));
    π/2 when the leg may shrink to nothing."""
    q = wk[WK_Q + i]
    if not (q - hz > move_a):
        return 0.5 * math.pi
    lh = math.sqrt(wk[WK_LX + i] * wk[WK_LX + i] + wk[WK_LY + i] * wk[WK_LY + i])
    return math.atan(hz * (lh / q) / (q - hz)) + math.asin(move_a / (q - hz))


@kernel(cache=True, inline="always", error_model="numpy")
def _delta_change(p, wk, i, z, u, v, hz, ht, hp, eps_o, sin_t, half):  # type: ignore[no-untyped-def]
    """How much δ_i (m) may fall over the cell, from the centre's closest points.

    X(μ) = S + μ(P − S) on the spindle and Y(t) = B_i + t(A_i − B_i) on leg i, p = (μ, t) in
    [0, 1]², D(p) = |X − Y|. Over the cell, X(μ) − Y(t) moves by (1 − t)ΔO' + s_μ·Δw − t·Δ(R a_i)
    (s_μ = −l + μ(l + e) the point's place on the axis; B_i is fixed), so by at most
    E(p) = (1 − t)·ε_O + |s_μ|·(h_θ + sin θ⁺·h_ψ) + t·a·(h_θ + 4 sin(θ⁺/2)·h_ψ), which is
    Lipschitz in p with constant g. D² is a quadratic in p with Hessian 2MᵀM, M = [P − S,
    −(A_i − B_i)], so at its minimiser p* over the square D² ≥ δ_c² + λ|p − p*|² (λ = MᵀM's
    smallest eigenvalue; the first-order term is ≥ 0 at a constrained minimum). Hence for every
    pose of the cell δ ≥ min_p D(p) − E(p) ≥ δ_c·sqrt(1 − g²/λ) − E(p*) when g² < λ. Returns
    δ_c − that bound, or inf where the bound does not apply (near-parallel segments)."""
    a = p[PG_A]
    b = p[PG_B]
    e = p[PG_E]
    l_back = p[PG_L]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    ox = a * k * u * v
    oy = 0.5 * a * k * (u * u - v * v)
    sx = ox - l_back * v
    sy = oy + l_back * u
    sz = z - l_back * c
    d1x = (ox + e * v) - sx
    d1y = (oy - e * u) - sy
    d1z = (z + e * c) - sz
    bx = b * p[PG_RX + i]
    by = b * p[PG_RY + i]
    d2x = wk[WK_LX + i]
    d2y = wk[WK_LY + i]
    d2z = wk[WK_LZ + i]
    rx = sx - bx
    ry = sy - by
    rz = sz
    aa = d1x * d1x + d1y * d1y + d1z * d1z
    ee = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    cc = d1x * rx + d1y * ry + d1z * rz
    bb = d1x * d2x + d1y * d2y + d1z * d2z
    # |d1 × d2|² = aa·ee − bb², without the cancellation.
    cx = d1y * d2z - d1z * d2y
    cy = d1z * d2x - d1x * d2z
    cz = d1x * d2y - d1y * d2x
    det = cx * cx + cy * cy + cz * cz
    tr = aa + ee
    lam = det / (0.5 * (tr + math.sqrt(max(tr * tr - 4.0 * det, 0.0))))
    # The minimiser, as seg_dist2 finds it (the same steps).
    mu = 0.0
    if aa * ee - bb * bb > 1e-14 * aa * ee:
        mu = min(max((bb * f - cc * ee) / (aa * ee - bb * bb), 0.0), 1.0)
    t = (bb * mu + f) / ee
    if t < 0.0:
        mu = min(max(-cc / aa, 0.0), 1.0)
    elif t > 1.0:
        mu = min(max((bb - cc) / aa, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    dx = rx + mu * d1x - t * d2x
    dy = ry + mu * d1y - t * d2y
    dz = rz + mu * d1z - t * d2z
    delta_c = math.sqrt(dx * dx + dy * dy + dz * dz)
    turn_w = ht + sin_t * hp
    turn_a = a * (ht + 4.0 * half * hp)
    s_mu = abs(-l_back + mu * (l_back + e))
    moved = (1.0 - t) * eps_o + s_mu * turn_w + t * turn_a
    g_mu = (l_back + e) * turn_w
    g_t = eps_o + turn_a
    g2 = g_mu * g_mu + g_t * g_t
    if not (g2 < 0.25 * lam):
        return math.inf
    return delta_c - delta_c * math.sqrt(1.0 - g2 / lam) + moved


@kernel(cache=True, error_model="numpy")
def _theta_turns(p, wk, z, th, ps, hz, ht, hp, wk2, tb):  # type: ignore[no-untyped-def]
    """Each leg's smallest (tb[i]) and largest (tb[3 + i]) change of its revolute angle θ_i =
    atan2(l·r_i, l_z) from the centre's (whose legs are in wk) to the cell's 8 corners (rad)."""
    for i in range(3):
        tb[i] = math.inf
        tb[3 + i] = -math.inf
    for a in range(2):
        zc = z - hz if a == 0 else z + hz
        for b in range(2):
            st = math.sin(th - ht if b == 0 else th + ht)
            for c in range(2):
                pc = ps - hp if c == 0 else ps + hp
                legs_into(p, zc, st * math.cos(pc), st * math.sin(pc), wk2)
                for i in range(3):
                    rx = p[PG_RX + i]
                    ry = p[PG_RY + i]
                    t1 = math.atan2(wk2[WK_LX + i] * rx + wk2[WK_LY + i] * ry, wk2[WK_LZ + i])
                    tb[i] = min(tb[i], t1)
                    tb[3 + i] = max(tb[3 + i], t1)
    # Less the centre's angle, once: rounding a difference is monotone, so this is the corners'
    # extreme change as the corners' changes would give it.
    for i in range(3):
        t0 = math.atan2(wk[WK_LX + i] * p[PG_RX + i] + wk[WK_LY + i] * p[PG_RY + i], wk[WK_LZ + i])
        tb[i] = tb[i] - t0
        tb[3 + i] = tb[3 + i] - t0
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def _theta_curvature(a, q_lo, hz, ht, hp, cos_t, half, sin_t):  # type: ignore[no-untyped-def]
    """Σ_j h_j²/2 · sup|∂²θ_i/∂x_j²| over the cell (rad), the multilinear interpolation
    remainder of θ_i from the cell's corners: θ_i is the angle of the leg vector d in the leg's
    plane, so |∂²θ_i| ≤ |∂²d|/|d| + 2|∂d|²/|d|², with |d| ≥ q_lo, |∂d/∂z| = 1, ∂²d/∂z² = 0 and
    the bounds of |∂A/∂θ|, |∂A/∂ψ|, |∂²A/∂θ²| and |∂²A/∂ψ²| of the module docstring."""
    d_t = 0.5 * a * sin_t + a
    d_p = a * (1.0 - cos_t) + 4.0 * a * half
    c_z = 2.0 / (q_lo * q_lo)
    c_t = 1.5 * a / q_lo + 2.0 * d_t * d_t / (q_lo * q_lo)
    c_p = 2.0 * d_p / q_lo + 2.0 * d_p * d_p / (q_lo * q_lo)
    return 0.5 * (hz * hz * c_z + ht * ht * c_t + hp * hp * c_p)


@kernel(cache=True, error_model="numpy")
def _feasible(  # type: ignore[no-untyped-def]
    p,
    geo,
    wk,
    m,
    z,
    u,
    v,
    hz,
    ht,
    hp,
    move_a,
    eps_a,
    eps_s,
    eps_p,
    eps_o,
    phi_r,
    sin_t,
    half,
    th,
    ps,
    wk2,
    tb,
    cos_t,
):
    """Every non-stroke margin m (at the centre) stays >= 0 over the cell."""
    corners = False
    for i in range(3):
        q = wk[WK_Q + i]
        if not (q - hz > move_a):
            return False
        phi_w = _leg_turn(wk, i, hz, move_a)
        ang = phi_w + phi_r
        if m[6 + i] - phi_w < ROUND_M or m[9 + i] - phi_w < ROUND_M:
            # θ_i from the cell's corners and its curvature (a turn bound is 9 to 17 times the
            # real change where θ_max binds on the a > b head of benchmarks/bench_heads.py).
            rem = _theta_curvature(geo[G_A], q - eps_a, hz, ht, hp, cos_t, half, sin_t)
            if min(m[6 + i], m[9 + i]) - rem < ROUND_M:
                return False  # the corners' changes only lower it
            if not corners:
                _theta_turns(p, wk, z, th, ps, hz, ht, hp, wk2, tb)
                corners = True
            if m[6 + i] + tb[i] - rem < ROUND_M or m[9 + i] - tb[3 + i] - rem < ROUND_M:
                return False
        if m[12 + i] - ang < ROUND_M:
            return False
        lat = (geo[G_AMAX] - m[12 + i]) + ang  # |α_i| + its change
        if lat >= 0.5 * math.pi - 1e-9:
            return False
        if m[15 + i] - ang / math.cos(lat) < ROUND_M:
            return False
        # δ: the z move translates S, P and A_i alike (B_i stays), changing δ by at most h_z;
        # the rest moves the segments' ends by the non-z parts of ε_S, ε_P and ε_A; or, from
        # the closest points, by _delta_change (the smaller of the two bounds holds).
        fall = max(eps_s, eps_p) + eps_a - hz
        if m[18 + i] - fall < ROUND_M:
            fall = min(fall, _delta_change(p, wk, i, z, u, v, hz, ht, hp, eps_o, sin_t, half))
            if m[18 + i] - fall < ROUND_M:
                return False
    if m[21] - (hz + geo[G_E] * sin_t * ht) < ROUND_M:
        return False
    if m[22] - hz < ROUND_M or m[23] - hz < ROUND_M or m[24] - ht < ROUND_M:
        return False
    return True


@kernel(cache=True, inline="always", error_model="numpy")
def _mean_legs_at_two_heights(p, z_lo, z_hi, u, v, out):  # type: ignore[no-untyped-def]
    """out[0], out[1] = the mean leg s (m) of the poses (z_lo, u, v) and (z_hi, u, v): the leg
    formula of :mod:`~powerhead.kinematics.leg_formula` with L_x and L_y, which do not depend
    on z, computed once (the same arithmetic as :func:`legs_into`, bit for bit)."""
    a = p[PG_A]
    b = p[PG_B]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    s_lo = 0.0
    s_hi = 0.0
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        lx = leg_xy(a, b, rx, c, k, tilt_x(rx, ry, u, v))
        ly = leg_xy(a, b, ry, c, k, tilt_y(rx, ry, u, v))
        flat = lx * lx + ly * ly
        l_lo = leg_z(a, rx, ry, z_lo, u, v)
        l_hi = leg_z(a, rx, ry, z_hi, u, v)
        s_lo = s_lo + math.sqrt(flat + l_lo * l_lo)
        s_hi = s_hi + math.sqrt(flat + l_hi * l_hi)
    out[0] = s_lo / 3.0
    out[1] = s_hi / 3.0
    return 1


@kernel(cache=True, error_model="numpy")
def _rejected(  # type: ignore[no-untyped-def]
    p, geo, ct, z, th, ps, hz, ht, hp, wk, wk2, cb, move_a, eps_a, half, d_theta_o, d_psi_o
):
    """The check fails for every leg triple within eps of the legs of every pose of the cell
    (wk: the centre's legs; the cell's bounds as :func:`settle_cell` computes them)."""
    a = geo[G_A]
    tilt = 0.0
    for i in range(3):
        q = wk[WK_Q + i]
        tilt = max(tilt, math.acos(min(1.0, abs(wk[WK_LZ + i]) / q)) + _leg_turn(wk, i, hz, move_a))
    eps = eps_a + LEG_SLOP
    q1 = wk[WK_Q]
    q2 = wk[WK_Q + 1]
    q3 = wk[WK_Q + 2]
    if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(q3)):
        return False
    lo = ct[CT_QMIN]
    hi = ct[CT_QMAX]
    for i in range(3):
        q = wk[WK_Q + i]
        if q + eps < lo or q - eps > hi:
            return True
    s = (q1 + q2 + q3) / 3.0
    # s over the cell, to second order: its extremes at the 8 corners, widened by the
    # tensor-product interpolation remainder Σ_j h_j²/2 · sup|∂²s/∂x_j²|, with
    # |∂²q/∂x²| ≤ |∂²A/∂x²| + |∂A/∂x|²/q: ∂²A/∂z² = 0, |∂A/∂z| = 1; |∂²A/∂θ²| ≤ 1.5a;
    # |∂²A/∂ψ²| ≤ 2a(1 − cos θ⁺) + 8a·sin(θ⁺/2).
    q_low = min(q1, q2, q3) - eps_a
    if not (q_low > 0.0):
        return False
    d_t = d_theta_o + a
    d_p = d_psi_o + 4.0 * a * half
    rem = 0.5 * (
        hz * hz / q_low
        + ht * ht * (1.5 * a + d_t * d_t / q_low)
        + hp * hp * (2.0 * d_psi_o + 8.0 * a * half + d_p * d_p / q_low)
    )
    s_min = math.inf
    s_max = -math.inf
    for corner in range(4):  # (θ, ψ) corners; both heights share each one's tilt
        tc = th + (ht if corner % 2 == 1 else -ht)
        pc = ps + (hp if corner // 2 == 1 else -hp)
        stc = math.sin(tc)
        _mean_legs_at_two_heights(p, z - hz, z + hz, stc * math.cos(pc), stc * math.sin(pc), wk2)
        s_min = min(s_min, wk2[0], wk2[1])
        s_max = max(s_max, wk2[0], wk2[1])
    s_min = max(s_min - rem, s - eps) - LEG_SLOP
    s_max = min(s_max + rem, s + eps) + LEG_SLOP
    inv_ds = ct[CT_INVDS]
    n_s = ct[CT_NS]
    u_lo = (s_min - 1e-12 - ct[CT_SLO]) * inv_ds
    u_hi = (s_max + 1e-12 - ct[CT_SLO]) * inv_ds
    if u_hi < 0.0 or u_lo > n_s:
        return True
    u_lo = max(u_lo, 0.0)
    u_hi = min(u_hi, n_s)
    d1 = q1 - s
    d2 = q2 - s
    d3 = q3 - s
    rho = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
    # The deviation moves by the legs' non-common part: sqrt(8/3) per unit of leg motion, and
    # the common z motion only by the spread of ∂q_i/∂z ∈ [cos tilt, 1].
    d_dev = math.sqrt(8.0 / 3.0) * (move_a + LEG_SLOP) + math.sqrt(3.0) * 0.5 * hz * (
        1.0 - math.cos(min(tilt, 0.5 * math.pi))
    )
    r = rho * INV_SQRT_3_2
    dr = d_dev * INV_SQRT_3_2
    r_lo = r - dr - ROUND_R
    r_hi = r + dr + ROUND_R
    if rho - d_dev >= RHO_C:
        g3 = 3.0 * math.atan2((d2 - d3) * INV_SQRT_2, SQRT_3_2 * d1)
        cos_bounds(g3, 3.0 * math.asin(min(1.0, d_dev / rho)), cb)
        c_lo = max(cb[0] - ROUND_C, -1.0)
        c_hi = min(cb[1] + ROUND_C, 1.0)
    else:
        c_lo = -1.0
        c_hi = 1.0
    # w = c/(1 + √(1 − c²)) is monotone in c, so w at c's ends bounds the w of every c
    # between; widened by the check's rounding of w (ROUND_W).
    v_lo = max((_warped(c_lo) - ROUND_W + 1.0) * ct[CT_INVDC], 0.0)
    v_hi = min((_warped(c_hi) + ROUND_W + 1.0) * ct[CT_INVDC], ct[CT_NC])
    return rect_rejected(ct, u_lo, u_hi, v_lo, v_hi, r_lo, r_hi)


@kernel(cache=True, error_model="numpy")
def settle_cell(p, geo, ct, z, th, ps, hz, ht, hp, wk, wk2, m, cb, pieces, tb):  # type: ignore[no-untyped-def]
    """1 when every pose of the cell meets every Table 1 limit and the box, 2 when the check
    rejects the legs of every pose of the cell, 0 when neither is proven. The rejection is
    tried first where the check rejects the centre's legs, and not at all where it accepts
    them (it cannot hold there); each test is sound alone, so the order only saves time."""
    a = geo[G_A]
    e = geo[G_E]
    l_back = geo[G_L]
    t_sup = min(th + ht, 0.5 * math.pi)
    sin_t = math.sin(t_sup)
    cos_t = math.cos(t_sup)
    half = math.sin(0.5 * t_sup)
    d_theta_o = 0.5 * a * sin_t
    d_psi_o = a * (1.0 - cos_t)
    move_a = (d_theta_o + a) * ht + (d_psi_o + 4.0 * a * half) * hp
    eps_a = hz + move_a
    eps_s = hz + (d_theta_o + l_back) * ht + (d_psi_o + l_back * sin_t) * hp
    eps_p = hz + (d_theta_o + e) * ht + (d_psi_o + e * sin_t) * hp
    phi_r = ht + 2.0 * half * hp
    st = math.sin(th)
    u = st * math.cos(ps)
    v = st * math.sin(ps)
    legs_into(p, z, u, v, wk)
    if certified_eval(ct, wk[WK_Q], wk[WK_Q + 1], wk[WK_Q + 2], pieces) != 1:
        if _rejected(p, geo, ct, z, th, ps, hz, ht, hp, wk, wk2, cb, move_a, eps_a, half,
                     d_theta_o, d_psi_o):  # fmt: skip
            return 2
    margins_into(p, z, u, v, wk, m)
    eps_o = hz + d_theta_o * ht + d_psi_o * hp
    if _feasible(p, geo, wk, m, z, u, v, hz, ht, hp, move_a, eps_a, eps_s, eps_p, eps_o, phi_r,
                 sin_t, half, th, ps, wk2, tb, cos_t):  # fmt: skip
        return 1
    return 0


@kernel(cache=True, parallel=True, error_model="numpy")
def settle_cells(p, geo, ct, cells, hw, code):  # type: ignore[no-untyped-def]
    """:func:`settle_cell` of every cell (N, 3) with half-widths hw (N, 3) into code (N,)."""
    n = cells.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    for b in prange(n_blocks):
        wk = np.empty(N_WORK)
        wk2 = np.empty(N_WORK)
        m = np.empty(N_MARGINS)
        cb = np.empty(2)
        pieces = np.empty(N_PIECES)
        tb = np.empty(6)
        for k in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            code[k] = settle_cell(
                p, geo, ct, cells[k, 0], cells[k, 1], cells[k, 2],
                hw[k, 0], hw[k, 1], hw[k, 2], wk, wk2, m, cb, pieces, tb,
            )  # fmt: skip
