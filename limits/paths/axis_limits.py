"""World axis limits of a LinuxCNC machine, derived from the head so that no coordinated
move, rapid or jog drives a joint past its speed or acceleration.

LinuxCNC 2.9 limits a coordinated move, a rapid and a teleop jog per world axis
(``[AXIS_*] MAX_VELOCITY``, ``MAX_ACCELERATION``), never per joint, and every axis may run at its
limit at once. A joint's speed is then at most Σ_j G_ij·V_j, with G_ij the largest
|∂joint_i/∂axis_j| over the protected set, and its acceleration at most
Σ_j G_ij·A_j + Σ_jk H_ijk·V_j·V_k, with H_ijk the largest |∂²joint_i/∂axis_j∂axis_k|. The axis
limits share each joint's budget (the legs' ``leg_speed_max`` and ``leg_accel_max``, the
table's ``rapid_feed`` and ``leg_accel_max``) max-min fairly: every axis gets the same fraction
of the speed it could have alone, raised until a joint's budget is spent (progressive filling);
the axes that joint involves are then fixed, and the others go on. The curvature term takes at
most a quarter of a joint's acceleration budget (the speeds are lowered where it would take
more); the accelerations share the rest the same way.

G and H are the maxima over the feasible poses of a grid on (Z, A, B) (X and Y move the table
one to one), by central differences, raised by :data:`SAMPLING_MARGIN` for what falls between
the grid's points. The axes' travel is the protected set's bounding box on the same grid,
widened by one grid step, so it holds every protected pose.

Scaling the feed from the guard instead would react only after a leg has gone too fast; these
limits hold before the move starts, in LinuxCNC's own planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from powerhead.constraints.margins import margins_of
from powerhead.exceptions import InputError
from powerhead.kinematics.machine_kinematics import machine_inverse
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.as_built import AsBuiltHead, drawing_of
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.types import FloatArray

AXES = ("X", "Y", "Z", "A", "B")
JOINTS = ("tx", "ty", "q1", "q2", "q3")
#: The factor on the sampled G and H for what lies between the grid's points.
SAMPLING_MARGIN = 1.10
#: The share of a joint's acceleration budget the curvature term may take.
CURVATURE_SHARE = 0.25
#: Grid points per axis on (Z, A, B): the coarse search, then the refined grid.
COARSE, FINE = 41, 49
#: The longest tool the machine's axis limits hold for, mm (a longer tool moves the tip faster
#: at a tilt).
MAX_TOOL_MM = 100.0
#: Differentiation steps: Z in mm, A and B in degrees.
_STEP = np.array([1e-2, 1e-2, 1e-2])


@dataclass(frozen=True)
class AxisLimits:
    """Limits of the world axes X, Y, Z (mm), A, B (deg).

    Attributes:
        lower, upper: (5,) the axes' travel (mm, deg): the protected set's bounding box.
        velocity: (5,) MAX_VELOCITY (mm/s, deg/s).
        acceleration: (5,) MAX_ACCELERATION (mm/s², deg/s²).
        gain: (5, 5) G_ij, the largest |∂joint_i/∂axis_j| (mm/mm, mm/deg).
        joint_speed, joint_accel: (5,) the largest joint speed (mm/s) and acceleration (mm/s²)
            these limits allow, by the bounds in the module docstring.
        samples: how many feasible grid poses the maxima were taken over.
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    gain: FloatArray
    joint_speed: FloatArray
    joint_accel: FloatArray
    samples: int

    def stop_time(self, brake_fraction: float) -> float:
        """The longest a coordinated move takes to stop when the planner brakes at
        ``brake_fraction`` of the move's acceleration: max_j V_j / (κ·A_j), s."""
        return float(np.max(self.velocity / (brake_fraction * self.acceleration)))


def _feasible(
    head: Head | AsBuiltHead, machine: Machine, box: OperatingBox, world: FloatArray
) -> np.ndarray:
    """(N,) whether world samples (N, 5) lie in the protected set (Table 1 and the box)."""
    inv = machine_inverse(head, machine, world)
    ok = inv.reachable.copy()
    if not ok.any():
        return ok
    sol = inv.head_pose
    with np.errstate(invalid="ignore"):
        m = margins_of(drawing_of(head), sol).values
        b = box.margins(sol.z_platform, sol.theta)
        ok &= np.all(m >= 0.0, axis=0) & np.all(b >= 0.0, axis=0)
    return ok


