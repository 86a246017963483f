"""``powerhead fk``: the pose of three leg lengths, or of every row of a CSV of legs."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from powerhead.app.cli.arguments import NUMBER
from powerhead.app.cli.commands.common import add_head_option, load_as_built_head, print_json
from powerhead.app.cli.paths import input_file, output_file
from powerhead.app.files.table_io import read_columns, write_columns
from powerhead.exceptions import InputError, UnreachableError
from powerhead.kinematics import as_built_model
from powerhead.kinematics.forward import ForwardSolution, forward_kinematics, forward_pose
from powerhead.kinematics.inverse import InverseSolution
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.types import FloatArray


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "fk",
        help="forward kinematics: pose of three leg lengths",
        description="The working-mode pose of leg lengths --q Q1 Q2 Q3 (m), or of every row of "
        "--legs IN.csv (columns q1,q2,q3, optional t).",
    )
    add_head_option(p)
    p.add_argument(
        "--q",
        type=NUMBER,
        nargs=3,
        metavar=("Q1", "Q2", "Q3"),
        help="leg lengths, m (for a head as built: the legs' readings)",
    )
    p.add_argument("--legs", type=input_file, metavar="IN.csv", help="batch input")
    p.add_argument("--out", type=output_file, metavar="OUT.csv", help="batch output")
    p.add_argument(
        "--allow-unreachable",
        action="store_true",
        help="batch: write rows that have no pose with converged = 0 instead of failing",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def check_stroke(head: Head, q: FloatArray, where: str = "") -> None:
    """InputError for the first leg length that is non-finite or outside [q_min, q_max]."""
    lim = head.limits
    q = np.atleast_2d(q)
    bad = ~np.isfinite(q) | (q < lim.q_min) | (q > lim.q_max)
    if bad.any():
        row, leg = (int(x) for x in np.argwhere(bad)[0])
        prefix = f"{where}row {row + 1} " if where else ""
        raise InputError(
            f"{prefix}q{leg + 1}",
            float(q[row, leg]),
            f"must be a finite length in the stroke [{lim.q_min}, {lim.q_max}] m",
        )


def _as_built_pose(asb: AsBuiltHead, rho: FloatArray) -> InverseSolution:
    """The pose of one set of readings of a head as built; UnreachableError when none."""
    pose = as_built_model.forward_pose(asb, rho[None, :])
    if not pose.converged[0]:
        legs = ", ".join(f"{float(x):.6g}" for x in rho)
        raise UnreachableError(
            f"readings ({legs}) m have no working-mode pose of the head as built (residual "
            f"{float(pose.residual[0]):.3g} m)"
        )
    return as_built_model.solution_of(asb, pose)


def run(args: argparse.Namespace) -> int:
    asb = load_as_built_head(args)
    head = asb.head
    if args.legs is not None:
        if args.q is not None:
            raise InputError("--q", args.q, "give --q or --legs IN.csv, not both")
        if args.out is None:
            raise InputError("--out", None, "is required with --legs")
        return _run_batch(asb, args.legs, args.out, args.allow_unreachable)
    if args.q is None:
        raise InputError("--q", None, "give --q Q1 Q2 Q3 (m) or --legs IN.csv")
    q = np.asarray(args.q, dtype=float)
    offset = asb.joints.arrays()[3]
    check_stroke(head, q + offset)
    sol = forward_pose(head, *map(float, q)) if asb.is_drawing() else _as_built_pose(asb, q)
    data = {
        "head": head.name,
        "q": q,
        "z_platform": sol.z_platform[0],
        "z_tool": sol.z_tool[0],
        "theta_deg": math.degrees(sol.theta[0]),
        "psi_deg": math.degrees(sol.psi[0]),
        "spin_deg": math.degrees(sol.spin[0]),
        "platform_center": sol.platform_center[0],
        "tool_point": sol.tool_point[0],
        "converged": True,
    }
    if args.json:
        print_json(data)
    else:
        print(f"head {head.name}")
        print("legs   " + "   ".join(f"q{k + 1} = {q[k]:.6f} m" for k in range(3)))
        print(
            f"pose   z_platform = {data['z_platform']:.6f} m   z_tool = {data['z_tool']:.6f} m   "
            f"theta = {data['theta_deg']:.4f} deg   psi = {data['psi_deg']:.4f} deg"
        )
        print("platform centre O' = ({:.6f}, {:.6f}, {:.6f}) m".format(*sol.platform_center[0]))
        print("tool point P       = ({:.6f}, {:.6f}, {:.6f}) m".format(*sol.tool_point[0]))
    return 0


def _as_built_batch(asb: AsBuiltHead, rho: FloatArray) -> tuple[ForwardSolution, InverseSolution]:
    """The forward kinematics of readings (N, 3) of a head as built, in the drawing's shapes."""
    pose = as_built_model.forward_pose(asb, rho)
    sol = as_built_model.solution_of(asb, pose)
    u, v = -sol.tool_axis[:, 1], sol.tool_axis[:, 0]
    fk = ForwardSolution(
        sol.z_platform, u, v, sol.theta, sol.psi, pose.converged, pose.residual, pose.iterations
    )
    return fk, sol


