"""Compiled kernel of the exact check of a head as built, in the core subset.

The same decision as :class:`~powerhead.limits.checks.as_built_check.AsBuiltExactCheck`
(numpy), one sample at a time, written in the core subset of Python
(:mod:`powerhead.limits.controller.core`): numba compiles it for Python, and the translator
renders the same functions as C99 (``powerhead export-check --lang c --method exact`` of a head
as built). The head's joints (:mod:`powerhead.robot.as_built`) are the constant table ``p``.

The forward kinematics starts from the drawing's closed-form estimate
(:func:`~powerhead.kinematics.fk_kernel.fk_start` on the legs' lengths ρ_i + offset_i: the mean
leg gives the height, the legs' deviations the tilt) and takes Newton steps on the six equations of
:mod:`powerhead.kinematics.as_built_model` (three revolute planes, three leg lengths) in the
increments (δP, ω) of the tool point and the platform's rotation, R ← exp([ω]×)·R, each step a
6×6 Gaussian elimination with partial pivoting; it stops when every equation holds to the
tolerance (1e-12 m) and fails after 30 steps. A sample is inside only when it converged in the
working mode (every leg below the base, the tool axis within 75° of ez) and every margin is
>= 0.

Layout of ``p`` (:func:`as_built_params`): the drawing's exact-check vector first
(:func:`~powerhead.limits.checks.exact_kernel.kernel_params`, whose geometry starts the Newton
solve), then the joints and this check's own limits at the ``AB_*`` offsets. The state ``s``
(:data:`N_AB_STATE` doubles) holds the pose and the Newton system at the ``S_*`` offsets.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.as_built_model import align_to_z
from powerhead.kinematics.fk_kernel import (
    FK_TOLERANCE,
    N_FK,
    PG_A,
    PG_E,
    XS_U,
    XS_V,
    XS_Z,
    fk_start,
)
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.exact_kernel import (
    N_MARGINS,
    N_PARAMS,
    P_KIND,
    kernel_params,
    seg_dist2,
)
from powerhead.robot.as_built import AsBuiltHead
from powerhead.types import FloatArray

# Parameter vector: the drawing's vector, then (each per leg, xyz leg-major):
AB_B = N_PARAMS  # B_i, static frame, m
AB_N = AB_B + 9  # revolute axes n_i
AB_D = AB_N + 9  # A_i − P, platform frame, m
AB_W = AB_D + 9  # the spindle axis, platform frame
AB_OFF = AB_W + 3  # the legs' offsets, m
AB_Z0 = AB_OFF + 3  # θ_i's zero direction in leg i's plane
AB_OUT = AB_Z0 + 9  # n_i × z0_i, θ_i's positive direction
AB_SR = AB_OUT + 9  # the spherical joints' radius directions r_i, platform frame
AB_ST = AB_SR + 9  # their tangent directions t_i
AB_AL = AB_ST + 9  # the rotation (row-major) taking the spindle axis to ez
AB_QMIN, AB_QMAX, AB_THMIN, AB_THMAX = AB_AL + 9, AB_AL + 10, AB_AL + 11, AB_AL + 12
AB_AMAX, AB_BMAX, AB_DMIN, AB_ZMAX = AB_AL + 13, AB_AL + 14, AB_AL + 15, AB_AL + 16
AB_BZMIN, AB_BZMAX, AB_BTH, AB_SINWM = AB_AL + 17, AB_AL + 18, AB_AL + 19, AB_AL + 20
AB_TOL, AB_E, AB_L = AB_AL + 21, AB_AL + 22, AB_AL + 23
N_AB_PARAMS = AB_AL + 24

# State: the tool point P, the rotation R (row-major), R·d_i and L_i (per leg), the residuals,
# the Jacobian (row-major), the step, scratch, and the tool axis w = R·platform_w of the
# solved pose.
S_P, S_R, S_RD, S_L = 0, 3, 12, 21
S_RES, S_J, S_STEP, S_TMP, S_W = 30, 36, 72, 78, 87
#: The inverse kinematics' target: two unit vectors normal to the tool axis asked for.
S_E1, S_E2 = 90, 93
N_AB_STATE = 96
#: The Newton steps the as-built solve takes at most after the drawing's start.
AB_MAX_ITER = 30


def as_built_params(asb: AsBuiltHead, box: OperatingBox, theta_wm: float) -> FloatArray:
    """The parameter vector of a head as built, a box and a working-mode θ bound (rad)."""
    head = asb.head
    lim = head.limits
    b, n, a, off, tool, w = asb.joints.arrays()
    p = np.zeros(N_AB_PARAMS)
    p[:N_PARAMS] = kernel_params(head, box, theta_wm)
    p[P_KIND] = 1.0
    p[AB_B : AB_B + 9] = b.reshape(-1)
    p[AB_N : AB_N + 9] = n.reshape(-1)
    p[AB_D : AB_D + 9] = (a - tool[None, :]).reshape(-1)
    p[AB_W : AB_W + 3] = w
    p[AB_OFF : AB_OFF + 3] = off
    z0 = np.array([0.0, 0.0, 1.0])[None, :] - n[:, 2:3] * n
    z0 /= np.linalg.norm(z0, axis=1, keepdims=True)
    p[AB_Z0 : AB_Z0 + 9] = z0.reshape(-1)
    p[AB_OUT : AB_OUT + 9] = np.cross(n, z0).reshape(-1)
    phi = np.asarray(head.phi)
    p[AB_SR : AB_SR + 9] = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1).reshape(-1)
    p[AB_ST : AB_ST + 9] = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1).reshape(-1)
    p[AB_AL : AB_AL + 9] = align_to_z(w).reshape(-1)
    p[AB_QMIN], p[AB_QMAX] = lim.q_min, lim.q_max
    p[AB_THMIN], p[AB_THMAX] = lim.theta_i_min, lim.theta_i_max
    p[AB_AMAX], p[AB_BMAX] = lim.alpha_max, lim.beta_max
    p[AB_DMIN], p[AB_ZMAX] = lim.delta_min, lim.z_tool_max
    p[AB_BZMIN] = -np.inf if box.z_min is None else box.z_min
    p[AB_BZMAX] = np.inf if box.z_max is None else box.z_max
    p[AB_BTH] = np.inf if box.theta_max is None else box.theta_max
    p[AB_SINWM] = min(1.0, math.sin(theta_wm))
    p[AB_TOL] = FK_TOLERANCE
    p[AB_E], p[AB_L] = head.e, head.l
    return p


@kernel(cache=True, error_model="numpy")
def ab_start(p, x, s):  # type: ignore[no-untyped-def]
    """The drawing's pose x = (z, u, v) as the as-built start: P = O' + e·w and
    R = R_drawing(u, v)·align, into s; returns 1."""
    z = x[XS_Z]
    u = x[XS_U]
    v = x[XS_V]
    a = p[PG_A]
    e = p[PG_E]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    s[S_P] = a * k * u * v + e * v
    s[S_P + 1] = 0.5 * a * k * (u * u - v * v) - e * u
    s[S_P + 2] = z + e * c
    # The drawing's rotation c·I + [s]× + k·s·sᵀ, s = (u, v, 0), into S_TMP.
    s[S_TMP] = c + k * u * u
    s[S_TMP + 1] = k * u * v
    s[S_TMP + 2] = v
    s[S_TMP + 3] = k * u * v
    s[S_TMP + 4] = c + k * v * v
    s[S_TMP + 5] = -u
    s[S_TMP + 6] = -v
    s[S_TMP + 7] = u
    s[S_TMP + 8] = c
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc = acc + s[S_TMP + 3 * i + m] * p[AB_AL + 3 * m + j]
            s[S_R + 3 * i + j] = acc
    return 1


@kernel(cache=True, error_model="numpy")
def ab_legs(p, s):  # type: ignore[no-untyped-def]
    """R·d_i and L_i = P + R·d_i − B_i of the pose in s, into s; returns 1."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc = acc + s[S_R + 3 * j + m] * p[AB_D + 3 * i + m]
            s[S_RD + 3 * i + j] = acc
            s[S_L + 3 * i + j] = s[S_P + j] + acc - p[AB_B + 3 * i + j]
    return 1


