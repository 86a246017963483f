"""The solid bodies of a head: their shapes and places, their masses, and their clearance.

Every body is a solid cylinder along its link's z axis (lengths in m, mass in kg, inertia in
kg·m², about the body's centre, in the link's axes):

- ``static_platform``: radius b + r_cyl, thickness t, *behind* the joint plane of the B_i: from
  z = −c − t to z = −c, with c = :func:`plate_offset` (the revolute joints hang under it);
- ``moving_platform``: radius a + r_rod, thickness t, *in front of* the joint plane of the A_i:
  from c to c + t along w (the spherical joints sit on brackets under it);
- ``leg{i}_cylinder``: from B_i forward along the leg, ``leg_cylinder_length``;
- ``leg{i}_rod``: from A_i back along the leg, ``leg_rod_length``;
- ``spindle``: from its back end S = O' − l·w to the tool point P = O' + e·w, ``spindle_radius``.

:func:`check_clearance` proves that no two bodies that no joint connects meet in any pose that
keeps Table 1 (the proof is in its docstring); :class:`~powerhead.robot.head.Head` runs it, so a
head description whose bodies could collide is refused with the size that breaks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Protocol

from powerhead.exceptions import HeadDescriptionError
from powerhead.robot.values import check_positive

#: Gap between a plate and the joint plane beyond the legs' largest radius, in m: a leg body at
#: 90° to the plate still clears it by this much.
PLATE_CLEARANCE = 0.005
#: Density of every body when the head file gives none, in kg/m³ (steel).
STEEL_DENSITY = 7850.0
#: Token mass (kg) and inertia (kg·m²) of the two links inside leg 1's spherical joint S_1
#: (three revolute joints in a row): a ball joint has no such bodies, simulators need mass > 0.
TOKEN_MASS = 1e-3
TOKEN_INERTIA = 1e-6


@dataclass(frozen=True)
class CollisionSizes:
    """Sizes of the solid bodies drawn, collided and simulated (placed by this module).

    Attributes:
        spindle_radius: radius of the spindle body, from S = O' − l·w to the tool point P.
        leg_rod_radius: radius of each leg's moving rod (towards A_i).
        leg_cylinder_radius: radius of each leg's cylinder (housing, from B_i).
        leg_cylinder_length: length of each leg's cylinder from B_i along the leg.
        leg_rod_length: length of each leg's rod, back from A_i along the leg.
        platform_thickness: thickness of the static and moving platform plates.
        density: density of every body, in kg/m³ (default steel); it sets the URDF's and the
            MJCF's inertials.

    Lengths and radii are in m. :class:`~powerhead.robot.head.Head` checks that no two bodies that no joint connects
    can meet in a pose that keeps Table 1 (:func:`check_clearance`).
    """

    spindle_radius: float = 0.06
    leg_rod_radius: float = 0.025
    leg_cylinder_radius: float = 0.045
    leg_cylinder_length: float = 0.38
    leg_rod_length: float = 0.40
    platform_thickness: float = 0.03
    density: float = STEEL_DENSITY

    def __post_init__(self) -> None:
        for f in fields(self):
            what = "density > 0 kg/m³" if f.name == "density" else "length > 0 m"
            check_positive(f"collision.{f.name}", getattr(self, f.name), what)


class LimitsLike(Protocol):
    """The Table 1 rows the clearance depends on (:class:`~powerhead.robot.head.Limits`)."""

    @property
    def q_min(self) -> float: ...
    @property
    def q_max(self) -> float: ...
    @property
    def theta_i_min(self) -> float: ...
    @property
    def theta_i_max(self) -> float: ...
    @property
    def delta_min(self) -> float: ...


class HeadLike(Protocol):
    """What the bodies depend on (:class:`~powerhead.robot.head.Head`)."""

    @property
    def a(self) -> float: ...
    @property
    def b(self) -> float: ...
    @property
    def e(self) -> float: ...
    @property
    def l(self) -> float: ...  # noqa: E743 - the paper's name
    @property
    def limits(self) -> LimitsLike: ...
    @property
    def collision(self) -> CollisionSizes: ...


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder along its link's z axis.

    Attributes:
        radius, length: in m.
        z_center: the centre's z in the link frame, in m.
    """

    radius: float
    length: float
    z_center: float

    def mass(self, density: float) -> float:
        """Mass in kg at ``density`` kg/m³."""
        return density * math.pi * self.radius**2 * self.length

    def inertia(self, density: float) -> tuple[float, float, float]:
        """Principal moments (Ixx, Iyy, Izz) about the centre, in kg·m², at ``density``."""
        m = self.mass(density)
        side = m * (3.0 * self.radius**2 + self.length**2) / 12.0
        return side, side, 0.5 * m * self.radius**2


