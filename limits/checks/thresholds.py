"""The paper's thresholds (Section 3-4): Q_min, Q_max (active limit) and Q'_max (preventive).

For an operating box z_platform ∈ [A, B], θ ≤ θ_max:

- Q_min = min over the box of Q = q1 + q2 + q3 = 3·A (at θ = 0, since Q ≥ 3·z, Eq. 17);
- Q_max = max over the box of Q, at z = B and θ = θ_max, maximised over ψ;
- Q'_max = max over the box of the largest leg difference, at z = B, θ = θ_max, over ψ.

The fits of Eq. (25) and (26) are least-squares lines, as the paper made them from its
Tables 2 and 3: Q_upper(z) = 3z + c1·z + c0 through Q_max(z, θ_max) on the z rows, and
Q'_upper(θ) = k1·θ[deg] + k0 through the z-average of Q'_max(z, θ) on the θ rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from powerhead.exceptions import InputError
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.robot.head import Head
from powerhead.workspace.leg_tables import leg_difference_max, leg_sum_extrema


@dataclass(frozen=True)
class Thresholds:
    """The paper check's thresholds, in m, and the fits of Eq. (25)-(26).

    Attributes:
        Q_min, Q_max: bounds on the leg sum Q.
        Qp_max: bound on every |q_i − q_j|.
        eq25_slope, eq25_offset: Q_upper(z) = 3z + slope·z + offset (m).
        eq26_slope_per_deg, eq26_offset: Q'_upper(θ) = slope·θ[deg] + offset (m).
        source: where they come from ("paper" or "derived").
    """

    Q_min: float
    Q_max: float
    Qp_max: float
    eq25_slope: float
    eq25_offset: float
    eq26_slope_per_deg: float
    eq26_offset: float
    source: str


#: The values printed in the paper (Section 4, Eq. 25 and 26 as corrected).
PAPER_THRESHOLDS = Thresholds(
    Q_min=1.872000,
    Q_max=2.267824,
    Qp_max=0.272134,
    eq25_slope=-0.012251,
    eq25_offset=0.015190,
    eq26_slope_per_deg=0.006997,
    eq26_offset=0.003748,
    source="paper",
)


def box_for(head: Head, box: OperatingBox) -> tuple[float, float, float]:
    """(A, B, θ_max) of a box. Where the box leaves z or θ open, it is taken from the dexterous
    workspace (every ψ feasible from θ = 0 up): θ_max is 90 % of the largest dexterous θ_max
    (unless given), and [A, B] the run of heights around it whose dexterous θ_max reaches that
    θ_max (unless given). InputError when the head has no such box."""
    if box.z_min is not None and box.z_max is not None and box.theta_max is not None:
        return box.z_min, box.z_max, box.theta_max
    from powerhead.workspace.boundary_search import compute_workspace

    ws = compute_workspace(head, "coarse")
    dex = np.where(
        np.isfinite(ws.dexterous_theta_max) & (ws.dexterous_theta_min == 0.0),
        ws.dexterous_theta_max,
        -np.inf,
    )
    if box.z_min is not None and box.z_max is not None:
        inside = (ws.z >= box.z_min) & (ws.z <= box.z_max)
        if not (inside & np.isfinite(dex)).any():
            raise InputError("box", box.describe(), "holds no height with a dexterous workspace")
        return (
            box.z_min,
            box.z_max,
            float(dex[inside].min()) if box.theta_max is None else box.theta_max,
        )
    if not np.isfinite(dex).any() or dex.max() <= 0.0:
        raise InputError("head", head.name, "has no dexterous workspace to take a box from")
    theta = 0.9 * float(dex.max()) if box.theta_max is None else box.theta_max
    k = int(np.argmax(dex))
    if dex[k] < theta:
        raise InputError(
            "theta_max", f"{np.degrees(theta):g} deg", "is beyond every height's dexterous θ_max"
        )
    lo = hi = k
    while lo > 0 and dex[lo - 1] >= theta:
        lo -= 1
    while hi < ws.z.size - 1 and dex[hi + 1] >= theta:
        hi += 1
    if hi == lo:
        raise InputError(
            "theta_max", f"{np.degrees(theta):g} deg", "leaves a single height: no box"
        )
    return float(ws.z[lo]), float(ws.z[hi]), theta


def require_feasible(head: Head, box: OperatingBox | tuple[float, float, float]) -> None:
    """InputError unless some pose in the box meets every Table 1 limit: a check for a box that
    holds no pose would accept poses for nothing."""
    from powerhead.constraints.margins import constraint_margins

    a, b, theta_max = box if isinstance(box, tuple) else box_for(head, box)
    z, th, ps = np.meshgrid(
        np.linspace(a, b, 9), np.linspace(0.0, theta_max, 9), np.radians(np.arange(0, 360, 10)),
        indexing="ij",
    )  # fmt: skip
    feasible = constraint_margins(head, z.ravel(), th.ravel(), ps.ravel()).feasible()
    if not feasible.any():
        described = OperatingBox(a, b, theta_max).describe()
        raise InputError(
            "protected set",
            described,
            f"holds no pose of head {head.name!r} that meets every Table 1 limit",
        )


def derive_thresholds(head: Head, box: OperatingBox = PAPER_BOX, n_rows: int = 5) -> Thresholds:
    """Q_min, Q_max, Q'_max and the Eq. (25)-(26) fits for ``head`` over ``box``."""
    a, b, theta_max = box_for(head, box)
    require_feasible(head, (a, b, theta_max))
    q_max, _ = leg_sum_extrema(head, b, theta_max)
    _, q_min = leg_sum_extrema(head, a, 0.0)
    qp_max = leg_difference_max(head, b, theta_max)
    z_rows = np.linspace(a, b, n_rows)
    sums = np.array([leg_sum_extrema(head, z, theta_max)[0] for z in z_rows])
    slope25, offset25 = np.polyfit(z_rows, sums - 3.0 * z_rows, 1)
    theta_rows = np.linspace(0.0, theta_max, n_rows)
    diffs = np.array(
        [np.mean([leg_difference_max(head, z, t) for z in z_rows]) for t in theta_rows]
    )
    slope26, offset26 = np.polyfit(np.degrees(theta_rows), diffs, 1)
    return Thresholds(
        Q_min=q_min,
        Q_max=q_max,
        Qp_max=qp_max,
        eq25_slope=float(slope25),
        eq25_offset=float(offset25),
        eq26_slope_per_deg=float(slope26),
        eq26_offset=float(offset26),
        source="derived",
    )


def is_paper_head(head: Head) -> bool:
    """Whether ``head`` has the paper's geometry and limits (its name and bodies aside)."""
    return head.same_kinematics(Head())
