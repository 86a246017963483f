"""The main job: powerhead report, its files, its verdict and its failure path."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from powerhead.app.cli import main
from powerhead.app.reports.report import render_markdown


def test_report_files(report_dir: Path) -> None:
    summary = json.loads((report_dir / "summary.json").read_text())
    for rel in summary["files"].values():
        assert (report_dir / rel).is_file(), rel
    for name in (
        "index.html",
        "summary.md",
        "head.urdf",
        "head.xml",
        "view.html",
        "controller/check_certified.c",
        "workspace/envelope.stl",
        "replay/states.csv",
        "evaluation.json",
    ):
        assert (report_dir / name).is_file(), name
    index = (report_dir / "index.html").read_text()
    for rel in summary["files"].values():
        assert f'href="{rel}"' in index
    # Every picture is shown once, each with a caption that says what it shows.
    from powerhead.app.reports.report import FIGURE_CAPTIONS

    pngs = [rel for rel in summary["files"].values() if rel.endswith(".png")]
    for rel in pngs:
        assert index.count(f'src="{rel}"') == 1, rel
        shown_in_own_section = rel.startswith(("figures/", "experiment/"))
        assert shown_in_own_section or Path(rel).name in FIGURE_CAPTIONS, rel


def test_report_key_numbers(report_dir: Path) -> None:
    s = json.loads((report_dir / "summary.json").read_text())
    assert s["cross_validation_passed"] is True
    th = s["thresholds"]["derived"]
    assert abs(th["Q_max"] - 2.267824) <= 2e-6
    ev = s["evaluation"]["whole_workspace"]
    assert ev["certified"]["false_accepts"] == 0 and ev["paper"]["false_accepts"] > 0
    assert s["replay"]["counts"]["OK"] == 23
    md = (report_dir / "summary.md").read_text()
    assert md.index("Cross-validation passed") < md.index("## Key numbers")
    assert "false accepts" in md
    # The heading is followed by its numbers, not by another section.
    after = [x for x in md.split("## Key numbers", 1)[1].splitlines() if x.strip()]
    assert after[0].startswith("- "), after[:3]


def _evaluation() -> dict[str, object]:
    check = {
        "false_accepts": 0,
        "false_reject_rate_of_feasible": 0.0,
        "false_reject_rate_of_clearly_inside": 0.0,
        "samples_per_s": 1.0,
    }
    return {
        "samples": 1,
        "clearly_inside_samples": 1,
        "paper": {**check, "speedup_vs_exact_percent": 1.0},
        "certified": check,
        "exact": {"samples_per_s": 1.0},
    }


def test_failed_cross_validation_is_said_first() -> None:
    summary = {
        "head": "x",
        "cross_validation_passed": False,
        "cross_validation": {"analytic delta vs Coal": {"largest_error_m": 1e-3, "bound_m": 1e-9, "passed": False}},
        "workspace": {"z_platform_range": [0.4, 0.8], "theta_max_reachable_deg": 1.0, "theta_max_dexterous_deg": 1.0,
                      "theta_max_dexterous_at_z_platform": 0.5, "volume_tool_m3": 0.1},
        "thresholds": {"box": "b", "derived": {"Q_min": 1.0, "Q_max": 2.0, "Qp_max": 0.1}, "paper": None},
        "evaluation": {k: _evaluation() for k in ("whole_workspace", "paper_box")},
        "certificate": {"proven": True},
        "replay": {"samples": 1, "counts": {}},
        "files": {},
        "seconds": 1.0,
    }  # fmt: skip
    md = render_markdown(summary)
    first = md.splitlines()[2]
    assert first.startswith("**CROSS-VALIDATION FAILED") and "Coal" in first


def test_report_exit_status_follows_the_cross_validation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import powerhead.app.reports.report as report

    monkeypatch.setattr(report, "COAL_BOUND", 0.0)  # an impossible bound: the comparison fails
    assert (
        main(
            [
                "report",
                "--out",
                str(tmp_path),
                "--samples",
                "20000",
                "--resolution",
                "coarse",
                "--quiet",
            ]
        )
        == 1
    )
    assert "CROSS-VALIDATION FAILED" in (tmp_path / "summary.md").read_text()
