"""The 5-axis machine's kinematics for a head as built, in the core subset: world (X, Y, Z mm of
the tool tip, A, B deg) ↔ joints (tx, ty mm, and the legs' readings ρ1..ρ3 in mm).

The tool axis is w = (cos A sin B, −sin A, cos A cos B) = (v, −u, c), as on the drawing; the tip
lies at the tool length along w beyond the head's tool point P (the calibrated one), and the
table's tx, ty cancel the tip's parasitic motion (tx = tip_x − X, ty = tip_y + Y, mm). The head
pose comes from :func:`~powerhead.limits.checks.as_built_kernel.ab_ik` (inverse) and
:func:`~powerhead.limits.checks.as_built_kernel.ab_fk` (forward), the readings are the lengths
less the legs' offsets. :mod:`~powerhead.limits.paths.machine_kernel` calls these when the
parameter vector describes a head as built; the tests hold them to the numpy Newton solvers of
:mod:`~powerhead.kinematics.as_built_model`.
"""

from __future__ import annotations

import math

from powerhead.kernels import kernel
from powerhead.limits.checks.as_built_kernel import (
    AB_OFF,
    S_L,
    S_P,
    S_W,
    ab_fk,
    ab_ik,
)

_DEG = 180.0 / math.pi
_RAD = math.pi / 180.0


@kernel(cache=True, error_model="numpy")
def ab_machine_inverse(p, z_zero, world, tool, joints, x, s):  # type: ignore[no-untyped-def]
    """Joints (mm) of a world sample (mm, deg) with a tool ``tool`` m long, the head's z_zero
    (m): 0, or -1 when the head as built has no pose there (θ ≥ 90°, the Newton solve not
    converging, a leg above the base, a non-finite input; joints NaN). s gets the pose
    (:func:`~powerhead.limits.checks.as_built_kernel.ab_ik`)."""
    alpha = world[3] * _RAD
    beta = world[4] * _RAD
    u = math.sin(alpha)
    ca = math.cos(alpha)
    v = ca * math.sin(beta)
    c = ca * math.cos(beta)
    tip_z = z_zero - 1e-3 * world[2]
    ok = 1
    if not math.isfinite(tool + tip_z + u + v + c + world[0] + world[1]):
        ok = 0
    elif not math.atan2(math.sqrt(u * u + v * v), c) < 0.5 * math.pi:
        ok = 0
    elif ab_ik(p, tip_z - tool * c, v, -u, c, x, s) == 0:
        ok = 0
    if ok == 0:
        for j in range(5):
            joints[j] = math.nan
        return -1
    tip_x = s[S_P] + tool * s[S_W]
    tip_y = s[S_P + 1] + tool * s[S_W + 1]
    joints[0] = 1e3 * tip_x - world[0]
    joints[1] = 1e3 * tip_y + world[1]
    for i in range(3):
        lx = s[S_L + 3 * i]
        ly = s[S_L + 3 * i + 1]
        lz = s[S_L + 3 * i + 2]
        joints[2 + i] = 1e3 * (math.sqrt(lx * lx + ly * ly + lz * lz) - p[AB_OFF + i])
    return 0


@kernel(cache=True, error_model="numpy")
def ab_machine_forward(p, z_zero, joints, tool, world, x, s):  # type: ignore[no-untyped-def]
    """World (mm, deg) of the tool tip for joints tx, ty and readings ρ1..ρ3 (mm), a tool
    ``tool`` m long: 0, or -1 when the as-built FK did not converge in the working mode or the
    tool length is not finite (world NaN)."""
    ok = 0
    if math.isfinite(tool):
        q1 = 1e-3 * joints[2] + p[AB_OFF]
        q2 = 1e-3 * joints[3] + p[AB_OFF + 1]
        q3 = 1e-3 * joints[4] + p[AB_OFF + 2]
        if q1 > 0.0 and q2 > 0.0 and q3 > 0.0 and math.isfinite(q1 + q2 + q3):
            ok = ab_fk(p, q1, q2, q3, x, s)
    if ok == 0:
        for j in range(5):
            world[j] = math.nan
        return -1
    wx = s[S_W]
    wy = s[S_W + 1]
    wz = s[S_W + 2]
    tip_x = s[S_P] + tool * wx
    tip_y = s[S_P + 1] + tool * wy
    tip_z = s[S_P + 2] + tool * wz
    world[0] = 1e3 * tip_x - joints[0]
    world[1] = joints[1] - 1e3 * tip_y
    world[2] = 1e3 * (z_zero - tip_z)
    su = -wy
    if su > 1.0:
        su = 1.0
    if su < -1.0:
        su = -1.0
    world[3] = math.asin(su) * _DEG
    world[4] = math.atan2(wx, wz) * _DEG
    return 0
