"""Simulated heads as built and their measurements: the known truth calibration is tested on.

:func:`built_with_errors` moves every joint of a drawing's head by build errors drawn
uniformly within the given sizes (each coordinate of B_i, A_i and P; each axis n_i leaning in two
directions; each leg's offset) and places a measuring frame off the static frame by a few mm and
degrees. :func:`simulated_measurements` runs the legs to each commanded pose as the controller
would (the drawing's inverse kinematics gives the readings), finds where the head as built then
really is (its forward kinematics) and measures the tool point (and axis) in the measuring
frame with Gaussian noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.calibration.measurements import Measurements
from powerhead.calibration.parameters import Frame, leaned
from powerhead.exceptions import ConvergenceError
from powerhead.kinematics.as_built_model import forward_pose, rotation_exp
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.robot.as_built import AsBuiltHead, JointGeometry, drawing_joints
from powerhead.robot.head import Head
from powerhead.types import FloatArray


@dataclass(frozen=True)
class BuildErrors:
    """The largest build errors (uniform within ±), m and rad.

    Attributes:
        joint_position: each coordinate of B_i, A_i and the tool point P, m.
        axis_angle: each of the two leans of a revolute axis n_i, rad.
        leg_offset: each leg's encoder zero, m.
        spindle_angle: each of the two leans of the spindle axis, rad.
        tracker_position: each coordinate of the measuring frame's origin, m.
        tracker_angle: each component of its rotation vector, rad.
    """

    joint_position: float = 0.5e-3
    axis_angle: float = math.radians(0.1)
    leg_offset: float = 0.3e-3
    spindle_angle: float = 0.0
    tracker_position: float = 5e-3
    tracker_angle: float = math.radians(3.0)


def _rows(m: FloatArray) -> tuple[tuple[float, float, float], ...]:
    return tuple((float(x), float(y), float(z)) for x, y, z in m)


def built_with_errors(
    head: Head, errors: BuildErrors, rng: np.random.Generator
) -> tuple[AsBuiltHead, Frame]:
    """A head as built with random errors (module docstring) and a measuring frame's pose
    static_T_tracker."""
    b_pts, n, a_pts, _, tool, w = drawing_joints(head).arrays()
    u = lambda size, shape: rng.uniform(-size, size, shape)  # noqa: E731
    # Lean each axis towards two directions normal to it.
    side = np.cross(n, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    up = np.cross(side, n)
    n_new = leaned(n, side, up, np.tan(u(errors.axis_angle, 3)), np.tan(u(errors.axis_angle, 3)))
    w_new = leaned(
        w,
        np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 1.0, 0.0]),
        np.tan(u(errors.spindle_angle, 1)),
        np.tan(u(errors.spindle_angle, 1)),
    )[0]
    joints = JointGeometry(
        static_B=_rows(b_pts + u(errors.joint_position, (3, 3))),  # type: ignore[arg-type]
        static_n=_rows(n_new),  # type: ignore[arg-type]
        platform_A=_rows(a_pts + u(errors.joint_position, (3, 3))),  # type: ignore[arg-type]
        leg_offset=tuple(float(x) for x in u(errors.leg_offset, 3)),  # type: ignore[arg-type]
        platform_P=tuple(float(x) for x in tool + u(errors.joint_position, 3)),  # type: ignore[arg-type]
        platform_w=tuple(float(x) for x in w_new),  # type: ignore[arg-type]
    )
    rot = rotation_exp(u(errors.tracker_angle, (1, 3)))[0]
    return AsBuiltHead(head, joints), Frame(rot, u(errors.tracker_position, 3))


def commanded_readings(
    head: Head, z_tool: FloatArray, theta: FloatArray, psi: FloatArray
) -> FloatArray:
    """The leg readings (N, 3), m, the controller commands for poses (m, rad): the drawing's
    inverse kinematics."""
    return inverse_kinematics(head, z_tool=z_tool, theta=theta, psi=psi).q


def simulated_measurements(
    truth: AsBuiltHead,
    static_T_tracker: Frame,
    readings: FloatArray,
    noise: float,
    rng: np.random.Generator,
    axes: bool = False,
    axis_noise: float = 20e-6,
) -> Measurements:
    """What an instrument in ``static_T_tracker`` measures at leg readings (N, 3), m, with
    Gaussian noise of ``noise`` m per coordinate (and ``axis_noise`` per axis component)."""
    pose = forward_pose(truth, readings)
    if not pose.converged.all():
        k = int(np.flatnonzero(~pose.converged)[0])
        raise ConvergenceError(
            "the simulated head at a commanded pose", float(pose.residual[k]), 1e-12
        )
    inv = static_T_tracker.inverse()
    points = pose.tool_point @ inv.rotation.T + inv.translation
    points = points + rng.normal(0.0, noise, points.shape)
    measured_axes = None
    if axes:
        w = pose.static_R_platform @ truth.joints.arrays()[5]
        a = w @ inv.rotation.T + rng.normal(0.0, axis_noise, w.shape)
        measured_axes = a / np.linalg.norm(a, axis=1, keepdims=True)
    return Measurements(np.array(readings, dtype=float), points, measured_axes)
