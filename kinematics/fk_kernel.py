"""Compiled forward kinematics: the Newton iteration of :mod:`.forward`, one sample at a time.

Written in the core subset of Python (see :mod:`powerhead.limits.controller.core`): numba
compiles it for Python (:func:`fk_batch` behind :func:`~powerhead.kinematics.forward.forward_kinematics`,
a parallel loop on both cores) and the controller code generator translates the same functions
into C99 and Structured Text. It follows the numpy iteration
(:func:`~powerhead.kinematics.forward.forward_kinematics_numpy`) step for step: the closed-form
start, the Newton steps with the tilt pull-back, the convergence test (every leg within ``tol``
m, z > 0, |s| < sin θ_max); the tests hold the two to the same verdicts and poses.

Parameter vector ``p`` (:func:`fk_params`; the exact check's extends it): a, b, e, l (m), then
cos φ_i and sin φ_i. Work array ``wk`` (:data:`N_WORK` doubles): the legs q_i (0..2), their
vectors l_x, l_y, l_z (3..11), the Jacobian ∂q_i/∂(z, u, v) row by row (12..20), c = cos θ and
k = 1/(1 + c) of the pose (21, 22), one spare (23). FK result ``x`` (:data:`N_FK`): z, u, v, the
residual (m) and the Newton steps taken.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.leg_formula import leg_xy, leg_z, tilt_x, tilt_y
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: Newton tolerance, tilt bound and step bound shared with the numpy iteration.
FK_TOLERANCE = 1e-12
MAX_TILT = 0.995
FK_MAX_ITER = 30
#: Doubles in a work array and in an FK result.
N_WORK = 24
N_FK = 5
#: Doubles of the geometry prefix of a parameter vector.
N_GEOMETRY = 10
PG_A, PG_B, PG_E, PG_L = 0, 1, 2, 3
PG_RX, PG_RY = 4, 7  # cos φ_i, sin φ_i (3 each)
WK_Q, WK_LX, WK_LY, WK_LZ, WK_J, WK_C, WK_K = 0, 3, 6, 9, 12, 21, 22
XS_Z, XS_U, XS_V, XS_RES, XS_IT = 0, 1, 2, 3, 4
#: Samples per lockstep block in the parallel loop.
_BLOCK = 256


def fk_params(head: Head) -> FloatArray:
    """The geometry of a head as the kernels' parameter vector (m, and cos/sin φ_i)."""
    p = np.zeros(N_GEOMETRY)
    p[PG_A], p[PG_B], p[PG_E], p[PG_L] = head.a, head.b, head.e, head.l
    p[PG_RX : PG_RX + 3] = np.cos(head.phi)
    p[PG_RY : PG_RY + 3] = np.sin(head.phi)
    return p


