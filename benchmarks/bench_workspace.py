"""Time and peak memory of the workspace per resolution (targets: coarse < 10 s, default < 60 s).

Run: .venv/bin/python benchmarks/bench_workspace.py [--resolution coarse default fine]
(also part of `powerhead bench`). Each run is a fresh process, so the peak memory is its own.
"""

from __future__ import annotations

import argparse

from powerhead.app.bench.bench import workspace_timing

TARGETS_S = {"coarse": 10.0, "default": 60.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--resolution", nargs="+", default=["coarse", "default"])
    args = parser.parse_args()
    for name in args.resolution:
        seconds, peak, poses = workspace_timing(name)
        target = TARGETS_S.get(name)
        verdict = (
            "" if target is None else (" (target met)" if seconds <= target else " (target MISSED)")
        )
        print(
            f"{name:>8}: {seconds:7.2f} s, {poses} poses, {poses / seconds:.3g} poses/s, peak {peak:.0f} MB{verdict}"
        )


if __name__ == "__main__":
    main()
