"""False rejects of the certified check's form against the fit's slack, for the paper's head.

Run: .venv/bin/python benchmarks/bench_certified_slack.py [--samples N] [--out DIR]
(about 8 minutes at 2·10⁶ samples on 2 cores). For each slack the tables are fitted (not proven:
the proof only ever accepts or refuses a fitted table, and at the default 0.2 mm it accepts the fit as it is)
and judged against the exact check on seeded random poses (powerhead.limits.checks.evaluation):
the false rejects of the feasible poses and of the clearly inside ones (every margin above 5 mm
or 0.3°), over the whole workspace and the paper's box. Writes slack_curve.csv and
slack_curve.png into DIR.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from powerhead._atomic import write_text_atomic
from powerhead.limits.certificate.fit import fit_check, sample_boundary, settings_for
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.evaluation import evaluate
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.robot.head import Head

SLACKS_MM = (0.0, 0.1, 0.2, 0.3, 0.5, 1.0, 1.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=2_000_000)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    head = Head()
    rows = [
        "set,slack_mm,false_reject_feasible_percent,false_reject_clearly_inside_percent,false_accepts"
    ]
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for label, box in (("whole workspace", OperatingBox()), ("paper's box", PAPER_BOX)):
        boundary = sample_boundary(head, ExactCheck(head, box), settings_for(box))
        feasible, clear = [], []
        for slack in SLACKS_MM:
            check = fit_check(head, boundary, slack * 1e-3)
            entry = evaluate(head, {"certified": check}, box, n=args.samples, seed=11, repeat=1)
            c = entry["certified"]
            feasible.append(100 * c["false_reject_rate_of_feasible"])
            clear.append(100 * c["false_reject_rate_of_clearly_inside"])
            rows.append(f"{label},{slack},{feasible[-1]:.4f},{clear[-1]:.5f},{c['false_accepts']}")
            print(rows[-1], flush=True)
        ax.plot(SLACKS_MM, feasible, "o-", label=f"{label}: feasible poses")
        ax.plot(SLACKS_MM, clear, "s--", label=f"{label}: clearly inside")
    ax.axhline(0.3, color="0.5", lw=0.8, ls=":")
    ax.axvline(0.3, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("slack of the fit (mm)")
    ax.set_ylabel("false rejects (%)")
    ax.set_title("Certified check, paper's head: false rejects against slack")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out / "slack_curve.png", dpi=120)
    write_text_atomic(args.out / "slack_curve.csv", "\n".join(rows) + "\n")
    print(f"wrote {args.out / 'slack_curve.csv'} and {args.out / 'slack_curve.png'}")


if __name__ == "__main__":
    main()
