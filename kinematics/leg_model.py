"""The closed-form leg geometry of the 3-RPS head in the tilt coordinates (z, u, v).

With the tilt vector s = ez × w = (u, v, 0), c = cos θ = √(1 − u² − v²) and k = 1/(1 + c),
the platform rotation of Eq. (1) with ϕ = −ψ is R = c·I + [s]× + k·s·sᵀ (a rotation about a
horizontal axis), and the platform centre of Eq. (6) (without the e·w term) is

    o = (a·k·u·v, (a/2)·k·(u² − v²), z).

Leg i's vector is L_i = A_i − B_i = o + a·R·r_i − b·r_i with r_i = [cos φ_i, sin φ_i, 0]; its
component along the tangent t_i = [−sin φ_i, cos φ_i, 0] vanishes, which is the revolute
constraint of Eq. (5) with the tangent axis (docs/conventions.md). Everything here is rational
in (u, v) but for c, so it is smooth at θ = 0.

Arrays are laid out leg-first: inputs ``(N,)``, per-leg outputs ``(3, N)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from powerhead.kinematics import leg_formula as lf
from powerhead.robot.head import Head
from powerhead.types import FloatArray


def leg_directions(head: Head) -> tuple[FloatArray, FloatArray]:
    """cos φ_i and sin φ_i as ``(3, 1)`` columns, ready to broadcast against ``(N,)``."""
    phi = np.asarray(head.phi, dtype=float)
    return np.cos(phi)[:, None], np.sin(phi)[:, None]


@dataclass(frozen=True)
class LegVectors:
    """Leg vectors L_i = A_i − B_i in the static frame, components of shape ``(3, N)``, in m."""

    x: FloatArray
    y: FloatArray
    z: FloatArray

    def lengths(self) -> FloatArray:
        """q_i = |L_i|, shape (3, N), in m."""
        return np.sqrt(self.x * self.x + self.y * self.y + self.z * self.z)


def cos_tilt(u: FloatArray, v: FloatArray) -> FloatArray:
    """c = cos θ = √(1 − u² − v²); NaN where u² + v² > 1."""
    return np.sqrt(1.0 - u * u - v * v)


def leg_vectors(head: Head, z: FloatArray, u: FloatArray, v: FloatArray) -> LegVectors:
    """L_i for platform height z (m) and tilt (u, v); inputs (N,), outputs (3, N)."""
    a, b = head.a, head.b
    rx, ry = leg_directions(head)
    c = cos_tilt(u, v)
    k = 1.0 / (1.0 + c)
    lx = lf.leg_xy.py_func(a, b, rx, c, k, lf.tilt_x.py_func(rx, ry, u, v))
    ly = lf.leg_xy.py_func(a, b, ry, c, k, lf.tilt_y.py_func(rx, ry, u, v))
    lz = lf.leg_z.py_func(a, rx, ry, z, u, v)
    return LegVectors(lx, ly, lz)


def leg_lengths_and_jacobian(
    head: Head, z: FloatArray, u: FloatArray, v: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """q_i and dq_i/d(z, u, v) for inputs of shape (N,).

    Returns:
        q: (3, N) leg lengths in m.
        jac: (3, 3, N), ``jac[i, j]`` = dq_i/dx_j with x = (z [m], u [-], v [-]); units m/m and m.
    """
    l2, half = leg_squares_and_half_gradient(head, z, u, v)
    q = np.sqrt(l2)
    # dq_i/dx_j = (L_i·∂L_i/∂x_j) / q_i.
    return q, half * (1.0 / q)[:, None]


def leg_squares_and_half_gradient(
    head: Head, z: FloatArray, u: FloatArray, v: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """|L_i|² and ½·∂|L_i|²/∂(z, u, v) = L_i·∂L_i/∂(z, u, v) for inputs of shape (N,): the
    equations and Jacobian of the forward kinematics' Newton iteration, with no square root.

    Returns:
        l2: (3, N) squared leg lengths, m².
        jac: (3, 3, N), ``jac[i, j]`` = L_i·∂L_i/∂x_j with x = (z [m], u [-], v [-]); m and m².
    """
    a, b = head.a, head.b
    rx, ry = leg_directions(head)
    c = cos_tilt(u, v)
    k = 1.0 / (1.0 + c)
    d = u * rx + v * ry
    px = lf.tilt_x.py_func(rx, ry, u, v)
    py = lf.tilt_y.py_func(rx, ry, u, v)
    lx = lf.leg_xy.py_func(a, b, rx, c, k, px)
    ly = lf.leg_xy.py_func(a, b, ry, c, k, py)
    lz = lf.leg_z.py_func(a, rx, ry, z, u, v)
    l2 = lx * lx + ly * ly + lz * lz
    inv_c = 1.0 / c
    dc_u = -u * inv_c
    dc_v = -v * inv_c
    kk = k * k * inv_c
    dk_u = kk * u
    dk_v = kk * v
    dlx_u = a * (dk_u * px + k * (v + d + u * rx) + dc_u * rx)
    dlx_v = a * (dk_v * px + k * u * (1.0 + ry) + dc_v * rx)
    dly_u = a * (dk_u * py + k * (u + v * rx) + dc_u * ry)
    dly_v = a * (dk_v * py + k * (d - v + v * ry) + dc_v * ry)
    jac = np.empty((3, 3, *np.shape(z)), dtype=float)
    jac[:, 0] = lz
    jac[:, 1] = lx * dlx_u + ly * dly_u + lz * a * ry
    jac[:, 2] = lx * dlx_v + ly * dly_v - lz * a * rx
    return l2, jac


def platform_center(head: Head, z: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    """o, the moving-platform centre O' in the static frame (Eq. 6 without e·w), (N, 3), m."""
    c = cos_tilt(u, v)
    k = 1.0 / (1.0 + c)
    return np.stack([head.a * k * u * v, 0.5 * head.a * k * (u * u - v * v), z], axis=-1)


