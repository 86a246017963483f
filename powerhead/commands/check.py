"""``powerhead check``: is the head inside, from its three leg lengths?"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from powerhead.commands.common import (
    add_box_options,
    add_head_option,
    box_from_args,
    load_head,
    print_json,
)
from powerhead.exceptions import InputError
from powerhead.limits.box import OperatingBox
from powerhead.limits.check_store import certified_check_for
from powerhead.limits.exact_check import ExactCheck
from powerhead.limits.paper_check import PaperCheck
from powerhead.robot.head import Head
from powerhead.table_io import read_columns, write_columns

METHODS = ("exact", "paper", "certified")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "check",
        help="judge leg lengths: inside (exit 0) or outside (exit 1)",
        description="Judge --q Q1 Q2 Q3 or every row of --legs IN.csv with the exact check "
        "(FK and every Table 1 margin), the paper's Q/Q' check or the certified check.",
    )
    add_head_option(p)
    add_box_options(p)
    p.add_argument("--q", type=float, nargs=3, metavar=("Q1", "Q2", "Q3"), help="leg lengths, m")
    p.add_argument("--legs", type=Path, metavar="IN.csv", help="batch input (columns q1,q2,q3)")
    p.add_argument("--out", type=Path, metavar="OUT.csv", help="batch output")
    p.add_argument("--method", choices=METHODS, default="exact")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def make_check(head: Head, box: OperatingBox, method: str):  # type: ignore[no-untyped-def]
    """The check object of a method name."""
    if method == "exact":
        return ExactCheck(head, box)
    if method == "paper":
        return PaperCheck.for_head(head, box)
    return certified_check_for(head, box)


def run(args: argparse.Namespace) -> int:
    head = load_head(args)
    box = box_from_args(args)
    check = make_check(head, box, args.method)
    if args.legs is not None:
        if args.q is not None:
            raise InputError("--q", args.q, "give --q or --legs IN.csv, not both")
        if args.out is None:
            raise InputError("--out", None, "is required with --legs")
        cols = read_columns(args.legs, ["q1", "q2", "q3"], optional=["t"])
        q = np.stack([cols["q1"], cols["q2"], cols["q3"]], axis=1)
        inside = check.inside(q)
        table: dict[str, object] = dict(cols)
        table["inside"] = inside
        write_columns(args.out, table)  # type: ignore[arg-type]
        print(
            f"{int(inside.sum())} of {len(inside)} samples inside ({args.method}); wrote {args.out}"
        )
        return 0
    if args.q is None:
        raise InputError("--q", None, "give --q Q1 Q2 Q3 (m) or --legs IN.csv")
    q1, q2, q3 = (float(x) for x in args.q)
    if not all(np.isfinite([q1, q2, q3])):
        raise InputError("--q", args.q, "leg lengths must be finite numbers in m")
    data: dict[str, object] = {
        "method": args.method,
        "q": [q1, q2, q3],
        "protected_set": box.describe(),
    }
    if args.method == "exact":
        res = check.evaluate([[q1, q2, q3]])
        data["inside"] = bool(res.inside[0])
        data["converged"] = bool(res.converged[0])
        if res.converged[0]:
            data["margins"] = res.margins(0)
            data["z_platform"] = float(res.z_platform[0])
            data["theta_deg"] = float(np.degrees(res.theta[0]))
            data["psi_deg"] = float(np.degrees(res.psi[0]))
    elif args.method == "certified":
        inside, margins = check.evaluate_one(q1, q2, q3)
        data["inside"] = inside
        data["margins"] = margins
    else:
        data["inside"] = check.inside_one(q1, q2, q3)
        data["margins"] = {k: float(v[0]) for k, v in check.margins([[q1, q2, q3]]).items()}
    if args.json:
        print_json(data)
    else:
        verdict = "inside" if data["inside"] else "OUTSIDE"
        print(f"{verdict} ({args.method} check, {box.describe()})")
        margins = data.get("margins")
        if isinstance(margins, dict) and margins:
            worst = min(margins, key=lambda k: margins[k])
            print(f"  smallest margin: {worst} = {margins[worst]:.6g}")
    return 0 if data["inside"] else 1
