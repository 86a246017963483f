"""Compiled kernel of the exact check: FK by Newton, then every margin, one sample at a time.

This module is written in the *core subset* of Python (see
:mod:`powerhead.limits.controller.core`): scalar float and int arithmetic, ``math`` functions,
fixed-size arrays, ``if`` and ``for i in range(n)``, no tuples, no allocation inside a function.
numba compiles it for Python (the guard's one sample per servo cycle, and a parallel loop over
samples on both cores), and the controller code generator translates the very same functions
into C99 and IEC 61131-3 Structured Text, with the head's parameter vector ``p`` folded into
literals. So the check that runs in Python, in the C core and in the LinuxCNC module is one
source.

It follows the numpy implementation (:mod:`powerhead.kinematics.forward`,
:mod:`powerhead.constraints.margins`) step for step: the same closed-form start, the same Newton
steps and tilt pull-back, the same convergence test (every leg within ``tol``, in m, in the
working mode), the same margins (m and rad). The tests compare the two on random samples.

The decision alone (:func:`exact_decide`) needs no trigonometry: every angle row is an
equivalent comparison of the same vectors (|α| ≤ α_max ⇔ |sin α| ≤ sin α_max; |β| ≤ β_max ⇔
|w·r| ≤ tan β_max·(w·n); θ_min ≤ θ_i ≤ θ_max ⇔ tan θ_min·l_z ≤ l_h ≤ tan θ_max·l_z with
l_z > 0, since the limits lie in [−90°, 90°]; δ ≥ δ_min ⇔ δ² ≥ δ_min²), and the legs' stroke is
tested on the measured legs before any FK. It agrees with the margins' signs wherever no margin
is within rounding (1e-12) of zero.

Work array ``wk`` (:data:`N_WORK` doubles): the legs q_i (0..2), their vectors l_x, l_y, l_z
(3..11), the Jacobian ∂q_i/∂(z, u, v) row by row (12..20), c = cos θ and k = 1/(1 + c) of the pose
(21, 22), and one spare (23).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from powerhead.kinematics.forward import FK_MAX_ITER, FK_TOLERANCE, MAX_TILT
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: The kernel's margins: the 22 Table 1 rows and the 3 box rows.
N_MARGINS = 25
#: Its output vector: the margins, then the FK pose (z_platform, u, v).
N_OUT = N_MARGINS + 3
#: Doubles in a work array.
N_WORK = 24
#: Doubles in the FK result vector: z, u, v, residual (m), iterations.
N_FK = 5
# Parameter vector layout.
_A, _B, _E, _L = 0, 1, 2, 3
_RX, _RY = 4, 7  # cos φ_i, sin φ_i (3 each)
_QMIN, _QMAX, _THMIN, _THMAX, _AMAX, _BMAX, _DMIN, _ZMAX = 10, 11, 12, 13, 14, 15, 16, 17
_BZMIN, _BZMAX, _BTH, _SINWM, _TOL = 18, 19, 20, 21, 22
# Constants of the trig-free decision.
_TTHMIN, _TTHMAX, _SAMAX, _TBMAX, _DMIN2, _SBTH = 23, 24, 25, 26, 27, 28
N_PARAMS = 29
# Work array layout.
_WQ, _WLX, _WLY, _WLZ, _WJ, _WC, _WK = 0, 3, 6, 9, 12, 21, 22
# FK result layout.
_XZ, _XU, _XV, _XRES, _XIT = 0, 1, 2, 3, 4


def kernel_params(head: Head, box: OperatingBox, theta_wm: float) -> FloatArray:
    """The parameter vector of a head, box and working-mode θ bound (rad)."""
    lim = head.limits
    p = np.zeros(N_PARAMS)
    p[_A], p[_B], p[_E], p[_L] = head.a, head.b, head.e, head.l
    p[_RX : _RX + 3] = np.cos(head.phi)
    p[_RY : _RY + 3] = np.sin(head.phi)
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
    return p


@njit(cache=True, inline="always")
def legs_into(p, z, u, v, wk):  # type: ignore[no-untyped-def]
    """Leg lengths (m) and leg vectors of the pose (z, u, v) into wk; returns 1."""
    a = p[_A]
    b = p[_B]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    for i in range(3):
        rx = p[_RX + i]
        ry = p[_RY + i]
        d = u * rx + v * ry
        lx = a * (k * (u * (v + d)) + c * rx) - b * rx
        ly = a * (k * (0.5 * (u * u - v * v) + v * d) + c * ry) - b * ry
        lz = z + a * (u * ry - v * rx)
        wk[_WQ + i] = math.sqrt(lx * lx + ly * ly + lz * lz)
        wk[_WLX + i] = lx
        wk[_WLY + i] = ly
        wk[_WLZ + i] = lz
    wk[_WC] = c
    wk[_WK] = k
    return 1


@njit(cache=True, inline="always")
def jacobian_into(p, u, v, wk):  # type: ignore[no-untyped-def]
    """∂q_i/∂(z, u, v) at the pose whose legs ``legs_into`` left in wk, into wk; returns 1."""
    a = p[_A]
    c = wk[_WC]
    k = wk[_WK]
    inv_c = 1.0 / c
    dc_u = -u * inv_c
    dc_v = -v * inv_c
    kk = k * k * inv_c
    dk_u = kk * u
    dk_v = kk * v
    for i in range(3):
        rx = p[_RX + i]
        ry = p[_RY + i]
        d = u * rx + v * ry
        px = u * (v + d)
        py = 0.5 * (u * u - v * v) + v * d
        lx = wk[_WLX + i]
        ly = wk[_WLY + i]
        lz = wk[_WLZ + i]
        dlx_u = a * (dk_u * px + k * (v + d + u * rx) + dc_u * rx)
        dlx_v = a * (dk_v * px + k * u * (1.0 + ry) + dc_v * rx)
        dly_u = a * (dk_u * py + k * (u + v * rx) + dc_u * ry)
        dly_v = a * (dk_v * py + k * (d - v + v * ry) + dc_v * ry)
        inv_q = 1.0 / wk[_WQ + i]
        wk[_WJ + 3 * i] = lz * inv_q
        wk[_WJ + 3 * i + 1] = (lx * dlx_u + ly * dly_u + lz * a * ry) * inv_q
        wk[_WJ + 3 * i + 2] = (lx * dlx_v + ly * dly_v - lz * a * rx) * inv_q
    return 1


@njit(cache=True, inline="always")
def _max3(a, b, c):  # type: ignore[no-untyped-def]
    m = a
    if b > m:
        m = b
    if c > m:
        m = c
    return m


@njit(cache=True, inline="always")
def fk_start(p, q1, q2, q3, x):  # type: ignore[no-untyped-def]
    """Closed-form start of the FK into x (z, u, v; residual inf, 0 iterations); returns 0,
    or -1 when a leg is NaN, infinite or not > 0 (m)."""
    x[_XZ] = math.nan
    x[_XU] = math.nan
    x[_XV] = math.nan
    x[_XRES] = math.inf
    x[_XIT] = 0.0
    if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0):
        return -1
    if not math.isfinite(q1 + q2 + q3):
        return -1
    mean = (q1 + q2 + q3) / 3.0
    scale = 2.0 / (3.0 * p[_A])
    su = (q1 - mean) * p[_RY] + (q2 - mean) * p[_RY + 1] + (q3 - mean) * p[_RY + 2]
    sv = (q1 - mean) * p[_RX] + (q2 - mean) * p[_RX + 1] + (q3 - mean) * p[_RX + 2]
    u = scale * su
    v = -(scale * sv)
    s = math.sqrt(u * u + v * v)
    if s > 0.9:
        f = 0.9 / s
        u = u * f
        v = v * f
    ab = p[_A] - p[_B]
    z2 = mean * mean - ab * ab
    if z2 < 1e-6:
        z2 = 1e-6
    x[_XZ] = math.sqrt(z2)
    x[_XU] = u
    x[_XV] = v
    return 0


@njit(cache=True, inline="always")
def fk_step(p, q1, q2, q3, tol, wk, x):  # type: ignore[no-untyped-def]
    """One Newton iteration from the pose in x: the legs there (into wk) and their residual
    (into x); 1 when it is within ``tol`` (m), -1 when the iteration broke down (non-finite,
    singular), else 0 after moving x by the Newton step (with the tilt pull-back)."""
    z = x[_XZ]
    u = x[_XU]
    v = x[_XV]
    legs_into(p, z, u, v, wk)
    res = _max3(abs(wk[_WQ] - q1), abs(wk[_WQ + 1] - q2), abs(wk[_WQ + 2] - q3))
    x[_XRES] = res
    if not math.isfinite(res):
        x[_XRES] = math.inf
        return -1
    if res <= tol:
        return 1
    jacobian_into(p, u, v, wk)
    r0 = wk[_WQ] - q1
    r1 = wk[_WQ + 1] - q2
    r2 = wk[_WQ + 2] - q3
    ja = wk[_WJ]
    jb = wk[_WJ + 1]
    jc = wk[_WJ + 2]
    jd = wk[_WJ + 3]
    je = wk[_WJ + 4]
    jf = wk[_WJ + 5]
    jg = wk[_WJ + 6]
    jh = wk[_WJ + 7]
    ji = wk[_WJ + 8]
    co0 = je * ji - jf * jh
    co1 = jf * jg - jd * ji
    co2 = jd * jh - je * jg
    det = ja * co0 + jb * co1 + jc * co2
    if det == 0.0:
        return -1
    inv = 1.0 / det
    x0 = (r0 * co0 + r1 * (jc * jh - jb * ji) + r2 * (jb * jf - jc * je)) * inv
    x1 = (r0 * co1 + r1 * (ja * ji - jc * jg) + r2 * (jc * jd - ja * jf)) * inv
    x2 = (r0 * co2 + r1 * (jb * jg - ja * jh) + r2 * (ja * je - jb * jd)) * inv
    zn = z - x0
    un = u - x1
    vn = v - x2
    s_new = math.sqrt(un * un + vn * vn)
    if not s_new < MAX_TILT:
        target = 0.5 * (math.sqrt(u * u + v * v) + MAX_TILT)
        shrink = target / s_new
        un = un * shrink
        vn = vn * shrink
    if not (math.isfinite(zn) and math.isfinite(un) and math.isfinite(vn)):
        return -1
    x[_XZ] = zn
    x[_XU] = un
    x[_XV] = vn
    x[_XIT] = x[_XIT] + 1.0
    return 0


@njit(cache=True, inline="always")
def fk_finish(p, q1, q2, q3, status, tol, sin_wm, wk, x):  # type: ignore[no-untyped-def]
    """Verdict of an FK whose iterations ended with ``status`` (that of the last
    :func:`fk_step`, 0 when the iterations ran out): 1 converged in the working mode (every
    leg within ``tol`` m, z > 0, |s| < ``sin_wm``), else 0. When the iterations ran out, the
    legs of the final pose and their residual are computed into wk and x first."""
    if status == -1:
        return 0
    if status == 0:
        legs_into(p, x[_XZ], x[_XU], x[_XV], wk)
        x[_XRES] = _max3(abs(wk[_WQ] - q1), abs(wk[_WQ + 1] - q2), abs(wk[_WQ + 2] - q3))
        if not x[_XRES] <= tol:
            return 0
    if not x[_XZ] > 0.0:
        return 0
    if not math.sqrt(x[_XU] * x[_XU] + x[_XV] * x[_XV]) < sin_wm:
        return 0
    return 1


@njit(cache=True)
def fk_solve(p, q1, q2, q3, tol, max_iter, sin_wm, wk, x):  # type: ignore[no-untyped-def]
    """Newton FK of legs (m): 1 when converged in the working mode (every leg within ``tol``
    m, z > 0, |s| < ``sin_wm``), else 0. x gets z, u, v, the residual (m, inf when it
    diverged) and the Newton steps taken; wk holds the legs and leg vectors of the final pose.
    At most ``max_iter`` steps: it never iterates without bound."""
    status = fk_start(p, q1, q2, q3, x)
    if status == 0:
        for _ in range(max_iter):
            status = fk_step(p, q1, q2, q3, tol, wk, x)
            if status != 0:
                break
    return fk_finish(p, q1, q2, q3, status, tol, sin_wm, wk, x)


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _clamp01(x):  # type: ignore[no-untyped-def]
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(cache=True)
def margins_into(p, z, u, v, wk, out):  # type: ignore[no-untyped-def]
    """The 22 Table 1 margins and 3 box margins (m or rad) of the pose (z, u, v), whose legs
    ``legs_into`` left in wk, into out[0..24]; returns 1."""
    b = p[_B]
    e = p[_E]
    l_back = p[_L]
    a = p[_A]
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
        rx = p[_RX + i]
        ry = p[_RY + i]
        d = u * rx + v * ry
        g = u * ry - v * rx
        lx = wk[_WLX + i]
        ly = wk[_WLY + i]
        lz = wk[_WLZ + i]
        q = wk[_WQ + i]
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
    s = math.sqrt(u * u + v * v)
    cc = 1.0 - s * s
    if cc < 0.0:
        cc = 0.0
    out[24] = p[_BTH] - math.atan2(s, math.sqrt(cc))
    return 1


@njit(cache=True)
def exact_eval(p, q1, q2, q3, wk, x, out):  # type: ignore[no-untyped-def]
    """The exact check of one sample with its margins: 1 inside, 0 outside, -1 when the FK
    did not converge (out[0..24] NaN then). out[25..27] get the FK pose (z, u, v)."""
    ok = fk_solve(p, q1, q2, q3, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x)
    out[N_MARGINS] = x[_XZ]
    out[N_MARGINS + 1] = x[_XU]
    out[N_MARGINS + 2] = x[_XV]
    if ok == 0:
        for j in range(N_MARGINS):
            out[j] = math.nan
        return -1
    margins_into(p, x[_XZ], x[_XU], x[_XV], wk, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return 0
    return 1


@njit(cache=True)
def exact_decide(p, q1, q2, q3, wk, x):  # type: ignore[no-untyped-def]
    """The exact check's decision alone, without trigonometry: 1 inside, 0 outside (NaN,
    outside the stroke, FK not converging, or any limit broken)."""
    if stroke_ok(p, q1, q2, q3) == 0:
        return 0
    if fk_solve(p, q1, q2, q3, p[_TOL], FK_MAX_ITER, p[_SINWM], wk, x) == 0:
        return 0
    return decide_pose(p, wk, x)


@njit(cache=True, inline="always")
def stroke_ok(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """1 when every measured leg lies in the stroke (m), else 0 (NaN: 0)."""
    qmin = p[_QMIN]
    qmax = p[_QMAX]
    if not (qmin <= q1 and q1 <= qmax and qmin <= q2 and q2 <= qmax):
        return 0
    if not (qmin <= q3 and q3 <= qmax):
        return 0
    return 1


@njit(cache=True, inline="always")
def decide_pose(p, wk, x):  # type: ignore[no-untyped-def]
    """1 when the converged FK pose in x (legs in wk) meets every limit, else 0."""
    qmin = p[_QMIN]
    qmax = p[_QMAX]
    z = x[_XZ]
    u = x[_XU]
    v = x[_XV]
    e = p[_E]
    c = math.sqrt(1.0 - u * u - v * v)
    if not z + e * c <= p[_ZMAX]:
        return 0
    if not (p[_BZMIN] <= z and z <= p[_BZMAX]):
        return 0
    if not math.sqrt(u * u + v * v) <= p[_SBTH]:
        return 0
    a = p[_A]
    b = p[_B]
    l_back = p[_L]
    k = 1.0 / (1.0 + c)
    ox = a * k * u * v
    oy = 0.5 * a * k * (u * u - v * v)
    for i in range(3):
        rx = p[_RX + i]
        ry = p[_RY + i]
        lx = wk[_WLX + i]
        ly = wk[_WLY + i]
        lz = wk[_WLZ + i]
        q = wk[_WQ + i]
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

#: Samples per work array in the parallel loops.
_BLOCK = 1024


@njit(cache=True)
def exact_one(p, q1, q2, q3, out):  # type: ignore[no-untyped-def]
    """(converged, inside) of one sample; margins in out[:25] (NaN when not converged) and
    the FK pose (z, u, v) in out[25:28]."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    r = exact_eval(p, q1, q2, q3, wk, x, out)
    return r >= 0, r == 1