@kernel(cache=True, inline="always", error_model="numpy")
def legs_into(p, z, u, v, wk):  # type: ignore[no-untyped-def]
    """Leg lengths (m) and leg vectors of the pose (z, u, v) into wk; returns 1."""
    a = p[PG_A]
    b = p[PG_B]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        lx = leg_xy(a, b, rx, c, k, tilt_x(rx, ry, u, v))
        ly = leg_xy(a, b, ry, c, k, tilt_y(rx, ry, u, v))
        lz = leg_z(a, rx, ry, z, u, v)
        wk[WK_Q + i] = math.sqrt(lx * lx + ly * ly + lz * lz)
        wk[WK_LX + i] = lx
        wk[WK_LY + i] = ly
        wk[WK_LZ + i] = lz
    wk[WK_C] = c
    wk[WK_K] = k
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def legs2_into(p, z, u, v, wk):  # type: ignore[no-untyped-def]
    """Squared leg lengths (m²) and leg vectors of the pose (z, u, v) into wk; returns 1."""
    a = p[PG_A]
    b = p[PG_B]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        lx = leg_xy(a, b, rx, c, k, tilt_x(rx, ry, u, v))
        ly = leg_xy(a, b, ry, c, k, tilt_y(rx, ry, u, v))
        lz = leg_z(a, rx, ry, z, u, v)
        wk[WK_Q + i] = lx * lx + ly * ly + lz * lz
        wk[WK_LX + i] = lx
        wk[WK_LY + i] = ly
        wk[WK_LZ + i] = lz
    wk[WK_C] = c
    wk[WK_K] = k
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def jacobian_into(p, u, v, wk):  # type: ignore[no-untyped-def]
    """½·∂|L_i|²/∂(z, u, v) = L_i·∂L_i/∂(z, u, v) (m, m², m²) at the pose whose leg vectors
    ``legs2_into`` left in wk, into wk; returns 1."""
    a = p[PG_A]
    c = wk[WK_C]
    k = wk[WK_K]
    inv_c = 1.0 / c
    dc_u = -u * inv_c
    dc_v = -v * inv_c
    kk = k * k * inv_c
    dk_u = kk * u
    dk_v = kk * v
    for i in range(3):
        rx = p[PG_RX + i]
        ry = p[PG_RY + i]
        d = u * rx + v * ry
        px = tilt_x(rx, ry, u, v)
        py = tilt_y(rx, ry, u, v)
        lx = wk[WK_LX + i]
        ly = wk[WK_LY + i]
        lz = wk[WK_LZ + i]
        dlx_u = a * (dk_u * px + k * (v + d + u * rx) + dc_u * rx)
        dlx_v = a * (dk_v * px + k * u * (1.0 + ry) + dc_v * rx)
        dly_u = a * (dk_u * py + k * (u + v * rx) + dc_u * ry)
        dly_v = a * (dk_v * py + k * (d - v + v * ry) + dc_v * ry)
        wk[WK_J + 3 * i] = lz
        wk[WK_J + 3 * i + 1] = lx * dlx_u + ly * dly_u + lz * a * ry
        wk[WK_J + 3 * i + 2] = lx * dlx_v + ly * dly_v - lz * a * rx
    return 1


@kernel(cache=True, inline="always", error_model="numpy")
def _max3(a, b, c):  # type: ignore[no-untyped-def]
    m = a
    if b > m:
        m = b
    if c > m:
        m = c
    return m


@kernel(cache=True, inline="always", error_model="numpy")
def fk_start(p, q1, q2, q3, x):  # type: ignore[no-untyped-def]
    """Closed-form start of the FK into x (z, u, v; residual inf, 0 iterations); returns 0,
    or -1 when a leg is NaN, infinite or not > 0 (m)."""
    x[XS_Z] = math.nan
    x[XS_U] = math.nan
    x[XS_V] = math.nan
    x[XS_RES] = math.inf
    x[XS_IT] = 0.0
    if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0):
        return -1
    if not math.isfinite(q1 + q2 + q3):
        return -1
    mean = (q1 + q2 + q3) / 3.0
    scale = 2.0 / (3.0 * p[PG_A])
    su = (q1 - mean) * p[PG_RY] + (q2 - mean) * p[PG_RY + 1] + (q3 - mean) * p[PG_RY + 2]
    sv = (q1 - mean) * p[PG_RX] + (q2 - mean) * p[PG_RX + 1] + (q3 - mean) * p[PG_RX + 2]
    u = scale * su
    v = -(scale * sv)
    s = math.sqrt(u * u + v * v)
    if s > 0.9:
        f = 0.9 / s
        u = u * f
        v = v * f
    ab = p[PG_A] - p[PG_B]
    z2 = mean * mean - ab * ab
    if z2 < 1e-6:
        z2 = 1e-6
    x[XS_Z] = math.sqrt(z2)
    x[XS_U] = u
    x[XS_V] = v
    return 0


