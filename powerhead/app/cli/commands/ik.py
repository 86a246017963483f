"""``powerhead ik``: leg lengths and joint angles of one pose or of a CSV of poses."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from powerhead.app.cli.commands.common import (
    add_head_option,
    add_pose_options,
    has_pose,
    load_as_built_head,
    pose_from_args,
    print_json,
)
from powerhead.app.cli.paths import input_file, output_file
from powerhead.app.files.table_io import read_columns, write_columns
from powerhead.exceptions import InputError
from powerhead.kinematics.as_built_model import inverse_solution, leg_readings
from powerhead.kinematics.inverse import InverseSolution
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "ik",
        help="inverse kinematics: leg lengths of a pose",
        description="Leg lengths q_i (Eq. 7), platform centre, tool point and joint angles of a "
        "pose, or of every row of --poses IN.csv (columns z_platform or z_tool, theta_deg, "
        "psi_deg).",
    )
    add_head_option(p)
    add_pose_options(p)
    p.add_argument("--poses", type=input_file, metavar="IN.csv", help="batch input")
    p.add_argument("--out", type=output_file, metavar="OUT.csv", help="batch output")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def solution_dict(head: Head, sol: InverseSolution, i: int = 0) -> dict[str, object]:
    """The JSON view of pose ``i`` of an inverse solution (m and degrees)."""
    q = sol.q[i]
    lim = head.limits
    return {
        "head": head.name,
        "q": q,
        "z_platform": sol.z_platform[i],
        "z_tool": sol.z_tool[i],
        "theta_deg": math.degrees(sol.theta[i]),
        "psi_deg": math.degrees(sol.psi[i]),
        "spin_deg": math.degrees(sol.spin[i]),
        "platform_center": sol.platform_center[i],
        "tool_point": sol.tool_point[i],
        "tool_axis": sol.tool_axis[i],
        "theta_i_deg": np.degrees(sol.theta_i[i]),
        "alpha_i_deg": np.degrees(sol.alpha_i[i]),
        "beta_i_deg": np.degrees(sol.beta_i[i]),
        "within_stroke": bool(((q >= lim.q_min) & (q <= lim.q_max)).all()),
    }


def print_solution(head: Head, sol: InverseSolution, i: int = 0) -> None:
    """Human-readable report of pose ``i``."""
    d = solution_dict(head, sol, i)
    q = sol.q[i]
    print(f"head {head.name}")
    print(
        f"pose   z_platform = {sol.z_platform[i]:.6f} m   z_tool = {sol.z_tool[i]:.6f} m   "
        f"theta = {d['theta_deg']:.4f} deg   psi = {d['psi_deg']:.4f} deg   "
        f"spin = {d['spin_deg']:.4f} deg"
    )
    print("legs   " + "   ".join(f"q{k + 1} = {q[k]:.6f} m" for k in range(3)))
    print("platform centre O' = ({:.6f}, {:.6f}, {:.6f}) m".format(*sol.platform_center[i]))
    print("tool point P       = ({:.6f}, {:.6f}, {:.6f}) m".format(*sol.tool_point[i]))
    for label, key in (
        ("theta_i", "theta_i_deg"),
        ("alpha_i", "alpha_i_deg"),
        ("beta_i", "beta_i_deg"),
    ):
        values = d[key]
        print(f"{label:<8}" + "   ".join(f"{v:9.4f}" for v in values) + "  deg")  # type: ignore[attr-defined]
    if not d["within_stroke"]:
        lim = head.limits
        print(f"note: a leg is outside the stroke [{lim.q_min}, {lim.q_max}] m")


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)
    head = asb.head
    if args.poses is not None:
        if has_pose(args):
            raise InputError("pose", None, "give a POSE or --poses IN.csv, not both")
        if args.out is None:
            raise InputError("--out", None, "is required with --poses")
        return _run_batch(asb, args.poses, args.out)
    if args.out is not None:
        raise InputError("--out", str(args.out), "is only used with --poses IN.csv")
    zp, th, ps = pose_from_args(head, args)
    sol = inverse_solution(asb, z_platform=zp, theta=th, psi=ps)
    data = solution_dict(head, sol)
    if not asb.is_drawing():
        data["readings"] = leg_readings(asb, sol)[0]
        data["as_built"] = True
    if args.json:
        print_json(data)
    else:
        print_solution(head, sol)
        if not asb.is_drawing():
            rho = leg_readings(asb, sol)[0]
            print(
                "as built: readings "
                + "   ".join(f"rho{k + 1} = {rho[k]:.6f} m" for k in range(3))
                + "  (q_i = rho_i + leg offset)"
            )
    return 0


def _run_batch(asb: AsBuiltHead, path: Path, out: Path) -> int:
    head = asb.head
    cols = read_columns(path, ["theta_deg", "psi_deg"], any_of=[("z_platform", "z_tool")])
    theta = np.radians(cols["theta_deg"])
    psi = np.radians(cols["psi_deg"])
    if "z_platform" in cols:
        sol = inverse_solution(asb, z_platform=cols["z_platform"], theta=theta, psi=psi)
    else:
        sol = inverse_solution(asb, z_tool=cols["z_tool"], theta=theta, psi=psi)
    lim = head.limits
    table: dict[str, object] = dict(cols)
    table.update(
        {
            "q1": sol.q[:, 0],
            "q2": sol.q[:, 1],
            "q3": sol.q[:, 2],
            "z_platform" if "z_tool" in cols else "z_tool": (
                sol.z_platform if "z_tool" in cols else sol.z_tool
            ),
            "x_platform": sol.platform_center[:, 0],
            "y_platform": sol.platform_center[:, 1],
            "x_tool": sol.tool_point[:, 0],
            "y_tool": sol.tool_point[:, 1],
            "within_stroke": ((sol.q >= lim.q_min) & (sol.q <= lim.q_max)).all(axis=1),
        }
    )
    if not asb.is_drawing():
        rho = leg_readings(asb, sol)
        table.update({"rho1": rho[:, 0], "rho2": rho[:, 1], "rho3": rho[:, 2]})
    write_columns(out, table)  # type: ignore[arg-type]
    print(f"wrote {len(theta)} poses to {out}")
    return 0
