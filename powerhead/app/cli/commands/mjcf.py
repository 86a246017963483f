"""``powerhead mjcf``: write the closed-loop MJCF of a head (MuJoCo runs it as written)."""

from __future__ import annotations

import argparse

from powerhead.app.cli.commands.urdf import add_model_options, write_model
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
    add_model_options(p, "MJCF")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    return write_model(args, write_mjcf, "MJCF")
