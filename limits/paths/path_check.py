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
from powerhead.margin_rule import ordered, smallest_rows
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
#: Dense poses evaluated at once: memory stays O(block), not O(poses).
BLOCK = 65_536


@dataclass(frozen=True)
class Dense:
    """How a path of N waypoints is cut: segment k holds ``counts[k]`` poses, the first at
    ``offsets[k]`` in dense order; one more pose, the last waypoint, closes the path."""

    w: FloatArray
    counts: np.ndarray
    offsets: np.ndarray

    @property
    def size(self) -> int:
        return int(self.offsets[-1]) + 1


def cut(head: Head, z: FloatArray, theta: FloatArray, psi: FloatArray, step: float) -> Dense:
    """Cut each segment so that no step moves the tool point by more than ``step`` (m).

    Raises:
        InputError: the path would take over :data:`MAX_PATH_POSES` poses.
    """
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
    n = np.maximum(counts, 1.0).astype(np.int64)
    return Dense(w, n, np.concatenate([[0], np.cumsum(n)]))


def dense_poses(
    dense: Dense, z: FloatArray, start: int, stop: int
) -> tuple[np.ndarray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Dense poses ``start``..``stop`` − 1 of a cut path: (segment index, fraction, z, θ, ψ)."""
    idx = np.arange(start, stop)
    last = dense.counts.size - 1
    sidx = np.minimum(np.searchsorted(dense.offsets, idx, side="right") - 1, last)
    f = (idx - dense.offsets[sidx]) / dense.counts[sidx]
    f = np.where(idx == dense.offsets[-1], 1.0, f)  # the closing waypoint
    w0, w1 = dense.w[sidx], dense.w[sidx + 1]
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


def interpolate(
    head: Head, z: FloatArray, theta: FloatArray, psi: FloatArray, step: float
) -> tuple[np.ndarray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Every dense pose of a path at once: (segment index, fraction, z, θ, ψ), each (M,)."""
    dense = cut(head, z, theta, psi, step)
    return dense_poses(dense, z, 0, dense.size)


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
    margin, :data:`BLOCK` poses at a time; with ``check``, also say what that leg-length check
    decides on each pose's legs."""
    box = box or OperatingBox()
    names = EXACT_NAMES
    if len(z) < 2:
        dense = None
        total = 1
    else:
        dense = cut(head, z, theta, psi, step)
        total = dense.size
    best, binding = math.inf, names[0]
    violation: PathViolation | None = None
    rejects = false_accepts = 0
    for start in range(0, total, BLOCK):
        stop = min(start + BLOCK, total)
        if dense is None:
            sidx, f, zi, th, ps = np.zeros(1, int), np.zeros(1), z, theta, psi
        else:
            sidx, f, zi, th, ps = dense_poses(dense, z, start, stop)
        m = np.vstack([constraint_margins(head, zi, th, ps).values, box.margins(zi, th)])
        rows, smallest = smallest_rows(m)
        worst = ordered(smallest)
        k = int(np.argmin(worst))
        if worst[k] < best:
            best, binding = float(worst[k]), names[int(rows[k])]
        bad = np.flatnonzero(worst < 0.0)
        if bad.size and violation is None:
            i = int(bad[0])
            row = int(rows[i])
            violation = PathViolation(
                segment=int(sidx[i]),
                fraction=float(f[i]),
                z_platform=float(zi[i]),
                theta=float(th[i]),
                psi=float(ps[i]),
                constraint=names[row],
                margin=float(m[row, i]),
            )
        if check is not None:
            accepted = check.inside(leg_lengths(head, zi, th, ps))
            rejects += int((~accepted).sum())
            false_accepts += int((accepted & (worst < 0.0)).sum())
    if check is None:
        return PathResult(len(z), total, best, binding, violation)
    return PathResult(len(z), total, best, binding, violation, check.name, rejects, false_accepts)
