"""``powerhead report``: the whole analysis of one head in one folder.

Steps (each writes its files, every one atomically): the URDF; the cross-validation (analytic
against Pinocchio and yourdfpy, analytic δ against Coal, the model against the paper's Tables
2 and 3); the workspace with its exports and plots; the paper's thresholds beside the derived
ones; the evaluation of the three checks; the replay of the paper's experiment; the controller
code; the static visual-check page; and ``summary.md`` and ``index.html`` leading with the key
numbers and linking every file. A failed cross-validation is stated at the top of both and
makes the command exit non-zero.
"""

from __future__ import annotations

import html
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.app.files.json_io import write_json
from powerhead.app.files.paper_tables import read_paper_table, reproduce_table2, reproduce_table3
from powerhead.app.files.table_io import write_columns
from powerhead.app.files.workspace_export import write_workspace
from powerhead.app.reports.experiment import write_experiment
from powerhead.app.reports.flaw_figures import map_counts, write_flaw_figures
from powerhead.collision.coal_distance import CoalDelta
from powerhead.constraints.margins import spindle_leg_distance
from powerhead.kinematics.cross_validation import cross_validate, random_poses
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.kinematics.reference import ReferenceModel
from powerhead.limits.checks.attitude_map import attitude_map, theta_reach
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.check import Check
from powerhead.limits.checks.evaluation import evaluate
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS, derive_thresholds, is_paper_head
from powerhead.limits.controller.core_files import (
    certified_check_c,
    certified_check_st,
    paper_check_c,
    paper_check_st,
)
from powerhead.limits.guard.limit_guard import LimitGuard
from powerhead.limits.paths.replay import replay
from powerhead.limits.stores.check_store import certified_check_for, provenance
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.robot.mjcf_writer import write_mjcf
from powerhead.robot.urdf_writer import write_urdf
from powerhead.workspace.boundary_search import Workspace, compute_workspace

#: Bounds of the report's own checks against the paper's tables (m).
TABLE2_BOUND = 1e-6
TABLE3_BOUND = 2e-5
COAL_BOUND = 1e-9

STEPS = (
    "urdf",
    "cross-validation",
    "workspace",
    "thresholds",
    "evaluation",
    "figures",
    "replay",
    "controller code",
    "visual check",
    "summary",
)