def static_R_platform(u: FloatArray, v: FloatArray) -> FloatArray:
    """static_R_platform = c·I + [s]× + k·s·sᵀ of Eq. (1) with ϕ = −ψ, shape (N, 3, 3)."""
    c = cos_tilt(u, v)
    k = 1.0 / (1.0 + c)
    out = np.empty((*np.shape(u), 3, 3), dtype=float)
    out[..., 0, 0] = c + k * u * u
    out[..., 0, 1] = k * u * v
    out[..., 0, 2] = v
    out[..., 1, 0] = k * u * v
    out[..., 1, 1] = c + k * v * v
    out[..., 1, 2] = -u
    out[..., 2, 0] = -v
    out[..., 2, 1] = u
    out[..., 2, 2] = c
    return out


def joint_angles(
    head: Head, legs: LegVectors, q: FloatArray, u: FloatArray, v: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Revolute angles θ_i and spherical angles α_i, β_i, each (3, N), in rad.

    θ_i = atan2(L_i·r_i, L_i·ez), positive outward. α_i and β_i describe the leg direction w_i
    against the platform's own axes at A_i (R·t_i, R·r_i, w): α_i = asin(w_i·R·t_i) is its tilt
    towards the platform tangent, β_i = atan2(w_i·R·r_i, w_i·w) its tilt towards the radius.
    """
    rx, ry = leg_directions(head)
    c = cos_tilt(u, v)
    k = 1.0 / (1.0 + c)
    theta_i = np.arctan2(legs.x * rx + legs.y * ry, legs.z)
    inv_q = 1.0 / q
    wx, wy, wz = legs.x * inv_q, legs.y * inv_q, legs.z * inv_q
    d = u * rx + v * ry
    g = u * ry - v * rx
    # R·t_i = (−c·ry − k·u·g, c·rx − k·v·g, d) and R·r_i = (c·rx + k·u·d, c·ry + k·v·d, g).
    w_dot_t = wx * (-c * ry - k * u * g) + wy * (c * rx - k * v * g) + wz * d
    w_dot_r = wx * (c * rx + k * u * d) + wy * (c * ry + k * v * d) + wz * g
    w_dot_n = wx * v - wy * u + wz * c
    alpha_i = np.arcsin(np.clip(w_dot_t, -1.0, 1.0))
    beta_i = np.arctan2(w_dot_r, w_dot_n)
    return theta_i, alpha_i, beta_i
