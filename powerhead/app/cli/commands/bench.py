"""``powerhead bench``: speed against the paper and the machine, with targets."""

from __future__ import annotations

import argparse

from powerhead.app.cli.arguments import float_in
from powerhead.app.cli.commands.common import print_json


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmark IK, FK, the checks, the guard, the C check, the reference and the workspace",
        description="Measure every figure in one run on the same seeded samples and compare with "
        "the targets; --quick finishes in under a minute.",
    )
    p.add_argument("--quick", action="store_true", help="smaller sizes (under 60 s)")
    p.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    p.add_argument(
        "--memory",
        action="store_true",
        help="instead, the peak memory of every command on the largest input its caps accept "
        "(about 15 minutes)",
    )
    p.add_argument("--memory-scale", type=float_in(0.0, 1.0, low_open=True), default=1.0,
                   help=argparse.SUPPRESS)  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.memory:
        return _memory(args)
    from powerhead.app.bench.bench import render, run_bench

    res = run_bench(quick=args.quick, tiny=args.tiny)
    if args.json:
        print_json(res)
    else:
        print(render(res))
    return 0


def _memory(args: argparse.Namespace) -> int:
    """Exit 0 when every command stays under the limit at its caps and exits as expected."""
    import dataclasses
    import sys

    from powerhead.app.bench.memory_bench import LIMIT_MB, render_memory, run_memory

    def say(name: str) -> None:
        if not args.json:
            print(f"running {name} ...", file=sys.stderr, flush=True)

    rows = run_memory(args.memory_scale, say)
    ok = all(r.expected and r.peak_mb < LIMIT_MB for r in rows)
    if args.json:
        print_json({"limit_mb": LIMIT_MB, "scale": args.memory_scale,
                    "cases": [dataclasses.asdict(r) for r in rows]})  # fmt: skip
    else:
        print(render_memory(rows))
    return 0 if ok else 1
