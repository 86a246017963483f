"""``powerhead path``: check a programmed path densely, between its waypoints too."""

from __future__ import annotations

import argparse
import math

import numpy as np

from powerhead.app.cli.arguments import float_in
from powerhead.app.cli.commands.common import (
    add_box_options,
    add_head_option,
    add_time_budget_option,
    box_from_args,
    load_head,
    print_json,
)
from powerhead.app.cli.paths import input_file
from powerhead.app.files.table_io import read_columns
from powerhead.exceptions import InputError
from powerhead.kinematics.attitude import z_platform_from_tool
from powerhead.kinematics.inverse import MAX_HEIGHT
from powerhead.limits.checks.check import format_margin, margin_unit
from powerhead.limits.paths.path_check import check_path
from powerhead.limits.stores.check_store import METHODS, check_for


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "path",
        help="check a programmed path of poses densely (exit 1 on a violation)",
        description="IN.csv has columns z_platform or z_tool, theta_deg, psi_deg. Between rows z "
        "moves linearly and the tool axis by slerp; every step of at most --step-mm of the tool "
        "point is checked against every Table 1 limit (and the box).",
    )
    add_head_option(p)
    add_time_budget_option(p)
    add_box_options(p)
    p.add_argument("poses", type=input_file, metavar="IN.csv")
    p.add_argument("--step-mm", type=float_in(1e-3, 1e4), default=1.0, metavar="S")
    p.add_argument(
        "--method",
        choices=METHODS,
        help="also judge every pose's legs with this check, and count what it lets through",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.step_mm > 0:
        raise InputError("--step-mm", args.step_mm, "must be > 0")
    head = load_head(args)
    box = box_from_args(args)
    cols = read_columns(args.poses, ["theta_deg", "psi_deg"], any_of=[("z_platform", "z_tool")])
    theta = np.radians(cols["theta_deg"])
    psi = np.radians(cols["psi_deg"])
    bad = (theta < 0) | (theta >= np.pi / 2)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"row {i + 1} theta_deg", float(cols["theta_deg"][i]), "must lie in [0, 90) deg"
        )
    z = (
        cols["z_platform"]
        if "z_platform" in cols
        else z_platform_from_tool(cols["z_tool"], theta, head.e)
    )
    off = ~((z > 0.0) & (z <= MAX_HEIGHT))
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise InputError(
            f"row {i + 1} z_platform", float(z[i]), f"must lie in (0, {MAX_HEIGHT:g}] m"
        )
    check = (
        None
        if args.method is None
        else check_for(
            args.method, head, box, max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
        )
    )
    result = check_path(head, z, theta, psi, step=args.step_mm * 1e-3, box=box, check=check)
    v = result.violation
    data: dict[str, object] = {
        "waypoints": result.n_waypoints,
        "poses_checked": result.n_checked,
        "min_margin": result.min_margin,
        "min_constraint": result.min_constraint,
        "inside": v is None,
        "first_violation": None
        if v is None
        else {
            "segment": v.segment + 1,
            "fraction": v.fraction,
            "z_platform": v.z_platform,
            "theta_deg": math.degrees(v.theta),
            "psi_deg": math.degrees(v.psi),
            "constraint": v.constraint,
            "margin": v.margin,
        },
    }
    if check is not None:
        data["check"] = {
            "method": result.check_name,
            "rejects": result.check_rejects,
            "false_accepts": result.check_false_accepts,
        }
    if args.json:
        print_json(data)
    elif v is None:
        print(
            f"path inside: {result.n_checked} poses checked, smallest margin "
            f"{result.min_constraint} = {format_margin(result.min_margin, margin_unit(result.min_constraint))}"
        )
    else:
        print(
            f"path leaves the workspace in segment {v.segment + 1} at {100 * v.fraction:.1f} %: "
            f"z_platform {v.z_platform:.4f} m, θ {math.degrees(v.theta):.3f}°, ψ {math.degrees(v.psi):.2f}°, "
            f"{v.constraint} margin {format_margin(v.margin, margin_unit(v.constraint))}"
        )
    if check is not None and not args.json:
        print(
            f"  the {result.check_name} check rejects {result.check_rejects} of "
            f"{result.n_checked} poses and accepts {result.check_false_accepts} outside ones"
        )
    return 0 if v is None else 1
