"""The experiment of the paper's Section 5 in full: the model's circle beside the printed samples.

The paper's machine held the tool point at z_tool = 1.1687 m and turned the tool axis at
θ = 30° with ψ from 0° to 360° over 36 s; Table 4 prints only 23 of the measured samples (the
first 15 and the last 8) and Figs. 10-12 show the whole run. powerhead rebuilds the whole run
from the model (ψ = 360°·t/36 s, at Table 4's sample interval), overlays the printed samples,
and sets the model's ranges of the leg sum and of the pairwise leg differences beside the
paper's (2.2514-2.2521 m and 0-0.2164 m).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from powerhead.app.files.json_io import write_json
from powerhead.app.files.paper_tables import read_paper_table
from powerhead.app.files.table_io import write_columns
from powerhead.app.reports.plots import save
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.limits.checks.thresholds import Thresholds
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.types import FloatArray

Z_TOOL = 1.1687
THETA_DEG = 30.0
DURATION = 36.0
#: The paper's ranges of Section 5 (Figs. 11a and 12a), m.
PAPER_SUM_RANGE = (2.2514, 2.2521)
PAPER_DIFFERENCE_RANGE = (0.0, 0.2164)


def _pair_differences(q: FloatArray) -> FloatArray:
    """(N, 3) q1 − q2, q2 − q3, q3 − q1."""
    return q - np.roll(q, -1, axis=1)


def reconstruct(head: Head) -> dict[str, Any]:
    """The model's run (t, ψ, legs, sums, differences) and Table 4's samples beside it."""
    t4 = read_paper_table("table4")
    printed_t = t4["t"]
    printed_q = np.stack([t4["q1"], t4["q2"], t4["q3"]], axis=1)
    # Table 4's interval: its first 15 samples are evenly spaced.
    dt = float((printed_t[14] - printed_t[0]) / 14)
    t = np.arange(0.0, DURATION + 0.5 * dt, dt)
    psi = 2.0 * math.pi * t / DURATION
    theta = math.radians(THETA_DEG)
    q = inverse_kinematics(head, z_tool=Z_TOOL, theta=theta, psi=psi).q
    model_at_printed = inverse_kinematics(
        head, z_tool=Z_TOOL, theta=theta, psi=2.0 * math.pi * printed_t / DURATION
    ).q
    # The last printed samples lie past 36 s, where the machine has stopped (their legs hold
    # still) while the model's circle would go on: compare the samples within the run.
    within = printed_t <= DURATION
    residual = (printed_q - model_at_printed)[within]
    total, diff = q.sum(axis=1), _pair_differences(q)
    p_total, p_diff = printed_q.sum(axis=1), _pair_differences(printed_q)
    summary = {
        "z_tool_m": Z_TOOL,
        "theta_deg": THETA_DEG,
        "duration_s": DURATION,
        "sample_interval_s": dt,
        "samples": int(t.size),
        "leg_sum_range_m": {
            "model": [float(total.min()), float(total.max())],
            "paper": list(PAPER_SUM_RANGE),
            "printed_samples": [float(p_total.min()), float(p_total.max())],
        },
        "leg_difference_range_m": {
            "model": [0.0, float(np.abs(diff).max())],
            "paper": list(PAPER_DIFFERENCE_RANGE),
            "printed_samples": [float(np.abs(p_diff).min()), float(np.abs(p_diff).max())],
        },
        "printed_minus_model_m": {
            "rms": float(np.sqrt(np.mean(residual**2))),
            "max_abs": float(np.abs(residual).max()),
            "leg_sum_mean": float(np.mean((p_total - model_at_printed.sum(axis=1))[within])),
            "samples_compared": int(within.sum()),
            "samples_after_the_run": int((~within).sum()),
        },
    }
    return {
        "t": t,
        "psi": psi,
        "q": q,
        "printed_t": printed_t,
        "printed_q": printed_q,
        "summary": summary,
    }


def explanation(summary: dict[str, Any]) -> str:
    """The reproduced ranges beside the paper's, in words."""
    s, d = summary["leg_sum_range_m"], summary["leg_difference_range_m"]
    r = summary["printed_minus_model_m"]
    return (
        f"Leg sum: the model gives {s['model'][0]:.4f}-{s['model'][1]:.4f} m over the whole "
        f"circle, the paper {s['paper'][0]:.4f}-{s['paper'][1]:.4f} m, its printed samples "
        f"{s['printed_samples'][0]:.4f}-{s['printed_samples'][1]:.4f} m. Largest pairwise "
        f"difference: model {d['model'][1]:.4f} m, paper {d['paper'][1]:.4f} m. The "
        f"{r['samples_compared']} printed samples within the 36 s run differ from the model by "
        f"{1e3 * r['rms']:.2f} mm rms ({1e3 * r['max_abs']:.2f} mm at most; their sum is "
        f"{1e3 * r['leg_sum_mean']:+.2f} mm off on average; the {r['samples_after_the_run']} "
        "samples printed after 36 s hold still, the machine having stopped): the legs are "
        "printed to 0.1 mm, and a measured run carries encoder noise, the machine's own "
        "calibration and a tool point held only approximately at 1.1687 m, while the model's "
        "circle is exact."
    )