@kernel(cache=True, error_model="numpy")
def ab_plane_rows(p, s):  # type: ignore[no-untyped-def]
    """The three revolute-plane equations L_i·n_i (m) and their Jacobian rows in (δP, ω) into
    rows 0..2 of s; returns the largest |residual| (m), inf when one is not finite."""
    ab_legs(p, s)
    worst = 0.0
    for i in range(3):
        nx = p[AB_N + 3 * i]
        ny = p[AB_N + 3 * i + 1]
        nz = p[AB_N + 3 * i + 2]
        rx = s[S_RD + 3 * i]
        ry = s[S_RD + 3 * i + 1]
        rz = s[S_RD + 3 * i + 2]
        f = s[S_L + 3 * i] * nx + s[S_L + 3 * i + 1] * ny + s[S_L + 3 * i + 2] * nz
        s[S_RES + i] = f
        if abs(f) > worst:
            worst = abs(f)
        if not math.isfinite(f):
            worst = math.inf
        row = S_J + 6 * i
        s[row] = nx
        s[row + 1] = ny
        s[row + 2] = nz
        s[row + 3] = ry * nz - rz * ny
        s[row + 4] = rz * nx - rx * nz
        s[row + 5] = rx * ny - ry * nx
    return worst


@kernel(cache=True, error_model="numpy")
def ab_ik_rows(p, tz, s):  # type: ignore[no-untyped-def]
    """The inverse kinematics' six equations (the revolute planes, P_z − tz in m, and w·e1,
    w·e2 for the tool axis w = R·platform_w and the target's normals e1, e2 in s) and their
    Jacobian in (δP, ω) into s; returns the largest |residual|."""
    worst = ab_plane_rows(p, s)
    for j in range(3):
        acc = 0.0
        for m in range(3):
            acc = acc + s[S_R + 3 * j + m] * p[AB_W + m]
        s[S_W + j] = acc
    wx = s[S_W]
    wy = s[S_W + 1]
    wz = s[S_W + 2]
    g = s[S_P + 2] - tz
    s[S_RES + 3] = g
    row = S_J + 18
    for m in range(6):
        s[row + m] = 0.0
    s[row + 2] = 1.0
    if abs(g) > worst:
        worst = abs(g)
    for k in range(2):
        o = S_E1
        if k == 1:
            o = S_E2
        ex = s[o]
        ey = s[o + 1]
        ez = s[o + 2]
        f = wx * ex + wy * ey + wz * ez
        s[S_RES + 4 + k] = f
        if abs(f) > worst:
            worst = abs(f)
        row = S_J + 6 * (4 + k)
        s[row] = 0.0
        s[row + 1] = 0.0
        s[row + 2] = 0.0
        s[row + 3] = wy * ez - wz * ey
        s[row + 4] = wz * ex - wx * ez
        s[row + 5] = wx * ey - wy * ex
    if not math.isfinite(worst):
        worst = math.inf
    return worst


