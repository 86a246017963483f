"""``powerhead bench``: speed against the paper and the machine, with targets."""

from __future__ import annotations

import argparse

from powerhead.app.commands.common import print_json


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmark IK, FK, the checks, the guard, the C check, the reference and the workspace",
        description="Measure every figure in one run on the same seeded samples and compare with "
        "the targets; --quick finishes in under a minute.",
    )
    p.add_argument("--quick", action="store_true", help="smaller sizes (under 60 s)")
    p.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from powerhead.app.bench import render, run_bench

    res = run_bench(quick=args.quick, tiny=args.tiny)
    if args.json:
        print_json(res)
    else:
        print(render(res))
    return 0
