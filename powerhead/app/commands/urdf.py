"""``powerhead urdf``: write the closed-loop URDF of a head."""

from __future__ import annotations

import argparse

from powerhead.app.commands.common import add_head_option, load_head
from powerhead.app.paths import output_file
from powerhead.robot.urdf_writer import write_urdf


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "urdf",
        help="write the closed-loop URDF of a head",
        description="Generate the closed-loop URDF (spanning tree plus <loop_joint>s S2, S3) of "
        "a head description.",
    )
    add_head_option(p)
    p.add_argument(
        "--out", type=output_file, metavar="FILE", required=True, help="URDF file to write"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    head = load_head(args)
    write_urdf(head, args.out)
    print(f"wrote the URDF of head {head.name!r} to {args.out}")
    return 0
