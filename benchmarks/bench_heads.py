"""The certified check derived and proven for six heads across the valid range, from nothing.

Run: .venv/bin/python benchmarks/bench_heads.py [--samples N] [--out DIR] [--only NAME ...]
(about half an hour on 2 cores). Each head's whole-workspace check is derived in a fresh
process with an empty user cache, as a user's first `powerhead check --method certified`
would: its wall time and its peak resident memory (the process's ``ru_maxrss``, from
``os.wait4``) are measured from outside. The proven check is then read back from that cache
(its binding, head and spot check verified) and judged against the exact check on N seeded
poses (powerhead.limits.checks.evaluation): false accepts, and false rejects of the feasible and
of the clearly inside poses. Writes heads.csv and heads.md into DIR.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from powerhead._atomic import write_text_atomic
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.evaluation import evaluate
from powerhead.limits.stores.check_store import entry_of
from powerhead.robot import head_file
from powerhead.robot.head import Head, Limits

_L = Limits()
_deg = math.radians

#: Six heads beyond the tests' ones: a < b and a > b, long and short spindles, tight and wide
#: revolute limits, a large δ_min, narrow α and β. (With a > b the legs lean outward by about
#: atan((a − b)/q), which the paper's revolute limit of +3° bounds: a − b stays small.)
HEADS: dict[str, Head] = {
    "a<b, long spindle": Head(
        a=0.22, b=0.28, e=0.56, l=0.12, limits=dataclasses.replace(_L, z_tool_max=1.35),
        name="a<b, long spindle",
    ),
    "a>b, short spindle": Head(
        a=0.28, b=0.26, e=0.40, l=0.08, limits=dataclasses.replace(_L, q_min=0.42, q_max=0.88),
        name="a>b, short spindle",
    ),
    "tight revolute": Head(
        a=0.26, b=0.26, e=0.47,
        limits=dataclasses.replace(_L, theta_i_min=_deg(-6.0), theta_i_max=_deg(2.0)),
        name="tight revolute",
    ),
    "wide revolute": Head(
        a=0.24, b=0.25, e=0.50,
        limits=dataclasses.replace(_L, theta_i_min=_deg(-15.0), theta_i_max=_deg(8.0)),
        name="wide revolute",
    ),
    "large delta_min": Head(
        a=0.27, b=0.26, e=0.50, limits=dataclasses.replace(_L, delta_min=0.19),
        name="large delta_min",
    ),
    "narrow alpha and beta": Head(
        a=0.25, b=0.24, e=0.46,
        limits=dataclasses.replace(_L, alpha_max=_deg(30.0), beta_max=_deg(45.0)),
        name="narrow alpha and beta",
    ),
}  # fmt: skip

_DERIVE = """
import json, sys
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot import head_file
check = certified_check_for(head_file.loads(sys.stdin.read()), progress=lambda f, m: None)
print(json.dumps(check.certificate))
"""


#: Where main() writes (the certificates go there as the derivations end).
OUT_DIR = Path("out/bench")


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name)


def derive(head: Head) -> tuple[float, float, dict[str, object], dict[str, object]]:
    """(wall s, peak resident MB, certificate, stored entry) of a derivation from nothing."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "POWERHEAD_CACHE": cache}
        start = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-c", _DERIVE], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            env=env, text=True,
        )  # fmt: skip
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(head_file.dumps(head))
        proc.stdin.close()
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"{head.name}: the derivation exited {proc.returncode}")
        stored = json.loads(next(Path(cache).glob("certified_*.json")).read_text())
        (OUT_DIR / f"certificate_{_slug(head.name)}.json").write_text(out)
    return seconds, usage.ru_maxrss / 1024.0, json.loads(out), stored


def _warm_numba() -> None:
    """Fill numba's on-disk cache as any earlier use of powerhead has (the kernels of the fit
    and the proof compile once per install, about a minute): a few seconds of proving the
    shipped box check, in a process of its own. The derivations below then load them."""
    code = (
        "import time\n"
        "from powerhead.limits.certificate.fit import FitSettings\n"
        "from powerhead.limits.certificate.proof import prove\n"
        "from powerhead.limits.checks.box import PAPER_BOX\n"
        "from powerhead.limits.stores.check_store import certified_check_for\n"
        "from powerhead.robot.head import Head\n"
        "check = certified_check_for(Head(), PAPER_BOX)\n"
        "prove(Head(), check, PAPER_BOX, FitSettings(), deadline=time.perf_counter() + 3.0,\n"
        "      stop_at_counterexample=True)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=2_000_000)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--only", nargs="*", default=None, help="heads by name")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    global OUT_DIR
    OUT_DIR = args.out
    header = (
        "head,a_m,b_m,e_m,derivation_s,peak_mb,attempt,last_resort_cells,"
        "false_accepts,false_reject_feasible_percent,false_reject_clearly_inside_percent"
    )
    rows = [header]
    table = [
        "| head | derivation | peak memory | proven | false accepts | false rejects, feasible "
        "| false rejects, clearly inside |",
        "|---|---|---|---|---|---|---|",
    ]
    _warm_numba()
    for name, head in HEADS.items():
        if args.only and name not in args.only:
            continue
        seconds, peak, cert, stored = derive(head)
        box = OperatingBox()
        check = entry_of(stored, head, box, stored["key"])  # type: ignore[arg-type]
        c = evaluate(head, {"certified": check}, box, n=args.samples, seed=23, repeat=1)[
            "certified"
        ]
        last = cert.get("last_resort")
        emptied = last["emptied_table_cells"] if isinstance(last, dict) else 0
        feasible = 100 * c["false_reject_rate_of_feasible"]
        clear = 100 * c["false_reject_rate_of_clearly_inside"]
        rows.append(
            f"{name},{head.a},{head.b},{head.e},{seconds:.1f},{peak:.0f},{cert['attempt']},"
            f"{emptied},{c['false_accepts']},{feasible:.4f},{clear:.5f}"
        )
        how = f"try {cert['attempt']}" if not emptied else f"last resort, {emptied} cells emptied"
        table.append(
            f"| {name} (a = {head.a}, b = {head.b}, e = {head.e} m) | {seconds:.0f} s | "
            f"{peak / 1024:.2f} GB | {how} | {c['false_accepts']} | {feasible:.2f} % | "
            f"{clear:.3f} % |"
        )
        print(rows[-1], flush=True)
    write_text_atomic(args.out / "heads.csv", "\n".join(rows) + "\n")
    write_text_atomic(args.out / "heads.md", "\n".join(table) + "\n")
    print("\n".join(table))


if __name__ == "__main__":
    main()
