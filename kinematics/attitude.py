"""Attitude parameterisations of the tool axis w and the height conversion of Eq. (11).

Three descriptions of the same attitude, all in rad and all vectorised over ``(N,)`` arrays:

- (θ, ψ): nutation and precession of Eq. (1), R = Rz(ψ)·Rx(θ)·Rz(−ψ) (spin ϕ = −ψ, Eq. 6);
  w = R·ez = [sin ψ sin θ, −cos ψ sin θ, cos θ].
- (α, β): the rotations about x and y of Eq. (2), w = Ry(β)·Rx(α)·ez
  = [cos α sin β, −sin α, cos α cos β].
- (u, v) = sin θ·[cos ψ, sin ψ]: the tilt vector s = ez × w, smooth at θ = 0. powerhead's
  solvers work in (u, v) because ψ is undefined at θ = 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from powerhead.types import FloatArray


def tilt_from_nutation(theta: ArrayLike, psi: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(θ, ψ) in rad → tilt vector (u, v) = sin θ·[cos ψ, sin ψ] (dimensionless)."""
    theta = np.asarray(theta, dtype=float)
    psi = np.asarray(psi, dtype=float)
    s = np.sin(theta)
    return s * np.cos(psi), s * np.sin(psi)


def nutation_from_tilt(u: ArrayLike, v: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Tilt vector (u, v), with u² + v² < 1 → (θ ∈ [0, π/2), ψ ∈ [0, 2π)) in rad.

    ψ is set to 0 where θ = 0 (it is undefined there).
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    s = np.hypot(u, v)
    c = np.sqrt(np.maximum(1.0 - s * s, 0.0))
    theta = np.arctan2(s, c)
    psi = np.mod(np.arctan2(v, u), 2.0 * np.pi)
    psi = np.where(s > 0.0, psi, 0.0)
    # np.mod can return 2π itself for tiny negative angles.
    psi = np.where(psi >= 2.0 * np.pi, 0.0, psi)
    return theta, psi


def nutation_from_attitude(alpha: ArrayLike, beta: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Eq. (2): (α, β) in rad → (θ, ψ) in rad, with ψ ∈ [0, 2π) and ψ = 0 at θ = 0.

    Uses the tool axis rather than arccos(cos α cos β), which loses precision near θ = 0.
    """
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    # w = [cos α sin β, −sin α, cos α cos β] and w = [v, −u, c].
    u = np.sin(alpha)
    v = np.cos(alpha) * np.sin(beta)
    s = np.hypot(u, v)
    theta = np.arctan2(s, np.cos(alpha) * np.cos(beta))
    psi = np.mod(np.arctan2(v, u), 2.0 * np.pi)
    psi = np.where(s > 0.0, psi, 0.0)
    psi = np.where(psi >= 2.0 * np.pi, 0.0, psi)
    return theta, psi


def attitude_from_nutation(theta: ArrayLike, psi: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Inverse of Eq. (2): (θ, ψ) in rad → (α, β) in rad, α ∈ [−π/2, π/2], β ∈ (−π, π]."""
    u, v = tilt_from_nutation(theta, psi)
    c = np.cos(np.asarray(theta, dtype=float))
    return np.arcsin(np.clip(u, -1.0, 1.0)), np.arctan2(v, c)


def tool_axis(theta: ArrayLike, psi: ArrayLike) -> FloatArray:
    """w = R·ez in the static frame, shape (N, 3), from (θ, ψ) in rad."""
    theta = np.asarray(theta, dtype=float)
    psi = np.asarray(psi, dtype=float)
    s = np.sin(theta)
    return np.stack([np.sin(psi) * s, -np.cos(psi) * s, np.cos(theta)], axis=-1)


def z_tool_from_platform(z_platform: ArrayLike, theta: ArrayLike, e: float) -> FloatArray:
    """Eq. (11): z of the tool point = z_platform + e·cos θ, in m."""
    return np.asarray(z_platform, dtype=float) + e * np.cos(np.asarray(theta, dtype=float))


def z_platform_from_tool(z_tool: ArrayLike, theta: ArrayLike, e: float) -> FloatArray:
    """Eq. (11) solved for the platform centre: z_platform = z_tool − e·cos θ, in m."""
    return np.asarray(z_tool, dtype=float) - e * np.cos(np.asarray(theta, dtype=float))
