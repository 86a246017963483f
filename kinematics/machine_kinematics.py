"""Inverse and forward kinematics of the 5-axis machine: world (X, Y, Z, A, B) ↔ joints
(tx, ty, q1, q2, q3), vectorised over N samples.

World: the tool tip in the work frame, X, Y, Z in mm, and the attitude A = α, B = β of Eq. (2)
in degrees. Joints: the table's tx, ty and the three legs, in mm. A tool-length offset L (mm,
G43) puts the tip at L along the tool axis beyond the head's gauge point P = O' + e·w. The frames
are those of :mod:`powerhead.robot.machine`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.exceptions import InputError
from powerhead.kinematics.as_built_model import (
    forward_pose,
    inverse_pose,
    leg_readings,
    solution_of,
)
from powerhead.kinematics.attitude import (
    attitude_from_nutation,
    nutation_from_attitude,
    tilt_from_nutation,
)
from powerhead.kinematics.forward import forward_kinematics, forward_kinematics_numpy
from powerhead.kinematics.inverse import InverseSolution, solution_from_tilt
from powerhead.robot.as_built import AsBuiltHead, built_only, drawing_of
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.types import FloatArray


@dataclass(frozen=True)
class MachineInverse:
    """The joints of N world samples, and the head pose behind them.

    Attributes:
        joints: (N, 5) tx, ty, q1, q2, q3 in mm.
        head_pose: the head's IK solution of each sample (m, rad).
        reachable: (N,) False where the pose has no head pose (θ ≥ 90°, or the platform above
            the base); those rows of ``joints`` are NaN.
    """

    joints: FloatArray
    head_pose: InverseSolution
    reachable: NDArray[np.bool_]


def _column(name: str, value: ArrayLike) -> FloatArray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise InputError(name, arr.shape, "must be a scalar or a 1-D array")
    return arr


def _inverse_as_built(
    asb: AsBuiltHead, machine: Machine, w: FloatArray, length: FloatArray
) -> MachineInverse:
    """:func:`machine_inverse` of a head as built: the tool point's height and the tool axis
    to the Newton IK (its parasitic motions solved), the legs' readings as joints q1..q3."""
    theta, psi = nutation_from_attitude(np.radians(w[:, 3]), np.radians(w[:, 4]))
    c = np.cos(theta)
    z_tool = machine.z_zero - w[:, 2] * 1e-3 - length * c
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(w).all(axis=1) & np.isfinite(length) & (theta < 0.5 * np.pi)
        ok &= z_tool - asb.head.e * c > 0.0  # the platform below the base (as on the drawing)
    home = asb.head.e + 0.5 * (asb.head.limits.q_min + asb.head.limits.q_max)
    pose = inverse_pose(
        asb,
        z_tool=np.where(ok, z_tool, home),
        theta=np.where(ok, theta, 0.0),
        psi=np.where(ok, psi, 0.0),
    )
    ok &= pose.converged
    sol = solution_of(asb, replace(pose, converged=ok))
    tip = sol.tool_point + length[:, None] * sol.tool_axis
    readings = leg_readings(asb, sol)
    joints = np.column_stack([1e3 * tip[:, 0] - w[:, 0], 1e3 * tip[:, 1] + w[:, 1], 1e3 * readings])
    return MachineInverse(joints, sol, ok)


def machine_inverse(
    head: Head | AsBuiltHead, machine: Machine, world: ArrayLike, tool_length: ArrayLike = 0.0
) -> MachineInverse:
    """Joints (N, 5) of world samples ``world`` (N, 5) = X, Y, Z (mm), A, B (deg), with tool
    lengths (N,) or a scalar in mm. Of a head as built, q1..q3 are the legs' readings and the
    pose is its Newton IK's."""
    w = np.atleast_2d(np.asarray(world, dtype=float))
    if w.ndim != 2 or w.shape[1] != 5:
        raise InputError("world", w.shape, "must have shape (N, 5): X, Y, Z, A, B")
    length = np.broadcast_to(_column("tool_length", tool_length), w.shape[:1]) * 1e-3
    asb = built_only(head)
    if asb is not None:
        return _inverse_as_built(asb, machine, w, length)
    head = drawing_of(head)
    theta, psi = nutation_from_attitude(np.radians(w[:, 3]), np.radians(w[:, 4]))
    u, v = tilt_from_nutation(theta, psi)
    c = np.cos(theta)
    # Tip in the head frame (z only: x, y follow from the table), then the gauge point.
    z_tip = machine.z_zero - w[:, 2] * 1e-3
    z_platform = z_tip - length * c - head.e * c
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(w).all(axis=1) & (theta < 0.5 * np.pi) & (z_platform > 0.0)
    nan = np.where(ok, 0.0, np.nan)
    sol = solution_from_tilt(head, z_platform + nan, u + nan, v + nan, theta + nan, psi + nan)
    tip = sol.tool_point + length[:, None] * sol.tool_axis
    joints = np.column_stack([1e3 * tip[:, 0] - w[:, 0], 1e3 * tip[:, 1] + w[:, 1], 1e3 * sol.q])
    return MachineInverse(joints, sol, ok)


def machine_forward(
    head: Head | AsBuiltHead,
    machine: Machine,
    joints: ArrayLike,
    tool_length: ArrayLike = 0.0,
    *,
    reference: bool = False,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """World samples (N, 5) of joints (N, 5) = tx, ty, q1, q2, q3 (mm), and (N,) whether the
    head's FK converged (NaN rows where it did not). ``reference`` takes the numpy FK instead
    of the compiled one (the tests hold generated code to it)."""
    j = np.atleast_2d(np.asarray(joints, dtype=float))
    if j.ndim != 2 or j.shape[1] != 5:
        raise InputError("joints", j.shape, "must have shape (N, 5): tx, ty, q1, q2, q3")
    length = np.broadcast_to(_column("tool_length", tool_length), j.shape[:1]) * 1e-3
    asb = built_only(head)
    if asb is not None:  # the readings to the as-built Newton FK (numpy)
        pose = forward_pose(asb, j[:, 2:] * 1e-3)
        sol = solution_of(asb, pose)
        converged = pose.converged
    else:
        head = drawing_of(head)
        # Legs to 1e-14 m, so that the world comes back to 1e-9 mm after the lever arms.
        solve = forward_kinematics_numpy if reference else forward_kinematics
        fk = solve(head, j[:, 2:] * 1e-3, tol=1e-14)
        sol = fk.inverse(head)
        converged = fk.converged
    tip = sol.tool_point + length[:, None] * sol.tool_axis
    alpha, beta = attitude_from_nutation(sol.theta, sol.psi)
    world = np.column_stack(
        [
            1e3 * tip[:, 0] - j[:, 0],
            j[:, 1] - 1e3 * tip[:, 1],
            1e3 * (machine.z_zero - tip[:, 2]),
            np.degrees(alpha),
            np.degrees(beta),
        ]
    )
    return world, converged
