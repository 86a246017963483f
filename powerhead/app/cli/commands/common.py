"""Options and helpers shared by the subcommands: the head file, the pose, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from powerhead.app.cli.arguments import NUMBER
from powerhead.app.cli.paths import input_file
from powerhead.app.files.json_io import to_jsonable
from powerhead.exceptions import InputError
from powerhead.kinematics.inverse import resolve_pose
from powerhead.robot import head_file
from powerhead.robot.as_built import AsBuiltHead, as_built
from powerhead.robot.head import Head


def add_head_option(parser: argparse.ArgumentParser) -> None:
    """``--head FILE``: a TOML head description (default: the paper's head)."""
    parser.add_argument(
        "--head",
        type=input_file,
        metavar="FILE",
        help="head description (TOML); default: the paper's head",
    )


def add_time_budget_option(parser: argparse.ArgumentParser) -> None:
    """``--max-seconds S`` and ``--max-memory MB``: the time budget and the resident-memory limit
    of deriving a certified check the head has none of yet (shipped or cached)."""
    from powerhead.app.cli.arguments import float_in

    parser.add_argument(
        "--max-seconds",
        type=float_in(0.0, 7 * 86400.0, low_open=True),
        default=None,
        metavar="S",
        help="time budget for deriving a certified check this head has none of yet (default "
        "1800 s); past it the command stops with exit 4, and nothing is cached",
    )
    parser.add_argument(
        "--max-memory",
        dest="max_memory_mb",
        type=float_in(64.0, 1e7),
        default=None,
        metavar="MB",
        help="resident-memory limit of that derivation, MB (default 2048); past it the command "
        "stops with exit 4, and nothing is cached",
    )


def add_warn_band_options(parser: argparse.ArgumentParser) -> None:
    """``--warn-band M`` and ``--warn-band-deg DEG``: the guard's warning bands of the length
    and of the angle margins (read back by :func:`warn_bands`)."""
    from powerhead.app.cli.arguments import float_in
    from powerhead.limits.guard.limit_guard import GuardConfig

    parser.add_argument(
        "--warn-band",
        type=float_in(0.0, 1.0, low_open=True),
        default=GuardConfig.warn_band,
        metavar="M",
        help="warning band of the length margins, m",
    )
    parser.add_argument(
        "--warn-band-deg",
        type=float_in(0.0, 45.0, low_open=True),
        default=math.degrees(GuardConfig.warn_band_angle),
        metavar="DEG",
        help="warning band of the angle margins (revolute, alpha, beta, box tilt), deg",
    )


def warn_bands(args: argparse.Namespace) -> tuple[float, float]:
    """The warning bands of :func:`add_warn_band_options`: lengths in m, angles in rad."""
    return args.warn_band, math.radians(args.warn_band_deg)


def load_head(args: argparse.Namespace) -> Head:
    """The head named by ``--head``, or the paper's (a head as built is refused: the command
    works on the drawing's closed forms)."""
    if args.head is None:
        return Head()
    return head_file.load(args.head)


def load_as_built_head(args: argparse.Namespace) -> AsBuiltHead:
    """The head as built named by ``--head`` (a head file without ``[joints]`` is its
    drawing), or the paper's."""
    if args.head is None:
        return as_built(Head())
    asb = head_file.load_as_built(args.head)
    if not asb.is_drawing():
        _require_assembly(asb, str(args.head))
    return asb


def _require_assembly(asb: AsBuiltHead, where: str) -> None:
    """HeadDescriptionError unless the joints of a head as built assemble at the drawing's
    home pose (level, legs near mid-stroke): joints that no pose of the head can hold are no
    head, and every solver would fail on them later."""
    import numpy as np

    from powerhead.exceptions import HeadDescriptionError
    from powerhead.kinematics.as_built_model import inverse_pose
    from powerhead.robot.bodies import home_state

    home = home_state(asb.head)
    pose = inverse_pose(
        asb, z_platform=np.array([home.z_platform]), theta=np.zeros(1), psi=np.zeros(1)
    )
    if not pose.converged[0]:
        raise HeadDescriptionError(
            "joints",
            None,
            f"the joints of {where} do not assemble at the home pose (level, z_platform = "
            f"{home.z_platform:.4f} m; residual {float(pose.residual[0]):.3g} m): check the "
            "vectors' frames and units (m)",
        )


def add_pose_options(parser: argparse.ArgumentParser) -> None:
    """POSE: ``--z-platform M`` or ``--z-tool M``, and ``--theta-deg``/``--psi-deg``
    (or ``--alpha-deg``/``--beta-deg``, the attitude of Eq. 2)."""
    group = parser.add_argument_group("pose (give one height and one attitude)")
    group.add_argument("--z-platform", type=NUMBER, metavar="M", help="height of O' in m")
    group.add_argument("--z-tool", type=NUMBER, metavar="M", help="height of the tool point in m")
    group.add_argument("--theta-deg", type=NUMBER, metavar="D", help="nutation θ in degrees")
    group.add_argument("--psi-deg", type=NUMBER, metavar="D", help="precession ψ in degrees")
    group.add_argument("--alpha-deg", type=NUMBER, metavar="D", help="α of Eq. (2) in degrees")
    group.add_argument("--beta-deg", type=NUMBER, metavar="D", help="β of Eq. (2) in degrees")


def has_pose(args: argparse.Namespace) -> bool:
    """Whether any pose option was given."""
    return any(
        getattr(args, k) is not None
        for k in ("z_platform", "z_tool", "theta_deg", "psi_deg", "alpha_deg", "beta_deg")
    )


def pose_from_args(head: Head, args: argparse.Namespace) -> tuple[float, float, float]:
    """(z_platform [m], θ [rad], ψ [rad]) from the POSE options; InputError when incomplete."""
    if (args.z_platform is None) == (args.z_tool is None):
        raise InputError("pose", None, "give exactly one of --z-platform and --z-tool")
    nutation = args.theta_deg is not None or args.psi_deg is not None
    attitude = args.alpha_deg is not None or args.beta_deg is not None
    if nutation == attitude:
        raise InputError(
            "pose", None, "give --theta-deg and --psi-deg, or --alpha-deg and --beta-deg"
        )
    kwargs: dict[str, Any] = {"z_platform": args.z_platform, "z_tool": args.z_tool}
    if nutation:
        if args.theta_deg is None or args.psi_deg is None:
            raise InputError("pose", None, "give both --theta-deg and --psi-deg")
        kwargs["theta"] = math.radians(args.theta_deg)
        kwargs["psi"] = math.radians(args.psi_deg)
    else:
        if args.alpha_deg is None or args.beta_deg is None:
            raise InputError("pose", None, "give both --alpha-deg and --beta-deg")
        kwargs["alpha"] = math.radians(args.alpha_deg)
        kwargs["beta"] = math.radians(args.beta_deg)
    zp, th, ps = resolve_pose(head, **kwargs)
    return float(zp[0]), float(th[0]), float(ps[0])


def print_json(data: dict[str, Any]) -> None:
    """Print ``data`` as indented JSON on stdout."""
    json.dump(to_jsonable(data), sys.stdout, indent=2)
    sys.stdout.write("\n")


def add_box_options(parser: argparse.ArgumentParser) -> None:
    """``--z-platform-range A B`` and ``--theta-max-deg D``: the operating box to protect."""
    parser.add_argument(
        "--z-platform-range", type=NUMBER, nargs=2, metavar=("A", "B"), help="z_platform range, m"
    )
    parser.add_argument("--theta-max-deg", type=NUMBER, metavar="D", help="largest θ, degrees")


def box_from_args(args: argparse.Namespace) -> Any:
    """The OperatingBox of the box options (the whole workspace when none is given)."""
    from powerhead.limits.checks.box import OperatingBox

    z = args.z_platform_range
    theta = None if args.theta_max_deg is None else math.radians(args.theta_max_deg)
    if z is None:
        return OperatingBox(theta_max=theta)
    return OperatingBox(z[0], z[1], theta)
