"""The paper's claims, measured: each cheap check judged against the exact one.

Poses are drawn uniformly over and around the workspace (z_platform 0.38-0.95 m, θ 0-60°,
ψ 0-360°); their legs go to every check. For each cheap check: true/false accepts and rejects,
the false rejects among the feasible poses and among the clearly inside ones (every margin above
5 mm or 0.3°), the worst false accept (its pose, how far outside it is and the constraint it
breaks), the largest θ it accepts, and its speed in samples per second, all in the same run on
the same legs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from powerhead.constraints.margins import constraint_margins
from powerhead.exceptions import InputError
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.check import Check, margin_unit
from powerhead.limits.checks.exact_check import EXACT_NAMES, ExactCheck
from powerhead.margin_rule import smallest_rows
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.timing import best_seconds

SAMPLE_BOX = {"z_platform": (0.38, 0.95), "theta_deg": (0.0, 60.0), "psi_deg": (0.0, 360.0)}
#: A pose is *clearly inside* when every margin exceeds these (m for lengths, rad for angles).
CLEAR_LENGTH = 0.005
CLEAR_ANGLE = math.radians(0.3)


@dataclass(frozen=True)
class Samples:
    """Seeded poses (m, rad) and their legs (N, 3)."""

    z_platform: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    q: np.ndarray


#: Samples whose margins are evaluated at once.
BLOCK = 262_144


def draw(head: Head, n: int, seed: int) -> Samples:
    rng = np.random.default_rng(seed)
    z = rng.uniform(*SAMPLE_BOX["z_platform"], n)
    theta = np.radians(rng.uniform(*SAMPLE_BOX["theta_deg"], n))
    psi = np.radians(rng.uniform(*SAMPLE_BOX["psi_deg"], n))
    return Samples(z, theta, psi, leg_lengths(head, z, theta, psi))


def _timed(
    fn: Callable[[np.ndarray], NDArray[np.bool_]], q: np.ndarray, repeat: int = 3
) -> tuple[NDArray[np.bool_], float]:
    """The decisions of ``fn`` on ``q`` and its speed in samples per second."""
    return fn(q), q.shape[0] / best_seconds(lambda: fn(q), repeat)


def evaluate(
    head: Head,
    checks: dict[str, Check],
    box: OperatingBox,
    n: int = 1_000_000,
    seed: int = 0,
    repeat: int = 3,
) -> dict[str, Any]:
    """Confusion counts, worst false accept, θ reach and speed of each check (see module)."""
    samples = draw(head, n, seed)
    exact = ExactCheck(head, box)
    truth, exact_rate = _timed(exact.inside, samples.q, repeat=1)
    # How far outside each sample is: its most negative margin (Table 1 rows and the box) and
    # that margin's row, a block at a time (memory O(block), not 27 rows of every sample).
    smallest, row_of = np.empty(n), np.empty(n, dtype=np.intp)
    clear = np.empty(n, dtype=bool)
    for start in range(0, n, BLOCK):
        sl = slice(start, min(start + BLOCK, n))
        z, th, ps = samples.z_platform[sl], samples.theta[sl], samples.psi[sl]
        m = np.vstack([constraint_margins(head, z, th, ps).values, box.margins(z, th)])
        row_of[sl], smallest[sl], clear[sl] = _worst_and_clear(m)
    report: dict[str, Any] = {"samples": n, "seed": seed}
    return _judged(report, samples, clear, truth, exact_rate, smallest, row_of,
                   checks, box, repeat)  # fmt: skip


def _worst_and_clear(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each sample's smallest margin's row and value, and whether every margin of its
    (EXACT_NAMES rows, N) margins ``m`` is past the clearly-inside bands."""
    clear_at = np.array(
        [CLEAR_ANGLE if margin_unit(name) == "rad" else CLEAR_LENGTH for name in EXACT_NAMES]
    )
    row_of, smallest = smallest_rows(m)
    return row_of, smallest, np.asarray((m > clear_at[:, None]).all(axis=0))