@kernel(cache=True, inline="always", error_model="numpy")
def fk_step(p, q1, q2, q3, tol, wk, x):  # type: ignore[no-untyped-def]
    """One Newton iteration from the pose in x on the squared equations |L_i(x)|² = q_i²:
    1 when every leg there is within ``tol`` (m) of its length (the legs into wk and the
    residual into x), -1 when the iteration broke down (non-finite, singular), else 0 after
    moving x by the Newton step (with the tilt pull-back). The legs' square roots are taken
    only where |L_i|² − q_i² ≤ 4·tol·q_i, without which no leg can be within ``tol``."""
    z = x[XS_Z]
    u = x[XS_U]
    v = x[XS_V]
    legs2_into(p, z, u, v, wk)
    d0 = wk[WK_Q] - q1 * q1
    d1 = wk[WK_Q + 1] - q2 * q2
    d2 = wk[WK_Q + 2] - q3 * q3
    if not math.isfinite(d0 + d1 + d2):
        return -1
    near = 4.0 * tol
    if abs(d0) <= near * q1 and abs(d1) <= near * q2 and abs(d2) <= near * q3:
        l0 = math.sqrt(wk[WK_Q])
        l1 = math.sqrt(wk[WK_Q + 1])
        l2 = math.sqrt(wk[WK_Q + 2])
        res = _max3(abs(l0 - q1), abs(l1 - q2), abs(l2 - q3))
        if res <= tol:
            wk[WK_Q] = l0
            wk[WK_Q + 1] = l1
            wk[WK_Q + 2] = l2
            x[XS_RES] = res
            return 1
    jacobian_into(p, u, v, wk)
    r0 = 0.5 * d0
    r1 = 0.5 * d1
    r2 = 0.5 * d2
    ja = wk[WK_J]
    jb = wk[WK_J + 1]
    jc = wk[WK_J + 2]
    jd = wk[WK_J + 3]
    je = wk[WK_J + 4]
    jf = wk[WK_J + 5]
    jg = wk[WK_J + 6]
    jh = wk[WK_J + 7]
    ji = wk[WK_J + 8]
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
    s2_new = un * un + vn * vn
    if not s2_new < MAX_TILT * MAX_TILT:
        target = 0.5 * (math.sqrt(u * u + v * v) + MAX_TILT)
        shrink = target / math.sqrt(s2_new)
        un = un * shrink
        vn = vn * shrink
    if not (math.isfinite(zn) and math.isfinite(un) and math.isfinite(vn)):
        return -1
    x[XS_Z] = zn
    x[XS_U] = un
    x[XS_V] = vn
    x[XS_IT] = x[XS_IT] + 1.0
    return 0


@kernel(cache=True, inline="always", error_model="numpy")
def fk_finish(p, q1, q2, q3, status, tol, sin_wm, wk, x):  # type: ignore[no-untyped-def]
    """Verdict of an FK whose iterations ended with ``status`` (that of the last
    :func:`fk_step`, 0 when the iterations ran out): 1 converged in the working mode (every
    leg within ``tol`` m, z > 0, |s| < ``sin_wm``), else 0. Unless it converged, the legs of
    the last pose and their residual (inf when not finite) are computed into wk and x."""
    if status != 1:
        legs_into(p, x[XS_Z], x[XS_U], x[XS_V], wk)
        res = _max3(abs(wk[WK_Q] - q1), abs(wk[WK_Q + 1] - q2), abs(wk[WK_Q + 2] - q3))
        if not math.isfinite(res):
            res = math.inf
        x[XS_RES] = res
        if status == -1:
            return 0
        if not res <= tol:
            return 0
    if not x[XS_Z] > 0.0:
        return 0
    if not math.sqrt(x[XS_U] * x[XS_U] + x[XS_V] * x[XS_V]) < sin_wm:
        return 0
    return 1


@kernel(cache=True, error_model="numpy")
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


@kernel(cache=True, error_model="numpy")
def fk_solve_from(p, q1, q2, q3, z, u, v, tol, max_iter, sin_wm, wk, x):  # type: ignore[no-untyped-def]
    """:func:`fk_solve` started from the pose (z, u, v) instead of the closed form: for legs
    close to those of a pose just solved (a probe, a braking point), Newton needs fewer steps.
    A NaN, infinite or non-positive leg is not solved (0)."""
    x[XS_Z] = z
    x[XS_U] = u
    x[XS_V] = v
    x[XS_RES] = math.inf
    x[XS_IT] = 0.0
    status = 0
    if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0 and math.isfinite(q1 + q2 + q3)):
        status = -1
    if status == 0:
        for _ in range(max_iter):
            status = fk_step(p, q1, q2, q3, tol, wk, x)
            if status != 0:
                break
    return fk_finish(p, q1, q2, q3, status, tol, sin_wm, wk, x)


