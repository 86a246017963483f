"""``powerhead report``: the whole analysis of a head, with summary.md and index.html."""

from __future__ import annotations

import argparse

from powerhead.app.cli.arguments import SAMPLES
from powerhead.app.cli.commands.common import add_head_option, add_time_budget_option, load_head
from powerhead.app.cli.paths import output_dir
from powerhead.progress import progress_bar
from powerhead.robot.head_file import load_machine


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "report",
        help="the whole analysis of a head in one folder (the main job)",
        description="URDF, cross-validation, workspace and exports, thresholds, evaluation of "
        "the checks, replay of the paper's experiment, controller code, visual-check page, "
        "plots, summary.md and index.html. Exits 1 when a cross-validation fails.",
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
    from powerhead.app.reports.report import STEPS, build_report

    head = load_head(args)
    with output_directory(args.out), progress_bar(len(STEPS), "report", quiet=args.quiet) as bar:

        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        summary = build_report(
            head,
            args.out,
            samples=args.samples,
            resolution=args.resolution,
            step=step,
            machine=load_machine(args.head),
            max_seconds=args.max_seconds,
            max_memory_mb=args.max_memory_mb,
        )
    print(
        (args.out / "summary.md")
        .read_text(encoding="utf-8")
        .split("## Cross-validation")[0]
        .strip()
    )
    print(f"\nreport written to {args.out}/index.html")
    return 0 if summary["cross_validation_passed"] else 1
