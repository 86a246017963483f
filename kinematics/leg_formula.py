"""The leg vector L_i = A_i − B_i of the 3-RPS head, written once.

In the tilt coordinates (z, u, v) of :mod:`.leg_model`, with c = cos θ = √(1 − u² − v²),
k = 1/(1 + c), r_i = [cos φ_i, sin φ_i, 0] = [rx, ry, 0] and d = u·rx + v·ry, leg i's vector is

    L_x = a·(k·t_x + c·rx) − b·rx,   t_x = u·(v + d)
    L_y = a·(k·t_y + c·ry) − b·ry,   t_y = ½·(u² − v²) + v·d
    L_z = z + a·(u·ry − v·rx)

(m, for a, b, z in m). These functions are the only place the formula is written: the
compiled kernels (forward kinematics, the exact check, the machine) call them, numba inlines
them, the controller core renders them as C and Structured Text, and the numpy models call
their Python (``.py_func``), which broadcasts over arrays as it is. They call no other kernel,
so that their Python runs on arrays without numba.
"""

from __future__ import annotations

from powerhead.kernels import kernel


@kernel(cache=True, inline="always", error_model="numpy")
def tilt_x(rx, ry, u, v):  # type: ignore[no-untyped-def]
    """t_x = u·(v + d), d = u·rx + v·ry (dimensionless)."""
    return u * (v + (u * rx + v * ry))


@kernel(cache=True, inline="always", error_model="numpy")
def tilt_y(rx, ry, u, v):  # type: ignore[no-untyped-def]
    """t_y = ½·(u² − v²) + v·d, d = u·rx + v·ry (dimensionless)."""
    return 0.5 * (u * u - v * v) + v * (u * rx + v * ry)


@kernel(cache=True, inline="always", error_model="numpy")
def leg_xy(a, b, r, c, k, t):  # type: ignore[no-untyped-def]
    """L_x (r = rx, t = t_x) or L_y (r = ry, t = t_y): a·(k·t + c·r) − b·r, m."""
    return a * (k * t + c * r) - b * r


@kernel(cache=True, inline="always", error_model="numpy")
def leg_z(a, rx, ry, z, u, v):  # type: ignore[no-untyped-def]
    """L_z = z + a·(u·ry − v·rx), m."""
    return z + a * (u * ry - v * rx)
