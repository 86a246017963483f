"""The paper's Tables 2, 3 and 4 (shipped in powerhead/data), read from CSV, and their reproduction.

Table 2: Q = q1 + q2 + q3, its max and min over ψ ∈ [0°, 360°), per (z_platform, θ).
Table 3: Q', the largest difference between two legs over ψ, per (z_platform, θ).
Table 4: the measured legs of the experiment of Section 5.
"""

from __future__ import annotations

import csv
from importlib import resources

import numpy as np

from powerhead.robot.head import Head
from powerhead.types import FloatArray
from powerhead.workspace.leg_tables import leg_difference_max, leg_sum_extrema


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
