"""``powerhead nc``: check a whole NC program before it runs, through LinuxCNC's interpreter."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path
from typing import Any

import numpy as np

from powerhead.app.cli.arguments import float_in
from powerhead.app.cli.commands.common import (
    add_head_option,
    add_time_budget_option,
    load_as_built_head,
    print_json,
)
from powerhead.app.cli.paths import input_file, output_dir
from powerhead.exceptions import InputError
from powerhead.limits.checks.check import METHODS, format_margin
from powerhead.numbers import parse_float, parse_int
from powerhead.robot.as_built import AsBuiltHead, drawing_of, reading_stroke
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

#: Most poses in the program's Meshcat animation.
FRAMES = 200
#: Decimals of samples.csv's float columns: 1e-6 s, mm, deg and mm/s (LinuxCNC itself shows 4),
#: the smallest margin (m or rad) to 1e-9.
SAMPLE_DECIMALS = {
    **dict.fromkeys(("t", "X", "Y", "Z", "A", "B", "tx", "ty", "q1", "q2", "q3"), 6),
    **dict.fromkeys(("v1_mm_s", "v2_mm_s", "v3_mm_s"), 6),
    "min_margin": 9,
}


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "nc",
        help="check an NC program (G-code) densely: exit 0 inside, 1 if it leaves",
        description="Interpret PROGRAM.ngc with LinuxCNC's rs274, sample every move (arcs on "
        "the arc) and check the machine's IK, every Table 1 limit, the table's travel and the "
        "legs' speed and acceleration at the programmed feed.",
    )
    add_head_option(p)
    add_time_budget_option(p)
    p.add_argument("program", type=input_file, metavar="PROGRAM.ngc")
    p.add_argument(
        "--out", type=output_dir, metavar="DIR", help="write samples.csv, summary.json, plots"
    )
    # Checked here, before the program is read (nc_program.MIN_STEP_MM and MIN_STEP_DEG).
    p.add_argument(
        "--step-mm", type=float_in(1e-3, 1e3), default=1.0, metavar="S", help="tool-tip step, mm"
    )
    p.add_argument(
        "--step-deg", type=float_in(1e-3, 90.0), default=0.5, metavar="D", help="A/B step, degrees"
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        action="append",
        help="also say what this leg-length check decides along the program (repeatable)",
    )
    p.add_argument(
        "--tool",
        action="append",
        default=[],
        metavar="T:LEN",
        help="a tool's length in mm for G43 (e.g. 2:50.0); repeatable",
    )
    p.add_argument(
        "--tool-table",
        type=input_file,
        metavar="FILE",
        help="LinuxCNC's tool table (T<n> P<n> Z<length mm> ...; default: the exported "
        "machine's tool.tbl, T1 0 mm and T2 50 mm); --tool adds to it",
    )
    p.add_argument(
        "--subroutine-path",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="a folder of subroutine files (o<name> call); repeatable; the program's own "
        "folder is searched last",
    )
    p.add_argument(
        "--from",
        dest="start",
        metavar="X,Y,Z,A,B",
        help="where the machine stands when the program starts (mm, deg; default: the home "
        "pose 0,0,0,0,0)",
    )
    p.add_argument(
        "--from-joints",
        dest="start_joints",
        metavar="TX,TY,Q1,Q2,Q3",
        help="where the machine stands, as its joints (mm): the table and the three legs, "
        "as LinuxCNC shows them; the pose is their forward kinematics (no tool offset)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _tools(specs: list[str]) -> dict[int, float]:
    out: dict[int, float] = {}
    for spec in specs:
        try:
            number, length = spec.split(":")
            t, value = parse_int(number), parse_float(length)
        except ValueError as exc:
            raise InputError("--tool", spec, "must be T:LEN, e.g. 2:50.0 (tool 2, 50 mm)") from exc
        if not (t > 0 and abs(value) < 1e4):
            raise InputError("--tool", spec, "needs a tool number > 0 and a length below 10 m")
        out[t] = value
    return out


def _folder(path: Path) -> Path:
    if not path.is_dir():
        raise InputError("--subroutine-path", str(path), "must be an existing folder")
    return path


def _five(flag: str, spec: str, names: str) -> tuple[float, float, float, float, float]:
    """The five comma-separated finite numbers of ``spec``; InputError naming ``flag``."""
    try:
        a, b, c, d, e = (parse_float(p) for p in spec.split(","))
    except ValueError:
        raise InputError(flag, spec, f"must be five finite numbers {names}") from None
    return a, b, c, d, e


def _start(spec: str | None) -> tuple[float, float, float, float, float] | None:
    return None if spec is None else _five("--from", spec, "X,Y,Z,A,B (mm, deg)")


def _start_joints(
    spec: str, head: Head | AsBuiltHead, machine: Machine
) -> tuple[float, float, float, float, float]:
    """The world pose (mm, deg) of the joints ``spec`` = tx,ty,q1,q2,q3 (mm; of a head as
    built, the legs' readings)."""
    from powerhead.kinematics.machine_kinematics import machine_forward

    values = _five("--from-joints", spec, "TX,TY,Q1,Q2,Q3 (mm)")
    lo, hi = (1e3 * v for v in reading_stroke(head))
    if not all(lo <= q <= hi for q in values[2:]):
        raise InputError(
            "--from-joints", spec, f"needs leg lengths within [{lo:g}, {hi:g}] mm (the strokes)"
        )
    world, ok = machine_forward(head, machine, np.array([values]))
    if not ok[0]:
        raise InputError("--from-joints", spec, "has no head pose (the forward kinematics fail)")
    a, b, c, d, e = (float(v) for v in world[0])
    return a, b, c, d, e


def verdict_of(result: Any) -> str:
    """ "leaves" when a sample is outside, "stopped" when none is but the machine's guard
    stops the program, "not judged" when the program has motion powerhead does not model
    (and no sample before it leaves), else "inside"."""
    if result.first_violation is not None:
        return "leaves"
    if result.guard_stop is not None:
        return "stopped"
    return "not judged" if result.unmodelled else "inside"


def summary_of(result: Any, program: Path) -> dict[str, Any]:
    """The JSON summary of a checked program."""
    first = result.first_violation
    return {
        "program": str(program),
        "verdict": verdict_of(result),
        "inside": first is None and result.guard_stop is None and not result.unmodelled,
        "samples": int(result.samples.t.size),
        "duration_s": result.duration,
        "first_violation": first,
        "guard_stop": result.guard_stop,
        "worst": result.worst,
        "per_line": {str(k): v for k, v in result.per_line.as_dict().items()},
        "checks": result.checks,
        "unmodelled": result.unmodelled,
        "timing": "LinuxCNC 2.9's planner on the exported machine's axis limits: exact stops "
        "under G61; under G64 its blend arcs, tangent joins and parabolic blends, with the "
        "look-ahead's speeds (an arc meeting another move at a corner: the better of a "
        "parabolic blend and a tangent join)",
        "between_samples": {
            "step_mm": result.samples.step_mm,
            "step_deg": result.samples.step_deg,
            "path_from_chord_mm": result.samples.sag_mm,
            "axis_from_chord_deg": result.samples.sag_deg,
            "note": "between two samples the tool tip moves at most step_mm and the tool axis "
            "turns at most step_deg, and the path stays within path_from_chord_mm (XYZ) and "
            "axis_from_chord_deg (A, B) of the chord joining them; the margins are checked at "
            "the samples only",
        },
    }


def run(args: argparse.Namespace) -> int:
    from powerhead.app.external.nc_check import is_long
    from powerhead.app.external.rs274 import parse_tool_table, read_tool_table_text, tool_diameters
    from powerhead.limits.controller.tool_table import TOOL_TABLE
    from powerhead.robot.head_file import load_machine

    asb = load_as_built_head(args)  # a head file with [joints]: the head as built's machine
    head: Head | AsBuiltHead = asb.head if asb.is_drawing() else asb
    machine = load_machine(args.head)
    out: Path | None = args.out
    if out is not None and out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "is a file; give a directory")
    if args.start is not None and args.start_joints is not None:
        raise InputError("--from-joints", args.start_joints, "cannot be given with --from")
    if args.tool_table:
        table, table_name = read_tool_table_text(args.tool_table), str(args.tool_table)
    else:
        table, table_name = TOOL_TABLE, "the exported machine's tool.tbl"
    lengths, diameters = parse_tool_table(table, table_name), tool_diameters(table, table_name)
    start = _start(args.start)
    if args.start_joints is not None:
        start = _start_joints(args.start_joints, head, machine)
    with contextlib.ExitStack() as stack:
        helpers = None
        if out is not None and is_long(Path(args.program)):
            from powerhead.app.files.beside import ahead

            # Forked now, before check_nc_file starts its thread: the two children import
            # matplotlib and meshcat while rs274 and the check run.
            helpers = (
                stack.enter_context(ahead("the program's figure", FIGURE_MODULES)),
                stack.enter_context(ahead("the program's page", PAGE_MODULES)),
            )
        result = _checked(args, head, machine, start, lengths, diameters)
        if out is not None:
            summary = _write_files(out, head, machine, result, args.program, helpers)
        else:
            summary = summary_of(result, args.program)
    _print_outcome(args, result, summary)
    return {"inside": 0, "leaves": 1, "stopped": 1, "not judged": 3}[verdict_of(result)]


