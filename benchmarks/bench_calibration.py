"""How well the calibration's uncertainties hold, over many simulated heads.

Run: .venv/bin/python benchmarks/bench_calibration.py [--heads N] [--poses K]
(about 1.3 s a head on this machine). Each head is the paper's drawing with the acceptance's
build errors (joints ±0.5 mm, axes ±0.1°, leg offsets ±0.3 mm, a tracker 5 mm and 3° off),
measured at the K poses of one D-optimal plan with 10 um of noise, and calibrated. For every
identified parameter z = (identified − truth)/σ: if the standard uncertainties are right, z is
standard normal, its standard deviation 1 and 0.27 % of |z| beyond 3. Prints those figures, the
heads whose every parameter lies within 3σ, and the mean RMS residual after calibration.
"""

from __future__ import annotations

import argparse

import numpy as np

from powerhead.calibration import identification, parameters, plan, simulation
from powerhead.robot.head import Head

NOISE = 10e-6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--heads", type=int, default=50)
    parser.add_argument("--poses", type=int, default=40)
    args = parser.parse_args()
    head = Head()
    chosen = plan.plan_measurements(head, args.poses)
    zs, whole, rms = [], 0, []
    for seed in range(100, 100 + args.heads):
        rng = np.random.default_rng(seed)
        truth, tracker = simulation.built_with_errors(head, simulation.BuildErrors(), rng)
        meas = simulation.simulated_measurements(truth, tracker, chosen.readings, NOISE, rng)
        result = identification.calibrate(head, meas)
        joints, frame = parameters.canonical(truth.joints, tracker)
        z = (result.values - parameters.values_of(head, joints, frame)) / result.sigma
        z = z[result.identified]
        zs.append(z)
        whole += bool(np.all(np.abs(z) <= 3.0))
        rms.append(result.rms(result.residual_after))
    z = np.concatenate(zs)
    print(
        f"{args.heads} heads, {args.poses} planned poses, {NOISE * 1e6:g} um noise: "
        f"{z.size} identified parameters, std of z {z.std():.3f} (1 if the uncertainties are "
        f"right), {100 * (np.abs(z) > 3).mean():.2f} % beyond 3 sigma (normal: 0.27 %); "
        f"{whole} of {args.heads} heads with every parameter within 3 sigma; RMS residual "
        f"after calibration {np.mean(rms) * 1e6:.1f} um per coordinate"
    )


if __name__ == "__main__":
    main()
