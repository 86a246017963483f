"""``powerhead verify``: re-run the proof on a stored certified check."""

from __future__ import annotations

import argparse
import json
import math
import time

from powerhead.app.cli.arguments import float_in
from powerhead.app.cli.commands.common import print_json
from powerhead.app.cli.paths import input_file
from powerhead.exceptions import CertificationError, HeadDescriptionError, InputError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "verify",
        help="re-prove a stored certified check (a cache entry, a shipped file, export-check --lang json)",
        description="Read a certified check as powerhead stores it (the head, the box, the "
        "tables, bound by one hash), refuse it if the binding, the head or the box do not hold or "
        "if it accepts a seeded pose the exact check rejects, then run the proof again on its "
        "tables. Exit 0 when it is proven again, 1 when it is refused or not proven, 2 for a file "
        "that is no stored check.",
    )
    p.add_argument("entry", type=input_file, metavar="CHECK.json")
    p.add_argument(
        "--max-seconds", type=float_in(0.0, 86400.0, low_open=True), default=600.0,
        metavar="S", help="the proof's time limit (default 600 s)",
    )  # fmt: skip
    p.add_argument(
        "--max-memory", dest="max_memory_mb", type=float_in(64.0, 1e7), default=2048.0,
        metavar="MB", help="the proof's resident-memory limit (default 2048 MB); past it, exit 4",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from powerhead.limits.certificate.fit import settings_for
    from powerhead.limits.certificate.proof import prove
    from powerhead.limits.checks.box import OperatingBox
    from powerhead.limits.stores.check_store import entry_of, proof_progress
    from powerhead.progress import progress_bar
    from powerhead.robot import head_file

    try:
        stored = json.loads(args.entry.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputError(str(args.entry), None, f"is not a JSON stored check ({exc})") from exc
    if not isinstance(stored, dict) or not isinstance(stored.get("head"), str):
        raise InputError(str(args.entry), None, "is not a stored check (no head description)")
    try:
        head = head_file.loads(stored["head"])
    except HeadDescriptionError as exc:
        raise InputError(str(args.entry), None, f"holds a bad head description ({exc})") from exc
    box_form = stored.get("box")
    try:
        box = OperatingBox(**box_form) if isinstance(box_form, dict) else None
    except (TypeError, InputError) as exc:
        raise InputError(str(args.entry), None, f"holds a bad box ({exc})") from exc
    if box is None:
        raise InputError(str(args.entry), None, "is not a stored check (no box)")
    outcome: dict[str, object] = {
        "entry": str(args.entry),
        "head": head.name,
        "box": box.describe(),
    }
    try:
        check = entry_of(stored, head, box, None)
    except CertificationError as exc:
        outcome.update(verdict="refused", reason=exc.reason)
        _say(args, outcome)
        return 1
    fit = dataclasses.replace(
        settings_for(box), max_seconds=args.max_seconds, max_memory_mb=args.max_memory_mb
    )
    start = time.perf_counter()
    with progress_bar(1000, f"re-proving {head.name!r}", unit="‰ of poses") as bar:
        summary = prove(
            head, check, box, fit, proof_progress(bar), deadline=start + args.max_seconds
        )
    summary.pop("unsettled_cells", None)
    outcome.update(
        verdict="proven" if summary["proven"] else "not proven",
        cells_checked=summary["cells_checked"],
        seconds=time.perf_counter() - start,
    )
    if not summary["proven"]:
        outcome["stopped_by"] = summary.get("stopped_by")
        outcome["unsettled_volume_fraction"] = summary.get("unsettled_volume_fraction", math.nan)
    _say(args, outcome)
    return 0 if summary["proven"] else 1


def _say(args: argparse.Namespace, outcome: dict[str, object]) -> None:
    if args.json:
        print_json(outcome)
        return
    line = f"{outcome['entry']}: {str(outcome['verdict']).upper()} for head {outcome['head']!r} over {outcome['box']}"
    if outcome["verdict"] == "refused":
        line += f": {outcome['reason']}"
    elif outcome["verdict"] == "proven":
        line += f" ({outcome['cells_checked']} cells in {float(outcome['seconds']):.0f} s)"  # type: ignore[arg-type]
    else:
        line += f" (stopped by its {outcome['stopped_by']} limit)"
    print(line)