def build_report(
    head: Head,
    out: Path,
    *,
    validate_poses: int = 300,
    coal_poses: int = 1000,
    samples: int = 1_000_000,
    resolution: str = "default",
    step: Callable[[str], None] | None = None,
    machine: Machine | None = None,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> dict[str, Any]:
    """Run every step into ``out``; returns the summary (also written as summary.json).
    ``machine`` (the head file's [machine] table) sets the URDF's and the MJCF's leg limits;
    ``max_seconds`` and ``max_memory_mb`` are the time budget and the memory limit of each
    certified check it must derive."""
    from powerhead.app.reports import plots

    def mark(name: str) -> None:
        if step is not None:
            step(name)

    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    files: dict[str, str] = {}
    summary: dict[str, Any] = {"head": head.name, "paper_head": is_paper_head(head)}

    # 1. URDF and MJCF
    write_urdf(head, out / "head.urdf", machine)
    files["URDF of the head"] = "head.urdf"
    write_mjcf(head, out / "head.xml", machine)
    files["MJCF of the head (MuJoCo runs it as written)"] = "head.xml"
    mark("urdf")

    # 2. Cross-validation
    ref = ReferenceModel.from_head(head)
    cv = cross_validate(ref, n_poses=validate_poses, seed=0)
    coal_err = _coal_check(head, ref, coal_poses)
    checks: dict[str, dict[str, Any]] = {
        "analytic vs Pinocchio and yourdfpy": {
            "largest_errors": asdict(cv),
            "failures": cv.failures(),
            "passed": cv.passed,
        },
        "analytic delta vs Coal": {
            "largest_error_m": coal_err,
            "bound_m": COAL_BOUND,
            "passed": coal_err <= COAL_BOUND,
        },
    }
    if is_paper_head(head):
        t2 = reproduce_table2(head)
        t3 = reproduce_table3(head)
        e2 = float(
            max(
                np.abs(t2["Q_max_powerhead"] - t2["Q_max"]).max(),
                np.abs(t2["Q_min_powerhead"] - t2["Q_min"]).max(),
            )
        )
        gap3 = t3["Qp_max_powerhead"] - t3["Qp_max"]
        e3 = float(np.abs(gap3).max())
        ok3 = bool((gap3 >= -5e-7).all() and (gap3 <= TABLE3_BOUND).all())
        checks["model vs the paper's Table 2"] = {
            "largest_error_m": e2,
            "bound_m": TABLE2_BOUND,
            "passed": e2 <= TABLE2_BOUND,
        }
        checks["model vs the paper's Table 3"] = {
            "largest_error_m": e3,
            "bound_m": TABLE3_BOUND,
            "note": "the paper's maxima are low (a coarse ψ grid): ours must be >= theirs and within the bound",
            "passed": ok3,
        }
        write_columns(out / "table2_reproduction.csv", t2)
        write_columns(out / "table3_reproduction.csv", t3)
        files["Table 2 reproduction"] = "table2_reproduction.csv"
        files["Table 3 reproduction"] = "table3_reproduction.csv"
    summary["cross_validation"] = checks
    summary["cross_validation_passed"] = all(c["passed"] for c in checks.values())
    write_json(out / "cross_validation.json", checks)
    files["Cross-validation"] = "cross_validation.json"
    mark("cross-validation")

    # 3. Workspace
    ws, ws_files, summary["workspace"] = workspace_step(head, resolution, out, files)
    mark("workspace")

    # 4. Thresholds
    derived = derive_thresholds(head, PAPER_BOX)
    summary["thresholds"] = {
        "box": PAPER_BOX.describe(),
        "derived": asdict(derived),
        "paper": asdict(PAPER_THRESHOLDS) if is_paper_head(head) else None,
    }
    write_json(out / "thresholds.json", summary["thresholds"])
    files["Thresholds"] = "thresholds.json"
    mark("thresholds")

    # 5. Evaluation
    whole = OperatingBox()
    certified = certified_check_for(
        head, whole, max_seconds=max_seconds, max_memory_mb=max_memory_mb
    )
    paper_check = PaperCheck.for_head(head)
    evaluation = evaluate(
        head, {"paper": paper_check, "certified": certified}, whole, n=samples, seed=0
    )
    evaluation_box = evaluate(
        head,
        {
            "paper": paper_check,
            "certified": certified_check_for(
                head, PAPER_BOX, max_seconds=max_seconds, max_memory_mb=max_memory_mb
            ),
        },
        PAPER_BOX,
        n=max(10_000, samples // 4),
        seed=1,
    )
    summary["evaluation"] = {"whole_workspace": evaluation, "paper_box": evaluation_box}
    summary["certificate"] = {k: v for k, v in certified.certificate.items() if k != "rounds"}
    summary["certificate"]["origin"] = provenance(head, whole)
    summary["certificate"]["table"] = certified.layout()
    write_json(out / "evaluation.json", summary["evaluation"])
    files["Evaluation of the checks"] = "evaluation.json"
    mark("evaluation")

    # 5b. The flaw in pictures: attitude maps and the θ each check accepts.
    figure_checks: dict[str, Check] = {"paper": paper_check, "certified": certified}
    heights = _map_heights(ws.z)
    maps = [attitude_map(head, figure_checks, z) for z in heights]
    z_reach = np.linspace(float(ws.z[0]), float(ws.z[-1]), 45)
    reach = theta_reach(head, figure_checks, z_reach)
    lo, hi, th_max = (
        float(x or 0.0) for x in (PAPER_BOX.z_min, PAPER_BOX.z_max, PAPER_BOX.theta_max)
    )
    flaw_files = write_flaw_figures(
        maps, z_reach, reach, out / "figures", box=(lo, hi, math.degrees(th_max))
    )
    for path in flaw_files.values():
        files[f"figures: {path.name}"] = f"figures/{path.name}"
    summary["figures"] = {
        "heights_m": heights,
        "counts": map_counts(maps),
        "theta_reach_deg": {k: _nanmax_deg(v) for k, v in reach.items()},
    }
    mark("figures")

    # 6. Replay of the paper's experiment
    t4 = read_paper_table("table4")
    q4 = np.stack([t4["q1"], t4["q2"], t4["q3"]], axis=1)
    guard = LimitGuard(certified, head.limits.q_min, head.limits.q_max)
    rep = replay(guard, t4["t"], q4)
    rdir = out / "replay"
    rdir.mkdir(exist_ok=True)
    write_columns(
        rdir / "states.csv",
        {"t": t4["t"], "q1": q4[:, 0], "q2": q4[:, 1], "q3": q4[:, 2], "state": rep.states,
         "min_margin": [r.margin for r in rep.results]},
    )  # fmt: skip
    plots.plot_replay_legs(t4["t"], q4, rep.states, rdir / "fig10_legs.png")
    plots.plot_replay_sum(t4["t"], q4, paper_check.thresholds, rdir / "fig11_leg_sum.png")
    plots.plot_replay_differences(
        t4["t"], q4, paper_check.thresholds, rdir / "fig12_leg_differences.png"
    )
    plots.plot_replay_speeds(t4["t"], q4, guard.config.max_leg_speed, rdir / "leg_speeds.png")
    for name in (
        "states.csv", "fig10_legs.png", "fig11_leg_sum.png", "fig12_leg_differences.png",
        "leg_speeds.png",
    ):  # fmt: skip
        files[f"replay: {name}"] = f"replay/{name}"
    summary["replay"] = {"samples": len(rep.results), "counts": rep.counts(),
                         "exact_inside": int(ExactCheck(head).inside(q4).sum())}  # fmt: skip
    if is_paper_head(head):
        exp = write_experiment(
            head, out / "experiment", paper_check.thresholds, guard.config.max_leg_speed
        )
        for name in exp["files"]:
            files[f"experiment: {name}"] = f"experiment/{name}"
        summary["experiment"] = {k: v for k, v in exp.items() if k != "files"}
    mark("replay")

    # 7. Controller code
    cdir = out / "controller"
    cdir.mkdir(exist_ok=True)
    for method, c_text, st_text in (
        ("certified", certified_check_c(certified), certified_check_st(certified)),
        ("paper", paper_check_c(paper_check), paper_check_st(paper_check)),
    ):
        write_text_atomic(cdir / f"check_{method}.c", c_text)
        write_text_atomic(cdir / f"check_{method}.st", st_text)
        files[f"controller: {method} check (C)"] = f"controller/check_{method}.c"
        files[f"controller: {method} check (Structured Text)"] = f"controller/check_{method}.st"
    mark("controller code")

    # 8. Static visual check
    _write_view(head, ws_files, out / "view.html")
    files["Visual check (Meshcat, static page)"] = "view.html"
    mark("visual check")

    summary["seconds"] = time.perf_counter() - start
    summary["files"] = files
    write_json(out / "summary.json", summary)
    write_text_atomic(out / "summary.md", render_markdown(summary))
    write_text_atomic(out / "index.html", render_html(summary))
    mark("summary")
    return summary


def workspace_step(
    head: Head | AsBuiltHead, resolution: str, out: Path, files: dict[str, str]
) -> tuple[Workspace, dict[str, Path], dict[str, Any]]:
    """The report's workspace: computed, written into ``out``/workspace (its files added to
    ``files``); returns it, its files and the summary's numbers of it."""
    t0 = time.perf_counter()
    ws = compute_workspace(head, resolution)
    ws_files = write_workspace(ws, out / "workspace", time.perf_counter() - t0)
    for path in ws_files.values():
        files[f"workspace: {path.name}"] = f"workspace/{path.name}"
    ws_summary = json.loads((out / "workspace" / "summary.json").read_text(encoding="utf-8"))
    numbers = {k: ws_summary[k] for k in (
        "z_platform_range", "theta_max_reachable_deg", "theta_max_dexterous_deg",
        "theta_max_dexterous_at_z_platform", "volume_tool_m3", "bounds",
    )}  # fmt: skip
    return ws, ws_files, numbers


def _coal_check(head: Head, ref: ReferenceModel, n: int) -> float:
    """Largest |analytic δ − Coal δ| over n seeded poses, in m."""
    coal = CoalDelta(ref)
    z, theta, psi = random_poses(n, seed=5)
    fast = spindle_leg_distance(head, inverse_kinematics(head, z_platform=z, theta=theta, psi=psi))
    worst = 0.0
    for k in range(n):
        conf = ref.inverse(float(z[k]), float(theta[k]), float(psi[k])).configuration
        worst = max(worst, float(np.abs(coal.delta(conf) - fast[:, k]).max()))
    return worst


def _map_heights(z: np.ndarray) -> list[float]:
    """The attitude maps' heights: the paper box's bottom, middle and top, and one above it
    where the z_tool limit cuts a hole around θ = 0 (when the workspace reaches there)."""
    lo, hi = float(PAPER_BOX.z_min or 0.0), float(PAPER_BOX.z_max or 0.0)
    out = [lo, round(0.5 * (lo + hi), 4), hi]
    above = round(hi + 0.046, 3)
    if above < float(z[-1]):
        out.append(above)
    return out


def _nanmax_deg(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(np.degrees(finite.max())) if finite.size else None


def _write_view(head: Head, ws_files: dict[str, Path], path: Path) -> None:
    """The static visual-check page: the paper's experiment pose inside the envelope."""
    from powerhead.app.browser.viewer import load_envelope, pose_frames, write_page

    frames = pose_frames(head, np.array([0.75]), np.array([math.radians(30.0)]), np.array([0.0]))
    write_page(head, frames, load_envelope(ws_files["stl"].parent), path)


def _key_numbers(s: dict[str, Any]) -> list[str]:
    ws = s["workspace"]
    ev = s["evaluation"]["whole_workspace"]
    evb = s["evaluation"]["paper_box"]
    th = s["thresholds"]["derived"]
    lines = [
        f"Workspace: z_platform {ws['z_platform_range'][0]:.4f}–{ws['z_platform_range'][1]:.4f} m; "
        f"reachable θ_max {ws['theta_max_reachable_deg']:.2f}°; dexterous θ_max "
        f"{ws['theta_max_dexterous_deg']:.2f}° at z_platform {ws['theta_max_dexterous_at_z_platform']:.4f} m; "
        f"tool-point volume {ws['volume_tool_m3'] * 1e3:.1f} L.",
        f"Thresholds over {s['thresholds']['box']}: Q_min = {th['Q_min']:.6f} m, Q_max = {th['Q_max']:.6f} m, "
        f"Q'_max = {th['Qp_max']:.6f} m"
        + (
            " (the paper prints 1.872000, 2.267824, 0.272134)." if s["thresholds"]["paper"] else "."
        ),
    ]
    for label, e in (("whole Table 1 workspace", ev), ("paper's box", evb)):
        p, c = e["paper"], e["certified"]
        lines.append(
            f"Against the {label} ({e['samples']} poses): the paper's check makes "
            f"{p['false_accepts']} false accepts (worst: {worst_false_accept_text(p)}) and "
            f"{100 * p['false_reject_rate_of_feasible']:.1f} % false rejects; "
            f"the certified check makes {c['false_accepts']} false accepts and "
            f"{100 * c['false_reject_rate_of_feasible']:.2f} % false rejects of the feasible "
            f"poses, {100 * c['false_reject_rate_of_clearly_inside']:.3f} % of the "
            f"{e['clearly_inside_samples']} clearly inside ones (every margin above 5 mm or 0.3°)."
        )
    p = ev["paper"]
    lines.append(
        f"Speed (same run): paper check {p['samples_per_s']:.3g}/s, "
        f"certified {ev['certified']['samples_per_s']:.3g}/s, "
        f"exact {ev['exact']['samples_per_s']:.3g}/s: the paper's check is {p['speedup_vs_exact_percent']:.2f} % "
        f"faster than the exact check (the paper claims 99.42 %)."
    )
    cert = s["certificate"]
    lines.append(
        f"Certificate: {'PROVEN' if cert.get('proven') else 'NOT PROVEN'} — {cert.get('statement', '')} "
        f"({cert.get('cells_checked', 0)} pose-space cells, slack {cert.get('slack_m', 0) * 1e3:.2g} mm, "
        f"{cert.get('table', '')})."
    )
    origin = cert.get("origin", {})
    lines.append(
        f"The certified check was {_origin_text(origin)}; its SHA-256 is {origin.get('hash', '?')}."
    )
    r = s["replay"]
    lines.append(f"Replay of the paper's experiment: {r['samples']} samples, states {r['counts']}.")
    return lines


def _origin_text(origin: dict[str, Any]) -> str:
    """How the report got the certified check, for people."""
    source = origin.get("source")
    if source == "shipped":
        return f"loaded from the shipped, proven checks ({origin.get('path')})"
    if source == "cache":
        return f"loaded from the cache ({origin.get('path')}), verified"
    if source == "proved in this run":
        return f"derived and proved in this run (cached in {origin.get('path')})"
    return "of unknown origin"


def _flaw_caption(s: dict[str, Any]) -> list[str]:
    """Two lines under the flaw figures, with the counts."""
    c = s["figures"]["counts"]
    ev = s["evaluation"]["whole_workspace"]
    heights = ", ".join(f"{z:.3f}" for z in s["figures"]["heights_m"])
    return [
        f"Attitude maps at z_platform = {heights} m ({c['cells']} grid poses, {c['feasible']} "
        f"feasible): the paper's check accepts {c['paper_false_accepts']} poses that break a "
        f"Table 1 limit (red; one mark per 10° of ψ names the limit broken), the certified "
        f"check {c['certified_false_accepts']}; it rejects {c['certified_false_rejects']} "
        "feasible ones (orange dots). The purple dashes bound what the paper's check accepts: "
        "inside the black feasible boundary and outside them, it rejects a feasible pose.",
        f"Over {ev['samples']} random poses: the paper's check makes "
        f"{ev['paper']['false_accepts']} false accepts and accepts θ up to "
        f"{ev['paper']['max_theta_accepted_deg']:.1f}°; the certified check makes "
        f"{ev['certified']['false_accepts']} and rejects "
        f"{100 * ev['certified']['false_reject_rate_of_feasible']:.2f} % of the feasible poses.",
    ]


def _theta_note(s: dict[str, Any]) -> str:
    ws = s["workspace"]
    return (
        "The paper states the reachable attitudes as θ up to 40°. powerhead finds the reachable "
        f"θ_max (feasible at some ψ) {ws['theta_max_reachable_deg']:.1f}° and the dexterous "
        f"θ_max (feasible at every ψ) {ws['theta_max_dexterous_deg']:.1f}° at z_platform "
        f"{ws['theta_max_dexterous_at_z_platform']:.3f} m: 40° is about the dexterous limit over "
        "the paper's box, where the revolute joints and the stroke bind at unfavourable ψ, "
        "while at favourable ψ the head tilts about 10° further (the θ-reach figure)."
    )


def worst_false_accept_text(entry: dict[str, Any]) -> str:
    w = entry.get("worst_false_accept")
    if not w:
        return "none"
    return (
        f"z_platform {w['z_platform']:.3f} m, θ {w['theta_deg']:.1f}°, ψ {w['psi_deg']:.0f}°, "
        f"{w['constraint']} broken by {-w['margin']:.3g} {w['units']}"
    )


def cross_validation_verdict(s: dict[str, Any]) -> str:
    if s["cross_validation_passed"]:
        return "Cross-validation passed: every comparison is within its bound."
    failed = [name for name, c in s["cross_validation"].items() if not c["passed"]]
    return "CROSS-VALIDATION FAILED: " + "; ".join(failed) + ". Do not trust the numbers below."


#: What each plot of the report shows and how to read it, by file name.
FIGURE_CAPTIONS = {
    "envelope.png": "the reachable workspace's envelope (the tool point's positions, m): an "
    "oblique 3-D view, then the side (x–z_tool) and top (x–y) views drawn flat; colour is the "
    "height z_tool, shading follows the surface's slope, not a margin.",
    "theta_max_polar.png": "the largest reachable nutation θ (deg, radial) for each precession "
    "ψ around, one curve per platform height z_platform (m).",
    "dexterous_theta_max.png": "the dexterous θ_max (deg: the largest θ reachable at every ψ) "
    "against the platform height z_platform (m), each point coloured by the limit that binds "
    "it; the grey curve is the largest θ reachable at some ψ.",
    "sections.png": "sections of the workspace at several tool heights z_tool (m): inside each "
    "filled region the tool point is reachable.",
    "table2_leg_sum.png": "the paper's Table 2 reproduced: the largest and smallest leg sum Q "
    "over ψ, drawn as Q − 3·z_platform (m) against z_platform, one colour per θ; the markers "
    "are the paper's values (o largest, x smallest).",
    "table3_leg_difference.png": "the paper's Table 3 reproduced: the largest leg difference "
    "Q'_max over ψ (m) against θ, one curve per z_platform, the paper's values as markers.",
    "fig10_legs.png": "the experiment's leg lengths (m) sample by sample, as in the paper's Fig. "
    "10; the dots give the guard's state at each sample on the longest leg.",
    "fig11_leg_sum.png": "Q = q1 + q2 + q3 (m) per sample against the paper's thresholds Q_min "
    "and Q_max (cf. Fig. 11): inside the band, the paper's check accepts the sum.",
    "fig12_leg_differences.png": "the pairwise leg differences (m) per sample against ±Q'_max "
    "(cf. Fig. 12).",
    "leg_speeds.png": "the legs' speeds between consecutive samples (mm/s) against the guard's "
    "fault threshold; no line is drawn across a gap in the record.",
}


def cross_validation_rows(s: dict[str, Any]) -> list[str]:
    """The rows of summary.md's cross-validation table."""
    rows = []
    for name, c in s["cross_validation"].items():
        result = "ok" if c["passed"] else "FAIL"
        if "largest_errors" in c:
            errs = c["largest_errors"]
            worst = ", ".join(f"{k} {v:.2e}" for k, v in errs.items() if k != "n_poses")
            rows.append(f"| {name} ({errs['n_poses']} poses) | {worst} | see docs | {result} |")
        else:
            rows.append(
                f"| {name} | {c['largest_error_m']:.2e} m | {c['bound_m']:.0e} m | {result} |"
            )
    return rows


def render_markdown(s: dict[str, Any]) -> str:
    """summary.md: verdict, key numbers, cross-validation table, file list."""
    lines = [
        f"# powerhead report: head {s['head']!r}",
        "",
        f"**{cross_validation_verdict(s)}**",
        "",
        "## Key numbers",
        "",
    ]
    if "figures" in s:  # before "## Key numbers", whose items follow it
        lines[4:4] = [
            "## The paper's check, pictured",
            "",
            "![attitude maps](figures/attitude_maps.png)",
            "",
            "![largest θ accepted](figures/theta_reach.png)",
            "",
            *(f"{x}  " for x in _flaw_caption(s)),
            "",
        ]
    lines += [f"- {x}" for x in _key_numbers(s)]
    lines += ["", _theta_note(s)]
    if "experiment" in s:
        lines += [
            "",
            "## The experiment of Section 5, in full",
            "",
            "![experiment](experiment/experiment.png)",
            "",
            "![Fig. 5 analogue](experiment/fig5_legs_vs_psi.png)",
            "",
            s["experiment"]["explanation"],
        ]
    lines += [
        "",
        "## Cross-validation",
        "",
        "| comparison | largest error | bound | result |",
        "|---|---|---|---|",
    ]
    lines += cross_validation_rows(s)
    lines += ["", "## Files", ""]
    lines += [f"- [{label}]({path})" for label, path in s["files"].items()]
    lines += ["", f"Made in {s['seconds']:.1f} s.", ""]
    return "\n".join(lines)


def render_html(s: dict[str, Any]) -> str:
    """index.html: the same content as summary.md, as a page."""
    esc = html.escape
    # Shown in their own sections above: not again under "Plots".
    top = {
        "figures/attitude_maps.png",
        "figures/theta_reach.png",
        "experiment/experiment.png",
        "experiment/fig5_legs_vs_psi.png",
    }
    flaw = ""
    if "figures" in s:
        caption = "<br>".join(esc(x) for x in _flaw_caption(s))
        flaw = (
            '<section id="flaw"><h2>The paper\'s check, pictured</h2>'
            '<figure><img src="figures/attitude_maps.png" alt="attitude maps" style="max-width:100%">'
            '<img src="figures/theta_reach.png" alt="largest theta accepted" style="max-width:100%">'
            f"<figcaption>{caption}</figcaption></figure></section>"
        )
    experiment = ""
    if "experiment" in s:
        experiment = (
            "<h2>The experiment of Section 5, in full</h2>"
            '<figure><img src="experiment/experiment.png" alt="experiment" style="max-width:100%">'
            '<img src="experiment/fig5_legs_vs_psi.png" alt="Fig. 5 analogue" style="max-width:640px">'
            f"<figcaption>{esc(s['experiment']['explanation'])}</figcaption></figure>"
        )
    view = ""
    if "view.html" in s["files"].values():
        view = (
            "<h2>Visual check</h2>"
            '<iframe id="visual-check" src="view.html" title="Meshcat visual check" '
            'style="width:100%;height:560px;border:1px solid #ccc"></iframe>'
        )
    return summary_page(
        f"powerhead report: head {s['head']}",
        s,
        _key_numbers(s),
        before=flaw,
        after=f"<p>{esc(_theta_note(s))}</p>\n{experiment}\n{view}",
        shown=top,
    )


def summary_page(
    title: str,
    s: dict[str, Any],
    key_numbers: list[str],
    *,
    before: str = "",
    after: str = "",
    shown: set[str] | frozenset[str] = frozenset(),
) -> str:
    """A report's index.html: ``title``, the cross-validation's verdict, the HTML ``before``,
    the key numbers, the HTML ``after``, the cross-validation table, the files and the plots
    (each with its caption, except those ``shown`` already)."""
    esc = html.escape
    verdict_color = "#1a7f37" if s["cross_validation_passed"] else "#b42318"
    items = "".join(f"<li>{esc(x)}</li>" for x in key_numbers)
    rows = "".join(
        f"<tr><td>{esc(name)}</td><td>{'ok' if c['passed'] else 'FAIL'}</td></tr>"
        for name, c in s["cross_validation"].items()
    )
    links = "".join(
        f'<li><a href="{esc(p)}">{esc(label)}</a></li>' for label, p in s["files"].items()
    )
    images = "".join(
        f'<figure><img src="{esc(p)}" alt="{esc(label)}" style="max-width:900px;width:100%">'
        f"<figcaption><b>{esc(p)}</b>: {esc(FIGURE_CAPTIONS.get(Path(p).name, label))}"
        "</figcaption></figure>"
        for label, p in s["files"].items()
        if p.endswith(".png") and p not in shown
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>
<style>body{{font-family:sans-serif;max-width:960px;margin:2em auto;line-height:1.45}}
table{{border-collapse:collapse}}td{{border:1px solid #ccc;padding:4px 8px}}</style></head>
<body><h1>{esc(title)}</h1>
<p style="color:{verdict_color};font-weight:bold">{esc(cross_validation_verdict(s))}</p>
{before}
<h2>Key numbers</h2><ul>{items}</ul>
{after}
<h2>Cross-validation</h2><table>{rows}</table>
<h2>Files</h2><ul>{links}</ul>
<h2>Plots</h2>{images}
<p>Made in {s["seconds"]:.1f} s.</p></body></html>
"""
