"""``powerhead mjcf``: write the closed-loop MJCF of a head (MuJoCo runs it as written)."""

from __future__ import annotations

import argparse

from powerhead.app.commands.common import add_head_option, load_head
from powerhead.app.commands.urdf import add_frame_option, note_legs
from powerhead.app.paths import output_file
from powerhead.robot.head_file import load_machine
from powerhead.robot.mjcf_writer import write_mjcf


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "mjcf",
        help="write the closed-loop MJCF of a head for MuJoCo",
        description="Generate the head as an MJCF model: the URDF's bodies in the start state, "
        "the cut joints S2 and S3 as <equality><connect> constraints, a position actuator per "
        "leg, contacts on. MuJoCo and Pinocchio's MJCF reader load it as written. See "
        "urdf/README.md.",
    )
    add_head_option(p)
    add_frame_option(p)
    p.add_argument(
        "--out", type=output_file, metavar="FILE", required=True, help="MJCF file to write"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    head = load_head(args)
    write_mjcf(head, args.out, load_machine(args.head), z_up=args.frame == "z-up")
    note_legs(head)
    print(f"wrote the MJCF of head {head.name!r} ({args.frame} frame) to {args.out}")
    return 0