def _grid(lo: FloatArray, hi: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """World samples (n³, 5) on (Z, A, B) in [lo, hi] (3,), X = Y = 0, and the steps (3,)."""
    axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
    z, a, b = (g.ravel() for g in np.meshgrid(*axes, indexing="ij"))
    world = np.column_stack([np.zeros_like(z), np.zeros_like(z), z, a, b])
    return world, (hi - lo) / (n - 1)


def _box_of(world: FloatArray, ok: np.ndarray, step: FloatArray) -> tuple[FloatArray, FloatArray]:
    pts = world[ok][:, 2:]
    return pts.min(axis=0) - step, pts.max(axis=0) + step


def _derivatives(
    head: Head | AsBuiltHead, machine: Machine, world: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """|∂joint/∂axis| (N, 5, 3) and |∂²joint/∂axis∂axis| (N, 5, 3, 3) on (Z, A, B), by
    central differences."""
    n = len(world)

    def joints(dw: FloatArray) -> FloatArray:
        w = world.copy()
        w[:, 2:] += dw
        return machine_inverse(head, machine, w).joints

    f0 = joints(np.zeros(3))
    first = np.empty((n, 5, 3))
    second = np.empty((n, 5, 3, 3))
    plus, minus = [], []
    for j in range(3):
        e = np.zeros(3)
        e[j] = _STEP[j]
        plus.append(joints(e))
        minus.append(joints(-e))
        first[:, :, j] = (plus[j] - minus[j]) / (2 * _STEP[j])
        second[:, :, j, j] = (plus[j] - 2 * f0 + minus[j]) / _STEP[j] ** 2
    for j in range(3):
        for k in range(j + 1, 3):
            e = np.zeros(3)
            e[j], e[k] = _STEP[j], _STEP[k]
            f = np.zeros(3)
            f[j], f[k] = _STEP[j], -_STEP[k]
            mixed = (joints(e) - joints(f) - joints(-f) + joints(-e)) / (4 * _STEP[j] * _STEP[k])
            second[:, :, j, k] = second[:, :, k, j] = mixed
    return np.abs(first), np.abs(second)


def fair_share(gain: FloatArray, budget: FloatArray) -> FloatArray:
    """Axis limits (n_axes,) with gain @ limits <= budget, max-min fair in the fraction of
    what each axis could have alone (progressive filling). gain (n_joints, n_axes) >= 0."""
    n_j, n_a = gain.shape
    alone = np.full(n_a, np.inf)
    for a in range(n_a):
        used = gain[:, a] > 0
        if used.any():
            alone[a] = np.min(budget[used] / gain[used, a])
    out = np.zeros(n_a)
    free = np.isfinite(alone)
    while free.any():
        best, tight = np.inf, -1
        for i in range(n_j):
            grow = float(gain[i, free] @ alone[free])
            if grow <= 0:
                continue
            s = (budget[i] - float(gain[i, ~free] @ out[~free])) / grow
            if s < best:
                best, tight = s, i
        if tight < 0:
            break
        fix = free & (gain[tight] > 0)
        out[fix] = best * alone[fix]
        free &= ~fix
    return out


def derive_axis_limits(
    kin: Head | AsBuiltHead,
    machine: Machine,
    box: OperatingBox | None = None,
    tool_length: float = 0.0,
) -> AxisLimits:
    """The axis limits of the machine (see the module docstring); ``tool_length`` (mm) is the
    longest tool the limits hold for (a longer tool moves the tip faster at a tilt). A head as
    built (``kin``) gets its own: its Newton IK, its legs' readings."""
    box = box or OperatingBox()
    head = drawing_of(kin)
    if not (math.isfinite(tool_length) and tool_length >= 0):
        raise InputError("tool_length", tool_length, "must be a finite length >= 0 mm")
    lim = head.limits
    # Z spans every tip height a head pose can have; A and B the working mode.
    z_far = 1e3 * (machine.z_zero - 0.0)
    z_near = 1e3 * (machine.z_zero - (lim.q_max + head.e + head.a + 1e-3 * tool_length))
    lo = np.array([z_near, -89.0, -89.0])
    hi = np.array([z_far, 89.0, 89.0])
    world, step = _grid(lo, hi, COARSE)
    ok = _feasible(kin, machine, box, world)
    if not ok.any():
        raise InputError("limits", head.name, "admit no pose: the protected set is empty")
    lo, hi = _box_of(world, ok, step)
    world, step = _grid(lo, hi, FINE)
    ok = _feasible(kin, machine, box, world)
    lo, hi = _box_of(world, ok, step)
    first, second = _derivatives(kin, machine, world[ok])
    g3 = SAMPLING_MARGIN * first.max(axis=0)  # (5 joints, 3 axes: Z A B)
    h3 = SAMPLING_MARGIN * second.max(axis=0)
    gain = np.zeros((5, 5))
    gain[:, 2:] = g3
    gain[0, 0] = gain[1, 1] = 1.0  # tx = tip_x − X, ty = tip_y + Y
    hess = np.zeros((5, 5, 5))
    hess[:, 2:, 2:] = h3
    v_budget = 1e3 * np.array([machine.rapid_feed] * 2 + [machine.leg_speed_max] * 3)
    a_budget = 1e3 * np.full(5, machine.leg_accel_max)
    vel = fair_share(gain, v_budget)
    curv = np.einsum("ijk,j,k->i", hess, vel, vel)
    scale = np.min(np.sqrt(np.minimum(1.0, CURVATURE_SHARE * a_budget / np.maximum(curv, 1e-300))))
    vel = vel * scale
    curv = np.einsum("ijk,j,k->i", hess, vel, vel)
    acc = fair_share(gain, a_budget - curv)
    # X and Y: tx = tip_x − X and ty = tip_y + Y (mm) within the table's travel, over the tip's
    # parasitic offsets (at X = Y = 0 the joints are the tip's offsets).
    tip = machine_inverse(kin, machine, world[ok]).joints
    lower = np.array(
        [tip[:, 0].min() - 1e3 * machine.tx_max, 1e3 * machine.ty_min - tip[:, 1].max(), *lo]
    )
    upper = np.array(
        [tip[:, 0].max() - 1e3 * machine.tx_min, 1e3 * machine.ty_max - tip[:, 1].min(), *hi]
    )
    return AxisLimits(
        lower=lower,
        upper=upper,
        velocity=vel,
        acceleration=acc,
        gain=gain,
        joint_speed=gain @ vel,
        joint_accel=gain @ acc + curv,
        samples=int(ok.sum()),
    )


@lru_cache(maxsize=8)
def machine_axis_limits(
    head: Head | AsBuiltHead, machine: Machine, box: OperatingBox | None = None
) -> AxisLimits:
    """The axis limits of the machine ``export-linuxcnc`` writes (tools up to
    :data:`MAX_TOOL_MM`), which ``powerhead nc`` times programs with; cached per head."""
    return derive_axis_limits(head, machine, box, tool_length=MAX_TOOL_MM)
