"""The workspace: hand-derived points, boundary correctness, exports and the CLI."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from powerhead.app.cli import main
from powerhead.constraints.margins import MARGIN_FAMILY, MARGIN_NAMES, constraint_margins
from powerhead.robot import head_file
from powerhead.robot.head import Head, Limits
from powerhead.workspace.boundary_search import compute_workspace, tool_xy_jacobian_det

EXPECTED_FILES = {
    "summary.json",
    "workspace.npz",
    "boundary.csv",
    "tool_points.ply",
    "envelope.stl",
    "envelope.ply",
    "envelope.png",
    "theta_max_polar.png",
    "dexterous_theta_max.png",
    "table2_leg_sum.png",
    "table3_leg_difference.png",
}


@pytest.fixture(scope="module")
def ws():
    return compute_workspace(Head(), "coarse")


@pytest.fixture(scope="module")
def ws_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ws")
    assert main(["workspace", "--resolution", "coarse", "--out", str(out), "--quiet"]) == 0
    return out


def test_dexterous_at_top_of_paper_box_is_set_by_q_max() -> None:
    ws = compute_workspace(Head(), "coarse", z_slices=np.array([0.754]))
    fam = MARGIN_FAMILY[int(ws.dexterous_binding[0])]
    assert fam == "q_max"
    # The paper's box goes to θ = 39° at this height (Table 2's Q_max is taken there); q_max
    # already binds a hair below it, so the box's corner is just outside the workspace.
    assert 38.8 < math.degrees(ws.dexterous_theta_max[0]) < 39.0


def test_paper_box_is_inside_the_dexterous_workspace() -> None:
    z = np.linspace(0.624, 0.754, 6)
    ws = compute_workspace(Head(), "coarse", z_slices=z)
    assert np.all(np.degrees(ws.dexterous_theta_max[:-1]) >= 39.0)
    assert np.all(ws.dexterous_theta_min == 0.0)


def test_z_tool_hole_above_0767(ws) -> None:
    # Above z_platform = 1.25 − e = 0.7665 m, θ = 0 breaks z_tool: rays enter the workspace.
    k = int(np.searchsorted(ws.z, 0.79))
    entries = (ws.boundary_z_index == k) & (ws.boundary_kind == -1)
    assert entries.sum() == ws.psi.size
    assert {MARGIN_NAMES[int(i)] for i in ws.boundary_binding[entries]} == {"z_tool"}
    assert not ws.feasible_grid[k, :, 0].any()
    assert ws.dexterous_theta_min[k] > 0.0


def test_boundary_points_feasible_inside_infeasible_outside(ws) -> None:
    tol = ws.resolution.theta_tol
    z, psi, theta = ws.boundary_z, ws.boundary_psi, ws.boundary_theta
    inside = constraint_margins(ws.head, z, theta, psi)
    outside = constraint_margins(ws.head, z, theta + ws.boundary_kind * tol, psi)
    assert inside.feasible().all()
    assert not outside.feasible().any()
    # The recorded binding row is the one violated just outside.
    rows = outside.values[ws.boundary_binding, np.arange(z.size)]
    assert (rows < 0).all()


def test_summary_values(ws) -> None:
    assert ws.z[0] == pytest.approx(0.4, abs=1e-6)
    # The volume against an independent integration: Monte Carlo over (z_platform, θ, ψ) of
    # |∂(x_P, y_P)/∂(θ, ψ)| (z_tool = z_platform + e·cos θ moves one to one with z_platform).
    rng = np.random.default_rng(3)
    n = 400_000
    z_lo, z_hi, th_hi = 0.35, 1.0, math.radians(60)
    z, th, ps = rng.uniform(z_lo, z_hi, n), rng.uniform(0, th_hi, n), rng.uniform(0, 2 * np.pi, n)
    ok = constraint_margins(Head(), z, th, ps).feasible()
    weight = tool_xy_jacobian_det(Head(), th, ps) * ok * (z_hi - z_lo) * th_hi * 2 * np.pi
    mc, err = weight.mean(), weight.std() / math.sqrt(n)
    assert abs(ws.volume_tool - mc) <= 4 * err + 0.01 * mc, (ws.volume_tool, mc, err)
    assert 40.0 < math.degrees(np.nanmax(ws.dexterous_theta_max)) < 42.0


def test_exports_load_back(ws_dir: Path) -> None:
    assert EXPECTED_FILES <= {p.name for p in ws_dir.iterdir()}
    assert not [p for p in ws_dir.iterdir() if p.name.startswith(".")]
    summary = json.loads((ws_dir / "summary.json").read_text())
    for key in (
        "z_platform_range",
        "theta_max_reachable_deg",
        "theta_max_dexterous_deg",
        "volume_tool_m3",
        "bounds",
        "slices",
    ):
        assert key in summary
    data = np.load(ws_dir / "workspace.npz")
    assert (
        data["feasible_grid"].ndim == 3
        and data["boundary_theta"].size == summary["n_boundary_points"]
    )
    with (ws_dir / "boundary.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {"z_platform", "psi_deg", "theta_deg", "binding"} <= set(rows[0])
    assert len(rows) == summary["n_boundary_points"]
    assert {r["binding"] for r in rows} <= set(MARGIN_NAMES)
    mesh = trimesh.load(ws_dir / "envelope.stl")
    assert mesh.is_watertight and mesh.volume > 0
    # The mesh encloses about the integrated volume (within a grid cell of the boundary).
    assert mesh.volume == pytest.approx(summary["volume_tool_m3"], rel=0.02)
    assert trimesh.load(ws_dir / "envelope.ply").is_watertight
    cloud = trimesh.load(ws_dir / "tool_points.ply")
    assert len(cloud.vertices) > 1000
    assert cloud.vertices[:, 2].max() <= Head().limits.z_tool_max + 1e-9


def test_impossible_limits_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = Head(limits=Limits(z_tool_max=0.3))
    path = tmp_path / "bad.toml"
    head_file.save(bad, path)
    out = tmp_path / "out"
    assert (
        main(
            [
                "workspace",
                "--head",
                str(path),
                "--resolution",
                "coarse",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "no pose satisfies" in err and err.count("\n") == 1
    assert not out.exists() or not any(out.iterdir())
