"""``powerhead evaluate``: every cheap check judged against the exact one, speed included."""

from __future__ import annotations

import argparse
from typing import Any

from powerhead.app.cli.arguments import SAMPLES, SEED
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    add_time_budget_option,
    box_from_args,
    load_as_built_head,
    print_json,
)
from powerhead.exceptions import InputError
from powerhead.limits.checks.evaluation import DRAWING_EXACT, evaluate, evaluate_as_built
from powerhead.limits.stores.check_store import check_for, drawing_checks


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "evaluate",
        help="measure the paper check and the certified check against the exact one",
        description="Sample poses over and around the workspace (z_platform 0.50-0.85 m, "
        "θ 0-55°, ψ 0-360°) and report, per check, true/false accepts and rejects, the worst "
        "false accept, the largest θ accepted and the speed. With a head as built (a head "
        "file with [joints], as powerhead calibrate writes), the poses are the head as built's, "
        "the checks get its encoder readings, the truth is its own exact check, and the "
        "checks made for its drawing (the paper's, the certified and the drawing's exact "
        "check) are measured as they would protect the real machine.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    add_box_options(p)
    p.add_argument("--samples", type=SAMPLES, default=1_000_000, metavar="N")
    p.add_argument("--seed", type=SEED, default=0, metavar="S")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.samples < 1000:
        raise InputError("--samples", args.samples, "must be >= 1000")
    asb = load_as_built_head(args)
    head = asb.head
    box = box_from_args(args)
    budget = (args.max_seconds, args.max_memory_mb)
    if asb.is_drawing():
        checks = {m: check_for(m, head, box, *budget) for m in ("paper", "certified")}
        report = evaluate(head, checks, box, n=args.samples, seed=args.seed)
    else:
        checks = drawing_checks(head, box, *budget)
        report = evaluate_as_built(asb, checks, box, n=args.samples, seed=args.seed)
    if args.json:
        print_json(report)
        return 0
    print(render(report))
    return 0


def render(report: dict[str, Any]) -> str:
    """The evaluation as text, with a plain verdict on the paper's check (and, on a head as
    built, on every check made for its drawing)."""
    as_built = report.get("as_built")
    lines = [
        f"{report['samples']} poses (seed {report['seed']}), {report['feasible_samples']} feasible; "
        f"protected set: {report['protected_set']}",
    ]
    if as_built:
        lines.append(
            f"  the head as built: {as_built['drawn']} poses drawn, {as_built['not_solved']} it "
            "cannot take; every check gets its encoder readings, the truth is its own exact check"
        )
    lines.append(f"  exact check: {report['exact']['samples_per_s']:.3g} samples/s")
    names = [n for n in ("paper", "certified", DRAWING_EXACT) if n in report]
    for name in names:
        e = report[name]
        theta = e["max_theta_accepted_deg"]
        lines.append(
            f"  {name:<9} accepts {e['true_accepts'] + e['false_accepts']}: false accepts {e['false_accepts']}, "
            f"false rejects {e['false_rejects']} ({100 * e['false_reject_rate_of_feasible']:.2f} % of feasible), "
            f"max θ accepted {'-' if theta is None else f'{theta:.2f}°'}, {e['samples_per_s']:.3g} samples/s "
            f"({e['exact_cost_ratio']:.1f}x the exact check)"
        )
        worst = e.get("worst_false_accept")
        if worst:
            lines.append(
                f"    worst false accept: z_platform {worst['z_platform']:.4f} m, θ {worst['theta_deg']:.2f}°, "
                f"ψ {worst['psi_deg']:.1f}° breaks {worst['constraint']} by {-worst['margin']:.4g} {worst['units']}"
            )
    paper = report["paper"]
    if paper["false_accepts"]:
        lines.append(
            f"  VERDICT: the paper's check accepts {paper['false_accepts']} poses outside the protected set; "
            "it does not by itself protect the head's limits."
        )
    if as_built:
        wrong = [n for n in names if n != "paper" and report[n]["false_accepts"]]
        if wrong:
            which = " and ".join(n.removeprefix("drawing's ") for n in wrong)
            lines.append(
                f"  VERDICT: on the head as built, the drawing's {which} "
                f"{'checks accept' if len(wrong) > 1 else 'check accepts'} poses outside a "
                "Table 1 limit: only "
                "the head as built's own checks protect it (powerhead check --head with this "
                "file, --method exact or certified)."
            )
    lines.append(
        f"  speed: the paper's check is {paper['speedup_vs_exact_percent']:.2f} % faster than the exact check here "
        f"(the paper claims {paper['paper_claim_percent']} % against its inverse-solution judgement)."
    )
    return "\n".join(lines)
