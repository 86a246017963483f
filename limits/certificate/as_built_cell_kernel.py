"""The certificate's cell test for a head as built, compiled: is a box of readings proven
inside, proven outside, or open?

A cell is the cube |ρ_i − ρ_c,i| ≤ h (m) of the legs' readings. The head as built has no
closed forms: its pose at the readings solves six equations (the three revolute planes
n_i·L_i = 0 and the three lengths |L_i| − (ρ_i + offset_i) = 0, L_i = P + R·d_i − B_i), which
the exact check solves by Newton (:mod:`powerhead.limits.checks.as_built_kernel`). The cell
test encloses that solution over the whole cell and then bounds every margin over the
enclosure (:mod:`powerhead.limits.certificate.as_built_proof` cuts the readings into cells):

1. **The centre.** The exact check's own forward kinematics (:func:`ab_fk`) solves the centre's
   pose (P_c, R_c) and :func:`ab_margins_into` its 25 margins. A centre that does not converge
   in the working mode leaves the cell open.
2. **The enclosure (Krawczyk).** Poses near the centre are O = O_c + δ (O the spherical joints'
   centre), R = exp([ω]×)·R_c, in the scaled unknown v = (δ, c·ω) (m; c the joints' largest
   distance from O). With J_c the Jacobian of the six equations at v = 0 and Y ≈ J_c⁻¹, the map
   T(v) = v − Y·F(v, ρ) takes the ball |v| ≤ ε into itself and contracts it for every ρ of the
   cell when |Y·F(0, ρ_c)| + h·Σ_j|Y_:,3+j| + κ(ε)·ε ≤ ε, with
   κ(ε) = ‖I − Y·J_c‖_F + Σ_k |Y_:,k|·sup|J_k,:(v) − J_k,:(0)|; the readings enter the length
   rows alone and linearly, so F(0, ρ) − F(0, ρ_c) = −Δρ on them. Then each reading of the cell
   has exactly one pose in the ball, and it lies within r = |Y·F(0, ρ_c)| + κ(ε)·ε of the linear
   prediction Y_:,3:6·Δρ. A plane row n_iᵀ[I, −[a_i]×J_l(ω)/c] moves by at most
   |a_i|(1.5θ + θ²/6)/c over the ball (|exp(ω)a − a| ≤ θ|a|, ‖J_l(ω)‖ ≤ 1,
   ‖J_l(ω) − I‖ ≤ θ/2 + θ²/6, θ = |ω| ≤ ε/c), a length row e_iᵀ[...] by that plus
   |Δe_i|·sqrt(1 + |a_i|²/c²), with |Δe_i| ≤ 2·sin(asin(|ΔL_i|/|L_i|)/2), the chord of the most
   the unit vector can turn.
3. **The margins.** A point fixed to the platform at a (from O, static frame at the centre)
   moves along a unit vector d by at most h·Σ_j|d·(M_a·Y)_:,3+j| + ‖M_a‖·r + |a|(θ²/2 + θ³/6),
   M_a = [I, −[a]×/c] (and normal to d, or in all, likewise with the projection); the platform
   turns by at most θ = (h·Σ_j|Y_3:6,3+j| + r)/c. From these:
   - a leg's length moves by h exactly (its reading does);
   - its revolute angle by atan(s/(|L_i,plane| − |ΔL_i|)), s the leg end's move along n_i × e_i
     (the angle of a vector in its plane turns with its move along the plane's normal to it);
   - α_i by atan(s⊥/(|L_i| − |ΔL_i|)) + θ (s⊥ the move normal to e_i);
   - β_i, the angle of (e·R r_i, e·R n), by asin((|Δe_i| + √2·θ)/|(e·R r_i, e·R n)|), that length being cos α_i;
   - δ_i: with n the unit vector between the segments' closest points at the centre,
     n·(X_spindle(t) − X_leg(u)) bounds the distance below for every t, u; after the move it is
     affine in (t, u), so its least value over the segments is at one of the four end pairs,
     each bounded by that pair's move along n (the leg's base is fixed; the spindle's ends and
     the leg's end move with the platform, so a pair of them moves by the platform's turn alone);
     the larger of that and δ_c less the ends' largest moves is δ_i's bound;
   - z_tool and the box's heights by their points' moves along ez, the box's tilt and the
     working mode's by θ, a leg's height above its base (the working mode) by its end's move.

A cell whose margins all stay >= :data:`TAU` (and whose working mode holds) is proven inside
(code 1): every reading of it has a pose in the enclosure (the one continued from the centre's,
which the exact check solves), and that pose meets every limit in the working mode. That the
exact check's Newton, started from the drawing's closed form at that reading, converges to that
pose is not part of the proof (the benchmark's 10⁶ poses found no reading where it did not). A
cell with one margin below
−TAU all over (with the enclosure proven) is proven outside (code 2). Else it is open (0), and
the proof splits it. Rounding: every bound is a few operations of magnitude ≤ 1 m or rad, so
its rounding is below 1e-14, far inside TAU (1e-8), which also covers the exact check's
Newton tolerance (its pose solves the equations to 1e-12 m).
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.fk_kernel import N_FK
from powerhead.limits.checks.as_built_kernel import (
    AB_AMAX,
    AB_B,
    AB_BTH,
    AB_DMIN,
    AB_E,
    AB_L,
    AB_N,
    AB_OFF,
    AB_OUT,
    AB_SINWM,
    AB_Z0,
    N_AB_STATE,
    S_L,
    S_P,
    S_RD,
    S_W,
    ab_fk,
    ab_margins_into,
)
from powerhead.limits.checks.exact_kernel import N_MARGINS

#: A cell is inside when every margin stays at least this far inside (m or rad), outside when
#: one stays this far outside: far above the bounds' rounding and the exact check's Newton
#: tolerance (1e-12 m).
TAU = 1e-8
#: The cell codes.
OPEN, INSIDE, OUTSIDE = 0, 1, 2
#: Krawczyk tries: the ball's radius starts at 1.25 times the first-order guess and doubles.
_TRIES = 5
#: Per cell, the diagnostics: the smallest margin's lower bound over the cell (m or rad; −inf
#: when the enclosure failed), its row (25: the working mode; −1 no enclosure, :data:`NO_POSE`
#: the centre has no pose), the enclosure radius ε (m), the centre's smallest margin (m or rad;
#: NaN without a pose).
N_DIAG = 4
NO_POSE = -2.0


@kernel(cache=True, error_model="numpy")
def _invert6(a, y):  # type: ignore[no-untyped-def]
    """y = a⁻¹ (6×6, Gauss-Jordan with partial pivoting; a is overwritten): 1, or 0 when a is
    singular."""
    for i in range(6):
        for j in range(6):
            y[i, j] = 0.0
        y[i, i] = 1.0
    for col in range(6):
        piv = col
        big = abs(a[col, col])
        for row in range(col + 1, 6):
            if abs(a[row, col]) > big:
                big = abs(a[row, col])
                piv = row
        if not big > 1e-300:
            return 0
        if piv != col:
            for m in range(6):
                t = a[col, m]
                a[col, m] = a[piv, m]
                a[piv, m] = t
                t = y[col, m]
                y[col, m] = y[piv, m]
                y[piv, m] = t
        inv = 1.0 / a[col, col]
        for m in range(6):
            a[col, m] = a[col, m] * inv
            y[col, m] = y[col, m] * inv
        for row in range(6):
            if row != col:
                f = a[row, col]
                if f != 0.0:
                    for m in range(6):
                        a[row, m] = a[row, m] - f * a[col, m]
                        y[row, m] = y[row, m] - f * y[col, m]
    return 1


@kernel(cache=True, error_model="numpy")
def _point_move_dir(y, ax, ay, az, c, h, r, theta, dx, dy, dz, perp, trans=1):  # type: ignore[no-untyped-def]
    """The most a point fixed to the platform at a (m, from O, static frame) moves over the
    cell (m) along the unit vector d (perp = 0), normal to it (perp = 1) or in all (perp = 2,
    d unused): the linear part h·Σ_j|d·(M_a·Y)_:,3+j| (or the projection's, or the whole
    vector's norm), M_a = [I, −[a]×/c], plus ‖M_a‖·r for the rest of the enclosure and
    |a|·(θ²/2 + θ³/6) for exp([ω]×)a − a − ω×a. With trans = 0, the move of a vector a fixed to
    the platform (M_a = [0, −[a]×/c]: the platform's turn alone)."""
    lin = 0.0
    for j in range(3):
        col = 3 + j
        wx = y[3, col] / c
        wy = y[4, col] / c
        wz = y[5, col] / c
        mx = trans * y[0, col] + wy * az - wz * ay
        my = trans * y[1, col] + wz * ax - wx * az
        mz = trans * y[2, col] + wx * ay - wy * ax
        along = mx * dx + my * dy + mz * dz
        if perp == 0:
            lin = lin + abs(along)
        elif perp == 2:
            lin = lin + math.sqrt(mx * mx + my * my + mz * mz)
        else:
            px = mx - along * dx
            py = my - along * dy
            pz = mz - along * dz
            lin = lin + math.sqrt(px * px + py * py + pz * pz)
    na = math.sqrt(ax * ax + ay * ay + az * az)
    gain = math.sqrt(trans + na * na / (c * c))
    return h * lin + gain * r + na * theta * theta * (0.5 + theta / 6.0)


@kernel(cache=True, error_model="numpy")
def _turn_bound(move_normal, move, radius):  # type: ignore[no-untyped-def]
    """The most the direction of a vector of length ``radius`` turns when it moves by at most
    ``move``, of which at most ``move_normal`` normal to it (or, for a turn within a plane
    that holds it, along the plane's normal to it): atan(move_normal / (radius − move)), or inf
    when move ≥ radius."""
    if not (move < radius):
        return math.inf
    return math.atan(move_normal / (radius - move))


@kernel(cache=True, error_model="numpy")
def _separation(sx, sy, sz, px, py, pz, bx, by, bz, ax, ay, az, nrm):  # type: ignore[no-untyped-def]
    """The unit vector n from the closest point of B–A to that of S–P (clamped parameters)
    into nrm: 1, or 0 when the segments meet. Any unit n gives a sound bound (the caller
    bounds n·(x − y) over the segments by their end pairs); the closest points' makes it
    tight."""
    d1x = px - sx
    d1y = py - sy
    d1z = pz - sz
    d2x = ax - bx
    d2y = ay - by
    d2z = az - bz
    rx = sx - bx
    ry = sy - by
    rz = sz - bz
    aa = d1x * d1x + d1y * d1y + d1z * d1z
    ee = d2x * d2x + d2y * d2y + d2z * d2z
    ff = d2x * rx + d2y * ry + d2z * rz
    cc = d1x * rx + d1y * ry + d1z * rz
    bb = d1x * d2x + d1y * d2y + d1z * d2z
    den = aa * ee - bb * bb
    t = 0.0
    if den > 1e-300:
        t = (bb * ff - cc * ee) / den
    t = min(1.0, max(0.0, t))
    u = (bb * t + ff) / ee
    if u < 0.0:
        u = 0.0
        t = min(1.0, max(0.0, -cc / aa))
    elif u > 1.0:
        u = 1.0
        t = min(1.0, max(0.0, (bb - cc) / aa))
    gx = sx + t * d1x - (bx + u * d2x)
    gy = sy + t * d1y - (by + u * d2y)
    gz = sz + t * d1z - (bz + u * d2z)
    gn = math.sqrt(gx * gx + gy * gy + gz * gz)
    if not gn > 0.0:
        return 0
    nrm[0] = gx / gn
    nrm[1] = gy / gn
    nrm[2] = gz / gn
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def _fold(acc, low, high, row):  # type: ignore[no-untyped-def]
    """Fold one row's bounds over the cell into acc: acc[0] the smallest lower bound and acc[1]
    its row, acc[2] the largest upper bound below −TAU (−inf while none is)."""
    if low < acc[0]:
        acc[0] = low
        acc[1] = row
    if high < -TAU and high > acc[2]:
        acc[2] = high
    return 1


@kernel(cache=True, error_model="numpy")
def _asin_bound(move, radius):  # type: ignore[no-untyped-def]
    """The most the direction of a vector of length ``radius`` turns when it moves by
    ``move``: asin(move/radius), or inf when move ≥ radius."""
    if not (move < radius):
        return math.inf
    return math.asin(move / radius)


@kernel(cache=True, error_model="numpy")
def ab_cell(p, c, rho, h, jc, a, y, x, s, m, nrm, fold, diag):  # type: ignore[no-untyped-def]
    """The code (:data:`OPEN`, :data:`INSIDE`, :data:`OUTSIDE`) of the cell of readings
    |ρ − rho| ≤ h (m) of the head as built ``p`` (:func:`~powerhead.limits.checks.
    as_built_kernel.as_built_params`), the unknowns scaled by the length ``c`` (m); jc, a, y
    are 6×6 scratch, x, s, m the kernels' vectors, nrm and fold (3,) scratch, diag (N_DIAG,)
    the diagnostics."""
    diag[0] = -math.inf
    diag[1] = -1.0
    diag[2] = math.nan
    diag[3] = math.nan
    q1 = rho[0] + p[AB_OFF]
    q2 = rho[1] + p[AB_OFF + 1]
    q3 = rho[2] + p[AB_OFF + 2]
    if not (q1 > h and q2 > h and q3 > h and math.isfinite(q1 + q2 + q3 + h)):
        return OPEN
    if ab_fk(p, q1, q2, q3, x, s) == 0:
        diag[1] = NO_POSE
        return OPEN
    ab_margins_into(p, s, m)
    smallest = math.inf
    for j in range(N_MARGINS):
        if m[j] < smallest:
            smallest = m[j]
    diag[3] = smallest
    # The platform's centre O (the spherical joints' mean), from the tool point P; the
    # unknowns are O's move δ and c·ω, the joints' offsets a_i from O.
    ox = (s[S_RD] + s[S_RD + 3] + s[S_RD + 6]) / 3.0
    oy = (s[S_RD + 1] + s[S_RD + 4] + s[S_RD + 7]) / 3.0
    oz = (s[S_RD + 2] + s[S_RD + 5] + s[S_RD + 8]) / 3.0
    # The Jacobian at the centre, in v = (δ, c·ω), and the residuals.
    f0 = 0.0
    for i in range(3):
        lx = s[S_L + 3 * i]
        ly = s[S_L + 3 * i + 1]
        lz = s[S_L + 3 * i + 2]
        rx = s[S_RD + 3 * i] - ox
        ry = s[S_RD + 3 * i + 1] - oy
        rz = s[S_RD + 3 * i + 2] - oz
        nx = p[AB_N + 3 * i]
        ny = p[AB_N + 3 * i + 1]
        nz = p[AB_N + 3 * i + 2]
        ln = math.sqrt(lx * lx + ly * ly + lz * lz)
        ex = lx / ln
        ey = ly / ln
        ez = lz / ln
        jc[i, 0] = nx
        jc[i, 1] = ny
        jc[i, 2] = nz
        jc[i, 3] = (ry * nz - rz * ny) / c
        jc[i, 4] = (rz * nx - rx * nz) / c
        jc[i, 5] = (rx * ny - ry * nx) / c
        jc[3 + i, 0] = ex
        jc[3 + i, 1] = ey
        jc[3 + i, 2] = ez
        jc[3 + i, 3] = (ry * ez - rz * ey) / c
        jc[3 + i, 4] = (rz * ex - rx * ez) / c
        jc[3 + i, 5] = (rx * ey - ry * ex) / c
        q = q1
        if i == 1:
            q = q2
        elif i == 2:
            q = q3
        fp = lx * nx + ly * ny + lz * nz
        fl = ln - q
        f0 = f0 + fp * fp + fl * fl
    f0 = math.sqrt(f0)  # |F(0, ρ_c)|, m
    for i in range(6):
        for j in range(6):
            a[i, j] = jc[i, j]
    if _invert6(a, y) == 0:
        return OPEN
    # ‖I − Y·J_c‖_F, ‖Y‖_F, ‖Y‖₂-bound on F, and the columns of the length rows.
    c0 = 0.0
    yf = 0.0
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                acc = acc + y[i, k] * jc[k, j]
            if i == j:
                acc = acc - 1.0
            c0 = c0 + acc * acc
            yf = yf + y[i, j] * y[i, j]
    c0 = math.sqrt(c0)
    yf = math.sqrt(yf)
    a0 = yf * f0 + 1e-15
    # |Y_:,k|, for ‖Y·ΔJ‖₂ ≤ Σ_k |Y_:,k|·|ΔJ_k,:|.
    ycol = np.empty(6)
    for k in range(6):
        acc = 0.0
        for i in range(6):
            acc = acc + y[i, k] * y[i, k]
        ycol[k] = math.sqrt(acc)
    lin = 0.0
    for j in range(3):
        col = 0.0
        for i in range(6):
            col = col + y[i, 3 + j] * y[i, 3 + j]
        lin = lin + math.sqrt(col)
    lin = h * lin
    if not c0 < 0.5:
        return OPEN
    eps = 1.25 * (a0 + lin) / (1.0 - c0)
    kappa = math.inf
    for _ in range(_TRIES):
        theta = eps / c
        djf = 0.0
        ok = 1
        for i in range(3):
            dx = s[S_RD + 3 * i] - ox
            dy = s[S_RD + 3 * i + 1] - oy
            dz = s[S_RD + 3 * i + 2] - oz
            nd = math.sqrt(dx * dx + dy * dy + dz * dz)
            lx = s[S_L + 3 * i]
            ly = s[S_L + 3 * i + 1]
            lz = s[S_L + 3 * i + 2]
            ln = math.sqrt(lx * lx + ly * ly + lz * lz)
            dplane = nd * (1.5 * theta + theta * theta / 6.0) / c
            lam = eps + nd * theta
            if not lam < 0.5 * ln:
                ok = 0
            de = 2.0 * math.sin(0.5 * math.asin(lam / ln))  # the chord of e's turn
            dlen = de * math.sqrt(1.0 + nd * nd / (c * c)) + dplane
            djf = djf + ycol[i] * dplane + ycol[3 + i] * dlen
        kappa = c0 + djf
        if ok == 1 and kappa < 1.0 and a0 + lin + kappa * eps <= eps * (1.0 - 1e-12):
            break
        kappa = math.inf
        eps = 2.0 * eps
    if not kappa < 1.0:
        return OPEN
    r = a0 + kappa * eps
    diag[2] = eps
    # The turn of the platform over the cell.
    rot = 0.0
    for j in range(3):
        col = 3 + j
        rot = rot + math.sqrt(y[3, col] ** 2 + y[4, col] ** 2 + y[5, col] ** 2)
    theta = (h * rot + r) / c
    if theta > eps / c:
        theta = eps / c
    wx = s[S_W]
    wy = s[S_W + 1]
    wz = s[S_W + 2]
    move_p = _point_move_dir(y, -ox, -oy, -oz, c, h, r, theta, 0.0, 0.0, 0.0, 2)
    back = p[AB_E] + p[AB_L]
    move_s = _point_move_dir(
        y, -ox - back * wx, -oy - back * wy, -oz - back * wz, c, h, r, theta, 0.0, 0.0, 0.0, 2
    )
    e = p[AB_E]
    # Heights: the points' moves along ez alone.
    rise_p = _point_move_dir(y, -ox, -oy, -oz, c, h, r, theta, 0.0, 0.0, 1.0, 0)
    rise_zp = _point_move_dir(
        y, -ox - e * wx, -oy - e * wy, -oz - e * wz, c, h, r, theta, 0.0, 0.0, 1.0, 0
    )
    spindle = move_p
    if move_s > spindle:
        spindle = move_s
    fold[0] = math.inf
    fold[1] = -1.0
    fold[2] = -math.inf
    for i in range(3):
        ax = s[S_RD + 3 * i] - ox
        ay = s[S_RD + 3 * i + 1] - oy
        az = s[S_RD + 3 * i + 2] - oz
        move_a = _point_move_dir(y, ax, ay, az, c, h, r, theta, 0.0, 0.0, 0.0, 2)
        lx = s[S_L + 3 * i]
        ly = s[S_L + 3 * i + 1]
        lz = s[S_L + 3 * i + 2]
        ln = math.sqrt(lx * lx + ly * ly + lz * lz)
        lo_ = lx * p[AB_OUT + 3 * i] + ly * p[AB_OUT + 3 * i + 1] + lz * p[AB_OUT + 3 * i + 2]
        lz0 = lx * p[AB_Z0 + 3 * i] + ly * p[AB_Z0 + 3 * i + 1] + lz * p[AB_Z0 + 3 * i + 2]
        ex = lx / ln
        ey = ly / ln
        ez = lz / ln
        # θ_i turns with the leg's move along n_i × e_i (in its plane, normal to it).
        nx = p[AB_N + 3 * i]
        ny = p[AB_N + 3 * i + 1]
        nz = p[AB_N + 3 * i + 2]
        tx = ny * ez - nz * ey
        ty = nz * ex - nx * ez
        tz = nx * ey - ny * ex
        tn = math.sqrt(tx * tx + ty * ty + tz * tz)
        side = _point_move_dir(y, ax, ay, az, c, h, r, theta, tx / tn, ty / tn, tz / tn, 0)
        normal = _point_move_dir(y, ax, ay, az, c, h, r, theta, ex, ey, ez, 1)
        turn_plane = _turn_bound(side, move_a, math.sqrt(lo_ * lo_ + lz0 * lz0))
        turn = _turn_bound(normal, move_a, ln)
        # β_i's vector (e·R r_i, e·R n) is e's part normal to R t_i (R r_i, R t_i, R n are
        # orthonormal), of length cos α_i, and |α_i| = α_max − its margin.
        turn_beta = _asin_bound(2.0 * math.sin(0.5 * min(turn, 3.0)) + math.sqrt(2.0) * theta,
                                math.cos(p[AB_AMAX] - m[12 + i]))  # fmt: skip
        if turn == math.inf:
            turn_beta = math.inf
        # δ_i along the segments' separating direction n: the spindle's ends and the leg's
        # end (its base is fixed) move along n by at most these.
        px = s[S_P]
        py = s[S_P + 1]
        pz = s[S_P + 2]
        bx = p[AB_B + 3 * i]
        by = p[AB_B + 3 * i + 1]
        bz = p[AB_B + 3 * i + 2]
        found = _separation(px - back * wx, py - back * wy, pz - back * wz, px, py, pz, bx, by,
                            bz, bx + lx, by + ly, bz + lz, nrm)  # fmt: skip
        # n·(X_spindle(t) − X_leg(u)) after the move is affine in (t, u): its least value
        # over the segments is at one of the four end pairs, each bounded by its own move.
        sep_low = -math.inf
        if found == 1:
            n0 = nrm[0]
            n1 = nrm[1]
            n2 = nrm[2]
            sep_low = math.inf
            for js in range(2):
                # the spindle's end: S (js = 0) or P, as offsets from O
                ex_ = -ox - back * wx
                ey_ = -oy - back * wy
                ez_ = -oz - back * wz
                if js == 1:
                    ex_ = -ox
                    ey_ = -oy
                    ez_ = -oz
                xs = (px - back * wx) * n0 + (py - back * wy) * n1 + (pz - back * wz) * n2
                if js == 1:
                    xs = px * n0 + py * n1 + pz * n2
                for jl in range(2):
                    if jl == 0:  # the leg's base, fixed
                        gap = xs - (bx * n0 + by * n1 + bz * n2)
                        mv = _point_move_dir(y, ex_, ey_, ez_, c, h, r, theta, n0, n1, n2, 0, 1)
                    else:  # the leg's end A, on the platform too
                        gap = xs - ((bx + lx) * n0 + (by + ly) * n1 + (bz + lz) * n2)
                        mv = _point_move_dir(y, ex_ - ax, ey_ - ay, ez_ - az, c, h, r, theta,
                                             n0, n1, n2, 0, 0)  # fmt: skip
                    if gap - mv < sep_low:
                        sep_low = gap - mv
        for k in range(7):
            idx = 3 * k + i
            change = h
            if k == 2 or k == 3:
                change = turn_plane
            elif k == 4:
                change = turn + theta
            elif k == 5:
                change = turn_beta
            elif k == 6:
                idx = 18 + i
                change = spindle + move_a
            lb = m[idx] - change
            if k == 6 and sep_low - p[AB_DMIN] > lb:
                lb = sep_low - p[AB_DMIN]
            _fold(fold, lb, m[idx] + change, idx)
        # The working mode: the leg below the base.
        _fold(fold, lz - move_a, math.inf, N_MARGINS)
    for k in range(4):
        idx = 21 + k
        change = rise_p
        if k == 1 or k == 2:
            change = rise_zp
        elif k == 3:
            change = theta
            if not p[AB_BTH] < math.inf:
                continue
        _fold(fold, m[idx] - change, m[idx] + change, idx)
    # The working mode: the tool axis within its tilt (the kernel's sin bound) and down.
    tilt = math.atan2(math.sqrt(wx * wx + wy * wy), wz)
    lb = math.asin(p[AB_SINWM]) - tilt - theta
    if p[AB_SINWM] >= 1.0:
        lb = 0.5 * math.pi - tilt - theta
    _fold(fold, lb, math.inf, N_MARGINS)
    diag[0] = fold[0]
    diag[1] = fold[1]
    if fold[0] >= TAU:
        return INSIDE
    if fold[2] > -math.inf:
        return OUTSIDE
    return OPEN


@kernel(cache=True, parallel=True, error_model="numpy")
def ab_cells(p, c, rho, h, codes, diag):  # type: ignore[no-untyped-def]
    """:func:`ab_cell` of the cells centred at ``rho`` (N, 3), half-width h (m), on every
    core: codes (N,) int8, diag (N, N_DIAG)."""
    n = rho.shape[0]
    for k in prange(n):
        jc = np.empty((6, 6))
        a = np.empty((6, 6))
        y = np.empty((6, 6))
        x = np.empty(N_FK)
        s = np.empty(N_AB_STATE)
        m = np.empty(N_MARGINS)
        d = np.empty(N_DIAG)
        nrm = np.empty(3)
        fold = np.empty(3)
        codes[k] = ab_cell(p, c, rho[k], h, jc, a, y, x, s, m, nrm, fold, d)
        for j in range(N_DIAG):
            diag[k, j] = d[j]
