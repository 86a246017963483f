"""``powerhead view``: the Meshcat visual check, live on 127.0.0.1 or as a static page."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

import numpy as np

from powerhead.app.cli.arguments import float_in, int_in
from powerhead.app.cli.commands.common import (
    add_head_option,
    add_pose_options,
    add_warn_band_options,
    has_pose,
    load_head,
    pose_from_args,
    warn_bands,
)
from powerhead.app.cli.paths import input_dir, input_file, output_file
from powerhead.app.files.table_io import read_columns
from powerhead.exceptions import InputError, UnreachableError
from powerhead.kinematics.attitude import z_platform_from_tool
from powerhead.kinematics.forward import forward_kinematics
from powerhead.limits.paths.path_check import interpolate
from powerhead.robot.head import Head

if TYPE_CHECKING:
    from powerhead.app.browser.viewer import PoseFrame


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "view",
        help="show the head in Meshcat (live on 127.0.0.1, or --html FILE)",
        description="Draw the head in a pose, along recorded legs (--replay) or along a programmed "
        "path (--path), legs coloured by their margins, with the workspace envelope of "
        "--workspace DIR. Serves on 127.0.0.1 until interrupted, or writes a static page.",
    )
    add_head_option(p)
    add_pose_options(p)
    p.add_argument("--replay", type=input_file, metavar="IN.csv", help="legs t,q1,q2,q3 to animate")
    p.add_argument(
        "--path", type=input_file, metavar="IN.csv", help="poses to interpolate and animate"
    )
    p.add_argument(
        "--workspace", type=input_dir, metavar="DIR", help="output of powerhead workspace"
    )
    p.add_argument("--html", type=output_file, metavar="FILE", help="write a static page and exit")
    p.add_argument("--port", type=int_in(1, 65535), metavar="N", help="web port of the live viewer")
    p.add_argument(
        "--seconds",
        type=float_in(0.0, 86400.0, low_open=True),
        metavar="S",
        help="serve S seconds, then stop",
    )
    add_warn_band_options(p)
    p.set_defaults(func=run)


#: The most poses an animation holds (a long recording is shown evenly in time).
MAX_FRAMES = 1000


def _evenly(n: int) -> np.ndarray:
    """Indices of at most MAX_FRAMES of ``n`` samples, evenly spread, first and last kept."""
    return np.unique(np.linspace(0, n - 1, min(n, MAX_FRAMES)).round().astype(int))


def _frames(head: Head, args: argparse.Namespace) -> list[PoseFrame]:
    from powerhead.app.browser.viewer import pose_frames

    given = [has_pose(args), args.replay is not None, args.path is not None]
    if sum(given) > 1:
        raise InputError("view", None, "give one of POSE, --replay IN.csv, --path IN.csv")
    band, band_angle = warn_bands(args)
    if args.replay is not None:
        cols = read_columns(args.replay, ["q1", "q2", "q3"], optional=["t"])
        q = np.stack([cols["q1"], cols["q2"], cols["q3"]], axis=1)
        fk = forward_kinematics(head, q)
        if not fk.converged.any():
            raise UnreachableError(f"{args.replay}: no sample has a working-mode pose")
        ok = np.flatnonzero(fk.converged)
        ok = ok[_evenly(ok.size)]
        return pose_frames(head, fk.z_platform[ok], fk.theta[ok], fk.psi[ok], band, band_angle)
    if args.path is not None:
        cols = read_columns(args.path, ["theta_deg", "psi_deg"], any_of=[("z_platform", "z_tool")])
        theta, psi = np.radians(cols["theta_deg"]), np.radians(cols["psi_deg"])
        z = (
            cols["z_platform"]
            if "z_platform" in cols
            else z_platform_from_tool(cols["z_tool"], theta, head.e)
        )
        if len(z) < 2:
            return pose_frames(head, z, theta, psi, band, band_angle)
        _, _, zi, th, ps = interpolate(head, z, theta, psi, 0.005)
        keep = _evenly(zi.size)
        return pose_frames(head, zi[keep], th[keep], ps[keep], band, band_angle)
    # Without a pose: the paper's experiment (z_platform 0.75 m, θ = 30°, ψ = 0).
    pose = pose_from_args(head, args) if has_pose(args) else (0.75, float(np.radians(30.0)), 0.0)
    return pose_frames(
        head, np.array([pose[0]]), np.array([pose[1]]), np.array([pose[2]]), band, band_angle
    )


def run(args: argparse.Namespace) -> int:
    # meshcat, matplotlib and trimesh load only for this command.
    from powerhead.app.browser.meshcat_server import LoopbackServer
    from powerhead.app.browser.viewer import build_scene, load_envelope, open_visualizer, write_page

    head = load_head(args)
    frames = _frames(head, args)
    envelope = load_envelope(args.workspace) if args.workspace is not None else None
    if args.port is not None and not 1024 <= args.port <= 65535:
        raise InputError("--port", args.port, "must be in 1024..65535")
    if args.html is not None:
        write_page(head, frames, envelope, args.html)
        print(f"wrote the static view ({len(frames)} frame(s)) to {args.html}")
        return 0
    with LoopbackServer(port=args.port) as server:
        build_scene(open_visualizer(server), head, frames, envelope)
        print(
            f"meshcat viewer of head {head.name!r}: {server.web_url}  (Ctrl-C to stop)", flush=True
        )
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        try:
            while deadline is None or time.monotonic() < deadline:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    return 0