# -- the batch form (numba only, not part of the controller core) ------------------------------


@kernel(cache=True, error_model="numpy")
def fk_block(p, q, lo, hi, tol, max_iter, qmin, qmax, st, xs):  # type: ignore[no-untyped-def]
    """The FK of samples lo..hi-1 of q, in lockstep: :func:`fk_start` and :func:`fk_step` with
    the same arithmetic, lane by lane, written without branches on lane-local arrays so that
    the compiler runs several samples per vector instruction. A lane outside [qmin, qmax] (m)
    on any leg is not solved (status -2). Per lane j = k − lo: st[j] the status
    :func:`fk_finish` takes; xs[:, j] the FK result (z, u, v, residual, steps). The tests hold
    it bit for bit to :func:`fk_solve`."""
    a = p[PG_A]
    b = p[PG_B]
    rx0, rx1, rx2 = p[PG_RX], p[PG_RX + 1], p[PG_RX + 2]
    ry0, ry1, ry2 = p[PG_RY], p[PG_RY + 1], p[PG_RY + 2]
    m = hi - lo
    mt2 = MAX_TILT * MAX_TILT
    near = 4.0 * tol
    Q1, Q2, Q3 = np.empty(m), np.empty(m), np.empty(m)
    Z, U, V, RES, IT = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    S = np.empty(m, dtype=np.int64)
    x = np.empty(N_FK)
    for j in range(m):
        q1, q2, q3 = q[lo + j, 0], q[lo + j, 1], q[lo + j, 2]
        Q1[j], Q2[j], Q3[j] = q1, q2, q3
        x[XS_Z] = math.nan
        x[XS_U] = math.nan
        x[XS_V] = math.nan
        x[XS_RES] = math.inf
        x[XS_IT] = 0.0
        status = -2
        if qmin <= q1 and q1 <= qmax and qmin <= q2 and q2 <= qmax:
            if qmin <= q3 and q3 <= qmax:
                status = fk_start(p, q1, q2, q3, x)
        S[j] = status
        Z[j], U[j], V[j], RES[j], IT[j] = x[XS_Z], x[XS_U], x[XS_V], x[XS_RES], x[XS_IT]
    for _ in range(max_iter):
        busy = 0
        for j in range(m):
            q1, q2, q3 = Q1[j], Q2[j], Q3[j]
            z, u, v = Z[j], U[j], V[j]
            c = math.sqrt(1.0 - u * u - v * v)
            k = 1.0 / (1.0 + c)
            lx0 = leg_xy(a, b, rx0, c, k, tilt_x(rx0, ry0, u, v))
            ly0 = leg_xy(a, b, ry0, c, k, tilt_y(rx0, ry0, u, v))
            lz0 = leg_z(a, rx0, ry0, z, u, v)
            lx1 = leg_xy(a, b, rx1, c, k, tilt_x(rx1, ry1, u, v))
            ly1 = leg_xy(a, b, ry1, c, k, tilt_y(rx1, ry1, u, v))
            lz1 = leg_z(a, rx1, ry1, z, u, v)
            lx2 = leg_xy(a, b, rx2, c, k, tilt_x(rx2, ry2, u, v))
            ly2 = leg_xy(a, b, ry2, c, k, tilt_y(rx2, ry2, u, v))
            lz2 = leg_z(a, rx2, ry2, z, u, v)
            l20 = lx0 * lx0 + ly0 * ly0 + lz0 * lz0
            l21 = lx1 * lx1 + ly1 * ly1 + lz1 * lz1
            l22 = lx2 * lx2 + ly2 * ly2 + lz2 * lz2
            d0 = l20 - q1 * q1
            d1 = l21 - q2 * q2
            d2 = l22 - q3 * q3
            dsum = d0 + d1 + d2
            fin = dsum - dsum == 0.0  # finite: isfinite without a call, for the vectoriser
            l0 = math.sqrt(l20)
            l1 = math.sqrt(l21)
            l2 = math.sqrt(l22)
            e0 = abs(l0 - q1)
            e1 = abs(l1 - q2)
            e2 = abs(l2 - q3)
            res = e1 if e1 > e0 else e0
            res = e2 if e2 > res else res
            close = (abs(d0) <= near * q1) & (abs(d1) <= near * q2) & (abs(d2) <= near * q3)
            conv = fin & close & (res <= tol)
            inv_c = 1.0 / c
            dc_u = -u * inv_c
            dc_v = -v * inv_c
            kk = k * k * inv_c
            dk_u = kk * u
            dk_v = kk * v
            d = u * rx0 + v * ry0
            px = tilt_x(rx0, ry0, u, v)
            py = tilt_y(rx0, ry0, u, v)
            dlx_u = a * (dk_u * px + k * (v + d + u * rx0) + dc_u * rx0)
            dlx_v = a * (dk_v * px + k * u * (1.0 + ry0) + dc_v * rx0)
            dly_u = a * (dk_u * py + k * (u + v * rx0) + dc_u * ry0)
            dly_v = a * (dk_v * py + k * (d - v + v * ry0) + dc_v * ry0)
            ja = lz0
            jb = lx0 * dlx_u + ly0 * dly_u + lz0 * a * ry0
            jc = lx0 * dlx_v + ly0 * dly_v - lz0 * a * rx0
            d = u * rx1 + v * ry1
            px = tilt_x(rx1, ry1, u, v)
            py = tilt_y(rx1, ry1, u, v)
            dlx_u = a * (dk_u * px + k * (v + d + u * rx1) + dc_u * rx1)
            dlx_v = a * (dk_v * px + k * u * (1.0 + ry1) + dc_v * rx1)
            dly_u = a * (dk_u * py + k * (u + v * rx1) + dc_u * ry1)
            dly_v = a * (dk_v * py + k * (d - v + v * ry1) + dc_v * ry1)
            jd = lz1
            je = lx1 * dlx_u + ly1 * dly_u + lz1 * a * ry1
            jf = lx1 * dlx_v + ly1 * dly_v - lz1 * a * rx1
            d = u * rx2 + v * ry2
            px = tilt_x(rx2, ry2, u, v)
            py = tilt_y(rx2, ry2, u, v)
            dlx_u = a * (dk_u * px + k * (v + d + u * rx2) + dc_u * rx2)
            dlx_v = a * (dk_v * px + k * u * (1.0 + ry2) + dc_v * rx2)
            dly_u = a * (dk_u * py + k * (u + v * rx2) + dc_u * ry2)
            dly_v = a * (dk_v * py + k * (d - v + v * ry2) + dc_v * ry2)
            jg = lz2
            jh = lx2 * dlx_u + ly2 * dly_u + lz2 * a * ry2
            ji = lx2 * dlx_v + ly2 * dly_v - lz2 * a * rx2
            r0 = 0.5 * d0
            r1 = 0.5 * d1
            r2 = 0.5 * d2
            co0 = je * ji - jf * jh
            co1 = jf * jg - jd * ji
            co2 = jd * jh - je * jg
            det = ja * co0 + jb * co1 + jc * co2
            inv = 1.0 / det
            x0 = (r0 * co0 + r1 * (jc * jh - jb * ji) + r2 * (jb * jf - jc * je)) * inv
            x1 = (r0 * co1 + r1 * (ja * ji - jc * jg) + r2 * (jc * jd - ja * jf)) * inv
            x2 = (r0 * co2 + r1 * (jb * jg - ja * jh) + r2 * (ja * je - jb * jd)) * inv
            zn = z - x0
            un = u - x1
            vn = v - x2
            s2_new = un * un + vn * vn
            over = not s2_new < mt2
            shrink = (0.5 * (math.sqrt(u * u + v * v) + MAX_TILT)) / math.sqrt(s2_new)
            un = un * shrink if over else un
            vn = vn * shrink if over else vn
            good = (det != 0.0) & (zn - zn == 0.0) & (un - un == 0.0) & (vn - vn == 0.0)
            status = S[j]
            active = status == 0
            verdict = 1 if conv else (0 if good else -1)
            verdict = verdict if fin else -1
            new = verdict if active else status
            step = active & (new == 0)
            hit = active & (new == 1)
            S[j] = new
            Z[j] = zn if step else z
            U[j] = un if step else u
            V[j] = vn if step else v
            IT[j] = IT[j] + 1.0 if step else IT[j]
            RES[j] = res if hit else RES[j]
            busy += 1 if step else 0
        if busy == 0:
            break
    for j in range(m):
        st[j] = S[j]
        xs[XS_Z, j], xs[XS_U, j], xs[XS_V, j], xs[XS_RES, j], xs[XS_IT, j] = (
            Z[j],
            U[j],
            V[j],
            RES[j],
            IT[j],
        )


