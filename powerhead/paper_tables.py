"""The paper's Tables 2, 3 and 4 (shipped in powerhead/data), and their reproduction.

Table 2: Q = q1 + q2 + q3, its max and min over ψ ∈ [0°, 360°), per (z_platform, θ).
Table 3: Q', the largest difference between two legs over ψ, per (z_platform, θ).
Table 4: the measured legs of the experiment of Section 5.
"""

from __future__ import annotations

import csv
from importlib import resources

import numpy as np

from powerhead.kinematics.attitude import FloatArray
from powerhead.kinematics.inverse import leg_lengths
from powerhead.robot.head import Head

#: ψ samples used to take maxima and minima over a circle (0.005° apart).
PSI_SAMPLES = 72_001


def read_paper_table(name: str) -> dict[str, FloatArray]:
    """Columns of a shipped paper table ("table2", "table3" or "table4") as float arrays."""
    files = {
        "table2": "paper_table2_leg_sum.csv",
        "table3": "paper_table3_leg_difference.csv",
        "table4": "paper_table4_experiment_legs.csv",
    }
    text = resources.files("powerhead").joinpath("data", files[name]).read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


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


def reproduce_table2(head: Head) -> dict[str, FloatArray]:
    """The paper's Table 2 beside powerhead's values for the same (z_platform, θ) rows."""
    paper = read_paper_table("table2")
    ours = np.array(
        [
            leg_sum_extrema(head, z, np.radians(t))
            for z, t in zip(paper["z_platform"], paper["theta_deg"], strict=True)
        ]
    )
    return {**paper, "Q_max_powerhead": ours[:, 0], "Q_min_powerhead": ours[:, 1]}


def reproduce_table3(head: Head) -> dict[str, FloatArray]:
    """The paper's Table 3 beside powerhead's values for the same (z_platform, θ) rows."""
    paper = read_paper_table("table3")
    ours = np.array(
        [
            leg_difference_max(head, z, np.radians(t))
            for z, t in zip(paper["z_platform"], paper["theta_deg"], strict=True)
        ]
    )
    return {**paper, "Qp_max_powerhead": ours}
