"""Signed margins of every Table 1 constraint, vectorised over poses.

A margin is ``>= 0`` inside its limit and negative outside, in m for lengths and distances and
in rad for angles. The 22 rows, in order, are, for each leg i = 1, 2, 3:

- ``q{i}_min`` = q_i − q_min,            ``q{i}_max`` = q_max − q_i;
- ``theta{i}_min`` = θ_i − θ_i_min,      ``theta{i}_max`` = θ_i_max − θ_i;
- ``alpha{i}`` = α_max − |α_i|,          ``beta{i}`` = β_max − |β_i|;
- ``delta{i}`` = δ_i − δ_min, with δ_i the exact distance between the spindle axis (S to P)
  and leg i's axis (B_i to A_i);

and ``z_tool`` = z_max − z_tool. A pose is feasible when every margin is >= 0; the binding
constraint is the row with the smallest margin (the units differ between rows, so "smallest"
compares metres with radians; at a workspace boundary the binding row is the one that changes
sign, which is unambiguous).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from powerhead.collision.segment_distance import point_line_distance, segment_distance
from powerhead.kinematics.attitude import nutation_from_tilt, tilt_from_nutation
from powerhead.kinematics.inverse import InverseSolution, solution_from_tilt
from powerhead.margin_table import MarginTable
from powerhead.robot.head import Head
from powerhead.types import FloatArray, Unit

#: Constraint families, in the order of the rows for each leg.
LEG_FAMILIES = ("q_min", "q_max", "theta_min", "theta_max", "alpha", "beta", "delta")
_TEMPLATES = {
    "q_min": "q{i}_min",
    "q_max": "q{i}_max",
    "theta_min": "theta{i}_min",
    "theta_max": "theta{i}_max",
    "alpha": "alpha{i}",
    "beta": "beta{i}",
    "delta": "delta{i}",
}
#: Names of the 22 margins, in row order.
MARGIN_NAMES: tuple[str, ...] = (
    *(_TEMPLATES[fam].format(i=i) for fam in LEG_FAMILIES for i in (1, 2, 3)),
    "z_tool",
)
#: The unit of each family's rows.
FAMILY_UNITS: dict[str, Unit] = {
    "q_min": "m",
    "q_max": "m",
    "theta_min": "rad",
    "theta_max": "rad",
    "alpha": "rad",
    "beta": "rad",
    "delta": "m",
}
#: The unit of each of the 22 margins, by name (declared: never guessed from a name).
MARGIN_UNITS: dict[str, Unit] = {
    **{_TEMPLATES[fam].format(i=i): FAMILY_UNITS[fam] for fam in LEG_FAMILIES for i in (1, 2, 3)},
    "z_tool": "m",
}
#: Family of each row (e.g. "delta" for delta2), to group the binding constraints.
MARGIN_FAMILY: tuple[str, ...] = (*(fam for fam in LEG_FAMILIES for _ in range(3)), "z_tool")


@dataclass(frozen=True)
class Margins(MarginTable):
    """The 22 margins of N poses, a :class:`~powerhead.margin_table.MarginTable` whose rows
    are :data:`MARGIN_NAMES` with :data:`MARGIN_UNITS`: ``Margins(values)``, values (22, N),
    m or rad."""

    names: tuple[str, ...] = MARGIN_NAMES
    units: tuple[Unit, ...] = tuple(MARGIN_UNITS.values())


def margins_of(head: Head, sol: InverseSolution) -> Margins:
    """The 22 margins of the N poses of an IK solution: its legs, joint angles and points are
    used as they are, nothing is recomputed."""
    lim = head.limits
    q = sol.q.T
    theta_i = sol.theta_i.T
    out = np.empty((22, q.shape[1]), dtype=float)
    out[0:3] = q - lim.q_min
    out[3:6] = lim.q_max - q
    out[6:9] = theta_i - lim.theta_i_min
    out[9:12] = lim.theta_i_max - theta_i
    out[12:15] = lim.alpha_max - np.abs(sol.alpha_i.T)
    out[15:18] = lim.beta_max - np.abs(sol.beta_i.T)
    out[18:21] = spindle_leg_distance(head, sol) - lim.delta_min
    out[21] = lim.z_tool_max - sol.z_tool
    return Margins(out)


def margins_from_tilt(head: Head, z_platform: FloatArray, u: FloatArray, v: FloatArray) -> Margins:
    """Margins of poses given in tilt coordinates (z_platform [m], u, v), each (N,)."""
    theta, psi = nutation_from_tilt(u, v)
    return margins_of(head, solution_from_tilt(head, z_platform, u, v, theta, psi))


def constraint_margins(
    head: Head, z_platform: ArrayLike, theta: ArrayLike, psi: ArrayLike
) -> Margins:
    """Margins of poses (z_platform [m], θ [rad], ψ [rad]), each broadcast to (N,)."""
    u, v = tilt_from_nutation(theta, psi)
    z, u, v = np.broadcast_arrays(np.atleast_1d(np.asarray(z_platform, dtype=float)), u, v)
    return margins_from_tilt(head, z.astype(float), u.astype(float), v.astype(float))


def spindle_ends(head: Head, sol: InverseSolution) -> tuple[FloatArray, FloatArray]:
    """S = O' − l·w and P = O' + e·w of each pose, (N, 3) each, m."""
    return (
        sol.platform_center - head.l * sol.tool_axis,
        sol.platform_center + head.e * sol.tool_axis,
    )


def spindle_leg_distance(head: Head, sol: InverseSolution) -> FloatArray:
    """δ_i, the exact distance between the spindle axis S–P and leg i's axis B_i–A_i, (3, N), m."""
    s_pt, p_pt = spindle_ends(head, sol)
    b_pt, a_pt = sol.b_points.transpose(2, 1, 0), sol.a_points.transpose(2, 1, 0)  # (3 xyz, 3, N)
    dist, _, _ = segment_distance(
        tuple(s_pt.T[:, None, :]),
        tuple(p_pt.T[:, None, :]),
        tuple(b_pt),
        tuple(a_pt),
    )
    return dist


def delta_paper(head: Head, sol: InverseSolution) -> FloatArray:
    """Eq. (10): the distance from the spindle's back end S to leg i's infinite line, (3, N), m.

    It equals the exact δ_i wherever the closest point of the spindle axis is S and its foot on
    the leg's line falls inside the segment B_i–A_i; elsewhere it over- or under-states δ_i.
    """
    s_pt, _ = spindle_ends(head, sol)
    b_pt = sol.b_points.transpose(2, 1, 0)
    axis = sol.leg_axes.transpose(2, 1, 0)
    return point_line_distance(tuple(s_pt.T[:, None, :]), tuple(b_pt), tuple(axis))