def _checked(
    args: argparse.Namespace,
    head: Head | AsBuiltHead,
    machine: Machine,
    start: tuple[float, float, float, float, float] | None,
    lengths: dict[int, float],
    diameters: dict[int, float],
) -> Any:
    from powerhead.app.external.nc_check import check_nc_file

    return check_nc_file(
        args.program,
        head,
        machine,
        step_mm=args.step_mm,
        step_deg=args.step_deg,
        methods=args.method or (),
        tool_lengths_mm={**lengths, **_tools(args.tool)},
        tool_diameters_mm=diameters,
        start=start,
        subroutine_path=tuple(_folder(d) for d in args.subroutine_path),
        max_seconds=args.max_seconds,
        max_memory_mb=args.max_memory_mb,
    )


def _print_outcome(args: argparse.Namespace, result: Any, summary: dict[str, Any]) -> None:
    from powerhead.limits.paths.nc_program import TOOL_AT_TILT, unit_of

    if args.json:
        print_json(summary)
    else:
        first = result.first_violation
        stop = result.guard_stop
        if first is None and stop is None:
            worst = min(result.worst.items(), key=lambda kv: kv[1]["margin"])
            label = "every modelled sample inside" if result.unmodelled else "inside"
            print(
                f"{label}: {summary['samples']} samples over {result.duration:.2f} s; smallest "
                f"margin {worst[0]} = {format_margin(worst[1]['margin'], unit_of(worst[0]))} on line "
                f"{worst[1]['line']}"
            )
        elif first is not None:
            where = ", ".join(f"{k} {v:.4g}" for k, v in first["world"].items())
            how = (
                first["constraint"]
                if first["constraint"] == TOOL_AT_TILT
                else "unreachable"
                if first["margin"] is None
                else f"{first['constraint']} = {format_margin(first['margin'], first['unit'])}"
            )
            print(
                f"LEAVES the workspace on line {first['line']} at t = {first['t']:.3f} s ({where}): {how}"
            )
        if stop is not None:
            where = ", ".join(f"{k} {v:.4g}" for k, v in stop["world"].items())
            who = (
                "STOPPED by the machine's guard"
                if first is None
                else "  the machine's guard stops it first"
            )
            print(
                f"{who} on line {stop['line']} at t = {stop['t']:.3f} s ({where}): every sample "
                f"{'is ' if first is None else 'up to there is '}inside, but the head moves so fast "
                "toward a limit that the legs would leave within their braking way; slow the feed "
                "near it"
            )
        for name, c in result.checks.items():
            print(
                f"  {name} check: accepts {c['accepted']} samples, of which {c['false_accepts']} "
                f"are outside; rejects {c['false_rejects']} inside ones"
            )
        if result.unmodelled:
            listed = ", ".join(f"{k} (line {v})" for k, v in result.unmodelled.items())
            print(f"  NOT JUDGED: the program moves in ways powerhead does not model: {listed}")


