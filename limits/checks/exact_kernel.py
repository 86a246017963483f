"""Compiled kernel of the exact check: FK by Newton, then every margin, one sample at a time.

The same scalar function serves the guard (one sample per servo cycle) and the vectorised check
(a parallel loop over samples on both cores), with numba. It follows the numpy implementation
(:mod:`powerhead.kinematics.forward`, :mod:`powerhead.constraints.margins`) step for step: the same
closed-form start, the same Newton steps and tilt pull-back, the same convergence test, the same
margins; the tests compare the two on random samples.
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
# Parameter vector layout.
_A, _B, _E, _L = 0, 1, 2, 3
_RX, _RY = 4, 7  # cos φ_i, sin φ_i (3 each)
_QMIN, _QMAX, _THMIN, _THMAX, _AMAX, _BMAX, _DMIN, _ZMAX = 10, 11, 12, 13, 14, 15, 16, 17
_BZMIN, _BZMAX, _BTH, _SINWM, _TOL = 18, 19, 20, 21, 22


def kernel_params(head: Head, box: OperatingBox, theta_wm: float) -> FloatArray:
    """The parameter vector of a head, box and working-mode θ bound (rad)."""
    lim = head.limits
    p = np.zeros(23)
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
    return p


@njit(cache=True, inline="always")
def _legs_jac(p, z, u, v, qo, jo):  # type: ignore[no-untyped-def]
    a, b = p[_A], p[_B]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    inv_c = 1.0 / c
    dc_u = -u * inv_c
    dc_v = -v * inv_c
    kk = k * k * inv_c
    dk_u = kk * u
    dk_v = kk * v
    for i in range(3):
        rx, ry = p[_RX + i], p[_RY + i]
        d = u * rx + v * ry
        px = u * (v + d)
        py = 0.5 * (u * u - v * v) + v * d
        lx = a * (k * px + c * rx) - b * rx
        ly = a * (k * py + c * ry) - b * ry
        lz = z + a * (u * ry - v * rx)
        q = math.sqrt(lx * lx + ly * ly + lz * lz)
        qo[i] = q
        dlx_u = a * (dk_u * px + k * (v + d + u * rx) + dc_u * rx)
        dlx_v = a * (dk_v * px + k * u * (1.0 + ry) + dc_v * rx)
        dly_u = a * (dk_u * py + k * (u + v * rx) + dc_u * ry)
        dly_v = a * (dk_v * py + k * (d - v + v * ry) + dc_v * ry)
        inv_q = 1.0 / q
        jo[i, 0] = lz * inv_q
        jo[i, 1] = (lx * dlx_u + ly * dly_u + lz * a * ry) * inv_q
        jo[i, 2] = (lx * dlx_v + ly * dly_v - lz * a * rx) * inv_q


@njit(cache=True)
def fk_one(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """(converged, z, u, v) for one sample; converged False for NaN or non-positive legs."""
    if not (q1 > 0.0 and q2 > 0.0 and q3 > 0.0) or not (math.isfinite(q1 + q2 + q3)):
        return False, math.nan, math.nan, math.nan
    qm = np.empty(3)
    qm[0], qm[1], qm[2] = q1, q2, q3
    mean = (q1 + q2 + q3) / 3.0  # numpy's mean over 3 rows adds them in the same order
    scale = 2.0 / (3.0 * p[_A])
    su, sv = 0.0, 0.0
    for i in range(3):
        su += (qm[i] - mean) * p[_RY + i]
        sv += (qm[i] - mean) * p[_RX + i]
    u = scale * su
    v = -scale * sv
    s = math.hypot(u, v)
    if s > 0.9:
        f = 0.9 / max(s, 1e-300)
        u, v = u * f, v * f
    ab = p[_A] - p[_B]
    z = math.sqrt(max(mean * mean - ab * ab, 1e-6))
    qo = np.empty(3)
    jo = np.empty((3, 3))
    tol = p[_TOL]
    res = math.inf
    for _ in range(FK_MAX_ITER):
        _legs_jac(p, z, u, v, qo, jo)
        r0, r1, r2 = qo[0] - q1, qo[1] - q2, qo[2] - q3
        res = max(abs(r0), abs(r1), abs(r2))
        if not math.isfinite(res):
            return False, z, u, v
        if res <= tol:
            break
        a_, b_, c_ = jo[0, 0], jo[0, 1], jo[0, 2]
        d_, e_, f_ = jo[1, 0], jo[1, 1], jo[1, 2]
        g_, h_, i_ = jo[2, 0], jo[2, 1], jo[2, 2]
        co0 = e_ * i_ - f_ * h_
        co1 = f_ * g_ - d_ * i_
        co2 = d_ * h_ - e_ * g_
        det = a_ * co0 + b_ * co1 + c_ * co2
        if det == 0.0:
            return False, z, u, v
        inv = 1.0 / det
        x0 = (r0 * co0 + r1 * (c_ * h_ - b_ * i_) + r2 * (b_ * f_ - c_ * e_)) * inv
        x1 = (r0 * co1 + r1 * (a_ * i_ - c_ * g_) + r2 * (c_ * d_ - a_ * f_)) * inv
        x2 = (r0 * co2 + r1 * (b_ * g_ - a_ * h_) + r2 * (a_ * e_ - b_ * d_)) * inv
        zn, un, vn = z - x0, u - x1, v - x2
        s_new = math.hypot(un, vn)
        if not s_new < MAX_TILT:
            target = 0.5 * (math.hypot(u, v) + MAX_TILT)
            shrink = target / s_new
            un, vn = un * shrink, vn * shrink
        if not (math.isfinite(zn) and math.isfinite(un) and math.isfinite(vn)):
            return False, z, u, v
        z, u, v = zn, un, vn
    else:
        _legs_jac(p, z, u, v, qo, jo)
        res = max(abs(qo[0] - q1), abs(qo[1] - q2), abs(qo[2] - q3))
    ok = res <= tol and z > 0.0 and math.hypot(u, v) < p[_SINWM]
    return ok, z, u, v


@njit(cache=True, inline="always")
def _seg_dist(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):  # type: ignore[no-untyped-def]
    d1x, d1y, d1z = p1x - p0x, p1y - p0y, p1z - p0z
    d2x, d2y, d2z = q1x - q0x, q1y - q0y, q1z - q0z
    rx, ry, rz = p0x - q0x, p0y - q0y, p0z - q0z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    tiny = 1e-14 * a * e
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > tiny else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        s = min(max((b - c) / a, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def margins_one(p, z, u, v, out):  # type: ignore[no-untyped-def]
    """The 22 Table 1 margins and 3 box margins of a pose in tilt coordinates, into out[25]."""
    a, b, e, l_back = p[_A], p[_B], p[_E], p[_L]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    ox, oy = a * k * u * v, 0.5 * a * k * (u * u - v * v)
    wx, wy, wz = v, -u, c
    sx, sy, sz = ox - l_back * wx, oy - l_back * wy, z - l_back * wz
    px, py, pz = ox + e * wx, oy + e * wy, z + e * wz
    for i in range(3):
        rx, ry = p[_RX + i], p[_RY + i]
        d = u * rx + v * ry
        g = u * ry - v * rx
        lx = a * (k * u * (v + d) + c * rx) - b * rx
        ly = a * (k * (0.5 * (u * u - v * v) + v * d) + c * ry) - b * ry
        lz = z + a * g
        q = math.sqrt(lx * lx + ly * ly + lz * lz)
        theta_i = math.atan2(lx * rx + ly * ry, lz)
        inv_q = 1.0 / q
        nx, ny, nz = lx * inv_q, ly * inv_q, lz * inv_q
        w_dot_t = nx * (-c * ry - k * u * g) + ny * (c * rx - k * v * g) + nz * d
        w_dot_r = nx * (c * rx + k * u * d) + ny * (c * ry + k * v * d) + nz * g
        w_dot_n = nx * v - ny * u + nz * c
        alpha_i = math.asin(min(max(w_dot_t, -1.0), 1.0))
        beta_i = math.atan2(w_dot_r, w_dot_n)
        bx, by = b * rx, b * ry
        delta = _seg_dist(sx, sy, sz, px, py, pz, bx, by, 0.0, bx + lx, by + ly, lz)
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
    s_ = math.hypot(u, v)
    out[24] = p[_BTH] - math.atan2(s_, max(1.0 - s_ * s_, 0.0) ** 0.5)


@njit(cache=True)
def exact_one(p, q1, q2, q3, out):  # type: ignore[no-untyped-def]
    """(converged, inside) of one sample; margins in out[:25] (NaN when not converged) and
    the FK pose (z, u, v) in out[25:28]."""
    ok, z, u, v = fk_one(p, q1, q2, q3)
    out[N_MARGINS], out[N_MARGINS + 1], out[N_MARGINS + 2] = z, u, v
    if not ok:
        for j in range(N_MARGINS):
            out[j] = math.nan
        return False, False
    margins_one(p, z, u, v, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return True, False
    return True, True


@njit(cache=True, parallel=True)
def exact_batch(p, q, inside):  # type: ignore[no-untyped-def]
    """Decisions of N samples (N, 3) into ``inside`` (N,), in parallel."""
    n = q.shape[0]
    for k in prange(n):
        out = np.empty(N_OUT)
        _, ins = exact_one(p, q[k, 0], q[k, 1], q[k, 2], out)
        inside[k] = ins
