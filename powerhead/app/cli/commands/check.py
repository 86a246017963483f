"""``powerhead check``: is the head inside, from its three leg lengths?"""

from __future__ import annotations

import argparse
import math

import numpy as np

from powerhead.app.cli.arguments import NUMBER, int_in
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    add_time_budget_option,
    box_from_args,
    load_as_built_head,
    print_json,
)
from powerhead.app.cli.paths import input_file, output_file
from powerhead.app.files.table_io import read_columns, write_columns
from powerhead.exceptions import InputError
from powerhead.limits.certificate.as_built_proof import LEVELS
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.check import Check
from powerhead.limits.stores.check_store import METHODS, check_for


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "check",
        help="judge leg lengths: inside (exit 0) or outside (exit 1)",
        description="Judge --q Q1 Q2 Q3 or every row of --legs IN.csv with the exact check "
        "(FK and every Table 1 margin), the paper's Q/Q' check or the certified check.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    add_box_options(p)
    p.add_argument(
        "--q",
        type=NUMBER,
        nargs=3,
        metavar=("Q1", "Q2", "Q3"),
        help="leg lengths, m (for a head as built: the legs' readings)",
    )
    p.add_argument(
        "--legs", type=input_file, metavar="IN.csv", help="batch input (columns q1,q2,q3)"
    )
    p.add_argument("--out", type=output_file, metavar="OUT.csv", help="batch output")
    p.add_argument("--method", choices=METHODS, default="exact")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--as-built-levels",
        type=int_in(1, 7),
        default=LEVELS,
        metavar="L",
        help="a head as built's certified check: halvings of its cubes of readings (then one "
        "more where a cube's centre is inside: the finest cube is the stroke / (8·2^(L+1)); "
        f"default {LEVELS}, 0.5 mm on the paper's stroke; each one more about three times the "
        "proof's time)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)
    head = asb.head
    box = box_from_args(args)
    if args.legs is not None:
        if args.q is not None:
            raise InputError("--q", args.q, "give --q or --legs IN.csv, not both")
        if args.out is None:
            raise InputError("--out", None, "is required with --legs")
    elif args.q is None:
        raise InputError("--q", None, "give --q Q1 Q2 Q3 (m) or --legs IN.csv")
    check: Check
    if asb.is_drawing():
        check = check_for(
            args.method, head, box, max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
        )
    elif args.method == "exact":
        # The head as built: its own FK and margins; --q and q1..q3 are the legs' readings.
        check = AsBuiltExactCheck(asb, box)
    elif args.method == "certified":
        # Its own certificate: cubes of readings proven (cached; about 90 s to prove).
        from powerhead.limits.stores.as_built_check_store import as_built_certified_check

        check = as_built_certified_check(
            asb,
            box,
            levels=args.as_built_levels,
            max_seconds=args.max_seconds,
            max_memory_mb=args.max_memory_mb,
        )
    else:
        raise InputError(
            "--method",
            args.method,
            "is the paper's Q/Q' check of a drawing's head; a head as built (a [joints] "
            "table) takes --method exact or certified",
        )
    # What the check judges against: the paper's check has its own box, whatever was asked.
    protected = getattr(check, "describe", box.describe)()
    if args.legs is not None:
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
    q1, q2, q3 = (float(x) for x in (args.q or ()))
    if not all(np.isfinite([q1, q2, q3])):
        raise InputError("--q", args.q, "leg lengths must be finite numbers in m")
    result = check.evaluate(q1, q2, q3)
    data: dict[str, object] = {
        "method": args.method,
        "q": [q1, q2, q3],
        "protected_set": protected,
        "inside": result.inside,
        "converged": result.converged,
    }
    if result.margins:
        data["margins"] = dict(result.margins)
        data["margin_units"] = dict(result.units)
    if result.pose:
        data["z_platform"] = result.pose["z_platform"]
        data["theta_deg"] = math.degrees(result.pose["theta"])
        data["psi_deg"] = math.degrees(result.pose["psi"])
    if args.json:
        print_json(data)
    else:
        verdict = "inside" if result.inside else "OUTSIDE"
        print(f"{verdict} ({args.method} check, {protected})")
        if not result.converged:
            print("  the forward kinematics did not converge: these legs give no pose")
        smallest = result.smallest()
        if smallest is not None:
            print(f"  smallest margin: {result.describe(smallest[0])}")
    return 0 if result.inside else 1
