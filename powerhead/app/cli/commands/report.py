"""``powerhead report``: the whole analysis of a head, with summary.md and index.html."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from typing import Any

from powerhead.app.cli.arguments import SAMPLES
from powerhead.app.cli.commands.common import (
    add_head_option,
    add_time_budget_option,
    load_as_built_head,
)
from powerhead.app.cli.paths import output_dir
from powerhead.progress import progress_bar
from powerhead.robot.head_file import load_machine


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "report",
        help="the whole analysis of a head in one folder (the main job)",
        description="URDF, cross-validation, workspace and exports, thresholds, evaluation of "
        "the checks, replay of the paper's experiment, controller code, visual-check page, "
        "plots, summary.md and index.html. For a head as built (a head file with [joints]): "
        "its URDF, its cross-validation, its workspace, the drawing's checks measured on it, "
        "its exact check as C and Structured Text. Exits 1 when a cross-validation fails.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    p.add_argument("--out", type=output_dir, metavar="DIR", required=True)
    p.add_argument(
        "--samples", type=SAMPLES, default=1_000_000, metavar="N", help="evaluation poses"
    )
    p.add_argument("--resolution", choices=("coarse", "default", "fine"), default="default")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from powerhead.app.files.output_dir import output_directory

    asb = load_as_built_head(args)
    options: dict[str, Any] = {
        "samples": args.samples,
        "resolution": args.resolution,
        "machine": load_machine(args.head),
        "max_seconds": args.max_seconds,
        "max_memory_mb": args.max_memory_mb,
    }
    build: Callable[..., dict[str, Any]]
    if asb.is_drawing():
        from powerhead.app.reports.report import STEPS, build_report

        steps: tuple[str, ...] = STEPS
        build = functools.partial(build_report, asb.head, args.out, **options)
    else:
        from powerhead.app.reports import as_built_report

        steps = as_built_report.STEPS
        build = functools.partial(as_built_report.build_as_built_report, asb, args.out, **options)
    with output_directory(args.out), progress_bar(len(steps), "report", quiet=args.quiet) as bar:

        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        summary = build(step=step)
    print(
        (args.out / "summary.md")
        .read_text(encoding="utf-8")
        .split("## Cross-validation")[0]
        .strip()
    )
    print(f"\nreport written to {args.out}/index.html")
    return 0 if summary["cross_validation_passed"] else 1