def _judged(
    report: dict[str, Any],
    samples: Samples,
    clear: NDArray[np.bool_],
    truth: NDArray[np.bool_],
    exact_rate: float,
    smallest: np.ndarray,
    row_of: np.ndarray,
    checks: dict[str, Check],
    box: OperatingBox,
    repeat: int,
) -> dict[str, Any]:
    """``report`` with the counts of the truth and, per check, its decisions on the samples'
    legs judged against ``truth``; the clearly inside samples are the feasible ones whose
    margins are all past the bands (``clear``)."""
    names = EXACT_NAMES
    clear = clear & truth
    report.update(
        {
            "sample_box": SAMPLE_BOX,
            "protected_set": box.describe(),
            "feasible_samples": int(truth.sum()),
            "clearly_inside_samples": int(clear.sum()),
            "exact": {
                "samples_per_s": exact_rate,
                "max_theta_accepted_deg": float(np.degrees(samples.theta[truth].max()))
                if truth.any()
                else None,
            },
        }
    )
    for name, check in checks.items():
        decided, rate = _timed(check.inside, samples.q, repeat=repeat)
        fa = decided & ~truth
        entry: dict[str, Any] = {
            "true_accepts": int((decided & truth).sum()),
            "false_accepts": int(fa.sum()),
            "true_rejects": int((~decided & ~truth).sum()),
            "false_rejects": int((~decided & truth).sum()),
            "false_reject_rate_of_feasible": float((~decided & truth).sum() / max(1, truth.sum())),
            "false_reject_rate_of_clearly_inside": float(
                (~decided & clear).sum() / max(1, clear.sum())
            ),
            "max_theta_accepted_deg": float(np.degrees(samples.theta[decided].max()))
            if decided.any()
            else None,
            "samples_per_s": rate,
            "exact_cost_ratio": rate / exact_rate,
        }
        if fa.any():
            k = int(np.argmin(smallest[fa]))
            i = int(np.flatnonzero(fa)[k])
            row = int(row_of[i])
            entry["worst_false_accept"] = {
                "z_platform": float(samples.z_platform[i]),
                "theta_deg": float(np.degrees(samples.theta[i])),
                "psi_deg": float(np.degrees(samples.psi[i])),
                "q": samples.q[i].tolist(),
                "constraint": names[row],
                "margin": float(smallest[i]),
                "units": margin_unit(names[row]),
            }
        report[name] = entry
    if "paper" in report:
        paper = report["paper"]
        paper["speedup_vs_exact_percent"] = 100.0 * (1.0 - 1.0 / paper["exact_cost_ratio"])
        paper["paper_claim_percent"] = 99.42
    return report


#: The drawing's exact check, as :func:`evaluate_as_built`'s callers name it.
DRAWING_EXACT = "drawing's exact"


def evaluate_as_built(
    asb: AsBuiltHead,
    checks: dict[str, Check],
    box: OperatingBox,
    n: int = 1_000_000,
    seed: int = 0,
    repeat: int = 3,
) -> dict[str, Any]:
    """The checks ``checks`` judged on the head as built: poses drawn as :func:`evaluate`
    draws them, each solved by the head's own inverse kinematics (poses it cannot take are
    left out and counted), the encoder readings ρ = q − leg_offset given to every check, and
    the truth the head as built's exact check
    (:class:`~powerhead.limits.checks.as_built_check.AsBuiltExactCheck`) on them. A check made
    for the drawing (the paper's, the drawing's certified or exact check) is thus measured as
    it would protect the real machine: its false accepts are poses of the machine outside a
    Table 1 limit that it lets through."""
    from powerhead.constraints.margins import margins_of
    from powerhead.kinematics.as_built_model import inverse_pose, solution_of
    from powerhead.limits.checks.as_built_check import AsBuiltExactCheck

    drawn = draw(asb.head, n, seed)
    offset = np.asarray(asb.joints.leg_offset, dtype=float)
    q, solved = np.empty((n, 3)), np.empty(n, dtype=bool)
    m = np.empty((len(EXACT_NAMES), n))
    for start in range(0, n, BLOCK):
        sl = slice(start, min(start + BLOCK, n))
        z, th, ps = drawn.z_platform[sl], drawn.theta[sl], drawn.psi[sl]
        pose = inverse_pose(asb, z_platform=z, theta=th, psi=ps)
        solved[sl] = pose.converged
        q[sl] = pose.q
        m[:, sl] = np.vstack([margins_of(asb.head, solution_of(asb, pose)).values,
                              box.margins(z, th)])  # fmt: skip
    keep = np.flatnonzero(solved)
    if keep.size == 0:
        raise InputError(
            "head", asb.name, f"as built takes none of the {n} poses drawn: nothing to evaluate"
        )
    samples = Samples(drawn.z_platform[keep], drawn.theta[keep], drawn.psi[keep],
                      q[keep] - offset)  # fmt: skip
    exact = AsBuiltExactCheck(asb, box)
    truth, exact_rate = _timed(exact.inside, samples.q, repeat=1)
    row_of, smallest, clear = _worst_and_clear(m[:, keep])
    report: dict[str, Any] = {
        "samples": int(keep.size),
        "seed": seed,
        "as_built": {
            "drawn": n,
            "not_solved": int(n - keep.size),
            "note": "poses of the head as built, their encoder readings given to every check; "
            "the truth is the head as built's exact check",
        },
    }
    return _judged(report, samples, clear, truth, exact_rate, smallest, row_of,
                   checks, box, repeat)  # fmt: skip
