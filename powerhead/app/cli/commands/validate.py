"""``powerhead validate``: analytic kinematics against Pinocchio, Pinocchio against yourdfpy."""

from __future__ import annotations

import argparse
from dataclasses import asdict

from powerhead.app.cli.arguments import SEED, int_in
from powerhead.app.cli.commands.common import add_head_option, load_as_built_head, print_json
from powerhead.app.cli.paths import input_file
from powerhead.exceptions import InputError
from powerhead.progress import progress_bar


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "validate",
        help="cross-validate the analytic model against Pinocchio and yourdfpy",
        description="Compare the analytic IK/FK with Pinocchio's constrained solves on the "
        "closed-loop URDF, and Pinocchio's frames with yourdfpy's, on seeded random poses. "
        "Exits 1 when any bound is missed.",
    )
    add_head_option(p)
    p.add_argument(
        "--urdf", type=input_file, metavar="FILE", help="validate this URDF (not --head)"
    )
    p.add_argument(
        "--poses", type=int_in(1, 100_000), default=1000, metavar="N", help="poses (default 1000)"
    )
    p.add_argument("--seed", type=SEED, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Pinocchio, yourdfpy and trimesh load only for this command.
    from powerhead.kinematics.cross_validation import BOUNDS, cross_validate
    from powerhead.kinematics.reference import ReferenceModel

    if args.poses < 1:
        raise InputError("--poses", args.poses, "must be >= 1")
    if args.urdf is not None:
        if args.head is not None:
            raise InputError("--urdf", str(args.urdf), "give --urdf or --head, not both")
        ref = ReferenceModel.from_urdf(args.urdf)
    else:
        asb = load_as_built_head(args)
        ref = (
            ReferenceModel.from_head(asb.head)
            if asb.is_drawing()
            else ReferenceModel.from_as_built(asb)
        )
    with progress_bar(args.poses, "validate", quiet=args.quiet) as bar:
        result = cross_validate(ref, args.poses, args.seed, progress=bar.update)
    failures = result.failures()
    if args.json:
        data = asdict(result)
        data.update(
            {"head": ref.head.name, "bounds": BOUNDS, "passed": not failures, "failures": failures}
        )
        print_json(data)
    else:
        print(f"cross-validation of head {ref.head.name!r} on {result.n_poses} poses")
        for key, bound in BOUNDS.items():
            value = getattr(result, key)
            mark = "ok  " if value <= bound else "FAIL"
            print(f"  {mark} {key:<28} {value:.3e}  (bound {bound:.0e})")
        print("PASSED" if not failures else "FAILED: " + ", ".join(failures))
    return 0 if not failures else 1