@kernel(cache=True, error_model="numpy")
def fk_lane(p, q, k, j, tol, sin_wm, st, xs, wk, x):  # type: ignore[no-untyped-def]
    """:func:`fk_finish` of lane j of a block (sample k), with its FK result copied into x and,
    for a converged lane, the legs of its pose into wk (:func:`legs_into` repeats the last
    step's arithmetic, so they are the legs that step found); returns the verdict (0 for a
    lane left out by the stroke)."""
    for f in range(N_FK):
        x[f] = xs[f, j]
    status = st[j]
    if status == -2:
        return 0
    if status == 1:
        legs_into(p, x[XS_Z], x[XS_U], x[XS_V], wk)
    return fk_finish(p, q[k, 0], q[k, 1], q[k, 2], status, tol, sin_wm, wk, x)


@kernel(cache=True, error_model="numpy")
def nutation_of_tilt(u, v):  # type: ignore[no-untyped-def]
    """(θ, ψ) in rad of one tilt (u, v): the scalar form of
    :func:`~powerhead.kinematics.attitude.nutation_from_tilt` (ψ in [0, 2π), 0 at θ = 0), with
    the C library's arctangent (numpy's vectorised one may differ in the last bit)."""
    s = math.hypot(u, v)
    theta = math.atan2(s, math.sqrt(max(1.0 - s * s, 0.0)))
    if not s > 0.0:
        return theta, 0.0
    psi = math.atan2(v, u)
    if psi < 0.0:
        psi += 2.0 * math.pi
    if psi >= 2.0 * math.pi:
        psi = 0.0
    return theta, psi