def plate_offset(col: CollisionSizes) -> float:
    """Distance from each joint plane to its plate's near face, in m: the legs' largest radius
    plus :data:`PLATE_CLEARANCE`."""
    return max(col.leg_cylinder_radius, col.leg_rod_radius) + PLATE_CLEARANCE


def static_plate(head: HeadLike) -> Cylinder:
    """The static platform's body in the ``static_platform`` frame."""
    col = head.collision
    t = col.platform_thickness
    return Cylinder(head.b + col.leg_cylinder_radius, t, -(plate_offset(col) + 0.5 * t))


def moving_plate(head: HeadLike) -> Cylinder:
    """The moving platform's body in the ``moving_platform`` frame (z along w)."""
    col = head.collision
    t = col.platform_thickness
    return Cylinder(head.a + col.leg_rod_radius, t, plate_offset(col) + 0.5 * t)


def leg_cylinder(head: HeadLike) -> Cylinder:
    """A leg's cylinder in the ``leg{i}_cylinder`` frame (origin B_i, z along the leg)."""
    col = head.collision
    return Cylinder(col.leg_cylinder_radius, col.leg_cylinder_length, 0.5 * col.leg_cylinder_length)


def leg_rod(head: HeadLike) -> Cylinder:
    """A leg's rod in the ``leg{i}_rod`` frame (origin A_i, z along the leg)."""
    col = head.collision
    return Cylinder(col.leg_rod_radius, col.leg_rod_length, -0.5 * col.leg_rod_length)


def spindle(head: HeadLike) -> Cylinder:
    """The spindle in the ``spindle`` frame (origin S, z along w)."""
    return Cylinder(head.collision.spindle_radius, head.e + head.l, 0.5 * (head.e + head.l))


@dataclass(frozen=True)
class HomeState:
    """The start state: every leg at the same length q, the platform level (R = I).

    Attributes:
        q: each leg's length, in m.
        theta: each revolute angle θ_i, in rad (sin θ = (a − b)/q).
        z_platform: the height of O' over the base, in m.
    """

    q: float
    theta: float
    z_platform: float


def home_state(head: HeadLike) -> HomeState:
    """The level pose nearest to mid-stroke whose θ_i is within Table 1's range.

    Raises:
        HeadDescriptionError: no leg length in [q_min, q_max] levels the platform within
            [θ_i_min, θ_i_max].
    """
    lim = head.limits
    offset = head.a - head.b
    # sin θ = offset / q: |θ| falls as q grows, so the feasible lengths form one interval.
    lo, hi = lim.q_min, lim.q_max
    s_lo, s_hi = math.sin(lim.theta_i_min), math.sin(lim.theta_i_max)
    if offset > 0.0:
        lo = max(lo, offset / s_hi) if s_hi > 0.0 else math.inf
    elif offset < 0.0:
        lo = max(lo, offset / s_lo) if s_lo < 0.0 else math.inf
    elif not s_lo <= 0.0 <= s_hi:
        lo = math.inf
    if lo > hi:
        raise HeadDescriptionError(
            "limits.theta_i_min",
            lim.theta_i_min,
            "leaves no level pose: with a − b = "
            f"{offset!r} m no leg length in [{lim.q_min!r}, {lim.q_max!r}] m keeps θ_i in range",
        )
    q = min(max(0.5 * (lim.q_min + lim.q_max), lo), hi)
    theta = math.asin(offset / q)
    return HomeState(q=q, theta=theta, z_platform=q * math.cos(theta))


