"""Analytic inverse kinematics of Eq. (1) to (9): leg lengths and joint angles from a pose.

A pose is the height of either the platform centre O' or the tool point P (Eq. 11; the caller
always says which), and the tool-axis attitude as nutation/precession (θ, ψ) or as the (α, β)
of Eq. (2). Everything is vectorised over N poses; per-leg arrays are ``(N, 3)`` (pose, leg) and
per-leg vectors ``(N, 3, 3)`` (pose, leg, xyz), all in the static frame O-xyz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from powerhead.chunks import map_chunks
from powerhead.exceptions import InputError
from powerhead.kinematics.attitude import (
    nutation_from_attitude,
    tilt_from_nutation,
    z_platform_from_tool,
)
from powerhead.kinematics.leg_model import (
    cos_tilt,
    joint_angles,
    leg_directions,
    leg_vectors,
    platform_center,
    static_R_platform,
)
from powerhead.robot.head import Head
from powerhead.types import FloatArray


@dataclass(frozen=True)
class InverseSolution:
    """Everything the analytic inverse kinematics gives for N poses (static frame, m and rad).

    Attributes:
        z_platform, z_tool: (N,) heights of O' and of P.
        theta, psi, spin: (N,) nutation θ, precession ψ, spin ϕ = −ψ.
        q: (N, 3) leg lengths q_i.
        leg_axes: (N, 3, 3) leg unit vectors w_i, from B_i towards A_i.
        a_points, b_points: (N, 3, 3) spherical joint centres A_i and revolute centres B_i.
        platform_center: (N, 3) O', with the parasitic x and y of Eq. (6).
        static_R_platform: (N, 3, 3) R of Eq. (1).
        tool_axis: (N, 3) w = R·ez.
        tool_point: (N, 3) P = O' + e·w.
        theta_i: (N, 3) revolute angles, from ez in the radial plane, positive outward.
        alpha_i, beta_i: (N, 3) spherical angles: the leg direction in the platform frame at A_i,
            tilted by α_i towards the platform tangent and by β_i towards the platform radius.
    """

    z_platform: FloatArray
    z_tool: FloatArray
    theta: FloatArray
    psi: FloatArray
    spin: FloatArray
    q: FloatArray
    leg_axes: FloatArray
    a_points: FloatArray
    b_points: FloatArray
    platform_center: FloatArray
    static_R_platform: FloatArray
    tool_axis: FloatArray
    tool_point: FloatArray
    theta_i: FloatArray
    alpha_i: FloatArray
    beta_i: FloatArray


def _as_1d(name: str, value: ArrayLike) -> FloatArray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise InputError(name, arr.shape, "must be a scalar or a 1-D array")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{name}[{i}]", float(arr[i]), "must be finite")
    return arr


#: The largest platform height a pose may have, m: far beyond any machine, and small enough
#: that the leg lengths stay finite.
MAX_HEIGHT = 1000.0


def resolve_pose(
    head: Head,
    *,
    z_platform: ArrayLike | None = None,
    z_tool: ArrayLike | None = None,
    theta: ArrayLike | None = None,
    psi: ArrayLike | None = None,
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate a pose given in any accepted form → (z_platform, θ, ψ), each (N,), m and rad.

    Exactly one of ``z_platform``/``z_tool`` and one of the pairs (θ, ψ)/(α, β) must be given.
    θ must lie in [0, π/2) and the platform must lie below the base (z_platform > 0).
    """
    if (z_platform is None) == (z_tool is None):
        raise InputError("z", None, "give exactly one of z_platform and z_tool")
    by_nutation = theta is not None or psi is not None
    by_attitude = alpha is not None or beta is not None
    if by_nutation == by_attitude:
        raise InputError("attitude", None, "give either theta and psi, or alpha and beta")
    if by_nutation:
        if theta is None or psi is None:
            raise InputError("attitude", None, "give both theta and psi")
        th = _as_1d("theta", theta)
        ps = _as_1d("psi", psi)
    else:
        if alpha is None or beta is None:
            raise InputError("attitude", None, "give both alpha and beta")
        th, ps = nutation_from_attitude(_as_1d("alpha", alpha), _as_1d("beta", beta))
    th, ps = np.broadcast_arrays(th, ps)
    bad = (th < 0.0) | (th >= np.pi / 2.0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"theta[{i}]", f"{np.degrees(th[i]):.6g} deg", "must lie in [0, 90) deg")
    if z_platform is not None:
        zp = _as_1d("z_platform", z_platform)
    else:
        zp = z_platform_from_tool(_as_1d("z_tool", z_tool), th, head.e)  # type: ignore[arg-type]
    zp, th, ps = (np.array(x, dtype=float) for x in np.broadcast_arrays(zp, th, ps))
    bad = zp <= 0.0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"z_platform[{i}]", float(zp[i]), "must be > 0 m (the platform lies below the base)"
        )
    far = zp > MAX_HEIGHT
    if far.any():
        i = int(np.flatnonzero(far)[0])
        raise InputError(
            f"z_platform[{i}]", float(zp[i]), f"is beyond any head: give at most {MAX_HEIGHT:g} m"
        )
    return zp, th, ps


