"""``powerhead calibrate``: identify the head as built from measurements, or plan where to
measure."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.app.cli.arguments import SEED, float_in, int_in
from powerhead.app.cli.commands.common import add_head_option, load_as_built_head, print_json
from powerhead.app.cli.paths import input_file, output_dir, output_file
from powerhead.app.files.json_io import write_json
from powerhead.calibration.identification import CalibrationSettings, calibrate
from powerhead.calibration.measurements import read_measurements
from powerhead.calibration.parameters import PARAMETER_NAMES, PARAMETER_UNITS
from powerhead.calibration.plan import PlanSettings, plan_measurements, plan_program, plan_table
from powerhead.exceptions import InputError
from powerhead.robot import head_file


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "calibrate",
        help="identify the head as built from measured poses, or plan where to measure",
        description="From MEASUREMENTS.csv (leg readings rho1..rho3 and the tool point x, y, z "
        "measured in the instrument's frame, each column with its unit: _m, _mm or _um; "
        "optionally the tool axis wx, wy, wz), identify the head's joint geometry, leg offsets, "
        "tool point and the instrument's pose by least squares, report what the data cannot "
        "identify, the uncertainties, residuals and outliers, and write the calibrated head "
        "file (--out). With --plan N, write N D-optimal poses to measure at (plan.csv, "
        "plan.ngc) instead.",
    )
    add_head_option(p)
    p.add_argument("measurements", nargs="?", type=input_file, metavar="MEASUREMENTS.csv")
    p.add_argument(
        "--plan",
        type=int_in(9, 10000),
        metavar="N",
        help="plan N poses to measure at (D-optimal) instead of calibrating",
    )
    p.add_argument(
        "--out",
        metavar="PATH",
        help="calibrating: the calibrated head file to write (TOML); planning: the folder for "
        "plan.csv and plan.ngc",
    )
    p.add_argument(
        "--report", type=output_file, metavar="FILE.json", help="the whole result as JSON"
    )
    p.add_argument(
        "--noise-um",
        type=float_in(0.0, 1e4, low_open=True),
        default=10.0,
        metavar="UM",
        help="the instrument's standard deviation per coordinate, um (weights, and the plan's "
        "predicted uncertainties; default 10)",
    )
    p.add_argument("--axes", action="store_true", help="--plan: the tool axis will be measured too")
    p.add_argument("--seed", type=SEED, default=0, help="--plan: the candidates' random seed")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.noise_um) and 0.0 < args.noise_um <= 1e4):
        raise InputError(
            "--noise-um", args.noise_um, "must be a standard deviation in (0, 10000] um"
        )
    if args.plan is not None:
        if args.measurements is not None:
            raise InputError("--plan", args.plan, "plans poses: give no MEASUREMENTS.csv with it")
        return _plan(args)
    if args.measurements is None:
        raise InputError("MEASUREMENTS.csv", None, "give the measurements, or --plan N")
    if args.out is None:
        raise InputError("--out", None, "name the calibrated head file to write (TOML)")
    out = _path(output_file, args.out)
    asb = load_as_built_head(args)
    meas = read_measurements(args.measurements)
    sigma = args.noise_um * 1e-6
    result = calibrate(asb.head, meas, CalibrationSettings(point_sigma=sigma))
    machine = head_file.load_machine(args.head)
    head_file.save(result.head.head, out, machine, result.head.joints)
    summary = result.as_dict()
    summary["head_file"] = str(out)
    if _reported(args, summary):
        return 0
    print(
        f"calibrated head {result.head.name!r} from {meas.count} measurements "
        f"({int((~result.used).sum())} set aside as outliers); wrote {out}"
    )
    print(
        f"  tool-point residual (RMS per coordinate): {result.rms(result.residual_before) * 1e6:.1f} um "
        f"with the drawing -> {result.rms(result.residual_after) * 1e6:.1f} um calibrated "
        f"(largest {float(result.residual_after[result.used].max()) * 1e6:.1f} um)"
    )
    print(
        f"  identified {result.rank} directions, condition number {result.condition_number:.3g}, "
        f"variance factor {result.variance_factor:.3g} (1: the noise is {args.noise_um:g} um)"
    )
    for name, value, s, unit in zip(
        PARAMETER_NAMES, result.values, result.sigma, PARAMETER_UNITS, strict=True
    ):
        scale, shown = (1e3, "mm") if unit == "m" else (math.degrees(1.0), "deg")
        err = "not identified" if not np.isfinite(s) else f"+- {s * scale:.4f} {shown}"
        print(f"    {name:<11} {value * scale:12.4f} {shown:<3}  {err}")
    for combo in result.fixed:
        print(f"  not identifiable: {combo.text()}")
    print(f"  weakest identified: {result.weakest.text()}")
    for line, resid in result.outliers():
        print(f"  outlier: line {line}, residual {resid * 1e6:.1f} um")
    return 0


def _reported(args: argparse.Namespace, summary: dict[str, object]) -> bool:
    """Write ``summary`` to ``--report`` when asked; print it as JSON and say so (True) with
    ``--json``, else the caller prints its text."""
    if args.report is not None:
        write_json(args.report, summary)
    if args.json:
        print_json(summary)
    return bool(args.json)


def _path(kind: Callable[[str], Path], text: str) -> Path:
    """``--out`` checked as ``kind`` (a file or a folder) says; InputError when it cannot be."""
    try:
        return kind(text)
    except argparse.ArgumentTypeError as exc:
        raise InputError("--out", text, str(exc).split(": ", 1)[-1]) from None


def _plan(args: argparse.Namespace) -> int:
    if args.out is None:
        raise InputError("--out", None, "name the folder for plan.csv and plan.ngc")
    folder = _path(output_dir, args.out)
    asb = load_as_built_head(args)
    machine = head_file.load_machine(args.head)
    settings = PlanSettings(axes=args.axes, seed=args.seed)
    plan = plan_measurements(asb, args.plan, machine, settings, noise=args.noise_um * 1e-6)
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(Path(folder) / "plan.csv", plan_table(plan))
    write_text_atomic(Path(folder) / "plan.ngc", plan_program(asb, plan, machine, settings))
    summary = {
        "poses": plan.count,
        "criterion": "D-optimal",
        "log_det": plan.log_det,
        "log_det_random_median": plan.log_det_random,
        "identified_directions": plan.rank,
        "condition_number": plan.condition_number,
        "noise_m": plan.noise,
        "predicted_sigma": {
            n: (None if not np.isfinite(s) else float(s))
            for n, s in zip(PARAMETER_NAMES, plan.predicted_sigma, strict=True)
        },
        "files": [str(Path(folder) / "plan.csv"), str(Path(folder) / "plan.ngc")],
    }
    if _reported(args, summary):
        return 0
    print(
        f"planned {plan.count} poses (D-optimal: log det {plan.log_det:.2f}, random plans "
        f"{plan.log_det_random:.2f}); {plan.rank} directions identifiable, condition number "
        f"{plan.condition_number:.3g}; wrote {folder}/plan.csv and {folder}/plan.ngc"
    )
    for unit, scale, shown in (("m", 1e6, "um"), ("rad", math.degrees(1.0) * 3600.0, "arcsec")):
        known = [
            (float(sg), name)
            for name, sg, u in zip(
                PARAMETER_NAMES, plan.predicted_sigma, PARAMETER_UNITS, strict=True
            )
            if u == unit and np.isfinite(sg)
        ]
        if known:
            sg, name = max(known)
            print(
                f"  least certain {'length' if unit == 'm' else 'angle'}: {name} +- "
                f"{sg * scale:.1f} {shown} at {args.noise_um:g} um noise"
            )
    return 0
