"""The leg sum and leg difference over a ψ circle: the quantities of the paper's Tables 2 and 3.

Table 2: Q = q1 + q2 + q3, its max and min over ψ ∈ [0°, 360°), per (z_platform, θ).
Table 3: Q', the largest difference between two legs over ψ, per (z_platform, θ).
The thresholds of the paper's check (:mod:`powerhead.limits.checks.thresholds`) are taken from
them; :mod:`powerhead.app.files.paper_tables` sets them beside the paper's printed values.
"""

from __future__ import annotations

import numpy as np

from powerhead.kinematics.inverse import leg_lengths
from powerhead.robot.head import Head

#: ψ samples used to take maxima and minima over a circle (0.005° apart).
PSI_SAMPLES = 72_001


def leg_sum_extrema(head: Head, z_platform: float, theta: float) -> tuple[float, float]:
    """(max, min) over ψ of Q = q1 + q2 + q3 at (z_platform [m], θ [rad]), in m."""
    psi = np.linspace(0.0, 2.0 * np.pi, PSI_SAMPLES)
    total = leg_lengths(head, z_platform, theta, psi).sum(axis=1)
    return float(total.max()), float(total.min())


def leg_difference_max(head: Head, z_platform: float, theta: float) -> float:
    """max over ψ of the largest |q_i − q_j| at (z_platform [m], θ [rad]), in m."""
    psi = np.linspace(0.0, 2.0 * np.pi, PSI_SAMPLES)
    q = leg_lengths(head, z_platform, theta, psi)
    return float(np.abs(q - np.roll(q, 1, axis=1)).max())
