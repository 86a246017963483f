"""Compiled kernel of the exact check: FK by Newton, then every margin, one sample at a time.

This module is written in the *core subset* of Python (see
:mod:`powerhead.limits.controller.core`): scalar float and int arithmetic, ``math`` functions,
fixed-size arrays, ``if`` and ``for i in range(n)``, no tuples, no allocation inside a function.
numba compiles it for Python (the guard's one sample per servo cycle, and a parallel loop over
samples on both cores), and the controller code generator translates the very same functions
into C99 and IEC 61131-3 Structured Text, with the head's parameter vector ``p`` as a constant
table. So the check that runs in Python, in the C core and in the LinuxCNC module is one source.

The FK is :mod:`powerhead.kinematics.fk_kernel`'s Newton iteration; the margins follow
:mod:`powerhead.constraints.margins` (m and rad), and the tests compare them with the numpy
reference on random samples.

The decision alone (:func:`exact_decide`) needs no trigonometry: every angle row is an
equivalent comparison of the same vectors (|α| ≤ α_max ⇔ |sin α| ≤ sin α_max; |β| ≤ β_max ⇔
|w·r| ≤ tan β_max·(w·n); θ_min ≤ θ_i ≤ θ_max ⇔ tan θ_min·l_z ≤ l_h ≤ tan θ_max·l_z with
l_z > 0, since the limits lie in [−90°, 90°]; δ ≥ δ_min ⇔ δ² ≥ δ_min²), and the legs' stroke is
tested on the measured legs before any FK. It agrees with the margins' signs wherever no margin
is within rounding (1e-12) of zero.

The work array ``wk`` and the FK result ``x`` are those of the FK kernel.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.fk_kernel import (
    FK_MAX_ITER,
    FK_TOLERANCE,
    N_FK,
    N_GEOMETRY,
    N_WORK,
    PG_A,
    PG_B,
    PG_E,
    PG_L,
    PG_RX,
    PG_RY,
    WK_J,
    WK_LX,
    WK_LY,
    WK_LZ,
    WK_Q,
    XS_U,
    XS_V,
    XS_Z,
    fk_block,
    fk_lane,
    fk_params,
    fk_solve,
    fk_solve_from,
    jacobian_into,
    legs_into,
)
from powerhead.kinematics.leg_formula import leg_xy, leg_z, tilt_x, tilt_y
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: The kernel's margins: the 22 Table 1 rows and the 3 box rows.
N_MARGINS = 25
#: Its output vector: the margins, then the FK pose (z_platform, u, v).
N_OUT = N_MARGINS + 3
# Parameter vector layout.
_QMIN, _QMAX, _THMIN, _THMAX, _AMAX, _BMAX, _DMIN, _ZMAX = 10, 11, 12, 13, 14, 15, 16, 17
_BZMIN, _BZMAX, _BTH, _SINWM, _TOL = 18, 19, 20, 21, 22
# Constants of the trig-free decision.
_TTHMIN, _TTHMAX, _SAMAX, _TBMAX, _DMIN2, _SBTH = 23, 24, 25, 26, 27, 28
#: Which head the vector describes: 0 the drawing (this vector alone), 1 a head as built (this
#: vector, then the joints: :func:`~powerhead.limits.checks.as_built_kernel.as_built_params`).
P_KIND = 29
N_PARAMS = 30


def kernel_params(head: Head, box: OperatingBox, theta_wm: float) -> FloatArray:
    """The parameter vector of a head, box and working-mode θ bound (rad)."""
    lim = head.limits
    p = np.zeros(N_PARAMS)
    p[:N_GEOMETRY] = fk_params(head)
    p[_QMIN], p[_QMAX] = lim.q_min, lim.q_max
    p[_THMIN], p[_THMAX] = lim.theta_i_min, lim.theta_i_max
    p[_AMAX], p[_BMAX], p[_DMIN], p[_ZMAX] = (
        lim.alpha_max,
        lim.beta_max,
        lim.delta_min,
        lim.z_tool_max,
    )
    p[_BZMIN] = -np.inf if box.z_min is None else box.z_min
    p[_BZMAX] = np.inf if box.z_max is None else box.z_max
    p[_BTH] = np.inf if box.theta_max is None else box.theta_max
    p[_SINWM] = min(1.0, math.sin(theta_wm))
    p[_TOL] = FK_TOLERANCE
    p[_TTHMIN], p[_TTHMAX] = math.tan(lim.theta_i_min), math.tan(lim.theta_i_max)
    p[_SAMAX] = math.sin(lim.alpha_max)
    p[_TBMAX] = math.tan(lim.beta_max)
    p[_DMIN2] = lim.delta_min * lim.delta_min
    # The box's θ ≤ θ_max as s = sin θ ≤ sin θ_max (θ_max < 90°); 2 when there is no bound.
    p[_SBTH] = 2.0 if box.theta_max is None else math.sin(box.theta_max)
    p[P_KIND] = 0.0
    return p


@kernel(cache=True, inline="always", error_model="numpy")
def seg_dist2(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):  # type: ignore[no-untyped-def]
    """Squared distance (m²) between the segments p0-p1 and q0-q1."""
    d1x = p1x - p0x
    d1y = p1y - p0y
    d1z = p1z - p0z
    d2x = q1x - q0x
    d2y = q1y - q0y
    d2z = q1z - q0z
    rx = p0x - q0x
    ry = p0y - q0y
    rz = p0z - q0z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = 0.0
    if denom > 1e-14 * a * e:
        s = (b * f - c * e) / denom
        s = _clamp01(s)
    t = (b * s + f) / e
    if t < 0.0:
        s = _clamp01(-c / a)
    elif t > 1.0:
        s = _clamp01((b - c) / a)
    t = _clamp01(t)
    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    return dx * dx + dy * dy + dz * dz


@kernel(cache=True, inline="always", error_model="numpy")
def _clamp01(x):  # type: ignore[no-untyped-def]
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@kernel(cache=True, error_model="numpy")
def margins_into(p, z, u, v, wk, out):  # type: ignore[no-untyped-def]
    """The 22 Table 1 margins and 3 box margins (m or rad) of the pose (z, u, v), whose legs
    ``legs_into`` left in wk, into out[0..24]; returns 1."""
    b = p[PG_B]
    e = p[PG_E]
    l_back = p[PG_L]
    a = p[PG_A]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    ox = a * k * u * v
    oy = 0.5 * a * k * (u * u - v * v)
    sx = ox - l_back * v
    sy = oy + l_back * u
    sz = z - l_back * c
    px = ox + e * v
    py = oy - e * u
    pz = z + e * c
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        d = u * rx + v * ry
        g = u * ry - v * rx
        lx = wk[WK_LX + i]
        ly = wk[WK_LY + i]
        lz = wk[WK_LZ + i]
        q = wk[WK_Q + i]
        theta_i = math.atan2(lx * rx + ly * ry, lz)
        inv_q = 1.0 / q
        nx = lx * inv_q
        ny = ly * inv_q
        nz = lz * inv_q
        w_dot_t = nx * (-c * ry - k * u * g) + ny * (c * rx - k * v * g) + nz * d
        w_dot_r = nx * (c * rx + k * u * d) + ny * (c * ry + k * v * d) + nz * g
        w_dot_n = nx * v - ny * u + nz * c
        if w_dot_t > 1.0:
            w_dot_t = 1.0
        if w_dot_t < -1.0:
            w_dot_t = -1.0
        alpha_i = math.asin(w_dot_t)
        beta_i = math.atan2(w_dot_r, w_dot_n)
        bx = b * rx
        by = b * ry
        delta = math.sqrt(seg_dist2(sx, sy, sz, px, py, pz, bx, by, 0.0, bx + lx, by + ly, lz))
        out[i] = q - p[_QMIN]
        out[3 + i] = p[_QMAX] - q
        out[6 + i] = theta_i - p[_THMIN]
        out[9 + i] = p[_THMAX] - theta_i
        out[12 + i] = p[_AMAX] - abs(alpha_i)
        out[15 + i] = p[_BMAX] - abs(beta_i)
        out[18 + i] = delta - p[_DMIN]
    out[21] = p[_ZMAX] - (z + e * c)
    out[22] = z - p[_BZMIN]
    out[23] = p[_BZMAX] - z
    out[24] = math.inf
    if p[_BTH] < math.inf:  # no θ bound: inf − θ is inf, without the arctangent
        s = math.sqrt(u * u + v * v)
        cc = 1.0 - s * s
        if cc < 0.0:
            cc = 0.0
        out[24] = p[_BTH] - math.atan2(s, math.sqrt(cc))
    return 1


@kernel(cache=True, error_model="numpy")
def exact_eval(p, q1, q2, q3, wk, x, out):  # type: ignore[no-untyped-def]
    """The exact check of one sample with its margins: 1 inside, 0 outside, -1 when the FK
    did not converge (out[0..24] NaN then). out[25..27] get the FK pose (z, u, v)."""
    ok = fk_solve(p, q1, q2, q3, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x)
    out[N_MARGINS] = x[XS_Z]
    out[N_MARGINS + 1] = x[XS_U]
    out[N_MARGINS + 2] = x[XS_V]
    if ok == 0:
        for j in range(N_MARGINS):
            out[j] = math.nan
        return -1
    margins_into(p, x[XS_Z], x[XS_U], x[XS_V], wk, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return 0
    return 1


@kernel(cache=True, error_model="numpy")
def exact_eval_from(p, q1, q2, q3, z, u, v, wk, x, out):  # type: ignore[no-untyped-def]
    """:func:`exact_eval` with the FK started from the pose (z, u, v) (a sample just solved
    whose legs differ from these by a probe step or a braking distance)."""
    ok = fk_solve_from(p, q1, q2, q3, z, u, v, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x)
    out[N_MARGINS] = x[XS_Z]
    out[N_MARGINS + 1] = x[XS_U]
    out[N_MARGINS + 2] = x[XS_V]
    if ok == 0:
        for j in range(N_MARGINS):
            out[j] = math.nan
        return -1
    margins_into(p, x[XS_Z], x[XS_U], x[XS_V], wk, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return 0
    return 1


@kernel(cache=True, error_model="numpy")
def exact_directions(p, margins, h, wk, m):  # type: ignore[no-untyped-def]
    """Direction bits of a sample that the exact check judged (margins[0..27]: its 25 margins
    and its FK pose z, u, v; wk: its work array), for probe steps of h (m) on each leg: bit 2i
    when leg i+1 may lengthen, bit 2i+1 when it may shorten. A step is free when, to first
    order, it keeps every margin >= 0 or raises the smallest one: each margin's gradient in
    the legs is its gradient in the pose (forward differences, 1e-7) times the inverse of the
    FK Jacobian ∂q/∂(z, u, v) at the pose. Margins that are not finite (an unbounded box) are
    left out. Returns 0 when the Jacobian is singular."""
    z = margins[N_MARGINS]
    u = margins[N_MARGINS + 1]
    v = margins[N_MARGINS + 2]
    legs_into(p, z, u, v, wk)
    jacobian_into(p, u, v, wk)
    # J = ∂q_i/∂x_j = (L_i·∂L_i/∂x_j) / q_i, then its inverse by cofactors.
    ja = wk[WK_J] / wk[WK_Q]
    jb = wk[WK_J + 1] / wk[WK_Q]
    jc = wk[WK_J + 2] / wk[WK_Q]
    jd = wk[WK_J + 3] / wk[WK_Q + 1]
    je = wk[WK_J + 4] / wk[WK_Q + 1]
    jf = wk[WK_J + 5] / wk[WK_Q + 1]
    jg = wk[WK_J + 6] / wk[WK_Q + 2]
    jh = wk[WK_J + 7] / wk[WK_Q + 2]
    ji = wk[WK_J + 8] / wk[WK_Q + 2]
    det = ja * (je * ji - jf * jh) - jb * (jd * ji - jf * jg) + jc * (jd * jh - je * jg)
    if not (det != 0.0 and math.isfinite(det)):
        return 0
    inv = 1.0 / det
    # k[j][i] = (J^-1)[j][i]: ∂x_j/∂q_i.
    k00 = (je * ji - jf * jh) * inv
    k01 = (jc * jh - jb * ji) * inv
    k02 = (jb * jf - jc * je) * inv
    k10 = (jf * jg - jd * ji) * inv
    k11 = (ja * ji - jc * jg) * inv
    k12 = (jc * jd - ja * jf) * inv
    k20 = (jd * jh - je * jg) * inv
    k21 = (jb * jg - ja * jh) * inv
    k22 = (ja * je - jb * jd) * inv
    eps = 1e-7
    # m rows: margins at z + eps, u + eps, v + eps.
    legs_into(p, z + eps, u, v, wk)
    margins_into(p, z + eps, u, v, wk, m)
    for j in range(N_MARGINS):
        m[N_OUT + j] = m[j]
    legs_into(p, z, u + eps, v, wk)
    margins_into(p, z, u + eps, v, wk, m)
    for j in range(N_MARGINS):
        m[N_OUT + N_MARGINS + j] = m[j]
    legs_into(p, z, u, v + eps, wk)
    margins_into(p, z, u, v + eps, wk, m)
    # Each margin's gradient in the legs, in place of its three pose rows.
    for j in range(N_MARGINS):
        m0 = margins[j]
        if math.isfinite(m0):
            gz = (m[N_OUT + j] - m0) / eps
            gu = (m[N_OUT + N_MARGINS + j] - m0) / eps
            gv = (m[j] - m0) / eps
            m[N_OUT + j] = gz * k00 + gu * k10 + gv * k20
            m[N_OUT + N_MARGINS + j] = gz * k01 + gu * k11 + gv * k21
            m[j] = gz * k02 + gu * k12 + gv * k22
    return direction_bits(margins, m, h)


@kernel(cache=True, error_model="numpy")
def direction_bits(margins, m, h):  # type: ignore[no-untyped-def]
    """The direction bits of a sample's margins[0..24], given each margin's gradient in the
    legs (m⁻¹ or rad/m) for leg 1 at m[N_OUT + j], leg 2 at m[N_OUT + N_MARGINS + j] and leg 3
    at m[j]: bit 2i when a step of h (m) lengthening leg i+1 keeps, to first order, every
    finite margin >= 0 or raises the smallest one; bit 2i+1 for shortening."""
    smallest = margins[0]
    for j in range(1, N_MARGINS):
        if margins[j] < smallest:
            smallest = margins[j]
    bits = 0
    bit = 1
    for i in range(3):
        for sgn in range(2):
            step = h
            if sgn == 1:
                step = -h
            low = math.inf
            for j in range(N_MARGINS):
                m0 = margins[j]
                if math.isfinite(m0):
                    gq = m[j]
                    if i == 0:
                        gq = m[N_OUT + j]
                    elif i == 1:
                        gq = m[N_OUT + N_MARGINS + j]
                    moved = m0 + step * gq
                    if moved < low:
                        low = moved
            if low >= 0.0 or low > smallest:
                bits = bits + bit
            bit = bit * 2
    return bits


@kernel(cache=True, error_model="numpy")
def exact_decide(p, q1, q2, q3, wk, x):  # type: ignore[no-untyped-def]
    """The exact check's decision alone, without trigonometry: 1 inside, 0 outside (NaN,
    outside the stroke, FK not converging, or any limit broken)."""
    if stroke_ok(p, q1, q2, q3) == 0:
        return 0
    if fk_solve(p, q1, q2, q3, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x) == 0:
        return 0
    return decide_pose(p, wk, x)


@kernel(cache=True, error_model="numpy")
def exact_decide_from(p, q1, q2, q3, z, u, v, wk, x):  # type: ignore[no-untyped-def]
    """:func:`exact_decide` with the FK started from the pose (z, u, v): the guard's test of
    its braking point, whose legs are near those of the sample just solved."""
    if stroke_ok(p, q1, q2, q3) == 0:
        return 0
    if fk_solve_from(p, q1, q2, q3, z, u, v, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x) == 0:
        return 0
    return decide_pose(p, wk, x)


@kernel(cache=True, inline="always", error_model="numpy")
def stroke_ok(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """1 when every measured leg lies in the stroke (m), else 0 (NaN: 0)."""
    qmin = p[_QMIN]
    qmax = p[_QMAX]
    if not (qmin <= q1 and q1 <= qmax and qmin <= q2 and q2 <= qmax):
        return 0
    if not (qmin <= q3 and q3 <= qmax):
        return 0
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def decide_pose(p, wk, x):  # type: ignore[no-untyped-def]
    """1 when the converged FK pose in x (legs in wk) meets every limit, else 0."""
    qmin = p[_QMIN]
    qmax = p[_QMAX]
    z = x[XS_Z]
    u = x[XS_U]
    v = x[XS_V]
    e = p[PG_E]
    c = math.sqrt(1.0 - u * u - v * v)
    if not z + e * c <= p[_ZMAX]:
        return 0
    if not (p[_BZMIN] <= z and z <= p[_BZMAX]):
        return 0
    if not math.sqrt(u * u + v * v) <= p[_SBTH]:
        return 0
    a = p[PG_A]
    b = p[PG_B]
    l_back = p[PG_L]
    k = 1.0 / (1.0 + c)
    ox = a * k * u * v
    oy = 0.5 * a * k * (u * u - v * v)
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        lx = wk[WK_LX + i]
        ly = wk[WK_LY + i]
        lz = wk[WK_LZ + i]
        q = wk[WK_Q + i]
        if not (qmin <= q and q <= qmax):
            return 0
        lh = lx * rx + ly * ry
        if not lz > 0.0:
            return 0
        if not (p[_TTHMIN] * lz <= lh and lh <= p[_TTHMAX] * lz):
            return 0
        d = u * rx + v * ry
        g = u * ry - v * rx
        inv_q = 1.0 / q
        nx = lx * inv_q
        ny = ly * inv_q
        nz = lz * inv_q
        w_dot_t = nx * (-c * ry - k * u * g) + ny * (c * rx - k * v * g) + nz * d
        if not abs(w_dot_t) <= p[_SAMAX]:
            return 0
        w_dot_r = nx * (c * rx + k * u * d) + ny * (c * ry + k * v * d) + nz * g
        w_dot_n = nx * v - ny * u + nz * c
        if not abs(w_dot_r) <= p[_TBMAX] * w_dot_n:
            return 0
        bx = b * rx
        by = b * ry
        d2 = seg_dist2(
            ox - l_back * v,
            oy + l_back * u,
            z - l_back * c,
            ox + e * v,
            oy - e * u,
            z + e * c,
            bx,
            by,
            0.0,
            bx + lx,
            by + ly,
            lz,
        )
        if not d2 >= p[_DMIN2]:
            return 0
    return 1


# -- numba entry points for Python (not part of the controller core) --------------------------

#: Samples per block in the parallel loops.
_BLOCK = 256


@kernel(cache=True, error_model="numpy")
def decide_block(p, st, xs, m, out):  # type: ignore[no-untyped-def]
    """:func:`fk_finish` and :func:`decide_pose` of the m lanes of a block whose FK converged
    (status 1), on the FK results xs (N_FK, m): out[j] = 1 inside, 0 outside (and 0 for every
    other status). The same arithmetic as the scalar functions (the legs of
    :func:`legs_into`, the limits, :func:`seg_dist2`), written without branches so that the
    compiler runs several lanes per vector instruction; the tests hold it to them."""
    a, b, e, l_back = p[PG_A], p[PG_B], p[PG_E], p[PG_L]
    qmin, qmax, zmax = p[_QMIN], p[_QMAX], p[_ZMAX]
    bzmin, bzmax, sbth, sinwm = p[_BZMIN], p[_BZMAX], p[_SBTH], p[_SINWM]
    tthmin, tthmax, samax, tbmax, dmin2 = p[_TTHMIN], p[_TTHMAX], p[_SAMAX], p[_TBMAX], p[_DMIN2]
    for j in range(m):
        z = xs[XS_Z, j]
        u = xs[XS_U, j]
        v = xs[XS_V, j]
        sabs = math.sqrt(u * u + v * v)
        ok = (st[j] == 1) & (z > 0.0) & (sabs < sinwm)
        c = math.sqrt(1.0 - u * u - v * v)
        k = 1.0 / (1.0 + c)
        ok = ok & (z + e * c <= zmax) & (bzmin <= z) & (z <= bzmax) & (sabs <= sbth)
        ox = a * k * u * v
        oy = 0.5 * a * k * (u * u - v * v)
        s0x = ox - l_back * v
        s0y = oy + l_back * u
        s0z = z - l_back * c
        d1x = (ox + e * v) - s0x
        d1y = (oy - e * u) - s0y
        d1z = (z + e * c) - s0z
        aa = d1x * d1x + d1y * d1y + d1z * d1z
        for i in range(3):  # fully unrolled by the compiler (a constant trip count)
            rx = p[PG_RX + i]
            ry = p[PG_RY + i]
            d = u * rx + v * ry
            lx = leg_xy(a, b, rx, c, k, tilt_x(rx, ry, u, v))
            ly = leg_xy(a, b, ry, c, k, tilt_y(rx, ry, u, v))
            lz = leg_z(a, rx, ry, z, u, v)
            q = math.sqrt(lx * lx + ly * ly + lz * lz)
            lh = lx * rx + ly * ry
            ok = ok & (qmin <= q) & (q <= qmax) & (lz > 0.0)
            ok = ok & (tthmin * lz <= lh) & (lh <= tthmax * lz)
            g = u * ry - v * rx
            inv_q = 1.0 / q
            nx = lx * inv_q
            ny = ly * inv_q
            nz = lz * inv_q
            w_dot_t = nx * (-c * ry - k * u * g) + ny * (c * rx - k * v * g) + nz * d
            w_dot_r = nx * (c * rx + k * u * d) + ny * (c * ry + k * v * d) + nz * g
            w_dot_n = nx * v - ny * u + nz * c
            ok = ok & (abs(w_dot_t) <= samax) & (abs(w_dot_r) <= tbmax * w_dot_n)
            bx = b * rx
            by = b * ry
            # seg_dist2(S, P, B_i, B_i + L_i), its arithmetic without branches
            e2x = (bx + lx) - bx
            e2y = (by + ly) - by
            e2z = lz - 0.0
            gx = s0x - bx
            gy = s0y - by
            gz = s0z - 0.0
            ee = e2x * e2x + e2y * e2y + e2z * e2z
            ff = e2x * gx + e2y * gy + e2z * gz
            cc = d1x * gx + d1y * gy + d1z * gz
            bb = d1x * e2x + d1y * e2y + d1z * e2z
            denom = aa * ee - bb * bb
            s1 = (bb * ff - cc * ee) / denom
            s1 = 0.0 if s1 < 0.0 else (1.0 if s1 > 1.0 else s1)
            s1 = s1 if denom > 1e-14 * aa * ee else 0.0
            t1 = (bb * s1 + ff) / ee
            sa = -cc / aa
            sa = 0.0 if sa < 0.0 else (1.0 if sa > 1.0 else sa)
            sb = (bb - cc) / aa
            sb = 0.0 if sb < 0.0 else (1.0 if sb > 1.0 else sb)
            s1 = sa if t1 < 0.0 else (sb if t1 > 1.0 else s1)
            t1 = 0.0 if t1 < 0.0 else (1.0 if t1 > 1.0 else t1)
            dx = gx + s1 * d1x - t1 * e2x
            dy = gy + s1 * d1y - t1 * e2y
            dz = gz + s1 * d1z - t1 * e2z
            ok = ok & (dx * dx + dy * dy + dz * dz >= dmin2)
        out[j] = 1 if ok else 0


@kernel(cache=True, parallel=True, error_model="numpy")
def exact_batch(p, q, inside):  # type: ignore[no-untyped-def]
    """Decisions of N samples (N, 3) into ``inside`` (N,), in parallel: :func:`exact_decide`'s,
    with the stroke test and the Newton iterations of a block of samples run in lockstep
    (:func:`~powerhead.kinematics.fk_kernel.fk_block`, bit for bit the same FK), the limits of
    the converged poses likewise (:func:`decide_block`), and the scalar functions for the
    rare lane whose iterations ran out."""
    n = q.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    tol = p[_TOL]
    for blk in prange(blocks):
        lo = blk * _BLOCK
        hi = min(n, lo + _BLOCK)
        st = np.empty(hi - lo, dtype=np.int64)
        xs = np.empty((N_FK, hi - lo))
        ok = np.empty(hi - lo, dtype=np.int64)
        wk = np.empty(N_WORK)
        x = np.empty(N_FK)
        fk_block(p, q, lo, hi, tol, FK_MAX_ITER, p[_QMIN], p[_QMAX], st, xs)
        decide_block(p, st, xs, hi - lo, ok)
        for k in range(lo, hi):
            j = k - lo
            if st[j] == 0:  # the iterations ran out: the final pose may still have converged
                done = fk_lane(p, q, k, j, tol, p[_SINWM], st, xs, wk, x) == 1
                inside[k] = done and decide_pose(p, wk, x) == 1
            else:
                inside[k] = ok[j] == 1


@kernel(cache=True, parallel=True, error_model="numpy")
def exact_batch_scalar(p, q, inside):  # type: ignore[no-untyped-def]
    """:func:`exact_decide` sample by sample: the reference the tests hold :func:`exact_batch`
    to, decision for decision."""
    for k in prange(q.shape[0]):
        wk = np.empty(N_WORK)
        x = np.empty(N_FK)
        inside[k] = exact_decide(p, q[k, 0], q[k, 1], q[k, 2], wk, x) == 1


@kernel(cache=True, error_model="numpy")
def exact_judge(p, q1, q2, q3, q, h, first, converged, inside, smallest):  # type: ignore[no-untyped-def]
    """:func:`exact_eval` of (q1, q2, q3) into ``first``; then for a few samples q (N, 3),
    serially, with the FK started from that sample's pose when it converged: whether the FK
    converged, the decision and the smallest of the 25 margins (the first kept where they
    tie; NaN when not converged). Returns the sample's status (1 inside, 0 outside, -1 not
    converged) and, when h > 0 and it converged, its direction bits times 4
    (:func:`exact_directions` with probe steps of h m): status + 4·bits."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    out = np.empty(N_OUT)
    status = exact_eval(p, q1, q2, q3, wk, x, first)
    z = first[N_MARGINS]
    u = first[N_MARGINS + 1]
    v = first[N_MARGINS + 2]
    for k in range(q.shape[0]):
        if status >= 0:
            r = exact_eval_from(p, q[k, 0], q[k, 1], q[k, 2], z, u, v, wk, x, out)
        else:
            r = exact_eval(p, q[k, 0], q[k, 1], q[k, 2], wk, x, out)
        converged[k] = r >= 0
        inside[k] = r == 1
        best = out[0]
        for j in range(1, N_MARGINS):
            if out[j] < best:
                best = out[j]
        smallest[k] = best
    bits = 0
    if status >= 0 and h > 0.0:
        scratch = np.empty(N_OUT + 2 * N_MARGINS)
        bits = exact_directions(p, first, h, wk, scratch)
    return status + 4 * bits
