"""matplotlib PNG plots of a workspace and of the paper's tables (Agg backend, atomic writes)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath
from matplotlib.ticker import FuncFormatter, MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from powerhead._atomic import atomic_path
from powerhead.constraints.margins import LEG_FAMILIES, MARGIN_FAMILY
from powerhead.robot.head import Head
from powerhead.workspace.boundary_search import Workspace

if TYPE_CHECKING:  # trimesh takes over a second to import; nc's plots do not need it
    import trimesh

FAMILY_COLORS = dict(
    zip(
        [*LEG_FAMILIES, "z_tool", "none"],
        [plt.get_cmap("tab10")(k) for k in range(10)],
        strict=False,
    )
)


def save(fig: Figure, path: Path, tight: bool = True) -> None:
    """Save a figure as PNG atomically and close it; ``tight`` crops it to its content (one
    more layout pass: a figure with fixed margins saves faster without)."""
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight" if tight else None)
    plt.close(fig)


def _shade(mesh: trimesh.Trimesh, light: np.ndarray) -> np.ndarray:
    """Face colours: the height (z_tool) through a colour map, dimmed by Lambert shading."""
    z = mesh.triangles_center[:, 2]
    base = plt.get_cmap("viridis")((z - z.min()) / max(np.ptp(z), 1e-12))
    lam = np.abs(mesh.face_normals @ (light / np.linalg.norm(light)))
    base[:, :3] *= (0.3 + 0.7 * lam)[:, None]
    return base


def _coarsened(mesh: trimesh.Trimesh, cell: float) -> trimesh.Trimesh:
    """The mesh with its vertices snapped to a ``cell`` (m) grid and merged: a closed surface
    of a few ten thousand faces that matplotlib draws in seconds (for pictures only)."""
    out = mesh.copy()
    out.vertices = np.round(out.vertices / cell) * cell
    out.merge_vertices()
    out.update_faces(out.nondegenerate_faces())
    out.update_faces(out.unique_faces())
    out.remove_unreferenced_vertices()
    return out


def _projected(
    ax: Any, sub: trimesh.Trimesh, colors: np.ndarray, axes: tuple[int, int], depth: int
) -> None:
    """The mesh drawn flat on ``ax``: its triangles projected on the two coordinates ``axes``,
    far ones first (the viewer looks along +``depth``), edges in the face colour (no moiré
    from hairline gaps)."""
    tri = sub.triangles
    order = np.argsort(-tri[:, :, depth].mean(axis=1))
    flat = tri[order][:, :, list(axes)]
    ax.add_collection(
        PolyCollection(flat, facecolors=colors[order], edgecolors=colors[order], linewidths=0.4)
    )
    ax.set_aspect("equal")
    ax.autoscale_view()


def plot_envelope(ws: Workspace, mesh: trimesh.Trimesh, path: Path) -> None:
    """The tool-point envelope as a shaded surface coloured by height: an oblique 3-D view,
    and the side (x–z_tool, seen along +y) and top (x–y, seen from the base along +z) views
    drawn flat. Head frame, z_tool drawn downwards as in the machine."""
    fig = plt.figure(figsize=(16, 5.6))
    fig.subplots_adjust(left=0.02, right=0.9, wspace=0.32)
    sub = _coarsened(mesh, cell=0.007)
    colors = _shade(sub, np.array([0.4, -0.6, -0.7]))
    v = mesh.vertices
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.add_collection3d(Poly3DCollection(sub.triangles, facecolors=colors, edgecolor="none"))
    ax.set_xlim(v[:, 0].min(), v[:, 0].max())
    ax.set_ylim(v[:, 1].min(), v[:, 1].max())
    ax.set_zlim(v[:, 2].max(), v[:, 2].min())
    ax.view_init(elev=20.0, azim=-60.0)
    ax.set_proj_type("ortho")
    ax.set_box_aspect((np.ptp(v[:, 0]), np.ptp(v[:, 1]), np.ptp(v[:, 2])), zoom=0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z_tool [m]", labelpad=8)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_title("oblique", fontsize=10)
    side = fig.add_subplot(1, 3, 2)
    _projected(side, sub, colors, (0, 2), depth=1)
    side.invert_yaxis()
    side.set_xlabel("x [m]")
    side.set_ylabel("z_tool [m]")
    side.set_title("side (x–z_tool), seen along +y; the table is below", fontsize=10)
    top = fig.add_subplot(1, 3, 3)
    _projected(top, sub, colors, (0, 1), depth=2)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("top (x–y), seen from the base", fontsize=10)
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(v[:, 2].min(), v[:, 2].max()))
    fig.colorbar(sm, cax=fig.add_axes((0.92, 0.2, 0.012, 0.6)), label="z_tool [m]")
    fig.suptitle(
        f"Reachable tool-point workspace of head {ws.head.name!r} "
        f"(volume {ws.volume_tool * 1e3:.1f} L), coloured by height"
    )
    save(fig, path)


def envelope_sections(mesh: trimesh.Trimesh, levels: np.ndarray) -> dict[str, np.ndarray]:
    """Sections of the envelope at the z_tool ``levels`` (m), as columns z_tool, loop, x, y:
    each closed outline is a loop, its points in order (the last repeats the first)."""
    cols: dict[str, list[float]] = {"z_tool": [], "loop": [], "x": [], "y": []}
    loop = 0
    for z in levels:
        section = mesh.section(plane_origin=[0.0, 0.0, float(z)], plane_normal=[0.0, 0.0, 1.0])
        if section is None:
            continue
        for pts in section.discrete:
            pts = np.asarray(pts)
            cols["z_tool"] += [float(z)] * len(pts)
            cols["loop"] += [loop] * len(pts)
            cols["x"] += pts[:, 0].tolist()
            cols["y"] += pts[:, 1].tolist()
            loop += 1
    return {k: np.asarray(v) for k, v in cols.items()}


def _region_path(loops: list[np.ndarray]) -> MplPath:
    """One filled region from its boundary loops (k, 2): a loop inside an odd number of the
    others is a hole. Outer loops run counter-clockwise and holes clockwise, so the region fills
    alike under the nonzero and the even-odd rule."""
    shapes = [MplPath(loop) for loop in loops]
    parts = []
    for i, loop in enumerate(loops):
        depth = sum(shapes[j].contains_point(loop[0]) for j in range(len(loops)) if j != i)
        x, y = loop[:, 0], loop[:, 1]
        ccw = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) > 0.0
        hole = depth % 2 == 1
        parts.append(loop if ccw != hole else loop[::-1])
    verts = np.concatenate([np.vstack([p, p[:1]]) for p in parts])
    codes = np.concatenate(
        [[MplPath.MOVETO] + [MplPath.LINETO] * (len(p) - 1) + [MplPath.CLOSEPOLY] for p in parts]
    )
    return MplPath(verts, codes)


def plot_sections(ws: Workspace, sections: dict[str, np.ndarray], path: Path) -> None:
    """The tool-point workspace cut at several z_tool, like the paper's Fig. 4 stereogram: one
    panel per height, the reachable region filled."""
    levels = np.unique(sections["z_tool"])
    cols = 3
    rows = max(1, math.ceil(len(levels) / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False, constrained_layout=True
    )
    cmap = plt.get_cmap("viridis")
    span = max(np.ptp(levels), 1e-12) if levels.size else 1.0
    pad = 0.02
    lim_x = (sections["x"].min() - pad, sections["x"].max() + pad) if levels.size else (-1, 1)
    lim_y = (sections["y"].min() - pad, sections["y"].max() + pad) if levels.size else (-1, 1)
    for ax, z in zip(axes.ravel(), levels, strict=False):
        color = cmap((z - levels.min()) / span)
        at = sections["z_tool"] == z
        loops = [
            np.column_stack([sections["x"][at & (sections["loop"] == k)],
                             sections["y"][at & (sections["loop"] == k)]])
            for k in np.unique(sections["loop"][at])
        ]  # fmt: skip
        loops = [lp for lp in loops if len(lp) >= 3]
        if loops:
            ax.add_patch(PathPatch(_region_path(loops), facecolor=color, alpha=0.35, lw=0))
            for lp in loops:
                ax.plot(*np.vstack([lp, lp[:1]]).T, color=color, lw=1.2)
        ax.set_xlim(*lim_x)
        ax.set_ylim(*lim_y)
        ax.set_aspect("equal")
        ax.set_title(f"z_tool = {z:.3f} m", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(levels) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"Sections of the tool-point workspace of head {ws.head.name!r}: "
        "the tool point is reachable inside each filled region"
    )
    save(fig, path)


def plot_polar(ws: Workspace, path: Path, n_curves: int = 7) -> None:
    """θ_max(ψ) of the reachable workspace, one polar curve per selected z slice."""
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection="polar")
    picks = np.unique(np.linspace(0, ws.z.size - 1, n_curves).round().astype(int))
    cmap = plt.get_cmap("viridis")
    skipped: list[str] = []
    for n, k in enumerate(picks):
        r = np.degrees(ws.reachable_theta_max[k])
        if not np.nanmax(r, initial=0.0) >= 0.5:  # no curve to see: only θ ≈ 0, or nothing
            skipped.append(f"{ws.z[k]:.3f}")
            continue
        ax.plot(
            np.append(ws.psi, ws.psi[0]),
            np.append(r, r[0]),
            color=cmap(n / max(1, len(picks) - 1)),
            label=f"z_platform = {ws.z[k]:.3f} m",
        )
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.0f}°"))
    note = f"\nno pose tilts 0.5° at z_platform = {', '.join(skipped)} m" if skipped else ""
    ax.set_title(f"reachable θ_max (radial) against ψ, one curve per platform height{note}")
    ax.legend(loc="lower left", bbox_to_anchor=(1.02, 0.0), fontsize=8)
    save(fig, path)


def plot_dexterous(ws: Workspace, path: Path) -> None:
    """Dexterous θ_max(z) coloured by the binding constraint, with the reachable maximum."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    reach = np.degrees(
        np.nanmax(
            np.where(np.isnan(ws.reachable_theta_max), -np.inf, ws.reachable_theta_max), axis=1
        )
    )
    ax.plot(
        ws.z,
        np.where(np.isfinite(reach), reach, np.nan),
        color="0.6",
        label="reachable θ_max (some ψ)",
    )
    fams = [MARGIN_FAMILY[int(i)] if i >= 0 else "none" for i in ws.dexterous_binding]
    for fam in dict.fromkeys(fams):
        sel = np.array([f == fam for f in fams]) & np.isfinite(ws.dexterous_theta_max)
        if sel.any():
            ax.scatter(
                ws.z[sel],
                np.degrees(ws.dexterous_theta_max[sel]),
                s=14,
                color=FAMILY_COLORS.get(fam, "k"),
                label=f"dexterous θ_max, bound by {fam}",
            )
    sel = np.isfinite(ws.dexterous_theta_min) & (ws.dexterous_theta_min > 0)
    if sel.any():
        ax.plot(
            ws.z[sel],
            np.degrees(ws.dexterous_theta_min[sel]),
            "k--",
            lw=1,
            label="dexterous θ_min (z_tool hole)",
        )
    ax.set_xlabel("z_platform [m]")
    ax.set_ylabel("θ [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Workspace of head {ws.head.name!r}")
    save(fig, path)


