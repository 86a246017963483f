"""The geometric parameters a calibration identifies, in the frames that make them unique.

A head's static frame and its platform frame are conventions: moving either one rigidly moves
every joint with it and changes no measurement. The calibration therefore fixes them to the
joints themselves (the gauge), as the drawing does:

- the static frame has its origin at the centroid of B1B2B3, its z axis normal to their plane
  (towards the platform) and B1 on its −y axis: B_1 = (0, B1_y, 0), B_2 = (B2_x, B2_y, 0),
  B_3 = (−B2_x, −B1_y − B2_y, 0);
- the platform frame is made the same way from A1A2A3 (A1_y, A2_x, A2_y).

The 26 parameters, in order (:data:`PARAMETER_NAMES`, units :data:`PARAMETER_UNITS`):

- ``B1_y, B2_x, B2_y`` (m) and ``A1_y, A2_x, A2_y`` (m): the joints' triangles;
- ``n{i}_r, n{i}_z`` (rad): revolute axis i leans from the drawing's tangent t_i towards the
  radius r_i and towards ez: n_i = unit(t_i + n_r·r_i + n_z·ez);
- ``offset{i}`` (m): leg i's length is its reading plus the offset;
- ``P_x, P_y, P_z`` (m): the tool point in the platform frame;
- ``w_x, w_y`` (rad): the spindle axis in the platform frame, w = unit(ez + w_x·ex + w_y·ey);
- ``tracker_x, tracker_y, tracker_z`` (m) and ``tracker_rx, tracker_ry, tracker_rz`` (rad): the
  measuring frame's pose in the static frame, static_T_tracker = (R_T, t_T), R_T = exp([r]×).

:func:`canonical` re-expresses any joint geometry (and the pose of a measuring frame) in these
frames, so that a simulated head with errors in every coordinate has a truth to compare with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from powerhead.kinematics.as_built_model import rotation_exp
from powerhead.robot.as_built import JointGeometry
from powerhead.robot.head import Head
from powerhead.types import FloatArray, Unit

PARAMETER_NAMES: tuple[str, ...] = (
    "B1_y",
    "B2_x",
    "B2_y",
    *(f"n{i}_{k}" for i in (1, 2, 3) for k in ("r", "z")),
    "A1_y",
    "A2_x",
    "A2_y",
    "offset1",
    "offset2",
    "offset3",
    "P_x",
    "P_y",
    "P_z",
    "w_x",
    "w_y",
    "tracker_x",
    "tracker_y",
    "tracker_z",
    "tracker_rx",
    "tracker_ry",
    "tracker_rz",
)
PARAMETER_UNITS: tuple[Unit, ...] = tuple(
    "rad" if name.startswith(("n", "w_", "tracker_r")) else "m" for name in PARAMETER_NAMES
)
N_PARAMETERS = len(PARAMETER_NAMES)
#: Slices of the parameter vector.
B_SLICE, N_SLICE, A_SLICE = slice(0, 3), slice(3, 9), slice(9, 12)
OFFSET_SLICE, P_SLICE, W_SLICE = slice(12, 15), slice(15, 18), slice(18, 20)
TRACKER_T_SLICE, TRACKER_R_SLICE = slice(20, 23), slice(23, 26)

#: d(triangle points)/d(its three parameters): (3 legs, 3 xyz, 3 parameters).
TRIANGLE_DERIVATIVE = np.array(
    [
        [[0, 0, 0], [1, 0, 0], [0, 0, 0]],
        [[0, 1, 0], [0, 0, 1], [0, 0, 0]],
        [[0, -1, 0], [-1, 0, -1], [0, 0, 0]],
    ],
    dtype=float,
)


def triangle(params: FloatArray) -> FloatArray:
    """The three points (3, 3) of a triangle in its own frame from (p1_y, p2_x, p2_y), m."""
    y1, x2, y2 = params
    return np.array([[0.0, y1, 0.0], [x2, y2, 0.0], [-x2, -y1 - y2, 0.0]])


@dataclass(frozen=True)
class AxisBasis:
    """The drawing's revolute axes t_i (3, 3) and the two directions each leans towards,
    r_i and ez (3, 3 each); the spindle's ez and ex, ey."""

    n0: FloatArray
    n_r: FloatArray
    n_z: FloatArray

    @staticmethod
    def of(head: Head) -> AxisBasis:
        """The basis of ``head``'s drawing."""
        phi = np.asarray(head.phi)
        t = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1)
        r = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
        return AxisBasis(t, r, np.tile([0.0, 0.0, 1.0], (3, 1)))


_EZ, _EX, _EY = np.eye(3)[2], np.eye(3)[0], np.eye(3)[1]


def _unit_rows(m: FloatArray) -> FloatArray:
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def leaned(
    base: FloatArray, d1: FloatArray, d2: FloatArray, a: FloatArray, b: FloatArray
) -> FloatArray:
    """unit(base + a·d1 + b·d2), rows."""
    return _unit_rows(base + a[..., None] * d1 + b[..., None] * d2)


