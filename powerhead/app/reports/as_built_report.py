"""``powerhead report`` of a head as built (a head file with ``[joints]``): what applies to it.

Steps (each writes its files atomically): the URDF with every joint where the calibration put
it; the cross-validation (the Newton IK and FK against Pinocchio's constrained solvers and
yourdfpy on that URDF, δ against Coal's capsules placed by Pinocchio); the workspace by the
boundary search on the Newton IK, with its exports and plots; the evaluation of the checks
made for the drawing (the paper's, the certified and the drawing's exact check) on the head as
built's poses and encoder readings, its own exact check the truth
(:func:`~powerhead.limits.checks.evaluation.evaluate_as_built`); the head as built's exact
check as C and Structured Text; and ``summary.md`` and ``index.html``.

What the drawing's report has and this one has not, and why: the paper's Tables 2 and 3 and its
thresholds (closed forms of the drawing, on which the paper's Q/Q' check rests), the attitude
maps of the paper's check, the replay of the paper's experiment (the paper's head's legs) and
the visual check (the viewer draws the drawing's bodies). The head as built's own certified check
(its proven cubes of readings, :mod:`~powerhead.limits.certificate.as_built_proof`, halved
:data:`CERTIFIED_LEVELS` times at the report's resolution) is evaluated beside the drawing's
checks, on the same poses.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.app.files.json_io import write_json
from powerhead.app.reports.report import (
    cross_validation_rows,
    cross_validation_verdict,
    summary_page,
    workspace_step,
    worst_false_accept_text,
)
from powerhead.collision.coal_distance import CoalDelta
from powerhead.constraints.margins import spindle_leg_distance
from powerhead.kinematics.as_built_model import inverse_solution
from powerhead.kinematics.cross_validation import cross_validate, random_poses
from powerhead.kinematics.reference import ReferenceModel
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.check import Check
from powerhead.limits.checks.evaluation import DRAWING_EXACT, evaluate_as_built
from powerhead.limits.controller.core_files import as_built_check_c, as_built_check_st
from powerhead.limits.stores.as_built_check_store import as_built_certified_check
from powerhead.limits.stores.check_store import drawing_checks
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.machine import Machine
from powerhead.robot.urdf_writer import write_urdf

#: The evaluation's name of the head as built's own certified check.
AS_BUILT_CERTIFIED = "certified (as built)"
#: Its cubes' halvings at each of the report's resolutions (the finest cube is the stroke /
#: (8·2^(levels + 1)) where its centre is inside: 4, 0.5 and 0.25 mm on the paper's stroke).
CERTIFIED_LEVELS = {"coarse": 3, "default": 6, "fine": 7}
#: The largest |Newton δ − Coal δ| the cross-validation accepts, m.
COAL_BOUND = 1e-9

STEPS = ("urdf", "cross-validation", "workspace", "evaluation", "controller code", "summary")


def _coal_check(asb: AsBuiltHead, ref: ReferenceModel, n: int) -> float:
    """Largest |δ of the Newton IK − Coal's δ on Pinocchio's configuration| over n seeded
    poses, m."""
    coal = CoalDelta(ref)
    z, theta, psi = random_poses(n, seed=5)
    sol = inverse_solution(asb, z_platform=z, theta=theta, psi=psi)
    fast = spindle_leg_distance(asb.head, sol)
    worst = 0.0
    for k in range(n):
        conf = ref.inverse_tool(float(sol.z_tool[k]), float(theta[k]), float(psi[k]))
        worst = max(worst, float(np.abs(coal.delta(conf.configuration) - fast[:, k]).max()))
    return worst


def build_as_built_report(
    asb: AsBuiltHead,
    out: Path,
    *,
    validate_poses: int = 300,
    coal_poses: int = 200,
    samples: int = 1_000_000,
    resolution: str = "default",
    step: Callable[[str], None] | None = None,
    machine: Machine | None = None,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> dict[str, Any]:
    """Run every step (module docstring) into ``out``; returns the summary (also written as
    summary.json). ``machine`` sets the URDF's leg limits; ``max_seconds`` and
    ``max_memory_mb`` bound the drawing's certified check if it must be derived."""

    def mark(name: str) -> None:
        if step is not None:
            step(name)

    head = asb.head
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    files: dict[str, str] = {}
    summary: dict[str, Any] = {"head": head.name, "as_built": True}

    write_urdf(head, out / "head.urdf", machine, joints=asb.joints)
    files["URDF of the head as built"] = "head.urdf"
    mark("urdf")

    ref = ReferenceModel.from_as_built(asb)
    cv = cross_validate(ref, n_poses=validate_poses, seed=0)
    coal_err = _coal_check(asb, ref, coal_poses)
    checks: dict[str, dict[str, Any]] = {
        "Newton IK and FK vs Pinocchio and yourdfpy": {
            "largest_errors": asdict(cv),
            "failures": cv.failures(),
            "passed": cv.passed,
        },
        "delta vs Coal": {
            "largest_error_m": coal_err,
            "bound_m": COAL_BOUND,
            "passed": coal_err <= COAL_BOUND,
        },
    }
    summary["cross_validation"] = checks
    summary["cross_validation_passed"] = all(c["passed"] for c in checks.values())
    write_json(out / "cross_validation.json", checks)
    files["Cross-validation"] = "cross_validation.json"
    mark("cross-validation")

    summary["workspace"] = workspace_step(asb, resolution, out, files)[2]
    mark("workspace")

    box = OperatingBox()
    judged: dict[str, Check] = dict(drawing_checks(head, box, max_seconds, max_memory_mb))
    own = as_built_certified_check(asb, box, levels=CERTIFIED_LEVELS[resolution], progress=False)
    judged[AS_BUILT_CERTIFIED] = own
    summary["evaluation"] = evaluate_as_built(asb, judged, box, n=samples, seed=0)
    summary["evaluation"][AS_BUILT_CERTIFIED]["protected_set"] = own.describe()
    write_json(out / "evaluation.json", summary["evaluation"])
    files["Evaluation of the checks on the head as built"] = "evaluation.json"
    mark("evaluation")

    cdir = out / "controller"
    cdir.mkdir(exist_ok=True)
    write_text_atomic(cdir / "check_exact_as_built.c", as_built_check_c(asb, box))
    write_text_atomic(cdir / "check_exact_as_built.st", as_built_check_st(asb, box))
    files["controller: the exact check of the head as built (C)"] = (
        "controller/check_exact_as_built.c"
    )
    files["controller: the exact check of the head as built (Structured Text)"] = (
        "controller/check_exact_as_built.st"
    )
    mark("controller code")

    summary["seconds"] = time.perf_counter() - start
    summary["files"] = files
    write_json(out / "summary.json", summary)
    write_text_atomic(out / "summary.md", render_markdown(summary))
    write_text_atomic(out / "index.html", render_html(summary))
    mark("summary")
    return summary


