"""Exports of a computed workspace: summary, arrays, boundary table, tool-point cloud, envelope.

Every file is written atomically. Files (in the output folder):

- ``summary.json``: z range, reachable and dexterous θ_max(z), overall maxima, tool-point
  volume, which constraint bounds which part;
- ``workspace.npz``: every array of the computation;
- ``boundary.csv``: one row per boundary point, ``z_platform,psi_deg,theta_deg,binding,kind``
  plus the tool point;
- ``tool_points.ply``: tool points of the feasible grid poses;
- ``envelope.stl`` and ``envelope.ply``: the closed envelope of the tool-point workspace.

The envelope is the zero level set of the smallest margin on a regular grid in the smooth
coordinates (u, v, z_platform), extracted by marching cubes (PyMCubes) and mapped vertex by
vertex to the tool point; the map is one-to-one, so the mesh stays closed. Its surface is within
one grid cell of the true boundary (the boundary rows of ``boundary.csv`` are exact to the
bisection tolerance).
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import mcubes
import numpy as np
import trimesh

from powerhead._atomic import atomic_path, write_bytes_atomic, write_text_atomic
from powerhead.app.files.json_io import write_json
from powerhead.app.files.table_io import format_csv, write_columns
from powerhead.constraints.margins import MARGIN_FAMILY, MARGIN_NAMES
from powerhead.types import FloatArray
from powerhead.workspace.boundary_search import Workspace, binding_name, min_margin

#: Largest number of points written to tool_points.ply (a seeded subsample beyond it).
MAX_CLOUD_POINTS = 200_000


def tool_point_from_tilt(ws: Workspace, z: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    """P = O' + e·w for tilt coordinates (u, v) = sin θ·(cos ψ, sin ψ), (N, 3), m."""
    return ws.model.tool_points_of_tilt(z, u, v)


