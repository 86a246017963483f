"""The certified check of a head as built, at full size: its proof, and 10⁶ poses against its
exact check.

Run: .venv/bin/python benchmarks/bench_as_built_certified.py [--levels L] [--poses N]
(about 2 minutes at the defaults on this machine). The head is the paper's drawing with the
acceptance's build errors (joints ±0.5 mm, axes ±0.1°, leg offsets ±0.3 mm; the seed of
``tests/test_as_built_certified.py``). Prints the proof's wall time, its peak resident memory
(``ru_maxrss`` of the process, which has done nothing else yet), the cubes it decided, and, on N
poses drawn as ``powerhead evaluate`` draws them (each solved by the head as built's own IK, the
encoders' readings given to the check), the false accepts against the head as built's exact
check and the false rejects among the feasible and the clearly inside poses.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from powerhead.calibration.simulation import BuildErrors, built_with_errors
from powerhead.limits.certificate.as_built_proof import LEVELS, prove_as_built
from powerhead.limits.checks.as_built_certified_check import AsBuiltCertifiedCheck
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.evaluation import evaluate_as_built
from powerhead.robot.head import Head


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, default=LEVELS)
    parser.add_argument("--poses", type=int, default=1_000_000)
    args = parser.parse_args()
    asb = built_with_errors(Head(), BuildErrors(), np.random.default_rng(11))[0]
    start = time.perf_counter()
    cert = prove_as_built(asb, levels=args.levels)
    seconds = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    kept = sum(k.size for k in cert.inside)
    print(
        f"proof: {seconds:.1f} s, peak {peak_mb:.0f} MB, {sum(cert.cells)} cubes decided, "
        f"{kept} kept, finest {cert.finest_mm:.3g} mm, {100 * cert.open_fraction:.3g} % of the "
        "readings' box left open"
    )
    check = AsBuiltCertifiedCheck(asb, cert, OperatingBox())
    report = evaluate_as_built(asb, {"certified": check}, OperatingBox(), n=args.poses, repeat=1)
    c = report["certified"]
    print(
        f"{report['samples']} poses ({report['feasible_samples']} feasible, "
        f"{report['clearly_inside_samples']} clearly inside): false accepts {c['false_accepts']}; "
        f"false rejects {100 * c['false_reject_rate_of_feasible']:.3f} % of feasible, "
        f"{100 * c['false_reject_rate_of_clearly_inside']:.4f} % of clearly inside; "
        f"{c['samples_per_s']:.3g} readings/s"
    )


if __name__ == "__main__":
    main()
