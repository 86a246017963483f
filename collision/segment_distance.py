"""Vectorised closest distance between line segments, and the paper's point-to-line δ (Eq. 10).

The fast path of δ_i: the spindle axis from S = O' − l·w to P = O' + e·w against leg i's axis
from B_i to A_i. Inputs are component arrays that broadcast together (e.g. ``(3, N)`` for three
legs), in m.
"""

from __future__ import annotations

import numpy as np

from powerhead.types import FloatArray

Vec = tuple[FloatArray, FloatArray, FloatArray]


def _dot(a: Vec, b: Vec) -> FloatArray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def segment_distance(
    p0: Vec, p1: Vec, q0: Vec, q1: Vec
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Distance between segments [p0, p1] and [q0, q1] (components broadcast together).

    Returns:
        distance: the closest distance, in m.
        s, t: the closest points' parameters on each segment, in [0, 1]
            (p0 + s·(p1 − p0) and q0 + t·(q1 − q0)).

    The algorithm minimises over s with t clamped (Ericson, Real-Time Collision Detection
    §5.1.9); parallel segments fall back to the end-point candidates, which is exact for them.
    """
    d1 = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    d2 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    r = (p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2])
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    denom = a * e - b * b
    tiny = 1e-14 * a * e
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > tiny, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        # Clamp t and recompute s for the clamped t.
        s = np.where(
            t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s)
        )
        t = np.clip(t, 0.0, 1.0)
    dx = r[0] + s * d1[0] - t * d2[0]
    dy = r[1] + s * d1[1] - t * d2[1]
    dz = r[2] + s * d1[2] - t * d2[2]
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    return dist, s, t


def point_line_distance(point: Vec, origin: Vec, direction: Vec) -> FloatArray:
    """|direction × (point − origin)| for a unit ``direction``: the paper's Eq. (10), in m."""
    r = (point[0] - origin[0], point[1] - origin[1], point[2] - origin[2])
    cx = direction[1] * r[2] - direction[2] * r[1]
    cy = direction[2] * r[0] - direction[0] * r[2]
    cz = direction[0] * r[1] - direction[1] * r[0]
    return np.sqrt(cx * cx + cy * cy + cz * cz)