@kernel(cache=True, error_model="numpy")
def ab_ik(p, tz, wx, wy, wz, x, s):  # type: ignore[no-untyped-def]
    """The as-built inverse kinematics of the tool point's height tz (m) and the unit tool
    axis (wx, wy, wz) into s (the pose, its legs and tool axis), by Newton from the drawing's
    closed form (x gets the drawing's pose z, u, v): 1 when every equation holds to the
    tolerance with every leg below the base and the axis pointing down, else 0. The parasitic
    motions (P_x, P_y, the spin about w) come out of the solve."""
    if not (wz > 0.0 and math.isfinite(tz + wx + wy + wz)):
        return 0
    u = -wy
    v = wx
    x[XS_Z] = tz - p[PG_E] * wz
    x[XS_U] = u
    x[XS_V] = v
    ab_start(p, x, s)
    # e1 = w × h / |w × h| for a helper h away from w, e2 = w × e1.
    hx = 1.0
    hy = 0.0
    if abs(wx) >= 0.9:
        hx = 0.0
        hy = 1.0
    e1x = wy * 0.0 - wz * hy
    e1y = wz * hx - wx * 0.0
    e1z = wx * hy - wy * hx
    n1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
    e1x = e1x / n1
    e1y = e1y / n1
    e1z = e1z / n1
    s[S_E1] = e1x
    s[S_E1 + 1] = e1y
    s[S_E1 + 2] = e1z
    s[S_E2] = wy * e1z - wz * e1y
    s[S_E2 + 1] = wz * e1x - wx * e1z
    s[S_E2 + 2] = wx * e1y - wy * e1x
    if ab_newton(p, 1, tz, 0.0, 0.0, s) == 0:
        return 0
    if not s[S_W + 2] > 0.0:
        return 0
    return 1


