"""``powerhead design``: dimensional synthesis of heads on a Dask cluster."""

from __future__ import annotations

import argparse
from pathlib import Path

from powerhead.app.cli.commands.common import print_json
from powerhead.app.cli.paths import input_file, output_dir
from powerhead.exceptions import InputError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "design",
        help="sweep head dimensions and limits (grid, Latin hypercube or NSGA-II) on Dask",
        description="Evaluate the designs of SPEC.toml in parallel on a Dask cluster (a local one "
        "by default) and write results.csv (a row per design, as results arrive), pareto.csv, "
        "plots, summary.md and the best designs as head files into --out DIR.",
    )
    p.add_argument("spec", type=input_file, metavar="SPEC.toml")
    p.add_argument("--out", type=output_dir, metavar="DIR", required=True)
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, tcp://HOST:PORT"
    )
    p.add_argument("--workers", type=int, metavar="N", help="local workers (default: one per core)")
    p.add_argument("--resume", action="store_true", help="skip the designs --out already holds")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from powerhead.app.cli.signals import sigterm_raises
    from powerhead.app.design.outputs import write_outputs
    from powerhead.app.design.spec import load_spec
    from powerhead.app.design.sweep import RESULTS, Engine, Store, check_scheduler, run_sweep
    from powerhead.app.files.output_dir import output_directory

    spec = load_spec(args.spec)
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise InputError("--workers", args.workers, "must be a whole number in [1, 256]")
    if args.scheduler is not None and args.workers is not None:
        raise InputError("--workers", args.workers, "goes with a local cluster, not --scheduler")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "is a file; give a directory")
    # Everything that can be refused is refused before the cluster starts.
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    if (out / RESULTS).exists() and not args.resume:
        raise InputError(
            str(out / RESULTS), None, "exists: pass --resume to continue it, or use another --out"
        )
    if args.resume:
        Store.check(out / RESULTS, spec)
    with output_directory(out), sigterm_raises():
        engine = Engine.start(args.scheduler, args.workers)
        try:
            if engine.dashboard and not args.quiet:
                print(f"Dask dashboard: {engine.dashboard}")
            with tqdm(
                total=spec.n_designs + 1, desc="designs", disable=args.quiet, unit="design"
            ) as bar:
                rows = run_sweep(spec, out, engine, args.resume, bar.update)
        finally:
            engine.close()
        outcome = write_outputs(spec, rows, out)
    if args.json:
        print_json(outcome)
    else:
        print(
            f"{outcome['designs']} designs, {outcome['ok']} evaluated, {outcome['front']} on the "
            f"Pareto front; wrote {out}/results.csv, pareto.csv, summary.md, best/"
        )
    return 0
