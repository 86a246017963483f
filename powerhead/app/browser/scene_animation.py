"""The scene's bodies over N poses, at once: their transforms and meshcat's animation of them.

meshcat builds an animation one frame and one property at a time (``Animation.at_frame``), and
turns each transform into a quaternion with an eigen-decomposition per matrix: for a path of
200 poses that took most of a second. Here the transforms of every body are computed for all
poses as arrays, the quaternions by the same method as meshcat's (the eigenvector of the
largest eigenvalue of Bar-Itzhack's symmetric matrix K, stacked, with its sign made positive),
and the command is the dictionary meshcat's ``SetAnimation`` lowers to: the same paths, tracks,
frame times and values (a test holds it to meshcat's own to 1e-15).

Frames: every transform is of the static frame (m), as the scene root's children use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from powerhead.robot import bodies
from powerhead.robot.head import Head
from powerhead.types import FloatArray


@dataclass(frozen=True)
class Poses:
    """N poses of the head's bodies (static frame, m): (N, 3, 3) joint points and leg axes
    (row i is leg i+1), (N, 3) platform centre, spindle back and tool point, (N, 3, 3) the
    platform's rotation."""

    a_points: FloatArray
    b_points: FloatArray
    leg_axes: FloatArray
    center: FloatArray
    static_R_platform: FloatArray
    spindle_back: FloatArray
    tool: FloatArray


def align_y(axis: FloatArray) -> FloatArray:
    """(N, 3, 3) rotations taking the local y axis (meshcat's cylinders) to each of the (N, 3)
    ``axis`` directions (any length): Rodrigues' formula about y × a; the half turn about x
    when ``axis`` points along −y."""
    a = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    # v = y × a and c = y · a, for y = (0, 1, 0)
    v = np.stack([a[:, 2], np.zeros(len(a)), -a[:, 0]], axis=1)
    c = a[:, 1]
    vx = np.zeros((len(a), 3, 3))
    vx[:, 0, 1], vx[:, 0, 2] = -v[:, 2], v[:, 1]
    vx[:, 1, 0], vx[:, 1, 2] = v[:, 2], -v[:, 0]
    vx[:, 2, 0], vx[:, 2, 1] = -v[:, 1], v[:, 0]
    small = np.linalg.norm(v, axis=1) < 1e-12
    denominator = np.where(small, 1.0, 1.0 + c)
    out = np.eye(3) + vx + np.matmul(vx, vx) / denominator[:, None, None]
    out[small & (c > 0)] = np.eye(3)
    out[small & ~(c > 0)] = np.diag([1.0, -1.0, -1.0])
    return out


def _segments(start: FloatArray, end: FloatArray) -> FloatArray:
    """(N, 4, 4) transforms of a cylinder of fixed length placed from ``start`` to ``end``."""
    out = np.tile(np.eye(4), (len(start), 1, 1))
    out[:, :3, :3] = align_y(end - start)
    out[:, :3, 3] = 0.5 * (start + end)
    return out


def _translations(points: FloatArray) -> FloatArray:
    out = np.tile(np.eye(4), (len(points), 1, 1))
    out[:, :3, 3] = points
    return out


def body_transforms(head: Head, poses: Poses) -> dict[str, FloatArray]:
    """Each scene body's (N, 4, 4) transforms, by its path under the scene root, in the order
    the scene sets them."""
    col = head.collision
    out: dict[str, FloatArray] = {}
    for i in range(3):
        b, a, w = poses.b_points[:, i], poses.a_points[:, i], poses.leg_axes[:, i]
        out[f"leg{i + 1}/cylinder"] = _segments(b, b + col.leg_cylinder_length * w)
        out[f"leg{i + 1}/rod"] = _segments(a - col.leg_rod_length * w, a)
        out[f"joint_B{i + 1}"] = _translations(b)
        out[f"joint_A{i + 1}"] = _translations(a)
    n = len(poses.center)
    plat = np.tile(np.eye(4), (n, 1, 1))
    plat[:, :3, :3] = np.matmul(poses.static_R_platform, align_y(np.array([[0.0, 0.0, 1.0]])))
    plat[:, :3, 3] = (
        poses.center + poses.static_R_platform[:, :, 2] * bodies.moving_plate(head).z_center
    )
    out["moving_platform"] = plat
    out["spindle"] = _segments(poses.spindle_back, poses.tool)
    out["tool"] = _translations(poses.tool)
    return out


def quaternions(transforms: FloatArray) -> FloatArray:
    """(N, 4) unit quaternions (w, x, y, z), w ≥ 0, of (N, 4, 4) transforms' rotations, by
    meshcat's method (``transformations.quaternion_from_matrix`` without ``isprecise``)."""
    m = transforms[:, :3, :3]
    k = np.zeros((len(m), 4, 4))
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    k[:, 0, 0] = m00 - m11 - m22
    k[:, 1, 0], k[:, 1, 1] = m01 + m10, m11 - m00 - m22
    k[:, 2, 0], k[:, 2, 1], k[:, 2, 2] = m02 + m20, m12 + m21, m22 - m00 - m11
    k[:, 3, 0], k[:, 3, 1], k[:, 3, 2] = m21 - m12, m02 - m20, m10 - m01
    k[:, 3, 3] = m00 + m11 + m22
    k /= 3.0
    w, v = np.linalg.eigh(k)  # the lower triangle, as meshcat's
    q = v[np.arange(len(m)), :, np.argmax(w, axis=1)][:, [3, 0, 1, 2]]
    q[q[:, 0] < 0.0] *= -1.0
    return q


def _keys(values: list[Any]) -> list[dict[str, Any]]:
    return [{"time": k, "value": value} for k, value in enumerate(values)]


def animation_command(
    root_path: Any,
    transforms: dict[str, FloatArray],
    visible: dict[str, list[bool]],
    fps: int,
    repetitions: int = 0,
) -> dict[str, Any]:
    """meshcat's ``set_animation`` command (its lowered dictionary) of the bodies'
    ``transforms`` (path → (N, 4, 4)) and the ``visible`` flags (path → N booleans) of the
    paths under ``root_path`` (a meshcat path), one frame a pose at ``fps``, playing."""
    animations = []
    for path, tr in transforms.items():
        q = quaternions(tr)
        tracks = [
            {"name": ".position", "type": "vector3", "keys": _keys(tr[:, :3, 3].tolist())},
            {
                "name": ".quaternion",
                "type": "quaternion",
                "keys": _keys(q[:, [1, 2, 3, 0]].tolist()),
            },
        ]
        animations.append((path, tracks))
    for path, flags in visible.items():
        animations.append((path, [{"name": ".visible", "type": "boolean", "keys": _keys(flags)}]))
    return {
        "type": "set_animation",
        "animations": [
            {
                "path": root_path.append(path).lower(),
                "clip": {"fps": fps, "name": "default", "tracks": tracks},
            }
            for path, tracks in animations
        ],
        "options": {"play": True, "repetitions": repetitions},
        "path": "",
    }


class Command:
    """A lowered meshcat command, sent as it is (``vis.window.send(Command(...))``)."""

    def __init__(self, lowered: dict[str, Any]) -> None:
        self.lowered = lowered

    def lower(self) -> dict[str, Any]:
        """The command as meshcat's window sends it."""
        return self.lowered
