"""``powerhead export-linuxcnc``: a LinuxCNC kinematics component for the head, on the C core."""

from __future__ import annotations

import argparse
import shlex

from powerhead._atomic import write_text_atomic
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    box_from_args,
    load_as_built_head,
)
from powerhead.app.cli.paths import output_dir
from powerhead.app.files.output_dir import output_directory
from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX
from powerhead.limits.checks.thresholds import require_feasible
from powerhead.limits.controller.linuxcnc import COMPONENT, linuxcnc_files
from powerhead.robot.head_file import load_machine


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "export-linuxcnc",
        help="generate a LinuxCNC kinematics component (and the C core) for the head",
        description="Write powerhead_core.h/.c (machine IK and FK, the exact check, the guards), "
        f"{COMPONENT}.comp (kinematicsForward/Inverse/Type/Home refusing poses outside the "
        "protected set, and a HAL guard that stops the head before a limit), a simulated "
        "machine (INI with AXIS or headless, HAL, tool table, axis limits derived from the "
        "head), run.sh and a README into DIR. The head, its [machine] table and the box are "
        "compiled in. A head file with [joints] (powerhead calibrate's) gives the machine of the "
        "head as built: its Newton kinematics, exact check and guard, the legs as the encoders' "
        "readings.",
    )
    add_head_option(p)
    add_box_options(p)
    p.add_argument("--out", type=output_dir, metavar="DIR", required=True)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)  # a head file with [joints]: the machine of the head as built
    head = asb.head
    box = box_from_args(args)
    lim = head.limits
    # As for every check: no controller code for limits (or a box) that admit no pose.
    span = (0.5 * lim.q_min, lim.q_max, float(WORKING_MODE_THETA_MAX))
    require_feasible(head, span if box.is_whole_workspace else box)
    files = linuxcnc_files(asb, load_machine(args.head), box)
    with output_directory(args.out) as folder:
        for name, text in files.files.items():
            write_text_atomic(folder / name, text)
            if name in files.executable:
                (folder / name).chmod(0o755)
    print(
        f"wrote the LinuxCNC machine of head {head.name!r}"
        f"{'' if asb.is_drawing() else ' as built (legs: the encoders readings)'} to {args.out} "
        f"({len(files.files)} files); install and run with: cd {shlex.quote(str(args.out))} && "
        f"halcompile --install {COMPONENT}.comp && ./run.sh --headless"
    )
    return 0
