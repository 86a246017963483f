"""The Jacobian dq/d(z_platform, θ, ψ) of the leg lengths, vectorised over N poses.

It is the chain rule through the tilt coordinates: u = sin θ cos ψ, v = sin θ sin ψ, so
d(u, v)/dθ = cos θ·(cos ψ, sin ψ) and d(u, v)/dψ = sin θ·(−sin ψ, cos ψ). The ψ column
vanishes at θ = 0, where ψ is undefined.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from powerhead.kinematics.leg_model import leg_lengths_and_jacobian
from powerhead.robot.head import Head
from powerhead.types import FloatArray


def leg_jacobian(head: Head, z_platform: ArrayLike, theta: ArrayLike, psi: ArrayLike) -> FloatArray:
    """dq_i/d(z_platform, θ, ψ), shape (N, 3, 3): ``[n, i, j]`` = dq_i/dx_j.

    Units: column 0 in m/m, columns 1 and 2 in m/rad. Inputs in m and rad.
    """
    z, th, ps = np.broadcast_arrays(
        np.atleast_1d(np.asarray(z_platform, dtype=float)),
        np.atleast_1d(np.asarray(theta, dtype=float)),
        np.atleast_1d(np.asarray(psi, dtype=float)),
    )
    st, ct = np.sin(th), np.cos(th)
    sp, cp = np.sin(ps), np.cos(ps)
    _, jac = leg_lengths_and_jacobian(head, z, st * cp, st * sp)  # (3 legs, 3 params, N)
    out = np.empty((z.shape[0], 3, 3), dtype=float)
    out[:, :, 0] = jac[:, 0].T
    out[:, :, 1] = (jac[:, 1] * (ct * cp) + jac[:, 2] * (ct * sp)).T
    out[:, :, 2] = (jac[:, 1] * (-st * sp) + jac[:, 2] * (st * cp)).T
    return out