def plot_table2(head: Head, table: dict[str, np.ndarray], path: Path) -> None:
    """Table 2 reproduction: Q max/min over ψ against the paper's values."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for t in np.unique(table["theta_deg"]):
        sel = table["theta_deg"] == t
        z = table["z_platform"][sel]
        line = ax.plot(
            z, table["Q_max_powerhead"][sel] - 3 * z, "-", label=f"θ = {t:g}° (powerhead)"
        )[0]
        ax.plot(z, table["Q_max"][sel] - 3 * z, "o", color=line.get_color(), mfc="none")
        ax.plot(z, table["Q_min_powerhead"][sel] - 3 * z, "--", color=line.get_color())
        ax.plot(z, table["Q_min"][sel] - 3 * z, "x", color=line.get_color())
    err = max(
        np.abs(table["Q_max_powerhead"] - table["Q_max"]).max(),
        np.abs(table["Q_min_powerhead"] - table["Q_min"]).max(),
    )
    ax.set_xlabel("z_platform [m]")
    ax.set_ylabel("Q − 3·z_platform [m]")
    ax.set_title(
        "Table 2: leg sum max (o paper, — ours) and min (x paper, -- ours); "
        f"largest gap {err:.1e} m",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax.grid(alpha=0.3)
    save(fig, path)


def plot_table3(head: Head, table: dict[str, np.ndarray], path: Path) -> None:
    """Table 3 reproduction: Q'_max over ψ against the paper's values, and Eq. (26)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for z in np.unique(table["z_platform"]):
        sel = table["z_platform"] == z
        line = ax.plot(
            table["theta_deg"][sel],
            table["Qp_max_powerhead"][sel],
            "-",
            label=f"z_platform = {z:.4f} m",
        )[0]
        ax.plot(
            table["theta_deg"][sel], table["Qp_max"][sel], "o", mfc="none", color=line.get_color()
        )
    t = np.linspace(0, 40, 50)
    ax.plot(t, 0.006997 * t + 0.003748, "k:", label="Eq. (26) fit")
    ax.plot(t, math.sqrt(3) * head.a * np.sin(np.radians(t)), "k--", lw=0.8, label="√3·a·sin θ")
    err = np.abs(table["Qp_max_powerhead"] - table["Qp_max"]).max()
    ax.set_xlabel("θ [deg]")
    ax.set_ylabel("Q'_max [m]")
    ax.set_title(f"Table 3: largest leg difference (o paper, — ours); largest gap {err:.1e} m")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    save(fig, path)