@njit(cache=True, parallel=True)
def exact_batch(p, q, inside):  # type: ignore[no-untyped-def]
    """Decisions of N samples (N, 3) into ``inside`` (N,), in parallel (the trig-free path)."""
    n = q.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in prange(blocks):
        wk = np.empty(N_WORK)
        x = np.empty(N_FK)
        for k in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            inside[k] = exact_decide(p, q[k, 0], q[k, 1], q[k, 2], wk, x) == 1


@njit(cache=True, parallel=True)
def exact_margins_batch(p, q, out, status):  # type: ignore[no-untyped-def]
    """Margins (N, 28) and status (N,) (1 inside, 0 outside, -1 FK failed) of N samples."""
    n = q.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in prange(blocks):
        wk = np.empty(N_WORK)
        x = np.empty(N_FK)
        for k in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            status[k] = exact_eval(p, q[k, 0], q[k, 1], q[k, 2], wk, x, out[k])


@njit(cache=True, parallel=True)
def fk_batch(p, q, tol, max_iter, sin_wm, x, converged):  # type: ignore[no-untyped-def]
    """Newton FK of N samples (N, 3): x (N, 5) = z, u, v, residual, iterations; converged (N,)."""
    n = q.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in prange(blocks):
        wk = np.empty(N_WORK)
        for k in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            converged[k] = (
                fk_solve(p, q[k, 0], q[k, 1], q[k, 2], tol, max_iter, sin_wm, wk, x[k]) == 1
            )
