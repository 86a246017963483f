"""The pictures and the data they are drawn from: attitude maps, θ reach, the Section 5 run,
workspace sections; and the report's page and the viewer page in a real headless Chromium."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
import trimesh

from powerhead.app.reports.experiment import PAPER_DIFFERENCE_RANGE, PAPER_SUM_RANGE, reconstruct
from powerhead.app.reports.plots import envelope_sections
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.attitude_map import FAMILIES, attitude_map, theta_reach
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.head import Head
from powerhead.workspace.boundary_search import compute_workspace

HEAD = Head()


@pytest.fixture(scope="module")
def checks():  # type: ignore[no-untyped-def]
    return {"paper": PaperCheck.for_head(HEAD), "certified": certified_check_for(HEAD)}


def test_attitude_map_truth_and_verdicts(checks) -> None:  # type: ignore[no-untyped-def]
    m = attitude_map(HEAD, checks, 0.754)
    # The truth of the map against the exact check on the same legs (FK, then every margin).
    th, ps = np.meshgrid(m.theta, m.psi, indexing="ij")
    q = leg_lengths(HEAD, np.full(th.size, 0.754), th.ravel(), ps.ravel())
    exact = ExactCheck(HEAD).inside(q).reshape(th.shape)
    assert (exact != m.feasible).mean() < 1e-3
    assert m.false_accepts("paper").sum() > 50  # the paper's flaw is on the map
    assert m.false_accepts("certified").sum() == 0  # and the proven check has none
    fam = {FAMILIES[f] for f in m.family[m.false_accepts("paper")]}
    assert fam and fam <= set(FAMILIES)
    # A false accept's family names a broken row: its margin really is negative there.
    assert not m.feasible[m.false_accepts("paper")].any()


def test_theta_reach_matches_the_workspace(checks) -> None:  # type: ignore[no-untyped-def]
    ws = compute_workspace(HEAD, "default")
    reach_by_z = np.nanmax(
        np.where(np.isnan(ws.reachable_theta_max), -np.inf, ws.reachable_theta_max), axis=1
    )
    k = int(np.argmax(reach_by_z))
    kd = int(np.nanargmax(ws.dexterous_theta_max))
    step = math.radians(60.0) / 240
    r = theta_reach(HEAD, checks, np.array([ws.z[k], ws.z[kd]]), n_psi=360)
    # The grid finds θ_max from below, within a θ step and the ψ grid's chord.
    assert 0 <= reach_by_z[k] - r["feasible"][0] <= step + math.radians(0.3)
    assert abs(ws.dexterous_theta_max[kd] - r["dexterous"][1]) <= step + math.radians(0.1)
    assert r["certified"][1] <= r["feasible"][1]  # never beyond the feasible set


def test_experiment_reconstruction_reproduces_the_papers_ranges() -> None:
    run = reconstruct(HEAD)
    s = run["summary"]
    assert s["samples"] == run["t"].size and run["t"][-1] == pytest.approx(36.0, abs=0.03)
    lo, hi = s["leg_sum_range_m"]["model"]
    assert PAPER_SUM_RANGE[0] - 1e-4 <= lo <= hi <= PAPER_SUM_RANGE[1] + 1e-4
    assert s["leg_difference_range_m"]["model"][1] == pytest.approx(
        PAPER_DIFFERENCE_RANGE[1], abs=5e-4
    )
    # The printed samples lie on the model's circle to within their printing and noise.
    assert s["printed_minus_model_m"]["rms"] < 5e-4
    assert s["printed_minus_model_m"]["samples_compared"] == 16


def test_envelope_sections_are_closed_loops_in_their_planes(tmp_path: Path) -> None:
    ws = compute_workspace(HEAD, "coarse")
    from powerhead.app.files.workspace_export import envelope_mesh

    mesh = envelope_mesh(ws)
    levels = np.array([1.0, 1.1])
    sec = envelope_sections(mesh, levels)
    assert set(np.unique(sec["z_tool"])) == set(levels)
    for loop in np.unique(sec["loop"]):
        sel = sec["loop"] == loop
        pts = np.column_stack([sec["x"][sel], sec["y"][sel]])
        np.testing.assert_allclose(pts[0], pts[-1], atol=1e-12)
    b = mesh.bounds
    assert (sec["x"] >= b[0, 0] - 1e-9).all() and (sec["x"] <= b[1, 0] + 1e-9).all()
    assert isinstance(mesh, trimesh.Trimesh)


# -- the report's page and the viewer's page, in Debian's Chromium ------------------------------

CHROMIUM = "/usr/bin/chromium"


def _not_blank(path: Path) -> None:
    img = mpimg.imread(path)[..., :3]
    assert img.std() > 0.05, f"{path.name} is flat"
    assert (img.min(axis=2) < 0.9).mean() > 0.03, f"{path.name} is nearly all white"


def test_every_figure_has_its_data(report_dir: Path) -> None:
    fig = report_dir / "figures"
    rows = list(csv.DictReader((fig / "attitude_maps.csv").open()))
    s = json.loads((report_dir / "summary.json").read_text())
    counts = s["figures"]["counts"]
    assert len(rows) == counts["cells"]
    fa = sum(1 for r in rows if r["paper"] == "1" and r["feasible"] == "0")
    assert fa == counts["paper_false_accepts"] > 0
    assert (fig / "theta_reach.csv").is_file() and (
        report_dir / "workspace" / "sections.csv"
    ).is_file()
    exp = list(csv.DictReader((report_dir / "experiment" / "experiment.csv").open()))
    assert len(exp) == s["experiment"]["samples"]
    for png in [*report_dir.glob("**/*.png")]:
        _not_blank(png)


def _page(path: Path, shot: Path, width: int = 1100):  # type: ignore[no-untyped-def]
    from playwright.sync_api import sync_playwright

    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync",
    ]  # fmt: skip
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=flags, headless=True)
        try:
            page = browser.new_page(viewport={"width": width, "height": 800})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(path.as_uri())
            page.wait_for_load_state("load")
            page.wait_for_timeout(2500)
            info = page.evaluate(
                """() => ({
                  images: Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth]),
                  legend: !!document.getElementById('powerhead-legend'),
                  label: (document.getElementById('powerhead-label') || {}).textContent || '',
                })"""
            )
            info["frames"] = [
                f.evaluate(
                    "() => [!!document.getElementById('powerhead-legend'),"
                    " !!document.getElementById('powerhead-label')]"
                )
                for f in page.frames[1:]
            ]
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    return info, errors


def test_report_page_in_chromium(report_dir: Path, tmp_path: Path) -> None:
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: make test installs Debian's chromium")
    info, errors = _page(report_dir / "index.html", tmp_path / "index.png")
    assert errors == []
    srcs = {src: w for src, w in info["images"]}
    assert srcs["figures/attitude_maps.png"] > 0 and srcs["figures/theta_reach.png"] > 0
    assert all(w > 0 for w in srcs.values()), srcs
    # Every plot the report wrote is on the page, once.
    pngs = {p.relative_to(report_dir).as_posix() for p in report_dir.rglob("*.png")}
    assert sorted(src for src, _ in info["images"]) == sorted(pngs)
    assert info["frames"] == [[True, True]]  # the visual check, embedded, with its legend
    _not_blank(tmp_path / "index.png")


def test_viewer_page_in_chromium(report_dir: Path, tmp_path: Path) -> None:
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: make test installs Debian's chromium")
    info, errors = _page(report_dir / "view.html", tmp_path / "view.png", width=900)
    assert errors == []
    assert info["legend"] and "binding" in info["label"] and "deg" in info["label"]
    _not_blank(tmp_path / "view.png")


def test_a_section_with_a_hole_fills_only_the_ring() -> None:
    """The sections plot fills a region from its loops, whatever their orientation: a loop
    inside another is a hole. Drawn by Agg, as the figure is, and read back pixel by pixel."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import PathPatch

    from powerhead.app.reports.plots import _region_path

    outer = np.array([[0.0, 0.0], [0.0, 4.0], [4.0, 4.0], [4.0, 0.0]])  # clockwise
    hole = np.array([[1.0, 1.0], [1.0, 3.0], [3.0, 3.0], [3.0, 1.0]])  # clockwise too
    island = np.array([[1.5, 1.5], [2.5, 1.5], [2.5, 2.5], [1.5, 2.5]])  # inside the hole
    fig = Figure(figsize=(4, 4), dpi=50)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(-1, 5)
    ax.set_ylim(-1, 5)
    ax.axis("off")
    ax.add_patch(PathPatch(_region_path([outer, hole, island]), facecolor="black", lw=0))
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())

    def filled(x: float, y: float) -> bool:
        px, py = ax.transData.transform((x, y))
        return bool(image[image.shape[0] - 1 - int(py), int(px), 0] < 128)

    assert filled(0.5, 0.5) and filled(3.5, 2.0)  # the ring
    assert not filled(1.2, 2.0)  # the hole
    assert filled(2.0, 2.0)  # the island inside the hole
    assert not filled(4.5, 4.5)