@kernel(cache=True, parallel=True, error_model="numpy")
def fk_batch(p, q, tol, max_iter, sin_wm, x, converged):  # type: ignore[no-untyped-def]
    """Newton FK of N samples (N, 3) on both cores: x (N, 7) = z, u, v, residual, steps, θ, ψ
    (ψ in [0, 2π), 0 at θ = 0, as :func:`~powerhead.kinematics.attitude.nutation_from_tilt`);
    converged (N,). The same results as :func:`fk_solve` sample by sample."""
    n = q.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in prange(blocks):
        lo = blk * _BLOCK
        hi = min(n, lo + _BLOCK)
        st = np.empty(hi - lo, dtype=np.int64)
        xs = np.empty((N_FK, hi - lo))
        wk = np.empty(N_WORK)
        fk_block(p, q, lo, hi, tol, max_iter, -math.inf, math.inf, st, xs)
        for k in range(lo, hi):
            row = x[k]
            j = k - lo
            if st[j] == 1:  # fk_finish of a converged lane: the working-mode test alone
                for f in range(N_FK):
                    row[f] = xs[f, j]
                u, v = row[XS_U], row[XS_V]
                converged[k] = row[XS_Z] > 0.0 and math.sqrt(u * u + v * v) < sin_wm
            else:
                converged[k] = fk_lane(p, q, k, j, tol, sin_wm, st, xs, wk, row) == 1
            row[5], row[6] = nutation_of_tilt(row[XS_U], row[XS_V])


@kernel(cache=True, parallel=True, error_model="numpy")
def fk_batch_scalar(p, q, tol, max_iter, sin_wm, x, converged):  # type: ignore[no-untyped-def]
    """:func:`fk_solve` sample by sample into x (N, 5) and converged (N,): the reference the
    tests hold :func:`fk_batch` to, bit for bit."""
    for k in prange(q.shape[0]):
        wk = np.empty(N_WORK)
        converged[k] = fk_solve(p, q[k, 0], q[k, 1], q[k, 2], tol, max_iter, sin_wm, wk, x[k]) == 1
