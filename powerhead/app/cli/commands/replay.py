"""``powerhead replay``: recorded legs through the LimitGuard, with Fig. 10-12 style plots."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from powerhead.app.cli.arguments import float_in
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    add_time_budget_option,
    add_warn_band_options,
    box_from_args,
    load_head,
    warn_bands,
)
from powerhead.app.cli.paths import input_file, output_dir
from powerhead.app.files.json_io import write_json
from powerhead.app.files.table_io import read_columns, write_columns
from powerhead.exceptions import InputError
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.guard.limit_guard import GuardConfig, LimitGuard
from powerhead.limits.paths.replay import replay
from powerhead.limits.stores.check_store import check_for


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "replay",
        help="replay recorded leg lengths through the limit guard",
        description="Feed IN.csv (columns t,q1,q2,q3) to the LimitGuard sample by sample; write "
        "states.csv (OK/WARN/LIMIT/FAULT per sample), summary.json and plots like the paper's "
        "Fig. 10-12 into --out DIR.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    add_box_options(p)
    p.add_argument("legs", type=input_file, metavar="IN.csv")
    p.add_argument("--out", type=output_dir, metavar="DIR", required=True)
    p.add_argument("--method", choices=("certified", "exact"), default="certified")
    add_warn_band_options(p)
    p.add_argument(
        "--max-leg-speed",
        type=float_in(0.0, 100.0, low_open=True),
        default=GuardConfig.max_leg_speed,
        metavar="M/S",
    )
    p.add_argument(
        "--deceleration",
        type=float_in(0.0, 1000.0, low_open=True),
        default=GuardConfig.deceleration,
        metavar="M/S2",
    )
    p.add_argument(
        "--experiment",
        action="store_true",
        help="also write the model's reconstruction of the paper's whole Section 5 run "
        "(DIR/experiment/: the 36 s circle with Table 4's samples over it, Fig. 5 analogue)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from powerhead.app.files.output_dir import output_directory

    with output_directory(args.out):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    head = load_head(args)
    box = box_from_args(args)
    for name in ("warn_band", "max_leg_speed", "deceleration"):
        if not getattr(args, name) > 0:
            raise InputError(f"--{name.replace('_', '-')}", getattr(args, name), "must be > 0")
    cols = read_columns(args.legs, ["t", "q1", "q2", "q3"])
    q = np.stack([cols["q1"], cols["q2"], cols["q3"]], axis=1)
    check = check_for(
        args.method, head, box, max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
    )
    band, band_angle = warn_bands(args)
    config = GuardConfig(
        warn_band=band,
        warn_band_angle=band_angle,
        max_leg_speed=args.max_leg_speed,
        deceleration=args.deceleration,
    )
    guard = LimitGuard(check, head.limits.q_min, head.limits.q_max, config)
    result = replay(guard, cols["t"], q)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    write_columns(
        out / "states.csv",
        {
            "t": cols["t"],
            "q1": q[:, 0],
            "q2": q[:, 1],
            "q3": q[:, 2],
            "state": result.states,
            "min_margin": [r.margin for r in result.results],
            "reason": [r.reason for r in result.results],
        },
    )
    from powerhead.app.reports import plots  # matplotlib: only when drawing

    paper = PaperCheck.for_head(head, box)
    plots.plot_replay_legs(cols["t"], q, result.states, out / "fig10_legs.png")
    plots.plot_replay_sum(cols["t"], q, paper.thresholds, out / "fig11_leg_sum.png")
    plots.plot_replay_differences(cols["t"], q, paper.thresholds, out / "fig12_leg_differences.png")
    plots.plot_replay_speeds(cols["t"], q, config.max_leg_speed, out / "leg_speeds.png")
    experiment = None
    if args.experiment:
        from powerhead.app.reports.experiment import write_experiment

        experiment = write_experiment(
            head, out / "experiment", paper.thresholds, config.max_leg_speed
        )
    counts = result.counts()
    summary = {
        "samples": len(result.results),
        "method": args.method,
        "counts": counts,
        "first_not_ok": next(
            (
                {"index": i, "t": float(cols["t"][i]), "state": r.state, "reason": r.reason}
                for i, r in enumerate(result.results)
                if r.state != "OK"
            ),
            None,
        ),
    }
    if experiment is not None:
        summary["experiment"] = {k: v for k, v in experiment.items() if k != "files"}
    write_json(out / "summary.json", summary)
    print(
        f"replayed {len(result.results)} samples ({args.method}): "
        + ", ".join(f"{k} {v}" for k, v in counts.items())
    )
    if experiment is not None:
        print(experiment["explanation"])
    return 0
