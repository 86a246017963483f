"""Compiled machine inverse kinematics and Table 1 margins, per NC sample, on both cores.

It follows :func:`powerhead.kinematics.machine_kinematics.machine_inverse` step for step (the
tool axis w = (cos A sin B, −sin A, cos A cos B) = (v, −u, c), the gauge point and the tip along
it, the table under the tip) and takes the margins from the exact check's kernel
(:func:`powerhead.limits.checks.exact_kernel.margins_into`); the tests compare it with the numpy
form on random samples.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange
from powerhead.kinematics.fk_kernel import (
    FK_MAX_ITER,
    N_FK,
    N_WORK,
    PG_A,
    PG_E,
    fk_solve,
    legs_into,
)
from powerhead.limits.checks.as_built_kernel import (
    N_AB_STATE,
    ab_margins_into,
    ab_pose_inside,
    as_built_params,
)
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.exact_kernel import (
    N_MARGINS,
    decide_pose,
    kernel_params,
    margins_into,
)
from powerhead.limits.checks.head_kernel import is_as_built
from powerhead.limits.paths.as_built_machine_kernel import ab_machine_forward, ab_machine_inverse
from powerhead.robot.as_built import AsBuiltHead, built_only, drawing_of
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: The Table 1 rows of the kernel's margins (the box rows after them are not used here).
N_TABLE1 = 22


def machine_params(head: Head | AsBuiltHead) -> FloatArray:
    """The exact kernel's parameter vector for a head (the drawing, or a head as built), with
    no box and no working-mode bound."""
    built = built_only(head)
    if built is not None:
        return as_built_params(built, OperatingBox(), 0.5 * math.pi)
    return kernel_params(drawing_of(head), OperatingBox(), 0.5 * math.pi)


@kernel(cache=True, error_model="numpy")
def _as_built_sample(p, z_zero, world, tool_mm, joints, k, out):  # type: ignore[no-untyped-def]
    """Sample k of :func:`machine_batch` on a head as built: its joints (the legs' readings)
    and margins into out[0..24]; 1 when it has a pose, else 0."""
    x = np.empty(N_FK)
    s = np.empty(N_AB_STATE)
    w = np.empty(5)
    j5 = np.empty(5)
    for j in range(5):
        w[j] = world[k, j]
    if ab_machine_inverse(p, z_zero, w, 1e-3 * tool_mm[k], j5, x, s) != 0:
        return 0
    for j in range(5):
        joints[k, j] = j5[j]
    ab_margins_into(p, s, out)
    return 1


@kernel(cache=True, parallel=True, error_model="numpy")
def machine_batch(  # type: ignore[no-untyped-def]
    p, a, e, q_min, z_zero, world, tool_mm, joints, margins, reachable, smallest, row
):
    """For N samples ``world`` (N, 5) (mm, deg) with tool lengths (N,) in mm: ``joints`` (N, 5)
    in mm, the 22 Table 1 ``margins`` (22, N), ``reachable`` (N,), and each sample's
    ``smallest`` margin (N,) and its ``row`` (N,). Where the pose has no head pose (θ ≥ 90°, the
    platform above the base, or a non-finite input) the joints are NaN and the margins −inf:
    nothing there is known to hold. A NaN margin also counts as −inf. ``p`` is
    :func:`machine_params`; a, e (m) and q_min (m) are the head's. For a head as built the
    pose is its Newton IK's and the joints q1..q3 are the legs' readings."""
    built = is_as_built(p) == 1
    for k in prange(world.shape[0]):
        out_k = np.empty(N_MARGINS)
        wk = np.empty(N_WORK)
        alpha = math.radians(world[k, 3])
        beta = math.radians(world[k, 4])
        u = math.sin(alpha)
        v = math.cos(alpha) * math.sin(beta)
        c = math.cos(alpha) * math.cos(beta)
        reach = 1e-3 * tool_mm[k] + e
        zp = z_zero - 1e-3 * world[k, 2] - reach * c
        # θ < 90° as the machine's IK decides it (atan2 in double precision; c > 0 alone would
        # take B = 90°, c = 6e-17, for a pose).
        ok = math.atan2(math.sqrt(u * u + v * v), c) < 0.5 * math.pi and zp > 0.0
        ok = ok and math.isfinite(zp + u + v + world[k, 0] + world[k, 1])
        if built:
            ok = _as_built_sample(p, z_zero, world, tool_mm, joints, k, out_k) == 1
        reachable[k] = ok
        if not ok:
            for j in range(5):
                joints[k, j] = math.nan
            for j in range(N_TABLE1):
                margins[j, k] = -math.inf
            smallest[k] = -math.inf
            row[k] = 0
            continue
        if not built:
            legs_into(p, zp, u, v, wk)
            margins_into(p, zp, u, v, wk, out_k)
            kk = 1.0 / (1.0 + c)
            tip_x = a * kk * u * v + reach * v
            tip_y = 0.5 * a * kk * (u * u - v * v) - reach * u
            joints[k, 0] = 1e3 * tip_x - world[k, 0]
            joints[k, 1] = 1e3 * tip_y + world[k, 1]
            for i in range(3):
                joints[k, 2 + i] = 1e3 * (out_k[i] + q_min)
        best, at = math.inf, 0
        for j in range(N_TABLE1):
            m = out_k[j] if out_k[j] == out_k[j] else -math.inf
            margins[j, k] = m
            if m < best:
                best, at = m, j
        smallest[k] = best
        row[k] = at


@kernel(cache=True, error_model="numpy")
def machine_rows(joints, t, move, limits, smallest, row, col_min, col_at, offset, v, acc):  # type: ignore[no-untyped-def]
    """The machine's 10 margin rows of N samples, folded into ``smallest``/``row`` (N,) and the
    per-row minima ``col_min``/``col_at`` (rows ``offset`` on); leg speeds ``v`` and
    accelerations ``acc`` (N, 3), m/s and m/s², are written too.

    ``limits`` = (tx_min, tx_max, ty_min, ty_max, leg_speed_max, leg_accel_max) in m, m/s, m/s².
    The speed of sample k is the backward difference over the step that ends at it (the step
    lies in sample k's move, which starts where the previous sample is): the speed at that
    step's middle. Its acceleration is the difference of the speeds of its step and the step
    before, inside one move, over the time between the two steps' middles (half the two steps'
    durations; dividing by the last step alone made a short step after a long one, as at a
    blend's ends, read up to 10⁶ times the real acceleration); 0 at a move's first sample
    (corners are exact stops whose ramps are not modelled). A step of no duration has speed
    0."""
    n = joints.shape[0]
    rows = np.empty(10)
    for k in range(n):
        for c in range(3):
            vk = 0.0
            if k > 0 and t[k] > t[k - 1]:
                vk = 1e-3 * (joints[k, 2 + c] - joints[k - 1, 2 + c]) / (t[k] - t[k - 1])
            v[k, c] = vk
            ak = 0.0
            if k > 0 and move[k] == move[k - 1] and t[k] > t[k - 1]:
                span = t[k] - t[k - 1]
                if k > 1:
                    span = 0.5 * (t[k] - t[k - 2])
                ak = (vk - v[k - 1, c]) / span
            acc[k, c] = ak
        tx, ty = 1e-3 * joints[k, 0], 1e-3 * joints[k, 1]
        rows[0] = tx - limits[0]
        rows[1] = limits[1] - tx
        rows[2] = ty - limits[2]
        rows[3] = limits[3] - ty
        for c in range(3):
            rows[4 + c] = limits[4] - abs(v[k, c])
            rows[7 + c] = limits[5] - abs(acc[k, c])
        for j in range(10):
            m = rows[j] if rows[j] == rows[j] else -math.inf
            if m < smallest[k]:
                smallest[k] = m
                row[k] = offset + j
            if m < col_min[offset + j]:
                col_min[offset + j] = m
                col_at[offset + j] = k


# -- one sample, in the core subset (see powerhead.limits.controller.core) -------------------

#: The machine's parameter vector: z_zero (m), a tool length compiled in (m, along the tool
#: axis), then the stop model of the machine's guard (see
#: :mod:`powerhead.limits.controller.machine_guard_kernel`): its latency (s), the fraction of an
#: axis's acceleration the planner is sure to brake with, the five world axes' accelerations
#: (X, Y, Z in mm/s², A, B in deg/s²), the leg speed below which a leg is at rest (m/s) and
#: how long the machine must stay at rest before a stop is released (s).
_MZ0, _MTOOL, MC_LAT, MC_KAPPA, MC_ACC = 0, 1, 2, 3, 4
MC_STILL, MC_HOLD = 9, 10
N_MACHINE_PARAMS = 11
#: Degrees per radian and radians per degree.
_DEG = 180.0 / math.pi
_RAD = math.pi / 180.0


def machine_vector(
    z_zero: float,
    tool_length: float = 0.0,
    *,
    latency: float = 0.0,
    brake_fraction: float = 1.0,
    axis_accel: tuple[float, float, float, float, float] = (math.inf,) * 5,
    still_speed: float = 0.0,
    hold_time: float = 0.0,
) -> FloatArray:
    """The machine's parameter vector: z_zero and the tool length in m, and the guard's stop
    model (s; a fraction; mm/s² and deg/s² for X Y Z A B; m/s; s). The defaults describe a
    machine that stops at once."""
    return np.array(
        [z_zero, tool_length, latency, brake_fraction, *axis_accel, still_speed, hold_time],
        dtype=float,
    )


@kernel(cache=True, error_model="numpy")
def machine_inverse_into(p, mc, world, joints, wk):  # type: ignore[no-untyped-def]
    """Joints (mm) of a world sample X, Y, Z (mm), A, B (deg) with the machine vector's tool
    length: :func:`machine_inverse_tool_into`."""
    x = np.empty(3)
    return machine_inverse_tool_into(p, mc, world, mc[_MTOOL], joints, wk, x)


@kernel(cache=True, error_model="numpy")
def machine_inverse_tool_into(p, mc, world, tool, joints, wk, x):  # type: ignore[no-untyped-def]
    """Joints (mm) of a world sample X, Y, Z (mm), A, B (deg), the tool tip, with a tool of
    length ``tool`` (m) along the tool axis beyond the gauge point: 0, or -1 when the pose has
    no head pose (θ ≥ 90°, the platform above the base, or a non-finite input; joints NaN).
    ``p`` is the exact kernel's parameter vector, ``mc`` :func:`machine_vector`'s; wk gets the
    legs (m) and leg vectors of :func:`~powerhead.kinematics.fk_kernel.legs_into`, x[0..2]
    the head pose (z_platform m, u, v) as the FK would return it. For a head as built
    (``p`` of :func:`~powerhead.limits.checks.as_built_kernel.as_built_params`) the legs are
    the readings, by :func:`~powerhead.limits.paths.as_built_machine_kernel.ab_machine_inverse`
    (wk is not used)."""
    if is_as_built(p) == 1:
        s = np.empty(N_AB_STATE)
        return ab_machine_inverse(p, mc[_MZ0], world, tool, joints, x, s)
    alpha = world[3] * _RAD
    beta = world[4] * _RAD
    u = math.sin(alpha)
    ca = math.cos(alpha)
    v = ca * math.sin(beta)
    c = ca * math.cos(beta)
    reach = tool + p[PG_E]
    zp = mc[_MZ0] - 1e-3 * world[2] - reach * c
    ok = 1
    if not math.isfinite(tool):
        ok = 0
    # θ < 90°, as atan2(|s|, cos θ) in double precision (c > 0 alone takes θ = 90° − 1e-17).
    if not (math.atan2(math.sqrt(u * u + v * v), c) < 0.5 * math.pi and zp > 0.0):
        ok = 0
    if not math.isfinite(zp + u + v + world[0] + world[1]):
        ok = 0
    if ok == 0:
        for j in range(5):
            joints[j] = math.nan
        return -1
    legs_into(p, zp, u, v, wk)
    x[0] = zp
    x[1] = u
    x[2] = v
    a = p[PG_A]
    kk = 1.0 / (1.0 + c)
    tip_x = a * kk * u * v + reach * v
    tip_y = 0.5 * a * kk * (u * u - v * v) - reach * u
    joints[0] = 1e3 * tip_x - world[0]
    joints[1] = 1e3 * tip_y + world[1]
    for i in range(3):
        joints[2 + i] = 1e3 * wk[i]
    return 0


@kernel(cache=True, error_model="numpy")
def machine_forward_into(p, mc, joints, world, wk, x):  # type: ignore[no-untyped-def]
    """World X, Y, Z (mm), A, B (deg) of joints (mm) with the machine vector's tool length:
    :func:`machine_forward_tool_into`."""
    return machine_forward_tool_into(p, mc, joints, mc[_MTOOL], world, wk, x)


@kernel(cache=True, error_model="numpy")
def machine_forward_tool_into(p, mc, joints, tool, world, wk, x):  # type: ignore[no-untyped-def]
    """World X, Y, Z (mm), A, B (deg) of the tool tip, for joints tx, ty, q1..q3 (mm) and a
    tool of length ``tool`` (m), by the Newton FK (legs to 1e-14 m, θ < 90°): 0, or -1 when it
    did not converge or the tool length is not finite (world NaN). x gets the FK result (z, u,
    v, residual, iterations). For a head as built the legs are its readings
    (:func:`~powerhead.limits.paths.as_built_machine_kernel.ab_machine_forward`; x then gets
    the drawing's start, and x[4] is 0: its steps are not counted)."""
    if is_as_built(p) == 1:
        s = np.empty(N_AB_STATE)
        r = ab_machine_forward(p, mc[_MZ0], joints, tool, world, x, s)
        x[4] = 0.0
        return r
    ok = fk_solve(
        p, 1e-3 * joints[2], 1e-3 * joints[3], 1e-3 * joints[4], 1e-14, FK_MAX_ITER, 1.0, wk, x
    )
    if ok == 0 or not math.isfinite(tool):
        for j in range(5):
            world[j] = math.nan
        return -1
    z = x[0]
    u = x[1]
    v = x[2]
    c = math.sqrt(1.0 - u * u - v * v)
    k = 1.0 / (1.0 + c)
    a = p[PG_A]
    reach = tool + p[PG_E]
    tip_x = a * k * u * v + reach * v
    tip_y = 0.5 * a * k * (u * u - v * v) - reach * u
    tip_z = z + reach * c
    world[0] = 1e3 * tip_x - joints[0]
    world[1] = joints[1] - 1e3 * tip_y
    world[2] = 1e3 * (mc[_MZ0] - tip_z)
    su = u
    if su > 1.0:
        su = 1.0
    if su < -1.0:
        su = -1.0
    world[3] = math.asin(su) * _DEG
    world[4] = math.atan2(v, c) * _DEG
    return 0


@kernel(cache=True, error_model="numpy")
def kins_inverse_into(p, mc, tip, tool, joints, wk, x):  # type: ignore[no-untyped-def]
    """Joints (mm) of the tool tip ``tip`` (X, Y, Z mm, A, B deg) with a tool ``tool`` m
    long, and the decision: 0 inside the protected set, -1 no head pose (joints NaN), -2 a
    pose outside the protected set (the exact check's limits and the box, on the pose
    itself)."""
    if is_as_built(p) == 1:
        s = np.empty(N_AB_STATE)
        m = np.empty(N_MARGINS)
        if ab_machine_inverse(p, mc[_MZ0], tip, tool, joints, x, s) != 0:
            return -1
        if ab_pose_inside(p, s, m) != 1:
            return -2
        return 0
    if machine_inverse_tool_into(p, mc, tip, tool, joints, wk, x) != 0:
        return -1
    if decide_pose(p, wk, x) != 1:
        return -2
    return 0