def leg_lengths(head: Head, z_platform: ArrayLike, theta: ArrayLike, psi: ArrayLike) -> FloatArray:
    """The fast path of Eq. (7): q_i only, shape (N, 3), in m. Inputs in m and rad, unchecked.

    Large inputs are processed in cache-sized chunks (see :mod:`powerhead.chunks`).
    """
    z, th, ps = (
        np.ascontiguousarray(x, dtype=float)
        for x in np.broadcast_arrays(
            np.atleast_1d(np.asarray(z_platform, dtype=float)),
            np.atleast_1d(np.asarray(theta, dtype=float)),
            np.atleast_1d(np.asarray(psi, dtype=float)),
        )
    )

    def legs(zc: FloatArray, tc: FloatArray, pc: FloatArray) -> FloatArray:
        u, v = tilt_from_nutation(tc, pc)
        return leg_vectors(head, zc, u, v).lengths()

    return map_chunks(legs, z, th, ps, rows=3).T


def inverse_kinematics(
    head: Head,
    *,
    z_platform: ArrayLike | None = None,
    z_tool: ArrayLike | None = None,
    theta: ArrayLike | None = None,
    psi: ArrayLike | None = None,
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
) -> InverseSolution:
    """Eq. (1)-(9) for N poses; see :func:`resolve_pose` for the accepted inputs (m, rad)."""
    zp, th, ps = resolve_pose(
        head, z_platform=z_platform, z_tool=z_tool, theta=theta, psi=psi, alpha=alpha, beta=beta
    )
    u, v = tilt_from_nutation(th, ps)
    return solution_from_tilt(head, zp, u, v, th, ps)


def solution_from_tilt(
    head: Head,
    z: FloatArray,
    u: FloatArray,
    v: FloatArray,
    theta: FloatArray,
    psi: FloatArray,
) -> InverseSolution:
    """Build the full solution from the tilt coordinates (z, u, v) and the matching (θ, ψ)."""
    legs = leg_vectors(head, z, u, v)
    q = legs.lengths()  # (3, N)
    rx, ry = leg_directions(head)
    c = cos_tilt(u, v)
    theta_i, alpha_i, beta_i = joint_angles(head, legs, q, u, v)
    wx, wy, wz = legs.x / q, legs.y / q, legs.z / q

    center = platform_center(head, z, u, v)
    axis = np.stack([v, -u, c], axis=-1)
    b_pts = np.stack([head.b * rx, head.b * ry, np.zeros_like(rx)], axis=-1)  # (3, 1, 3)
    leg_vec = np.stack([legs.x, legs.y, legs.z], axis=-1)  # (3, N, 3)
    a_pts = b_pts + leg_vec
    return InverseSolution(
        z_platform=z,
        z_tool=z + head.e * c,
        theta=theta,
        psi=psi,
        spin=-psi,
        q=q.T.copy(),
        leg_axes=np.stack([wx, wy, wz], axis=-1).transpose(1, 0, 2).copy(),
        a_points=a_pts.transpose(1, 0, 2).copy(),
        b_points=np.broadcast_to(b_pts[:, 0, :], (z.shape[0], 3, 3)).copy(),
        platform_center=center,
        static_R_platform=static_R_platform(u, v),
        tool_axis=axis,
        tool_point=center + head.e * axis,
        theta_i=theta_i.T.copy(),
        alpha_i=alpha_i.T.copy(),
        beta_i=beta_i.T.copy(),
    )
