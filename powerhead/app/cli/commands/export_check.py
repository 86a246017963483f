"""``powerhead export-check``: the paper or certified check as C or Structured Text."""

from __future__ import annotations

import argparse
import json

from powerhead._atomic import write_text_atomic
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    add_time_budget_option,
    box_from_args,
    load_as_built_head,
)
from powerhead.app.cli.paths import output_file
from powerhead.exceptions import InputError
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.controller.core_files import (
    as_built_check_c,
    as_built_check_st,
    certified_check_c,
    certified_check_st,
    exact_check_c,
    exact_check_st,
    paper_check_c,
    paper_check_st,
)
from powerhead.limits.stores.check_store import certified_check_for, stored_form


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "export-check",
        help="generate controller code (C99 or IEC 61131-3 ST) of a check",
        description="Render the paper check, the certified check (this head's thresholds or "
        "table) or the exact check (FK by Newton, then every Table 1 margin) as C "
        "(int powerhead_check(double, double, double)) or Structured Text.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    add_box_options(p)
    p.add_argument(
        "--lang", choices=("c", "st", "json"), required=True,
        help="json: the certified check as powerhead stores it, for `powerhead verify`",
    )  # fmt: skip
    p.add_argument("--method", choices=("paper", "certified", "exact"), required=True)
    p.add_argument("--out", type=output_file, metavar="FILE", required=True)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)
    head = asb.head
    box = box_from_args(args)
    if not asb.is_drawing():
        if args.method != "exact" or args.lang == "json":
            raise InputError(
                "--head",
                str(args.head),
                "is a head as built: export-check writes its exact check (--method exact, "
                "--lang c or st); the paper's and the certified checks are derived for a "
                "drawing's head",
            )
        text = as_built_check_c(asb, box) if args.lang == "c" else as_built_check_st(asb, box)
        write_text_atomic(args.out, text)
        print(
            f"wrote the exact check of the head as built {head.name!r} as {args.lang.upper()} "
            f"to {args.out}"
        )
        return 0
    if args.lang == "json":
        if args.method != "certified":
            raise InputError("--lang", "json", "goes with --method certified (a stored check)")
        check = certified_check_for(
            head, box, max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
        )
        write_text_atomic(args.out, json.dumps(stored_form(check, head, box), indent=1) + "\n")
        print(f"wrote the certified check of head {head.name!r} as JSON to {args.out}")
        return 0
    if args.method == "exact":
        text = exact_check_c(head, box) if args.lang == "c" else exact_check_st(head, box)
    elif args.method == "certified":
        check = certified_check_for(
            head, box, max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
        )
        text = certified_check_c(check) if args.lang == "c" else certified_check_st(check)
    else:
        paper = PaperCheck.for_head(head, box)
        text = paper_check_c(paper) if args.lang == "c" else paper_check_st(paper)
    write_text_atomic(args.out, text)
    print(
        f"wrote the {args.method} check of head {head.name!r} as {args.lang.upper()} to {args.out}"
    )
    return 0
