"""``powerhead workspace``: reachable and dexterous workspace, exports and plots."""

from __future__ import annotations

import argparse
import time

from powerhead.app.cli.commands.common import add_head_option, load_as_built_head
from powerhead.app.cli.paths import output_dir
from powerhead.progress import progress_bar
from powerhead.workspace.boundary_search import RESOLUTIONS, compute_workspace


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "workspace",
        help="compute the workspace and write its exports and plots",
        description="Reachable and dexterous workspace by discretisation and bisection along θ "
        "rays; writes summary.json, workspace.npz, boundary.csv, tool_points.ply, envelope.stl, "
        "envelope.ply and PNG plots into --out DIR.",
    )
    add_head_option(p)
    p.add_argument("--resolution", choices=sorted(RESOLUTIONS), default="default")
    p.add_argument("--out", type=output_dir, metavar="DIR", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # trimesh, PyMCubes and matplotlib load only for this command.
    from powerhead.app.files.output_dir import output_directory
    from powerhead.app.files.workspace_export import summary, write_workspace

    asb = load_as_built_head(args)  # a head file with [joints]: the head as built's workspace
    head = asb.head
    start = time.perf_counter()
    with (
        output_directory(args.out),
        progress_bar(4, f"workspace ({args.resolution})", quiet=args.quiet) as bar,
    ):
        ws = compute_workspace(
            head if asb.is_drawing() else asb, args.resolution, progress=bar.update
        )
        seconds = time.perf_counter() - start
        files = write_workspace(ws, args.out, seconds)
        bar.update(1)
    if not args.quiet:
        s = summary(ws, seconds)
        rate = ws.n_evaluated / seconds
        print(
            f"workspace of head {head.name!r}{'' if asb.is_drawing() else ' as built'} "
            f"({args.resolution}): "
            f"{ws.n_evaluated} poses in {seconds:.1f} s ({rate:.3g} poses/s)"
        )
        zr = s["z_platform_range"]
        print(
            f"  z_platform {zr[0]:.4f} .. {zr[1]:.4f} m; "
            f"reachable θ_max {s['theta_max_reachable_deg']:.2f}°; "
            f"dexterous θ_max {s['theta_max_dexterous_deg']:.2f}° at z_platform "
            f"{s['theta_max_dexterous_at_z_platform']:.4f} m; "
            f"tool volume {s['volume_tool_m3'] * 1e3:.2f} L"
        )
        print(f"  wrote {len(files)} files to {args.out}")
    return 0
