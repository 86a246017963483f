"""Make the synthetic calibration data set of examples/calibration/ and calibrate from it.

A head as built is simulated from the paper's drawing with known errors (every coordinate of
the joints within ±0.5 mm, the revolute axes within ±0.1°, the legs' zeros within ±0.3 mm) and
a laser tracker placed a few mm and 3° off the head's frame. The legs are run to the 40 poses
of a D-optimal plan (``powerhead calibrate --plan 40``) as the controller would, and the
tracker measures the tool point at each with 10 um of noise per coordinate. The script writes,
to the folder given (default: examples/calibration beside it):

- ``plan.csv``, ``plan.ngc``: the plan, as ``powerhead calibrate --plan 40`` writes it;
- ``measurements.csv``: what was measured (leg readings and tracker points, mm);
- ``truth.toml``: the simulated head as built, in the frames its joints define (what a
  calibration should find);

then calibrates from the measurements, writes ``calibrated.toml`` and says how close it came.

    .venv/bin/python examples/calibrate_head.py [FOLDER]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from powerhead.calibration import identification, measurements, parameters, plan, simulation
from powerhead.robot import head_file
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head

SEED = 2026
NOISE = 10e-6  # m per coordinate


def main(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    head = Head()
    chosen = plan.plan_measurements(head, 40)
    (folder / "plan.csv").write_text(plan.plan_table(chosen), encoding="utf-8")
    (folder / "plan.ngc").write_text(plan.plan_program(head, chosen), encoding="utf-8")

    rng = np.random.default_rng(SEED)
    truth, tracker = simulation.built_with_errors(head, simulation.BuildErrors(), rng)
    data = simulation.simulated_measurements(truth, tracker, chosen.readings, NOISE, rng)
    measurements.write_measurements(
        data,
        folder / "measurements.csv",
        f"synthetic: examples/calibrate_head.py (seed {SEED}, noise {NOISE * 1e6:g} um)",
    )
    joints, frame = parameters.canonical(truth.joints, tracker)
    head_file.save(head, folder / "truth.toml", None, joints)

    result = identification.calibrate(
        head, measurements.read_measurements(folder / "measurements.csv")
    )
    head_file.save(result.head.head, folder / "calibrated.toml", None, result.head.joints)
    want = parameters.values_of(head, AsBuiltHead(head, joints).joints, frame)
    z = np.abs(result.values - want) / result.sigma
    worst = float(np.max(z[result.identified]))
    print(f"planned 40 poses; measured them on a simulated head with {NOISE * 1e6:g} um noise")
    print(
        f"tool-point residual: {result.rms(result.residual_before) * 1e6:.0f} um with the drawing, "
        f"{result.rms(result.residual_after) * 1e6:.0f} um calibrated"
    )
    print(f"identified {result.rank} of {parameters.N_PARAMETERS} parameter directions")
    print(f"every identified parameter within 3 sigma of the truth: {worst <= 3.0}")
    for combo in result.fixed:
        print(f"not identifiable: {combo.text()}")


if __name__ == "__main__":
    here = Path(__file__).resolve().parent / "calibration"
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else here)