def check_clearance(head: HeadLike) -> None:
    """HeadDescriptionError unless no two bodies that no joint connects, legs against legs aside
    (:func:`legs_apart`), can meet in a pose that keeps Table 1.

    Pairs a joint connects (base–cylinder by R_i, cylinder–rod by P_i, rod–platform by S_i) are
    left out. With u_i the leg direction, w the platform normal and s ≥ 0 the distance along a
    leg back from A_i or forward from B_i:

    1. Cylinder and rod stay between B_i and A_i: ``leg_cylinder_length`` and ``leg_rod_length``
       are at most q_min.
    2. Legs and moving plate: cos ∠(u_i, w) = cos α_i·cos β_i ≥ 0 (|α_i|, |β_i| ≤ 90°), so a
       leg body point A_i − s·u_i + r·n (n ⊥ u_i, r ≤ r_leg) lies at most r_leg in front of the
       A-plane; the plate starts c = r_leg + clearance in front of it.
    3. Legs and static plate: likewise, |θ_i| < 90° keeps every leg body at most r_leg behind
       the B-plane, and the plate starts c behind it.
    4. Spindle and legs: their axes are δ_i ≥ δ_min apart, so δ_min > r_spindle + r_leg.
    5. Spindle and plates against the static plate: every A_i is q_i·cos θ_i ≥ z_min =
       q_min·cos(max|θ_i|) in front of the base, so O' is too; in the working mode the tool
       tilts less than 90° (w_z > 0), so the spindle reaches no lower than
       z_min − l − r_spindle and the moving plate no lower than z_min − (a + r_rod); both must
       stay above −c.
    """
    col, lim = head.collision, head.limits
    r_leg = max(col.leg_cylinder_radius, col.leg_rod_radius)
    for key, length in (
        ("leg_cylinder_length", col.leg_cylinder_length),
        ("leg_rod_length", col.leg_rod_length),
    ):
        if length > lim.q_min:
            raise HeadDescriptionError(
                f"collision.{key}",
                length,
                f"must be <= limits.q_min = {lim.q_min!r} m (the leg's bodies stay between "
                "B_i and A_i at the shortest stroke)",
            )
    reach = col.spindle_radius + r_leg
    if not lim.delta_min > reach:
        raise HeadDescriptionError(
            "collision.spindle_radius",
            col.spindle_radius,
            f"plus the leg radius {r_leg!r} m must be < limits.delta_min = {lim.delta_min!r} m "
            "(δ_min keeps the spindle's axis that far from each leg's axis)",
        )
    theta_abs = max(abs(lim.theta_i_min), abs(lim.theta_i_max))
    z_min = lim.q_min * math.cos(theta_abs)
    floor = -plate_offset(col)
    lowest_spindle = z_min - head.l - col.spindle_radius
    if not lowest_spindle > floor:
        raise HeadDescriptionError(
            "geometry.l",
            head.l,
            f"lets the spindle reach the static plate: its back end can come down to "
            f"{lowest_spindle!r} m, the plate's face is at {floor!r} m "
            f"(q_min·cos θ = {z_min!r} m)",
        )
    lowest_plate = z_min - (head.a + col.leg_rod_radius)
    if not lowest_plate > floor:
        raise HeadDescriptionError(
            "limits.q_min",
            lim.q_min,
            f"lets the moving plate reach the static plate: its rim can come down to "
            f"{lowest_plate!r} m, the static plate's face is at {floor!r} m",
        )


def legs_apart(head: HeadLike) -> float | None:
    """A lower bound, in m, on the gap between two legs' bodies over the poses that keep
    Table 1, or None when the sizes alone cannot bound it.

    Take X on leg i's axis a distance σ_i back from A_i, and Y on leg j's axis σ_j back from
    A_j. Two bounds hold at once:

    - the platform is rigid, |A_i − A_j| = a·√3, so |X − Y| ≥ a·√3 − (σ_i + σ_j);
    - each axis stays in its own radial half-plane, the two 120° apart, so with r the radial
      coordinates |X − Y|² ≥ r_X² + r_Y² + r_X·r_Y ≥ ¾·(r_X + r_Y)²; along leg i
      r = b + z·tan θ_i with z the height, tan θ_i ≥ −T (T = tan |θ_i_min| when θ_i_min < 0,
      else 0) and z_X ≤ q_max − σ_i·cos θ_m (cos θ_m the smallest cos θ_i), so
      r_X ≥ ρ_0 + T·cos θ_m·σ_i with ρ_0 = b − T·q_max.

    The first falls and the second rises with S = σ_i + σ_j, so the gap between the axes is
    at least their value where they cross, and the bodies' gap that less 2·r_leg.
    """
    col, lim = head.collision, head.limits
    r_leg = max(col.leg_cylinder_radius, col.leg_rod_radius)
    t = math.tan(-lim.theta_i_min) if lim.theta_i_min < 0.0 else 0.0
    cos_m = min(math.cos(lim.theta_i_min), math.cos(lim.theta_i_max))
    rho0 = head.b - t * lim.q_max
    top = math.sqrt(3.0) * head.a
    # a√3 − S = (√3/2)·(2ρ_0 + T·cos θ_m·S)
    crossing = (top - math.sqrt(3.0) * rho0) / (1.0 + 0.5 * math.sqrt(3.0) * t * cos_m)
    axes = top - max(0.0, crossing)
    gap = axes - 2.0 * r_leg
    return gap if gap > 0.0 else None
