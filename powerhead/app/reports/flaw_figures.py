"""The paper's flaw in pictures: attitude-plane maps of what each check accepts, and the largest
θ each check accepts against the platform height; with the tables they are drawn from."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, cast

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.projections.polar import PolarAxes
from matplotlib.ticker import FuncFormatter

from powerhead.app.files.table_io import write_columns
from powerhead.app.reports.plots import save
from powerhead.limits.checks.attitude_map import FAMILIES, AttitudeMap
from powerhead.types import FloatArray

#: Cell categories of a map and their colours.
CATEGORIES = (
    ("outside, rejected", "#ffffff"),
    ("inside, accepted by the certified check", "#b8e0b0"),
    ("inside, rejected by the certified check (false reject)", "#ff9f1a"),
    ("outside, accepted by the paper's check (false accept)", "#d62728"),
)
#: The paper's accepted boundary: purple, apart from the false accepts' red (where the paper's
#: check rejects the centre, a small dashed ring there is its false reject).
PAPER_BOUNDARY = "#7a0177"
FAMILY_MARKERS = {
    "q_min": "v",
    "q_max": "^",
    "theta_min": "<",
    "theta_max": ">",
    "alpha": "s",
    "beta": "D",
    "delta": "o",
    "z_tool": "x",
}


def _category(m: AttitudeMap) -> np.ndarray:
    cat = np.zeros(m.feasible.shape, dtype=int)
    cat[m.feasible & m.accepted["certified"]] = 1
    cat[m.false_rejects("certified")] = 2
    cat[m.false_accepts("paper")] = 3
    return cat


def map_table(maps: list[AttitudeMap]) -> dict[str, Any]:
    """Every cell of every map as columns (the data of the map figure)."""
    cols: dict[str, list[Any]] = {
        "z_platform": [], "theta_deg": [], "psi_deg": [], "feasible": [], "paper": [],
        "certified": [], "binding_family": [],
    }  # fmt: skip
    for m in maps:
        th, ps = np.meshgrid(np.degrees(m.theta), np.degrees(m.psi), indexing="ij")
        cols["z_platform"] += [m.z_platform] * th.size
        cols["theta_deg"] += th.ravel().tolist()
        cols["psi_deg"] += ps.ravel().tolist()
        cols["feasible"] += m.feasible.ravel().astype(int).tolist()
        cols["paper"] += m.accepted["paper"].ravel().astype(int).tolist()
        cols["certified"] += m.accepted["certified"].ravel().astype(int).tolist()
        cols["binding_family"] += [FAMILIES[f] for f in m.family.ravel()]
    return {k: np.asarray(v) for k, v in cols.items()}


def map_counts(maps: list[AttitudeMap]) -> dict[str, int]:
    """Cells over all maps: feasible, paper false accepts, certified false rejects."""
    return {
        "cells": int(sum(m.feasible.size for m in maps)),
        "feasible": int(sum(m.feasible.sum() for m in maps)),
        "paper_false_accepts": int(sum(m.false_accepts("paper").sum() for m in maps)),
        "certified_false_accepts": int(sum(m.false_accepts("certified").sum() for m in maps)),
        "certified_false_rejects": int(sum(m.false_rejects("certified").sum() for m in maps)),
    }


def plot_attitude_maps(maps: list[AttitudeMap], path: Path) -> None:
    """Polar maps (θ radial, ψ around), one per height: the categories of CATEGORIES, the
    boundaries of the feasible set and of each check's accepted set, and the paper's false
    accepts marked by the family of the limit they break."""
    cols = 2
    rows = math.ceil(len(maps) / cols)
    fig = plt.figure(figsize=(6.2 * cols, 5.6 * rows + 1.2))
    cmap = ListedColormap([c for _, c in CATEGORIES])
    for k, m in enumerate(maps):
        ax = cast(PolarAxes, fig.add_subplot(rows, cols, k + 1, projection="polar"))
        dpsi = m.psi[1] - m.psi[0]
        psi_edges = np.append(m.psi, m.psi[-1] + dpsi) - 0.5 * dpsi
        dth = np.degrees(m.theta[1] - m.theta[0])
        th_edges = np.append(np.degrees(m.theta), np.degrees(m.theta[-1]) + dth) - 0.5 * dth
        ax.pcolormesh(psi_edges, th_edges, _category(m), cmap=cmap, vmin=-0.5, vmax=3.5)
        psi_c = np.append(m.psi, m.psi[0] + 2 * np.pi)
        th_d = np.degrees(m.theta)

        for grid, color, style in (
            (m.feasible, "black", "solid"),
            (m.accepted["paper"], PAPER_BOUNDARY, "dashed"),
            (m.accepted["certified"], "#1f4e9c", "dotted"),
        ):
            wrapped = np.column_stack([grid, grid[:, :1]]).astype(float)
            if 0.0 < wrapped.mean() < 1.0:
                ax.contour(
                    psi_c, th_d, wrapped, levels=[0.5], colors=color, linestyles=style,
                    linewidths=1.4,
                )  # fmt: skip
        # The certified check's false rejects are thin slivers along the boundary: dots, so
        # they show at any size.
        fr = np.argwhere(m.false_rejects("certified"))
        if fr.size:
            ax.scatter(
                m.psi[fr[:, 1]], th_d[fr[:, 0]], s=7, c=CATEGORIES[2][1], edgecolors="#7a4100",
                linewidths=0.3, zorder=3,
            )  # fmt: skip
        # One marker per family and 10° of ψ, at the outermost false accept: the family reads
        # at a glance instead of merging into a hatch.
        fa = np.argwhere(m.false_accepts("paper"))
        fams = m.family[fa[:, 0], fa[:, 1]]
        bins = (m.psi[fa[:, 1]] // np.radians(10.0)).astype(int)
        for fam_index in np.unique(fams):
            cells, cell_bins = fa[fams == fam_index], bins[fams == fam_index]
            order = np.lexsort((-cells[:, 0], cell_bins))  # by bin, the largest θ first
            sel = cells[order][np.unique(cell_bins[order], return_index=True)[1]]
            fam = FAMILIES[fam_index]
            ax.scatter(
                m.psi[sel[:, 1]], th_d[sel[:, 0]] + 1.5, s=22, c="#5b0a0a",
                edgecolors="white", linewidths=0.5, marker=FAMILY_MARKERS.get(fam, "."), zorder=4,
            )  # fmt: skip
        n_fa = int(m.false_accepts("paper").sum())
        n_fr = int(m.false_rejects("certified").sum())
        ax.set_title(
            f"z_platform = {m.z_platform:.3f} m: {n_fa} paper false accepts, "
            f"{n_fr} certified false rejects",
            fontsize=10,
        )
        ax.set_rlim(0, th_d[-1])
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"θ {v:.0f}°"))
        ax.set_rlabel_position(100)
        ax.tick_params(labelsize=8)
    handles: list[Any] = [Patch(facecolor=c, edgecolor="0.4", label=lab) for lab, c in CATEGORIES]
    handles += [
        Line2D([], [], color="black", label="feasible boundary (Table 1)"),
        Line2D([], [], color=PAPER_BOUNDARY, ls="--", label="paper's check: accepted boundary"),
        Line2D([], [], color="#1f4e9c", ls=":", label="certified check: accepted boundary"),
    ]
    handles += [
        Line2D([], [], ls="", marker=mk, color="#5b0a0a", label=f"false accepts breaking {fam}")
        for fam, mk in FAMILY_MARKERS.items()
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("Attitude plane (θ radial in degrees, ψ around): what each check accepts", y=0.995)
    fig.tight_layout(rect=(0, 0.09, 1, 0.98))
    save(fig, path)


def plot_theta_reach(
    z: FloatArray,
    reach: dict[str, FloatArray],
    path: Path,
    paper_claim_deg: float = 40.0,
    box: tuple[float, float, float] | None = None,
) -> None:
    """The largest θ each check accepts at some ψ against z_platform, beside the feasible
    (reachable, some ψ) and dexterous (every ψ) θ_max, with the paper's stated 40°."""
    fig, ax = plt.subplots(figsize=(10, 4.8))
    styles = {
        "feasible": ("reachable θ_max (feasible at some ψ)", "black", "-"),
        "dexterous": ("dexterous θ_max (feasible at every ψ)", "0.45", "-"),
        "paper": ("largest θ the paper's check accepts", "#d62728", "--"),
        "certified": ("largest θ the certified check accepts", "#1f4e9c", ":"),
    }
    for key, (label, color, ls) in styles.items():
        if key in reach:
            ax.plot(z, np.degrees(reach[key]), color=color, ls=ls, lw=1.8, label=label)
    ax.axhline(paper_claim_deg, color="#7a5cff", lw=1, label="the paper's stated θ range (40°)")
    if box is not None:
        lo, hi, th = box
        ax.add_patch(
            plt.Rectangle((lo, 0), hi - lo, th, fill=False, ec="#b42318", lw=1, ls="-.",
                          label=f"the paper's box (θ ≤ {th:g}°)")
        )  # fmt: skip
    ax.set_xlabel("z_platform [m]")
    ax.set_ylabel("θ [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.set_title("Largest nutation each check accepts, against the true limits")
    save(fig, path)


def write_flaw_figures(
    maps: list[AttitudeMap], z: FloatArray, reach: dict[str, FloatArray], out: Path,
    box: tuple[float, float, float] | None = None,
) -> dict[str, Path]:  # fmt: skip
    """The two figures and their data (attitude_maps.csv, theta_reach.csv) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "attitude_maps_csv": out / "attitude_maps.csv",
        "theta_reach_csv": out / "theta_reach.csv",
        "attitude_maps_png": out / "attitude_maps.png",
        "theta_reach_png": out / "theta_reach.png",
    }
    write_columns(files["attitude_maps_csv"], map_table(maps))
    write_columns(
        files["theta_reach_csv"],
        {"z_platform": z, **{f"{k}_theta_max_deg": np.degrees(v) for k, v in reach.items()}},
    )
    plot_attitude_maps(maps, files["attitude_maps_png"])
    plot_theta_reach(z, reach, files["theta_reach_png"], box=box)
    return files
