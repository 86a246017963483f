"""How fast LinuxCNC's planner runs each move of a program, and when it is where.

The rules are those of LinuxCNC 2.9's canonical interface (``emccanon.cc``) and trajectory
planner (``tp.c``, ``tc.c``, ``blendmath.c``), with the world axes' limits of the machine
(:func:`~powerhead.limits.paths.axis_limits.machine_axis_limits`), for N moves at once:

- **Path.** A move with X, Y or Z motion runs along its XYZ length and the rotary axes follow
  it; a move of A and B alone runs along their combined length √(ΔA² + ΔB²), in degrees.
- **Speed limit.** Each axis j has MAX_VELOCITY V_j and MAX_ACCELERATION A_j; a straight move
  of length L whose axes travel d_j may run at L / max_j(d_j / V_j) and accelerate at
  L / max_j(d_j / A_j). An arc in a plane is limited by the plane's two axes (the smaller of
  their limits, for any direction in the plane), by √(0.866·a·r) on its radius r, and by the
  other axes' straight travel.
- **Feed.** G1 and arcs run at F: the linear feed (length units per minute, taken in mm when
  F is given) for moves with XYZ motion, the same number in degrees per minute for rotary-only
  moves (so G20 does not scale it); inverse time (G93) comes from the interpreter as a feed
  per block. A rapid runs at the limit.
- **Profile.** On its own, each move accelerates, cruises and decelerates (a trapezoid; a
  triangle when it is short) from rest to rest, as under G61. On an arc the tangential
  acceleration is what the normal acceleration leaves (``pmCircleActualMaxVel``). How moves
  join under G64 is :mod:`.blending`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.limits.paths.axis_limits import AxisLimits
from powerhead.types import FloatArray

#: Displacements below this are no motion (LinuxCNC's applyMinDisplacement), mm or deg.
MIN_DISPLACEMENT = 1e-7
#: The share of the acceleration left along an arc whose speed is limited by its radius.
_TANGENTIAL = 0.5
_NORMAL = math.sqrt(1.0 - _TANGENTIAL**2)


@dataclass(frozen=True)
class Profile:
    """The time profile of N moves.

    Attributes:
        length: (N,) path length, mm (or deg for rotary-only moves).
        speed: (N,) cruise speed, per second.
        limit: (N,) the fastest the axes' limits allow along it, per second.
        accel: (N,) the acceleration along the path, per second².
        duration: (N,) s, each from rest to rest.
    """

    length: FloatArray
    speed: FloatArray
    accel: FloatArray
    duration: FloatArray
    limit: FloatArray

    def time_at(self, move: np.ndarray, fraction: FloatArray) -> FloatArray:
        """Seconds from the start of move ``move`` (K,) until it has run ``fraction`` (K,) of
        its length."""
        length, v, a = self.length[move], self.speed[move], self.accel[move]
        s = fraction * length
        with np.errstate(invalid="ignore", divide="ignore"):
            ramp = np.minimum(v * v / a, length)  # length of both ramps
            half = 0.5 * ramp
            v_top = np.sqrt(a * ramp)  # the speed reached (v, or less when triangular)
            t_up = v_top / a
            t_cruise = (length - ramp) / v
            t_acc = np.sqrt(2.0 * s / a)
            t_mid = t_up + (s - half) / v
            left = np.maximum(length - s, 0.0)
            t_dec = t_up + t_cruise + t_up - np.sqrt(2.0 * left / a)
            t = np.where(s <= half, t_acc, np.where(s <= length - half, t_mid, t_dec))
        return np.where(length > 0.0, t, 0.0)


def _straight_limits(
    delta: FloatArray, limits: AxisLimits, rotary_only: np.ndarray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(length, speed limit, acceleration) of straight moves with axis travels ``delta``."""
    d = np.abs(delta)
    d = np.where(d < MIN_DISPLACEMENT, 0.0, d)
    length = np.where(
        rotary_only, np.linalg.norm(d[:, 3:], axis=1), np.linalg.norm(d[:, :3], axis=1)
    )
    t_v = np.max(d / limits.velocity, axis=1)
    t_a = np.max(d / limits.acceleration, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        v = np.where(t_v > 0, length / t_v, 0.0)
        a = np.where(t_a > 0, length / t_a, 0.0)
    return length, v, a


def move_profile(
    start: FloatArray,
    end: FloatArray,
    arc: FloatArray,
    plane: np.ndarray,
    rapid: np.ndarray,
    feed_linear: FloatArray,
    feed_angular: FloatArray,
    limits: AxisLimits,
) -> Profile:
    """The profile of N moves: ``start``, ``end`` (N, 5) in mm and deg; ``arc`` (N, 5) the
    arcs' (centre i, centre j, sweep rad, r0, r1), NaN for lines, in ``plane`` (N, 3) axes;
    feeds per minute (mm, deg); each from rest to rest."""
    delta = end - start
    d = np.abs(delta)
    cartesian = (np.where(d[:, :3] < MIN_DISPLACEMENT, 0.0, d[:, :3]) > 0).any(axis=1)
    is_arc = ~np.isnan(arc[:, 2])
    length, v_max, a_max = _straight_limits(delta, limits, ~cartesian & ~is_arc)
    ratio = np.ones(len(start))
    if is_arc.any():
        k = np.flatnonzero(is_arc)
        i, j, n = plane[k, 0], plane[k, 1], plane[k, 2]
        sweep, r0, r1 = np.abs(arc[k, 2]), arc[k, 3], arc[k, 4]
        r_min = np.minimum(r0, r1)
        dr = (r1 - r0) / np.maximum(sweep, 1e-300)
        r_eff = np.sqrt(dr * dr + r_min * r_min)
        v_axes = np.minimum(limits.velocity[i], limits.velocity[j])
        a_axes = np.minimum(limits.acceleration[i], limits.acceleration[j])
        v_planar = np.minimum(np.sqrt(_NORMAL * a_axes * r_eff), v_axes)
        spiral = np.hypot(r_min * sweep, r1 - r0)
        axis_len = np.abs(delta[k, n])
        total = np.hypot(spiral, axis_len)
        dk = np.where(d[k] < MIN_DISPLACEMENT, 0.0, d[k])
        t_motion = np.max(dk / limits.velocity, axis=1)
        tt_motion = np.max(dk / limits.acceleration, axis=1)
        v_arc = total / np.maximum(t_motion, spiral / v_planar)
        a_arc = total / np.maximum(tt_motion, spiral / a_axes)
        # The planner: a speed the radius cannot carry is cut, and the tangential share of
        # the acceleration is what the normal acceleration at that speed leaves.
        a_n = v_arc**2 / np.maximum(r_eff, 1e-300)
        cut = a_n > _NORMAL * a_arc
        v_arc = np.where(cut, np.sqrt(_NORMAL * a_arc * r_eff), v_arc)
        ratio[k] = np.where(cut, _TANGENTIAL, np.sqrt(np.clip(1.0 - (a_n / a_arc) ** 2, 0.0, 1.0)))
        length[k], v_max[k], a_max[k] = total, v_arc, a_arc
    requested = np.where(cartesian | is_arc, feed_linear, feed_angular) / 60.0
    speed = np.where(rapid, v_max, np.minimum(requested, v_max))
    accel = a_max * ratio
    with np.errstate(invalid="ignore", divide="ignore"):
        ramp = speed * speed / accel
        duration = np.where(
            length >= ramp, length / speed + speed / accel, 2.0 * np.sqrt(length / accel)
        )
    duration = np.where(length > 0.0, duration, 0.0)
    return Profile(length, speed, accel, duration, v_max)