@kernel(cache=True, error_model="numpy")
def ab_pose_inside(p, s, out):  # type: ignore[no-untyped-def]
    """1 when the pose solved in s (by :func:`ab_ik` or :func:`ab_fk`) lies in the working
    mode and meets every margin (into out[0..24]), else 0."""
    wx = s[S_W]
    wy = s[S_W + 1]
    if not (s[S_W + 2] > 0.0 and math.sqrt(wx * wx + wy * wy) <= p[AB_SINWM]):
        return 0
    ab_margins_into(p, s, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return 0
    return 1


@kernel(cache=True, error_model="numpy")
def ab_rows(p, q1, q2, q3, s):  # type: ignore[no-untyped-def]
    """The six equations (L_i·n_i, then (|L_i|² − q_i²)/(2·q_i), m) and their Jacobian in
    (δP, ω) into s; returns the largest |residual| (m)."""
    worst = ab_plane_rows(p, s)
    for i in range(3):
        q = q1
        if i == 1:
            q = q2
        elif i == 2:
            q = q3
        lx = s[S_L + 3 * i]
        ly = s[S_L + 3 * i + 1]
        lz = s[S_L + 3 * i + 2]
        rx = s[S_RD + 3 * i]
        ry = s[S_RD + 3 * i + 1]
        rz = s[S_RD + 3 * i + 2]
        g = (lx * lx + ly * ly + lz * lz - q * q) / (2.0 * q)
        s[S_RES + 3 + i] = g
        if abs(g) > worst:
            worst = abs(g)
        if not math.isfinite(g):
            worst = math.inf
        inv = 1.0 / q
        row = S_J + 6 * (3 + i)
        s[row] = lx * inv
        s[row + 1] = ly * inv
        s[row + 2] = lz * inv
        s[row + 3] = (ry * lz - rz * ly) * inv
        s[row + 4] = (rz * lx - rx * lz) * inv
        s[row + 5] = (rx * ly - ry * lx) * inv
    return worst


@kernel(cache=True, error_model="numpy")
def ab_solve6(s):  # type: ignore[no-untyped-def]
    """The Newton step: J·step = −res by Gaussian elimination with partial pivoting (J and
    res in s are overwritten), into s[S_STEP..]; 0 when J is singular, else 1."""
    for col in range(6):
        piv = col
        big = abs(s[S_J + 6 * col + col])
        for row in range(col + 1, 6):
            val = abs(s[S_J + 6 * row + col])
            if val > big:
                big = val
                piv = row
        if not big > 0.0:
            return 0
        if piv != col:
            for m in range(6):
                tmp = s[S_J + 6 * col + m]
                s[S_J + 6 * col + m] = s[S_J + 6 * piv + m]
                s[S_J + 6 * piv + m] = tmp
            tmp = s[S_RES + col]
            s[S_RES + col] = s[S_RES + piv]
            s[S_RES + piv] = tmp
        inv = 1.0 / s[S_J + 6 * col + col]
        for row in range(col + 1, 6):
            f = s[S_J + 6 * row + col] * inv
            for m in range(col, 6):
                s[S_J + 6 * row + m] = s[S_J + 6 * row + m] - f * s[S_J + 6 * col + m]
            s[S_RES + row] = s[S_RES + row] - f * s[S_RES + col]
    for k in range(6):
        row = 5 - k
        acc = -s[S_RES + row]
        for m in range(row + 1, 6):
            acc = acc - s[S_J + 6 * row + m] * s[S_STEP + m]
        s[S_STEP + row] = acc / s[S_J + 6 * row + row]
    return 1


@kernel(cache=True, error_model="numpy")
def ab_apply(s):  # type: ignore[no-untyped-def]
    """P += δP and R ← exp([ω]×)·R (Rodrigues) from the step in s; returns 1."""
    for j in range(3):
        s[S_P + j] = s[S_P + j] + s[S_STEP + j]
    wx = s[S_STEP + 3]
    wy = s[S_STEP + 4]
    wz = s[S_STEP + 5]
    th2 = wx * wx + wy * wy + wz * wz
    ca = 1.0 - th2 / 6.0
    cb = 0.5 - th2 / 24.0
    if th2 > 1e-12:
        th = math.sqrt(th2)
        ca = math.sin(th) / th
        cb = (1.0 - math.cos(th)) / th2
    # exp([ω]×) = (1 − cb·θ²)·I + ca·[ω]× + cb·ω·ωᵀ, into S_TMP.
    d = 1.0 - cb * th2
    s[S_TMP] = d + cb * wx * wx
    s[S_TMP + 1] = -ca * wz + cb * wx * wy
    s[S_TMP + 2] = ca * wy + cb * wx * wz
    s[S_TMP + 3] = ca * wz + cb * wy * wx
    s[S_TMP + 4] = d + cb * wy * wy
    s[S_TMP + 5] = -ca * wx + cb * wy * wz
    s[S_TMP + 6] = -ca * wy + cb * wz * wx
    s[S_TMP + 7] = ca * wx + cb * wz * wy
    s[S_TMP + 8] = d + cb * wz * wz
    for j in range(3):
        c0 = s[S_R + j]
        c1 = s[S_R + 3 + j]
        c2 = s[S_R + 6 + j]
        for i in range(3):
            s[S_R + 3 * i + j] = (
                s[S_TMP + 3 * i] * c0 + s[S_TMP + 3 * i + 1] * c1 + (s[S_TMP + 3 * i + 2] * c2)
            )
    return 1


@kernel(cache=True, error_model="numpy")
def ab_newton(p, ik, a1, a2, a3, s):  # type: ignore[no-untyped-def]
    """Newton steps from the pose in s, at most :data:`AB_MAX_ITER`, on the forward
    kinematics' equations (ik = 0: leg lengths a1..a3, m) or the inverse kinematics' (ik = 1:
    the tool point's height a1, m, and the target axis's normals in s): 1 when every equation
    holds to the tolerance with every leg below the base (s then holds the legs and the tool
    axis w = R·platform_w), else 0."""
    converged = 0
    for _ in range(AB_MAX_ITER):
        worst = 0.0
        if ik == 1:
            worst = ab_ik_rows(p, a1, s)
        else:
            worst = ab_rows(p, a1, a2, a3, s)
        if not math.isfinite(worst):
            break
        if worst <= p[AB_TOL]:
            converged = 1
            break
        if ab_solve6(s) == 0:
            break
        ab_apply(s)
    if converged == 0:
        return 0
    ab_legs(p, s)
    for j in range(3):
        acc = 0.0
        for m in range(3):
            acc = acc + s[S_R + 3 * j + m] * p[AB_W + m]
        s[S_W + j] = acc
    for i in range(3):
        if not s[S_L + 3 * i + 2] > 0.0:
            return 0
    return 1


@kernel(cache=True, error_model="numpy")
def ab_fk(p, q1, q2, q3, x, s):  # type: ignore[no-untyped-def]
    """The as-built FK of leg lengths q1..q3 (m) into s, from the drawing's closed-form start:
    1 when every equation holds to the tolerance in the working mode (legs below the base, the
    tool axis within the working-mode θ of ez), else 0. At most :data:`AB_MAX_ITER` Newton
    steps."""
    if fk_start(p, q1, q2, q3, x) != 0:
        return 0
    ab_start(p, x, s)
    if ab_newton(p, 0, q1, q2, q3, s) == 0:
        return 0
    wx = s[S_W]
    wy = s[S_W + 1]
    if not (s[S_W + 2] > 0.0 and math.sqrt(wx * wx + wy * wy) <= p[AB_SINWM]):
        return 0
    return 1


@kernel(cache=True, error_model="numpy")
def ab_margins_into(p, s, out):  # type: ignore[no-untyped-def]
    """The 22 Table 1 margins and 3 box margins (m or rad) of the pose :func:`ab_fk` solved
    in s (its legs and tool axis), into out[0..24]; returns 1."""
    wx = s[S_W]
    wy = s[S_W + 1]
    wz = s[S_W + 2]
    px = s[S_P]
    py = s[S_P + 1]
    pz = s[S_P + 2]
    back = p[AB_E] + p[AB_L]
    sx = px - back * wx
    sy = py - back * wy
    sz = pz - back * wz
    for i in range(3):
        lx = s[S_L + 3 * i]
        ly = s[S_L + 3 * i + 1]
        lz = s[S_L + 3 * i + 2]
        q = math.sqrt(lx * lx + ly * ly + lz * lz)
        theta_i = math.atan2(
            lx * p[AB_OUT + 3 * i] + ly * p[AB_OUT + 3 * i + 1] + lz * p[AB_OUT + 3 * i + 2],
            lx * p[AB_Z0 + 3 * i] + ly * p[AB_Z0 + 3 * i + 1] + lz * p[AB_Z0 + 3 * i + 2],
        )
        inv = 1.0 / q
        ux = lx * inv
        uy = ly * inv
        uz = lz * inv
        # The spherical joint's axes in the static frame: R·r_i, R·t_i and R·ez.
        dot_r = 0.0
        dot_t = 0.0
        for j in range(3):
            rr = 0.0
            tt = 0.0
            for m in range(3):
                rr = rr + s[S_R + 3 * j + m] * p[AB_SR + 3 * i + m]
                tt = tt + s[S_R + 3 * j + m] * p[AB_ST + 3 * i + m]
            comp = ux
            if j == 1:
                comp = uy
            elif j == 2:
                comp = uz
            dot_r = dot_r + comp * rr
            dot_t = dot_t + comp * tt
        dot_n = ux * s[S_R + 2] + uy * s[S_R + 5] + uz * s[S_R + 8]
        if dot_t > 1.0:
            dot_t = 1.0
        if dot_t < -1.0:
            dot_t = -1.0
        alpha_i = math.asin(dot_t)
        beta_i = math.atan2(dot_r, dot_n)
        bx = p[AB_B + 3 * i]
        by = p[AB_B + 3 * i + 1]
        bz = p[AB_B + 3 * i + 2]
        delta = math.sqrt(seg_dist2(sx, sy, sz, px, py, pz, bx, by, bz, bx + lx, by + ly, bz + lz))
        out[i] = q - p[AB_QMIN]
        out[3 + i] = p[AB_QMAX] - q
        out[6 + i] = theta_i - p[AB_THMIN]
        out[9 + i] = p[AB_THMAX] - theta_i
        out[12 + i] = p[AB_AMAX] - abs(alpha_i)
        out[15 + i] = p[AB_BMAX] - abs(beta_i)
        out[18 + i] = delta - p[AB_DMIN]
    out[21] = p[AB_ZMAX] - pz
    zp = pz - p[AB_E] * wz
    out[22] = zp - p[AB_BZMIN]
    out[23] = p[AB_BZMAX] - zp
    out[24] = math.inf
    if p[AB_BTH] < math.inf:
        out[24] = p[AB_BTH] - math.atan2(math.sqrt(wx * wx + wy * wy), wz)
    return 1


@kernel(cache=True, error_model="numpy")
def ab_exact_eval(p, r1, r2, r3, x, s, out):  # type: ignore[no-untyped-def]
    """The exact check of readings r1..r3 (m) with its margins into out[0..24]: 1 inside,
    0 outside, -1 when the FK did not converge (margins NaN). NaN readings are not solved."""
    q1 = r1 + p[AB_OFF]
    q2 = r2 + p[AB_OFF + 1]
    q3 = r3 + p[AB_OFF + 2]
    ok = 0
    if q1 > 0.0 and q2 > 0.0 and q3 > 0.0 and math.isfinite(q1 + q2 + q3):
        ok = ab_fk(p, q1, q2, q3, x, s)
    if ok == 0:
        for j in range(N_MARGINS):
            out[j] = math.nan
        return -1
    ab_margins_into(p, s, out)
    for j in range(N_MARGINS):
        if not out[j] >= 0.0:
            return 0
    return 1


@kernel(cache=True, error_model="numpy")
def ab_exact_decide(p, r1, r2, r3, x, s, out):  # type: ignore[no-untyped-def]
    """The decision alone: 1 inside, 0 outside (or not converged)."""
    status = ab_exact_eval(p, r1, r2, r3, x, s, out)
    if status == 1:
        return 1
    return 0


# -- the batch form (numba only, not part of the controller core) ------------------------------


@kernel(cache=True, parallel=True, error_model="numpy")
def ab_exact_batch(p, rho, inside, margins):  # type: ignore[no-untyped-def]
    """Decisions (N,) and margins (25, N) of readings (N, 3), in parallel."""
    for k in prange(rho.shape[0]):
        x = np.empty(N_FK)
        s = np.empty(N_AB_STATE)
        out = np.empty(N_MARGINS)
        inside[k] = ab_exact_eval(p, rho[k, 0], rho[k, 1], rho[k, 2], x, s, out) == 1
        for j in range(N_MARGINS):
            margins[j, k] = out[j]
