"""Time per Pinocchio reference IK and FK solve (target: under 0.2 ms each on 2 cores).

Run: .venv/bin/python benchmarks/bench_reference.py [--poses N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from powerhead.kinematics.cross_validation import random_poses
from powerhead.kinematics.reference import ReferenceModel
from powerhead.robot.head import Head


def measure(n: int, seed: int = 0) -> dict[str, float]:
    """Mean time per reference IK and FK solve, in ms, over n seeded poses."""
    ref = ReferenceModel.from_head(Head())
    z, theta, psi = random_poses(n, seed)
    t0 = time.perf_counter()
    sols = [ref.inverse(float(z[k]), float(theta[k]), float(psi[k])) for k in range(n)]
    t1 = time.perf_counter()
    for sol in sols:
        ref.forward(sol.q)
    t2 = time.perf_counter()
    return {
        "reference_ik_ms": (t1 - t0) / n * 1e3,
        "reference_fk_ms": (t2 - t1) / n * 1e3,
        "ik_iterations_mean": float(np.mean([s.iterations for s in sols])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=2000)
    args = parser.parse_args()
    res = measure(args.poses)
    print(
        f"reference IK: {res['reference_ik_ms']:.3f} ms/solve "
        f"({res['ik_iterations_mean']:.1f} Gauss-Newton steps on average)"
    )
    print(f"reference FK: {res['reference_fk_ms']:.3f} ms/solve")
    print(
        f"target 0.2 ms: IK {'met' if res['reference_ik_ms'] <= 0.2 else 'MISSED'}, "
        f"FK {'met' if res['reference_fk_ms'] <= 0.2 else 'MISSED'}"
    )
    assert math.isfinite(res["reference_ik_ms"])


if __name__ == "__main__":
    main()