def _key_numbers(s: dict[str, Any]) -> list[str]:
    ws, ev = s["workspace"], s["evaluation"]
    lines = [
        f"Workspace of the head as built: z_platform {ws['z_platform_range'][0]:.4f}–"
        f"{ws['z_platform_range'][1]:.4f} m; reachable θ_max {ws['theta_max_reachable_deg']:.2f}°; "
        f"dexterous θ_max {ws['theta_max_dexterous_deg']:.2f}° at z_platform "
        f"{ws['theta_max_dexterous_at_z_platform']:.4f} m; tool-point volume "
        f"{ws['volume_tool_m3'] * 1e3:.1f} L.",
        f"The drawing's checks on {ev['samples']} poses of the head as built "
        f"({ev['feasible_samples']} feasible; every check gets the encoder readings, the truth "
        "is the head as built's exact check):",
    ]
    for name in ("paper", "certified", DRAWING_EXACT):
        e = ev[name]
        short = name.removeprefix("drawing's ")
        lines.append(
            f"the drawing's {short} check: "
            f"{e['false_accepts']} false accepts (worst: {worst_false_accept_text(e)}), "
            f"{100 * e['false_reject_rate_of_feasible']:.2f} % false rejects of the feasible poses."
        )
    own = ev[AS_BUILT_CERTIFIED]
    lines.append(
        f"The head as built's own certified check ({own['protected_set']}): "
        f"{own['false_accepts']} false accepts, {100 * own['false_reject_rate_of_feasible']:.2f} % "
        "false rejects of the feasible poses."
    )
    wrong = [n for n in ("certified", DRAWING_EXACT) if ev[n]["false_accepts"]]
    lines.append(
        "The head as built's own checks protect it: its exact check (controller/"
        "check_exact_as_built.c and .st, `powerhead check --head` with this file) and its "
        "certified check (`powerhead check --head` with this file `--method certified`)"
        + (
            "; the drawing's own checks let through poses that break a limit of the real head."
            if wrong
            else "."
        )
    )
    return lines


def render_markdown(s: dict[str, Any]) -> str:
    """summary.md: verdict, key numbers, cross-validation table, file list."""
    lines = [
        f"# powerhead report: head as built {s['head']!r}",
        "",
        f"**{cross_validation_verdict(s)}**",
        "",
        "## Key numbers",
        "",
        *(f"- {x}" for x in _key_numbers(s)),
        "",
        "## Cross-validation",
        "",
        "| comparison | largest error | bound | result |",
        "|---|---|---|---|",
        *cross_validation_rows(s),
        "",
        "## Files",
        "",
        *(f"- [{label}]({path})" for label, path in s["files"].items()),
        "",
        f"Made in {s['seconds']:.1f} s.",
        "",
    ]
    return "\n".join(lines)


def render_html(s: dict[str, Any]) -> str:
    """index.html: the same content as summary.md, as a page, with the workspace's plots."""
    return summary_page(f"powerhead report: head as built {s['head']}", s, _key_numbers(s))