def _run_batch(asb: AsBuiltHead, path: Path, out: Path, allow_unreachable: bool) -> int:
    head = asb.head
    cols = read_columns(path, ["q1", "q2", "q3"], optional=["t"])
    q = np.stack([cols["q1"], cols["q2"], cols["q3"]], axis=1)
    # Rows outside the stroke (or not finite) are no legs of this head: marked, not solved.
    lim = head.limits
    length = q + asb.joints.arrays()[3][None, :]
    in_stroke = np.all(np.isfinite(length) & (length >= lim.q_min) & (length <= lim.q_max), axis=1)
    solvable = np.where(in_stroke[:, None], q, 0.5 * (lim.q_min + lim.q_max))
    if asb.is_drawing():
        fk = forward_kinematics(head, solvable)
        sol = fk.inverse(head)
    else:
        fk, sol = _as_built_batch(asb, solvable)
    converged = fk.converged & in_stroke
    unreachable = in_stroke & ~fk.converged
    if unreachable.any() and not allow_unreachable:
        i = int(np.flatnonzero(unreachable)[0])
        legs = ", ".join(f"{float(x):.6g}" for x in q[i])
        raise UnreachableError(
            f"{path.name} row {i + 1}: legs ({legs}) m have no working-mode pose (residual "
            f"{float(fk.residual[i]):.3g} m); --allow-unreachable writes such rows with converged = 0"
        )
    reason = np.where(
        ~in_stroke,
        f"outside the stroke [{lim.q_min}, {lim.q_max}] m",
        np.where(unreachable, "no working-mode pose", ""),
    )
    nan = np.where(converged, 0.0, np.nan)
    table: dict[str, object] = dict(cols)
    table.update(
        {
            "z_platform": sol.z_platform + nan,
            "z_tool": sol.z_tool + nan,
            "theta_deg": np.degrees(sol.theta) + nan,
            "psi_deg": np.degrees(sol.psi) + nan,
            "x_platform": sol.platform_center[:, 0] + nan,
            "y_platform": sol.platform_center[:, 1] + nan,
            "x_tool": sol.tool_point[:, 0] + nan,
            "y_tool": sol.tool_point[:, 1] + nan,
            "converged": converged,
            "residual_m": np.where(in_stroke, fk.residual, np.nan),
            "reason": reason,
        }
    )
    write_columns(out, table)  # type: ignore[arg-type]
    print(
        f"wrote {len(q)} poses to {out} ({int(converged.sum())} converged, "
        f"{int((~in_stroke).sum())} outside the stroke)"
    )
    return 0