def lean_derivatives(
    base: FloatArray, d1: FloatArray, d2: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """d unit(base + a·d1 + b·d2)/da and /db, rows: (I − n·nᵀ)·d/|m|."""
    m = base + a[..., None] * d1 + b[..., None] * d2
    size = np.linalg.norm(m, axis=-1, keepdims=True)
    n = m / size
    da = (d1 - n * np.sum(n * d1, axis=-1, keepdims=True)) / size
    db = (d2 - n * np.sum(n * d2, axis=-1, keepdims=True)) / size
    return da, db


@dataclass(frozen=True)
class Frame:
    """A rigid pose: ``rotation`` (3, 3) and ``translation`` (3,) in m; maps local points x to
    rotation·x + translation."""

    rotation: FloatArray
    translation: FloatArray

    def inverse(self) -> Frame:
        """The inverse pose."""
        rt = self.rotation.T
        return Frame(rt, -rt @ self.translation)

    def then(self, other: Frame) -> Frame:
        """self ∘ other: other's local points mapped through other, then self."""
        return Frame(
            self.rotation @ other.rotation, self.rotation @ other.translation + self.translation
        )


def rotation_vector(rot: FloatArray) -> FloatArray:
    """The rotation vector (3,) in rad of a rotation (3, 3), |r| < π."""
    cos = np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos))
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if angle < 1e-8:
        return 0.5 * axis
    return axis * (angle / (2.0 * np.sin(angle)))


def joints_of(head: Head, values: FloatArray) -> JointGeometry:
    """The joint geometry of a parameter vector (26,), see the module docstring."""
    basis = AxisBasis.of(head)
    lean = values[N_SLICE].reshape(3, 2)
    n = leaned(basis.n0, basis.n_r, basis.n_z, lean[:, 0], lean[:, 1])
    w = leaned(_EZ, _EX, _EY, values[W_SLICE][0], values[W_SLICE][1])

    def rows(m: FloatArray) -> tuple[tuple[float, float, float], ...]:
        return tuple((float(x), float(y), float(z)) for x, y, z in m)

    return JointGeometry(
        static_B=rows(triangle(values[B_SLICE])),  # type: ignore[arg-type]
        static_n=rows(n),  # type: ignore[arg-type]
        platform_A=rows(triangle(values[A_SLICE])),  # type: ignore[arg-type]
        leg_offset=tuple(float(x) for x in values[OFFSET_SLICE]),  # type: ignore[arg-type]
        platform_P=tuple(float(x) for x in values[P_SLICE]),  # type: ignore[arg-type]
        platform_w=tuple(float(x) for x in w),  # type: ignore[arg-type]
    )


def tracker_of(values: FloatArray) -> Frame:
    """static_T_tracker of a parameter vector."""
    return Frame(rotation_exp(values[None, TRACKER_R_SLICE])[0], values[TRACKER_T_SLICE].copy())


def values_of(head: Head, joints: JointGeometry, static_T_tracker: Frame) -> FloatArray:
    """The parameter vector (26,) of joints already in the canonical frames (see
    :func:`canonical`) and a measuring frame's pose."""
    basis = AxisBasis.of(head)
    b_pts, n, a_pts, offset, tool, w = joints.arrays()
    out = np.empty(N_PARAMETERS)
    out[B_SLICE] = (b_pts[0, 1], b_pts[1, 0], b_pts[1, 1])
    along = np.sum(n * basis.n0, axis=1)
    lean = np.stack(
        [np.sum(n * basis.n_r, axis=1) / along, np.sum(n * basis.n_z, axis=1) / along], axis=1
    )
    out[N_SLICE] = lean.reshape(-1)
    out[A_SLICE] = (a_pts[0, 1], a_pts[1, 0], a_pts[1, 1])
    out[OFFSET_SLICE] = offset
    out[P_SLICE] = tool
    out[W_SLICE] = (w[0] / w[2], w[1] / w[2])
    out[TRACKER_T_SLICE] = static_T_tracker.translation
    out[TRACKER_R_SLICE] = rotation_vector(static_T_tracker.rotation)
    return out


def triangle_frame(points: FloatArray) -> Frame:
    """The frame a triangle of points (3, 3) defines (module docstring): returns
    old_T_canonical, the canonical frame's pose in the points' frame."""
    centre = points.mean(axis=0)
    z = np.cross(points[1] - points[0], points[2] - points[0])
    z /= np.linalg.norm(z)
    y = -(points[0] - centre)
    y -= z * float(y @ z)
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return Frame(np.stack([x, y, z], axis=1), centre)


def canonical(joints: JointGeometry, static_T_tracker: Frame) -> tuple[JointGeometry, Frame]:
    """``joints`` and a measuring frame's pose re-expressed in the frames the joints define
    (module docstring): the same head, the same measurements."""
    b_pts, n, a_pts, offset, tool, w = joints.arrays()
    static = triangle_frame(b_pts)  # old static_T_new static
    plat = triangle_frame(a_pts)
    s_inv, p_inv = static.inverse(), plat.inverse()

    def rows(m: FloatArray) -> tuple[tuple[float, float, float], ...]:
        return tuple((float(x), float(y), float(z)) for x, y, z in m)

    new = JointGeometry(
        static_B=rows((s_inv.rotation @ b_pts.T).T + s_inv.translation),  # type: ignore[arg-type]
        static_n=rows(_unit_rows((s_inv.rotation @ n.T).T)),  # type: ignore[arg-type]
        platform_A=rows((p_inv.rotation @ a_pts.T).T + p_inv.translation),  # type: ignore[arg-type]
        leg_offset=tuple(float(x) for x in offset),  # type: ignore[arg-type]
        platform_P=tuple(float(x) for x in p_inv.rotation @ tool + p_inv.translation),  # type: ignore[arg-type]
        platform_w=tuple(float(x) for x in _unit_rows(p_inv.rotation @ w)),  # type: ignore[arg-type]
    )
    return new, s_inv.then(static_T_tracker)
