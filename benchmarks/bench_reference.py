"""Time per Pinocchio reference IK and FK solve (target: under 0.2 ms each on 2 cores).

Run: .venv/bin/python benchmarks/bench_reference.py [--poses N]   (also part of `powerhead bench`)
"""

from __future__ import annotations

import argparse

from powerhead.app.bench.bench import reference_timing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=2000)
    args = parser.parse_args()
    res = reference_timing(args.poses)
    for key in ("reference_ik_ms", "reference_fk_ms"):
        verdict = "met" if res[key] <= 0.2 else "MISSED"
        print(f"{key}: {res[key]:.3f} ms per solve (target 0.2 ms: {verdict})")


if __name__ == "__main__":
    main()