def tool_points(ws: Workspace, z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
    """Tool points of poses (z_platform, θ, ψ), (N, 3), m."""
    return ws.model.tool_points(z, theta, psi)


def summary(ws: Workspace, seconds: float | None = None) -> dict[str, Any]:
    """The content of summary.json (angles in degrees, lengths in m)."""
    reach_z = np.nanmax(
        np.where(np.isnan(ws.reachable_theta_max), -np.inf, ws.reachable_theta_max), axis=1
    )
    reach_z = np.where(np.isfinite(reach_z), reach_z, np.nan)
    k_reach = int(np.nanargmax(reach_z))
    has_dex = np.isfinite(ws.dexterous_theta_max)
    k_dex = int(np.nanargmax(np.where(has_dex, ws.dexterous_theta_max, -np.inf)))
    tool = tool_points(ws, ws.boundary_z, ws.boundary_theta, ws.boundary_psi)
    slices = []
    for k, z in enumerate(ws.z):
        slices.append(
            {
                "z_platform": float(z),
                "reachable_theta_max_deg": math.degrees(reach_z[k])
                if np.isfinite(reach_z[k])
                else None,
                "dexterous_theta_max_deg": math.degrees(ws.dexterous_theta_max[k])
                if has_dex[k]
                else None,
                "dexterous_theta_min_deg": math.degrees(ws.dexterous_theta_min[k])
                if has_dex[k]
                else None,
                "dexterous_binding": binding_name(int(ws.dexterous_binding[k])),
            }
        )
    dex_fams: dict[str, list[float]] = {}
    for k in np.flatnonzero(has_dex).tolist():
        if ws.dexterous_binding[k] >= 0:
            fam = MARGIN_FAMILY[int(ws.dexterous_binding[k])]
            dex_fams.setdefault(fam, []).append(float(ws.z[k]))
    return {
        "head": ws.head.name,
        "as_built": ws.as_built is not None,
        "resolution": ws.resolution.name,
        "z_platform_range": [float(ws.z[0]), float(ws.z[-1])],
        "z_tool_range": [float(tool[:, 2].min()), float(tool[:, 2].max())] if tool.size else None,
        "theta_max_reachable_deg": math.degrees(reach_z[k_reach]),
        "theta_max_reachable_at_z_platform": float(ws.z[k_reach]),
        "theta_max_dexterous_deg": math.degrees(ws.dexterous_theta_max[k_dex])
        if has_dex.any()
        else None,
        "theta_max_dexterous_at_z_platform": float(ws.z[k_dex]) if has_dex.any() else None,
        "volume_tool_m3": ws.volume_tool,
        "bounds": {
            "outer_boundary_points_by_constraint": ws.binding_counts(1),
            "inner_boundary_points_by_constraint": ws.binding_counts(-1),
            "dexterous_theta_max_binding_z_ranges": {
                fam: [min(zs), max(zs)] for fam, zs in dex_fams.items()
            },
        },
        "slices": slices,
        "n_boundary_points": int(ws.boundary_theta.size),
        "n_poses_evaluated": ws.n_evaluated,
        "seconds": seconds,
        "theta_tolerance_rad": ws.resolution.theta_tol,
    }


def envelope_mesh(ws: Workspace, n_uv: int | None = None) -> trimesh.Trimesh:
    """Closed triangle mesh of the tool-point workspace envelope (m)."""
    s_max = math.sin(
        min(math.radians(89.0), float(np.nanmax(ws.reachable_theta_max)) + math.radians(3.0))
    )
    n_uv = n_uv or max(41, ws.resolution.n_theta)
    uv = np.linspace(-s_max, s_max, n_uv)
    dz = (ws.z[-1] - ws.z[0]) / max(1, ws.z.size - 1)
    zs = np.concatenate([[ws.z[0] - dz], ws.z, [ws.z[-1] + dz]])
    gz, gu, gv = np.meshgrid(zs, uv, uv, indexing="ij")
    s = np.hypot(gu, gv)
    inside_disc = s < 0.999
    theta = np.arcsin(np.minimum(s, 0.999))
    psi = np.arctan2(gv, gu)
    field = min_margin(ws.model, gz.ravel(), theta.ravel(), psi.ravel()).reshape(gz.shape)
    field = np.where(inside_disc, field, -1.0)
    field = np.where(np.isfinite(field), field, -1.0)
    field = np.clip(field, -1.0, 1.0)
    padded = np.pad(field, 1, constant_values=-1.0)
    # A level just below 0 keeps vertices off grid nodes where the margin is exactly 0
    # (e.g. the single feasible pose of the lowest slice), so no triangle degenerates.
    verts, faces = mcubes.marching_cubes(padded, -1e-7)
    idx = verts - 1.0  # undo the padding
    zv = np.interp(idx[:, 0], np.arange(zs.size), zs)
    uu = np.interp(idx[:, 1], np.arange(n_uv), uv)
    vv = np.interp(idx[:, 2], np.arange(n_uv), uv)
    points = tool_point_from_tilt(ws, zv, uu, vv)
    mesh = trimesh.Trimesh(points, faces.astype(np.int64), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def write_workspace(ws: Workspace, out_dir: Path, seconds: float | None = None) -> dict[str, Path]:
    """Write every export of ``ws`` (and its plots) into ``out_dir``; returns the files by role."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    summ = summary(ws, seconds)
    files["summary"] = out_dir / "summary.json"
    write_json(files["summary"], summ)

    files["npz"] = out_dir / "workspace.npz"
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        z_platform=ws.z,
        psi=ws.psi,
        theta_grid=ws.theta_grid,
        feasible_grid=ws.feasible_grid,
        boundary_z_platform=ws.boundary_z,
        boundary_psi=ws.boundary_psi,
        boundary_theta=ws.boundary_theta,
        boundary_kind=ws.boundary_kind,
        boundary_binding=ws.boundary_binding,
        margin_names=np.array(MARGIN_NAMES),
        reachable_theta_max=ws.reachable_theta_max,
        dexterous_theta_max=ws.dexterous_theta_max,
        dexterous_theta_min=ws.dexterous_theta_min,
        dexterous_binding=ws.dexterous_binding,
        volume_tool=np.array(ws.volume_tool),
    )
    write_bytes_atomic(files["npz"], buf.getvalue())

    tool = tool_points(ws, ws.boundary_z, ws.boundary_theta, ws.boundary_psi)
    files["boundary"] = out_dir / "boundary.csv"
    write_text_atomic(
        files["boundary"],
        format_csv(
            {
                "z_platform": ws.boundary_z,
                "psi_deg": np.degrees(ws.boundary_psi),
                "theta_deg": np.degrees(ws.boundary_theta),
                "binding": [MARGIN_NAMES[int(i)] for i in ws.boundary_binding],
                "kind": ["exit" if k > 0 else "entry" for k in ws.boundary_kind],
                "x_tool": tool[:, 0],
                "y_tool": tool[:, 1],
                "z_tool": tool[:, 2],
            }
        ),
    )

    iz, ip, it = np.nonzero(ws.feasible_grid)
    if iz.size > MAX_CLOUD_POINTS:
        keep = np.sort(np.random.default_rng(0).choice(iz.size, MAX_CLOUD_POINTS, replace=False))
        iz, ip, it = iz[keep], ip[keep], it[keep]
    cloud = tool_points(ws, ws.z[iz], ws.theta_grid[it], ws.psi[ip])
    files["cloud"] = out_dir / "tool_points.ply"
    _export(trimesh.PointCloud(cloud), files["cloud"], "ply")

    mesh = envelope_mesh(ws)
    files["stl"] = out_dir / "envelope.stl"
    files["ply"] = out_dir / "envelope.ply"
    _export(mesh, files["stl"], "stl")
    _export(mesh, files["ply"], "ply")
    files.update(_write_plots(ws, mesh, out_dir))
    return files


def _write_plots(ws: Workspace, mesh: trimesh.Trimesh, out_dir: Path) -> dict[str, Path]:
    """The workspace's PNG plots, and the reproductions of the paper's Tables 2 and 3 (for a
    drawing's head only: they are the paper's closed forms, on which its Q/Q' check rests)."""
    from powerhead.app.files.paper_tables import reproduce_table2, reproduce_table3
    from powerhead.app.reports import plots

    figures = {
        "plot_envelope": ("envelope.png", lambda p: plots.plot_envelope(ws, mesh, p)),
        "plot_polar": ("theta_max_polar.png", lambda p: plots.plot_polar(ws, p)),
        "plot_dexterous": ("dexterous_theta_max.png", lambda p: plots.plot_dexterous(ws, p)),
    }
    if ws.as_built is None:
        figures["plot_table2"] = (
            "table2_leg_sum.png",
            lambda p: plots.plot_table2(ws.head, reproduce_table2(ws.head), p),
        )
        figures["plot_table3"] = (
            "table3_leg_difference.png",
            lambda p: plots.plot_table3(ws.head, reproduce_table3(ws.head), p),
        )
    z = mesh.vertices[:, 2]
    sections = plots.envelope_sections(mesh, np.linspace(z.min(), z.max(), 8)[1:-1])
    files = {"sections": out_dir / "sections.csv"}
    write_columns(files["sections"], sections)
    figures["plot_sections"] = ("sections.png", lambda p: plots.plot_sections(ws, sections, p))
    for role, (name, draw) in figures.items():
        draw(out_dir / name)
        files[role] = out_dir / name
    return files


def _export(geometry: trimesh.Trimesh | trimesh.PointCloud, path: Path, file_type: str) -> None:
    with atomic_path(path) as tmp:
        geometry.export(str(tmp), file_type=file_type)
