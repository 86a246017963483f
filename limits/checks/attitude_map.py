"""What each check accepts over the attitude plane (θ, ψ) at fixed platform heights.

For a grid of attitudes at a height z_platform, every pose gets the truth (every Table 1
margin >= 0, :func:`powerhead.constraints.margins.constraint_margins`) and the decision of each
leg-length check on its legs. The maps show the paper check's false accepts (accepted, but a
limit broken: their binding constraint family is kept) and the certified check's false rejects
(feasible, but rejected); :func:`theta_reach` gives, per height, the largest θ each check
accepts at some ψ beside the largest feasible one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from powerhead.constraints.margins import MARGIN_FAMILY, constraint_margins
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.check import Check
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: Families of the binding rows, in MARGIN_FAMILY's order of first appearance.
FAMILIES: tuple[str, ...] = tuple(dict.fromkeys(MARGIN_FAMILY))


@dataclass(frozen=True)
class AttitudeMap:
    """One height's map, on a (T, P) grid of θ (rad, rows) and ψ (rad, columns).

    Attributes:
        z_platform: the height, m.
        theta, psi: (T,) and (P,) grid values, rad.
        feasible: (T, P) every Table 1 margin >= 0.
        accepted: per check name, (T, P) its decision on the pose's legs.
        family: (T, P) index into :data:`FAMILIES` of the binding (smallest) margin's family.
    """

    z_platform: float
    theta: FloatArray
    psi: FloatArray
    feasible: NDArray[np.bool_]
    accepted: dict[str, NDArray[np.bool_]]
    family: NDArray[np.intp]

    def false_accepts(self, name: str) -> NDArray[np.bool_]:
        """(T, P) poses check ``name`` accepts although a limit is broken."""
        return self.accepted[name] & ~self.feasible

    def false_rejects(self, name: str) -> NDArray[np.bool_]:
        """(T, P) feasible poses check ``name`` rejects."""
        return ~self.accepted[name] & self.feasible


def attitude_map(
    head: Head,
    checks: dict[str, Check],
    z_platform: float,
    theta_max: float = math.radians(60.0),
    n_theta: int = 121,
    n_psi: int = 180,
) -> AttitudeMap:
    """The map of ``checks`` at ``z_platform`` (m) over θ ∈ [0, theta_max] (rad), ψ ∈ [0, 2π)."""
    theta = np.linspace(0.0, theta_max, n_theta)
    psi = np.linspace(0.0, 2.0 * np.pi, n_psi, endpoint=False)
    th, ps = (a.ravel() for a in np.meshgrid(theta, psi, indexing="ij"))
    z = np.full(th.shape, float(z_platform))
    margins = constraint_margins(head, z, th, ps)
    feasible = margins.feasible().reshape(n_theta, n_psi)
    rows = margins.binding_index()
    family_of_row = np.array([FAMILIES.index(f) for f in MARGIN_FAMILY])
    q = np.ascontiguousarray(leg_lengths(head, z, th, ps))
    accepted = {name: c.inside(q).reshape(n_theta, n_psi) for name, c in checks.items()}
    return AttitudeMap(
        float(z_platform),
        theta,
        psi,
        feasible,
        accepted,
        family_of_row[rows].reshape(n_theta, n_psi),
    )


def theta_reach(
    head: Head,
    checks: dict[str, Check],
    z_platform: FloatArray,
    theta_max: float = math.radians(60.0),
    n_theta: int = 241,
    n_psi: int = 180,
) -> dict[str, FloatArray]:
    """Per height (Z,), the largest θ (rad) at which some ψ is feasible ("feasible"), at which
    every ψ is feasible and every smaller θ too ("dexterous"), and at which each check accepts
    some ψ (by name); NaN where there is none. The grid's step bounds the error."""
    out: dict[str, list[float]] = {"feasible": [], "dexterous": [], **{n: [] for n in checks}}
    for z in np.atleast_1d(z_platform):
        m = attitude_map(head, checks, float(z), theta_max, n_theta, n_psi)
        for name, grid in (("feasible", m.feasible), *m.accepted.items()):
            rows = np.flatnonzero(grid.any(axis=1))
            out[name].append(float(m.theta[rows[-1]]) if rows.size else math.nan)
        whole = np.asarray(m.feasible.all(axis=1))
        # Dexterous: every ψ, from θ = 0 up (the z_tool hole makes it start above 0 at the top).
        first = np.flatnonzero(whole)
        if first.size:
            run = first[0] + np.flatnonzero(~whole[first[0] :])
            stop = run[0] if run.size else whole.size
            out["dexterous"].append(float(m.theta[stop - 1]))
        else:
            out["dexterous"].append(math.nan)
    return {k: np.asarray(v) for k, v in out.items()}
