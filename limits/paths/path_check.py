"""Dense check of a programmed path of poses, not only of its end points.

Between consecutive poses the platform height z moves linearly and the tool axis w turns along
the great circle (slerp), which has no singularity at θ = 0. Each segment is cut so that no
step moves the tool point by more than ``step`` (m); every interpolated pose gets every
Table 1 margin, and the first violation is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.constraints.margins import constraint_margins
from powerhead.exceptions import InputError
from powerhead.kinematics.attitude import nutation_from_tilt, tool_axis
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.check import Check
from powerhead.limits.checks.exact_check import EXACT_NAMES
from powerhead.robot.head import Head
from powerhead.types import FloatArray


@dataclass(frozen=True)
class PathViolation:
    """The first pose of a path that leaves the protected set."""

    segment: int
    fraction: float
    z_platform: float
    theta: float
    psi: float
    constraint: str
    margin: float


@dataclass(frozen=True)
class PathResult:
    """What a dense path check found.

    Attributes:
        n_waypoints, n_checked: the path's waypoints and the interpolated poses checked.
        min_margin: the smallest margin over every pose (m or rad).
        min_constraint: the row it belongs to (e.g. "delta2"; its unit follows the name).
        violation: the first pose outside the protected set, or None.
        check_name: the leg-length check also run on the poses' legs, if any.
        check_rejects: how many poses it rejects (0 when none was run).
        check_false_accepts: how many poses outside the protected set it accepts.
    """

    n_waypoints: int
    n_checked: int
    min_margin: float
    min_constraint: str
    violation: PathViolation | None
    check_name: str | None = None
    check_rejects: int = 0
    check_false_accepts: int = 0


#: The most poses a path check interpolates (bounded time and memory).
MAX_PATH_POSES = 5_000_000


def interpolate(
    head: Head, z: FloatArray, theta: FloatArray, psi: FloatArray, step: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Dense poses along a path: (segment index, fraction, z, θ, ψ), each (M,)."""
    w = tool_axis(theta, psi)
    cos_ang = np.clip(np.einsum("ij,ij->i", w[:-1], w[1:]), -1.0, 1.0)
    # The tool point moves by at most |Δz| + (e + a)·angle along a segment.
    length = np.abs(np.diff(z)) + (head.e + head.a) * np.arccos(cos_ang)
    with np.errstate(over="ignore", invalid="ignore"):
        counts = np.ceil(length / step)
    total = float(counts.sum()) if np.isfinite(counts).all() else math.inf
    if not total <= MAX_PATH_POSES:
        raise InputError(
            "--step-mm", step * 1e3,
            f"gives over {MAX_PATH_POSES} poses along this path: choose a larger step",
        )  # fmt: skip
    seg_idx, frac = [], []
    for k, c in enumerate(counts):
        n = max(1, int(c))
        seg_idx.append(np.full(n, k))
        frac.append(np.arange(n) / n)
    seg_idx.append(np.array([len(z) - 2]))
    frac.append(np.array([1.0]))
    sidx = np.concatenate(seg_idx).astype(int)
    f = np.concatenate(frac)
    w0, w1 = w[sidx], w[sidx + 1]
    cos_a = np.clip(np.einsum("ij,ij->i", w0, w1), -1.0, 1.0)
    ang = np.arccos(cos_a)
    with np.errstate(invalid="ignore", divide="ignore"):
        sin_a = np.sin(ang)
        a0 = np.where(sin_a > 1e-12, np.sin((1 - f) * ang) / sin_a, 1 - f)
        a1 = np.where(sin_a > 1e-12, np.sin(f * ang) / sin_a, f)
    wi = a0[:, None] * w0 + a1[:, None] * w1
    wi /= np.linalg.norm(wi, axis=1)[:, None]
    # w = [v, −u, c]: back to (θ, ψ).
    th, ps = nutation_from_tilt(-wi[:, 1], wi[:, 0])
    zi = z[sidx] + f * (z[sidx + 1] - z[sidx])
    return sidx, f, zi, th, ps


def check_path(
    head: Head,
    z: FloatArray,
    theta: FloatArray,
    psi: FloatArray,
    step: float = 0.001,
    box: OperatingBox | None = None,
    check: Check | None = None,
) -> PathResult:
    """Check a path of waypoints (z_platform m, θ rad, ψ rad), ``step`` in m, against every
    margin; with ``check``, also say what that leg-length check decides on each pose's legs."""
    box = box or OperatingBox()
    if len(z) < 2:
        sidx, f, zi, th, ps = np.zeros(1, int), np.zeros(1), z, theta, psi
    else:
        sidx, f, zi, th, ps = interpolate(head, z, theta, psi, step)
    m = np.vstack([constraint_margins(head, zi, th, ps).values, box.margins(zi, th)])
    names = EXACT_NAMES
    worst = np.min(np.where(np.isnan(m), -np.inf, m), axis=0)
    bad = np.flatnonzero(worst < 0.0)
    violation = None
    if bad.size:
        i = int(bad[0])
        row = int(np.argmin(np.where(np.isnan(m[:, i]), -np.inf, m[:, i])))
        violation = PathViolation(
            segment=int(sidx[i]),
            fraction=float(f[i]),
            z_platform=float(zi[i]),
            theta=float(th[i]),
            psi=float(ps[i]),
            constraint=names[row],
            margin=float(m[row, i]),
        )
    k = int(np.argmin(worst))
    binding = names[int(np.argmin(np.where(np.isnan(m[:, k]), -np.inf, m[:, k])))]
    if check is None:
        return PathResult(len(z), int(zi.size), float(worst.min()), binding, violation)
    accepted = check.inside(leg_lengths(head, zi, th, ps))
    return PathResult(
        len(z),
        int(zi.size),
        float(worst.min()),
        binding,
        violation,
        check.name,
        int((~accepted).sum()),
        int((accepted & (worst < 0.0)).sum()),
    )