def _state_colors(states: list[str]) -> list[str]:
    colors = {"OK": "tab:green", "WARN": "tab:orange", "LIMIT": "tab:red", "FAULT": "k"}
    return [colors[s] for s in states]


def _plottable(q: np.ndarray) -> np.ndarray:
    """Leg readings with the ones that are no length at all (NaN, inf, beyond 1 km: the guard
    FAULTs them) left out of the drawing, which they would otherwise break."""
    q = np.asarray(q, dtype=float)
    return np.where(np.isfinite(q) & (np.abs(q) < 1e3), q, np.nan)


#: The legs' colours in the replay figures: none of them is a guard state's colour.
LEG_COLORS = ("tab:blue", "tab:purple", "tab:brown")


def plot_replay_legs(t: np.ndarray, q: np.ndarray, states: list[str], path: Path) -> None:
    """Fig. 10: the leg lengths over time, samples coloured by the guard's state."""
    q = _plottable(q)
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(3):
        ax.plot(np.arange(len(t)), q[:, i], "-", lw=1, color=LEG_COLORS[i], label=f"q{i + 1}")
    colors = _state_colors(states)
    ax.scatter(np.arange(len(t)), q.max(axis=1), s=8, c=colors, zorder=3)
    for state in dict.fromkeys(states):  # one legend entry per state present
        ax.scatter([], [], s=8, c=_state_colors([state]), label=f"guard: {state} (longest leg)")
    ax.set_xlabel("sample")
    ax.set_ylabel("leg length [m]")
    ax.set_title("Leg lengths (cf. the paper's Fig. 10)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)


def plot_replay_speeds(t: np.ndarray, q: np.ndarray, speed_max: float, path: Path) -> None:
    """The legs' speeds between samples (mm/s), with the guard's largest credible speed."""
    q = _plottable(q)
    fig, ax = plt.subplots(figsize=(7, 4))
    dt = np.diff(t)
    with np.errstate(invalid="ignore", divide="ignore"):
        v = np.diff(q, axis=0) / dt[:, None]
    # No line across a gap in the record (over 5 times the typical step): the speed there is
    # an average over the gap, drawn as a lone point.
    gap = dt > 5.0 * np.median(dt) if dt.size else np.zeros(0, dtype=bool)
    for i in range(3):
        ax.plot(t[1:], 1e3 * v[:, i], ".", ms=3, color=LEG_COLORS[i])
        line = np.where(gap, np.nan, 1e3 * v[:, i])
        ax.plot(t[1:], line, "-", lw=1, color=LEG_COLORS[i], label=f"dq{i + 1}/dt")
    for sign in (1.0, -1.0):
        ax.axhline(sign * 1e3 * speed_max, color="tab:red", ls="--", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("leg speed [mm/s]")
    ax.set_title(
        f"Leg speeds between samples (guard's fault threshold ±{1e3 * speed_max:.0f} mm/s)"
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)


def plot_replay_sum(t: np.ndarray, q: np.ndarray, thresholds: object, path: Path) -> None:
    """Fig. 11: Q = q1 + q2 + q3 against the active limit [Q_min, Q_max]."""
    q = _plottable(q)
    fig, ax = plt.subplots(figsize=(7, 4))
    total = q.sum(axis=1)
    ax.plot(np.arange(len(t)), total, "o-", ms=3, label="Q = q1 + q2 + q3")
    ax.axhline(thresholds.Q_min, color="tab:red", ls="--", label="Q_min")  # type: ignore[attr-defined]
    ax.axhline(thresholds.Q_max, color="tab:red", ls="-", label="Q_max")  # type: ignore[attr-defined]
    ax.set_xlabel("sample")
    ax.set_ylabel("Q [m]")
    ax.set_title("Leg sum against the active limit (cf. Fig. 11)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)


def plot_replay_differences(t: np.ndarray, q: np.ndarray, thresholds: object, path: Path) -> None:
    """Fig. 12: the pairwise leg differences against the preventive limit ±Q'_max."""
    q = _plottable(q)
    fig, ax = plt.subplots(figsize=(7, 4))
    n = np.arange(len(t))
    for i, j in ((0, 1), (1, 2), (2, 0)):
        ax.plot(n, q[:, i] - q[:, j], "-", lw=1, label=f"q{i + 1} − q{j + 1}")
    qp = thresholds.Qp_max  # type: ignore[attr-defined]
    ax.axhline(qp, color="tab:red", label="±Q'_max")
    ax.axhline(-qp, color="tab:red")
    ax.set_xlabel("sample")
    ax.set_ylabel("difference [m]")
    ax.set_title("Leg differences against the preventive limit (cf. Fig. 12)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)
