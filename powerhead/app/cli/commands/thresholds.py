"""``powerhead thresholds``: the paper's Q/Q' thresholds and Eq. (25)-(26) fits for a head."""

from __future__ import annotations

import argparse
from dataclasses import asdict

from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    box_from_args,
    load_head,
    print_json,
)
from powerhead.limits.checks.box import PAPER_BOX
from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS, derive_thresholds, is_paper_head


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "thresholds",
        help="derive the paper's Q_min, Q_max, Q'_max for a head and box",
        description="Q_min, Q_max (active limit) and Q'_max (preventive limit) over an "
        "operating box (default: from the dexterous workspace), and the fits of Eq. (25)-(26).",
    )
    add_head_option(p)
    add_box_options(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    head = load_head(args)
    box = box_from_args(args)
    t = derive_thresholds(head, box)
    data = asdict(t)
    data["head"] = head.name
    data["box"] = box.describe()
    if is_paper_head(head) and box == PAPER_BOX:
        data["paper"] = asdict(PAPER_THRESHOLDS)
    if args.json:
        print_json(data)
        return 0
    print(f"thresholds of head {head.name!r} over {box.describe()}")
    print(f"  active limit     Q_min  = {t.Q_min:.6f} m   Q_max = {t.Q_max:.6f} m")
    print(f"  preventive limit Q'_max = {t.Qp_max:.6f} m")
    print(f"  Eq. (25): Q_upper = 3z {t.eq25_slope:+.6f}·z {t.eq25_offset:+.6f}")
    print(f"  Eq. (26): Q'_upper = {t.eq26_slope_per_deg:.6f}·θ[deg] {t.eq26_offset:+.6f}")
    if "paper" in data:
        p = PAPER_THRESHOLDS
        print(
            f"  the paper prints Q_min = {p.Q_min:.6f}, Q_max = {p.Q_max:.6f}, Q'_max = {p.Qp_max:.6f}"
        )
    return 0
