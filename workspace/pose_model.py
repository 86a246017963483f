"""How the workspace judges and places a pose (z_platform, θ, ψ): the drawing's closed forms, or
the numerical inverse kinematics of a head as built.

The workspace search (:mod:`~powerhead.workspace.boundary_search`) needs three things of a pose:
its 22 Table 1 margins (m or rad), its tool point P (m, static frame) and the volume element of
the tool-point map (z_platform, θ, ψ) → P. :class:`PoseModel` gives them for either head:

- the drawing's (:class:`~powerhead.robot.head.Head`): Eq. (6)'s closed forms
  (:func:`~powerhead.constraints.margins.margins_from_tilt`), the tool point of the platform
  centre's parasitic motion, and |∂(x_P, y_P)/∂(θ, ψ)| (∂z_P/∂z_platform = 1 there);
- a head as built (:class:`~powerhead.robot.as_built.AsBuiltHead`): the pose with O' = P − e·w at
  z_platform and tool axis w(θ, ψ) solved by
  :func:`~powerhead.kinematics.as_built_model.inverse_pose` (the parasitic motion numerically),
  the margins of :func:`~powerhead.constraints.margins.margins_of` on it (−inf, outside, where
  the solve does not converge), and |det ∂P/∂(z_platform, θ, ψ)| by central differences.

On the drawing's joints the two agree: margins to 1e-15, volume elements to 1e-7 relative (a
test holds them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from powerhead.constraints.margins import margins_from_tilt, margins_of
from powerhead.kinematics.leg_model import cos_tilt, platform_center
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: Central-difference steps of the as-built volume element: m in z_platform, rad in θ and ψ.
DIFF_STEP = 1e-6


@dataclass(frozen=True)
class PoseModel:
    """The margins, tool points and volume element of poses of ``head``, or of ``as_built``
    (whose ``head`` is then ``head``) when given."""

    head: Head
    as_built: AsBuiltHead | None = None

    @classmethod
    def of(cls, head: Head | AsBuiltHead) -> PoseModel:
        """The model of a drawing's head or of a head as built."""
        if isinstance(head, AsBuiltHead):
            return cls(head.head, head)
        return cls(head)

    def margins(self, z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
        """(22, N) Table 1 margins (m or rad) of the poses (N,); −inf where a head as built's
        pose does not solve."""
        if self.as_built is None:
            s = np.sin(theta)
            return margins_from_tilt(self.head, z, s * np.cos(psi), s * np.sin(psi)).values
        from powerhead.kinematics.as_built_model import inverse_pose, solution_of

        pose = inverse_pose(self.as_built, z_platform=z, theta=theta, psi=psi)
        values = margins_of(self.head, solution_of(self.as_built, pose)).values
        return np.where(pose.converged[None, :], values, -np.inf)

    def tool_points(self, z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
        """(N, 3) tool points P (m, static frame) of the poses; NaN where a pose does not
        solve."""
        if self.as_built is None:
            s = np.sin(theta)
            return self.tool_points_of_tilt(z, s * np.cos(psi), s * np.sin(psi))
        from powerhead.kinematics.as_built_model import inverse_pose

        pose = inverse_pose(self.as_built, z_platform=z, theta=theta, psi=psi)
        return np.where(pose.converged[:, None], pose.tool_point, np.nan)

    def tool_points_of_tilt(self, z: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
        """(N, 3) tool points of the poses with tilt coordinates (u, v) = sin θ·(cos ψ, sin ψ):
        the drawing's P = O' + e·w, O' its platform centre (Eq. 6)."""
        if self.as_built is not None:
            theta = np.arcsin(np.minimum(np.hypot(u, v), 1.0))
            return self.tool_points(z, theta, np.arctan2(v, u))
        c = cos_tilt(u, v)
        return platform_center(self.head, z, u, v) + self.head.e * np.stack([v, -u, c], axis=-1)

    def volume_element(self, z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
        """The tool-point map's |det ∂P/∂(z_platform, θ, ψ)| (m³/rad²) at the poses (any equal
        shapes)."""
        shape = np.shape(theta)
        z, theta, psi = (np.broadcast_to(x, shape).ravel() for x in (z, theta, psi))
        if self.as_built is None:
            return tool_xy_jacobian_det(self.head, theta, psi).reshape(shape)
        h = DIFF_STEP
        n = theta.size
        t_lo = np.maximum(theta - h, 0.0)  # θ >= 0: at θ < h the stencil moves up a little
        zs = np.concatenate([z + h, z - h, z, z, z, z])
        ts = np.concatenate([theta, theta, t_lo + 2.0 * h, t_lo, theta, theta])
        ps = np.concatenate([psi, psi, psi, psi, psi + h, psi - h])
        p = self.tool_points(zs, ts, ps).reshape(6, n, 3)
        jac = np.stack([p[0] - p[1], p[2] - p[3], p[4] - p[5]], axis=2) / (2.0 * h)
        return np.abs(np.linalg.det(jac)).reshape(shape)


def tool_xy_jacobian_det(head: Head, theta: FloatArray, psi: FloatArray) -> FloatArray:
    """|∂(x_P, y_P)/∂(θ, ψ)| of the drawing's tool point (Eq. 6), in m²/rad²."""
    a, e = head.a, head.e
    s, c = np.sin(theta), np.cos(theta)
    s2, c2 = np.sin(2.0 * psi), np.cos(2.0 * psi)
    sp, cp = np.sin(psi), np.cos(psi)
    x_t = 0.5 * a * s * s2 + e * c * sp
    y_t = 0.5 * a * s * c2 - e * c * cp
    x_p = a * (1.0 - c) * c2 + e * s * cp
    y_p = -a * (1.0 - c) * s2 + e * s * sp
    return np.abs(x_t * y_p - x_p * y_t)
