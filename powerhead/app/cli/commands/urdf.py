"""``powerhead urdf``: write the closed-loop URDF of a head."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from powerhead.app.cli.commands.common import add_head_option, load_as_built_head
from powerhead.app.cli.paths import output_file
from powerhead.exceptions import InputError
from powerhead.robot.bodies import legs_apart
from powerhead.robot.head import Head
from powerhead.robot.head_file import load_machine
from powerhead.robot.urdf_writer import write_urdf

#: ``--frame`` choices: z up with a ``world`` root (REP 103), or the head frame (z to the table).
FRAMES = ("z-up", "head")


def add_model_options(parser: argparse.ArgumentParser, kind: str) -> None:
    """``--head``, ``--frame {z-up,head}`` (the frame of the file's root) and ``--out FILE``
    of a command that writes the head as a ``kind`` ("URDF", "MJCF") file."""
    add_head_option(parser)
    parser.add_argument(
        "--frame",
        choices=FRAMES,
        default="z-up",
        help="z-up (default): a world root with z up, the head hanging from it (REP 103); "
        "head: rooted at static_platform in the head frame (z from the base to the table)",
    )
    parser.add_argument(
        "--out", type=output_file, metavar="FILE", required=True, help=f"{kind} file to write"
    )


def write_model(args: argparse.Namespace, writer: Callable[..., None], kind: str) -> int:
    """Write the head of ``args`` with ``writer`` (:func:`write_urdf` or its MJCF twin), with the
    head file's machine and the chosen frame, and say so."""
    asb = load_as_built_head(args)
    head = asb.head
    if asb.is_drawing():
        writer(head, args.out, load_machine(args.head), z_up=args.frame == "z-up")
    elif kind == "URDF":
        writer(
            head, args.out, load_machine(args.head), z_up=args.frame == "z-up", joints=asb.joints
        )
    else:
        raise InputError(
            "--head",
            str(args.head),
            f"is a head as built: the {kind} export takes the drawing's "
            "head only (the URDF takes the head as built)",
        )
    note_legs(head)
    print(f"wrote the {kind} of head {head.name!r} ({args.frame} frame) to {args.out}")
    return 0


def note_legs(head: Head) -> None:
    """Say on stderr when the bodies' sizes alone do not keep two legs apart (every other pair
    of bodies is proven apart when the head is read: :mod:`powerhead.robot.bodies`)."""
    if legs_apart(head) is None:
        print(
            f"note: head {head.name!r}: the sizes alone do not prove two legs' bodies apart in "
            "every valid pose (powerhead.robot.bodies.legs_apart); a simulator may find them "
            "touching",
            file=sys.stderr,
        )


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "urdf",
        help="write the closed-loop URDF of a head",
        description="Generate the closed-loop URDF (spanning tree plus <loop_joint>s S2, S3) of "
        "a head description: solid bodies that no valid pose makes collide, inertials from the "
        "head's density, the legs' effort and speed from its [machine] table, and the start "
        "state in <powerhead><home>. See urdf/README.md.",
    )
    add_model_options(p, "URDF")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    return write_model(args, write_urdf, "URDF")
