"""Time of the workspace computation per resolution (targets: coarse < 10 s, default < 60 s).

Run: .venv/bin/python benchmarks/bench_workspace.py [--resolution coarse default fine]
"""

from __future__ import annotations

import argparse
import time

from powerhead.limits.workspace import compute_workspace
from powerhead.robot.head import Head

TARGETS_S = {"coarse": 10.0, "default": 60.0}


def measure(resolution: str) -> dict[str, float]:
    """Seconds and poses per second of one workspace computation of the paper's head."""
    start = time.perf_counter()
    ws = compute_workspace(Head(), resolution)
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "poses": ws.n_evaluated, "poses_per_s": ws.n_evaluated / seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--resolution", nargs="+", default=["coarse", "default"])
    args = parser.parse_args()
    for name in args.resolution:
        r = measure(name)
        target = TARGETS_S.get(name)
        verdict = (
            ""
            if target is None
            else (" (target met)" if r["seconds"] <= target else " (target MISSED)")
        )
        print(
            f"{name:>8}: {r['seconds']:7.2f} s, {r['poses']:>10.0f} poses, "
            f"{r['poses_per_s']:.3g} poses/s{verdict}"
        )


if __name__ == "__main__":
    main()
