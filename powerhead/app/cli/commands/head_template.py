"""``powerhead head``: write a head description (the paper's, or a checked copy of one)."""

from __future__ import annotations

import argparse

from powerhead.app.cli.commands.common import add_head_option, load_as_built_head
from powerhead.app.cli.paths import output_file
from powerhead.robot import head_file


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "head",
        help="write a head description TOML to start from",
        description="Validate a head description and write it as TOML (default: the paper's "
        "head), with its [machine] table (the defaults when the file has none), or print it "
        "when --out is not given.",
    )
    add_head_option(p)
    p.add_argument("--out", type=output_file, metavar="FILE", help="where to write the TOML")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)
    head = asb.head
    joints = None if asb.is_drawing() else asb.joints  # a head as built keeps its [joints]
    machine = head_file.load_machine(args.head)
    if args.out is None:
        print(head_file.dumps(head, machine, joints), end="")
    else:
        head_file.save(head, args.out, machine, joints)
        print(f"wrote head {head.name!r} to {args.out}")
    return 0