def write_experiment(
    head: Head,
    out: Path,
    thresholds: Thresholds,
    leg_speed_max: float,
    machine_leg_speed: float | None = None,
) -> dict[str, Any]:
    """experiment.csv, experiment.json and the figures (Fig. 5 and Figs. 10-12 analogues, leg
    speeds) into ``out``; returns the summary with the files. The leg speeds are drawn against
    the machine's leg limit (m/s; default the [machine] table's) and the guard's fault
    threshold ``leg_speed_max`` (m/s)."""
    out.mkdir(parents=True, exist_ok=True)
    run = reconstruct(head)
    t, q, psi = run["t"], run["q"], run["psi"]
    diff = _pair_differences(q)
    speed = np.gradient(q, t, axis=0)
    write_columns(
        out / "experiment.csv",
        {
            "t": t, "psi_deg": np.degrees(psi), "q1": q[:, 0], "q2": q[:, 1], "q3": q[:, 2],
            "Q": q.sum(axis=1), "q1_minus_q2": diff[:, 0], "q2_minus_q3": diff[:, 1],
            "q3_minus_q1": diff[:, 2], "v1": speed[:, 0], "v2": speed[:, 1], "v3": speed[:, 2],
        },
    )  # fmt: skip
    pt, pq = run["printed_t"], run["printed_q"]
    write_columns(
        out / "experiment_printed_samples.csv",
        {"t": pt, "q1": pq[:, 0], "q2": pq[:, 1], "q3": pq[:, 2], "Q": pq.sum(axis=1)},
    )
    summary = dict(run["summary"])
    summary["explanation"] = explanation(summary)

    # Fig. 5: the three legs against ψ (a symmetric three-phase pattern).
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(3):
        ax.plot(np.degrees(psi), q[:, i], lw=1.5, label=f"q{i + 1} (model)")
    ax.set_xlabel("ψ [deg]")
    ax.set_ylabel("leg length [m]")
    ax.set_title(
        f"Legs against ψ at z_tool = {Z_TOOL} m, θ = {THETA_DEG:g}° (cf. the paper's Fig. 5)"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, out / "fig5_legs_vs_psi.png")

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5))
    ax = axes[0, 0]
    for i in range(3):
        line = ax.plot(t, q[:, i], lw=1, label=f"q{i + 1} model")[0]
        ax.plot(pt, pq[:, i], "o", ms=3.5, color=line.get_color(), label=f"q{i + 1} Table 4")
    ax.set_title("Legs over the whole 36 s circle (cf. Fig. 10)")
    ax.set_ylabel("leg length [m]")
    ax.legend(fontsize=7, ncol=2)
    ax = axes[0, 1]
    ax.plot(t, q.sum(axis=1), lw=1, label="Q model")
    ax.plot(pt, pq.sum(axis=1), "o", ms=3.5, label="Q Table 4")
    ax.axhspan(*PAPER_SUM_RANGE, color="#7a5cff", alpha=0.2, label="paper's range (Fig. 11a)")
    ax.axhline(thresholds.Q_max, color="tab:red", lw=1, label=f"Q_max = {thresholds.Q_max:.6f}")
    ax.set_title("Leg sum against the active limit (cf. Fig. 11)")
    ax.set_ylabel("Q [m]")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    for i, name in enumerate(("q1 − q2", "q2 − q3", "q3 − q1")):
        ax.plot(t, diff[:, i], lw=1, label=name)
    for sign in (1, -1):
        ax.axhline(sign * thresholds.Qp_max, color="tab:red", lw=1)
    ax.axhline(PAPER_DIFFERENCE_RANGE[1], color="#7a5cff", lw=1, ls="--", label="paper's 0.2164 m")
    ax.set_title("Pairwise differences against ±Q'_max (cf. Fig. 12)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("difference [m]")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    for i in range(3):
        ax.plot(t, 1e3 * speed[:, i], lw=1, label=f"dq{i + 1}/dt")
    machine_max = Machine().leg_speed_max if machine_leg_speed is None else machine_leg_speed
    for sign in (1, -1):
        ax.axhline(sign * 1e3 * machine_max, color="tab:red", lw=1, ls="--",
                   label="machine's leg limit" if sign > 0 else None)  # fmt: skip
        ax.axhline(sign * 1e3 * leg_speed_max, color="tab:gray", lw=1, ls=":",
                   label="guard's fault threshold" if sign > 0 else None)  # fmt: skip
    ax.set_title(
        f"Leg speeds (machine limit ±{1e3 * machine_max:.0f} mm/s, "
        f"guard fault ±{1e3 * leg_speed_max:.0f} mm/s)"
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [mm/s]")
    ax.legend(fontsize=7)
    for a in axes.ravel():
        a.grid(alpha=0.3)
    save(fig, out / "experiment.png")
    summary["files"] = [
        "experiment.csv", "experiment_printed_samples.csv", "experiment.json",
        "fig5_legs_vs_psi.png", "experiment.png",
    ]  # fmt: skip
    write_json(out / "experiment.json", summary)
    return summary