def _view_poses(
    head: Head | AsBuiltHead, machine: Machine, result: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The page's head poses (z_platform m, θ and ψ rad): at most FRAMES samples, evenly in
    time, the reachable ones (the machine's IK, on the compiled kernels)."""
    from powerhead.kinematics.machine_kinematics import machine_inverse

    s = result.samples
    keep = np.unique(np.linspace(0, s.t.size - 1, min(FRAMES, s.t.size)).astype(int))
    pose = machine_inverse(head, machine, s.world[keep], s.tool_length[keep])
    ok = pose.reachable
    sol = pose.head_pose
    return sol.z_platform[ok], sol.theta[ok], sol.psi[ok]


#: What the figure's and the page's children import (:func:`_figure`, :func:`_page`).
FIGURE_MODULES = ("powerhead.app.reports.nc_plot",)
PAGE_MODULES = ("powerhead.app.browser.viewer",)


def _figure(path: Path, data: Any) -> None:
    """legs_and_margins.png (in a child), of :func:`~powerhead.app.reports.nc_figure_data.
    nc_figure_data`."""
    from powerhead.app.reports.nc_plot import plot_nc_program

    plot_nc_program(data, path)


def _page(path: Path, head: Head, z: Any, theta: Any, psi: Any) -> None:
    """program.html, the head at the program's poses (in a child; nothing without a pose)."""
    from powerhead.app.browser.viewer import pose_frames, write_page

    if z.size:
        write_page(head, pose_frames(head, z, theta, psi), None, path)


def _write_files(
    out: Path,
    head: Head | AsBuiltHead,
    machine: Machine,
    result: Any,
    program: Path,
    helpers: tuple[Any, Any] | None,
) -> dict[str, Any]:
    """The figure and the Meshcat page each in a forked child (:mod:`~powerhead.app.files.
    beside`, which import matplotlib and meshcat there; the page needs no server), started
    first, while this process writes samples.csv (by the compiled writer once numba is on)
    and summary.json; returns the summary. The figure gets its curves already reduced to
    what it draws (:mod:`~powerhead.app.reports.nc_figure_data`). ``helpers`` are the two
    children forked ahead (:func:`run`), already importing; without them the children are
    forked here. All of it inside the output folder's transaction: its manifest is written
    after the children end."""
    from powerhead.app.files.beside import beside
    from powerhead.app.files.json_io import write_json
    from powerhead.app.files.output_dir import output_directory
    from powerhead.app.files.table_io import write_columns
    from powerhead.app.reports.nc_figure_data import nc_figure_data

    with output_directory(out):
        s, j = result.samples, result.joints
        data = nc_figure_data(s.t, s.line, j, result.leg_speed, result.leg_accel,
                              machine.leg_speed_max, machine.leg_accel_max,
                              result.length_margin, result.angle_margin)  # fmt: skip
        with contextlib.ExitStack() as children:

            def launch(k: int, what: str, fn: Any, *args: Any) -> None:
                """``fn(*args)`` in helper ``k``, or in a child forked now."""
                if helpers is not None:
                    helpers[k].start(fn, *args)
                else:
                    children.enter_context(beside(what, lambda: fn(*args)))

            launch(0, "the program's figure", _figure, out / "legs_and_margins.png", data)
            z, theta, psi = _view_poses(head, machine, result)
            launch(1, "the program's page", _page, out / "program.html", drawing_of(head),
                   z, theta, psi)  # fmt: skip
            summary = summary_of(result, program)
            write_columns(
                out / "samples.csv",
                {
                    "t": s.t,
                    "line": s.line,
                    "X": s.world[:, 0],
                    "Y": s.world[:, 1],
                    "Z": s.world[:, 2],
                    "A": s.world[:, 3],
                    "B": s.world[:, 4],
                    "tx": j[:, 0],
                    "ty": j[:, 1],
                    "q1": j[:, 2],
                    "q2": j[:, 3],
                    "q3": j[:, 4],
                    "v1_mm_s": 1e3 * result.leg_speed[:, 0],
                    "v2_mm_s": 1e3 * result.leg_speed[:, 1],
                    "v3_mm_s": 1e3 * result.leg_speed[:, 2],
                    "min_margin": result.min_margin,
                    "binding": result.binding,
                    "state": np.where(result.inside, "inside", "outside"),
                },
                SAMPLE_DECIMALS,
            )
            write_json(out / "summary.json", summary)
            for helper in helpers or ():  # inside the output folder: its manifest lists them
                helper.join()
    return summary
