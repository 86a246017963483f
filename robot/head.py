"""The description of one 1T2R (3-RPS) power head: geometry, Table 1 limits, collision sizes.

All lengths are in metres and all angles in radians. A :class:`Head` is a frozen value,
validated once when it is made; every other part of powerhead takes one as its first argument.

Frames (see ``docs/conventions.md``): the static frame O-xyz sits at the centre of B1B2B3 and
its z axis points from the static platform towards the moving platform and the tool.
B_i = b [cos φ_i, sin φ_i, 0] and, in the moving frame, A_i0 = a [cos φ_i, sin φ_i, 0] with
φ_i = 2π(i−1)/3 − π/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from powerhead.exceptions import HeadDescriptionError
from powerhead.robot.bodies import CollisionSizes, check_clearance
from powerhead.robot.values import check_finite, check_positive

#: Structural angles φ_i = 2π(i−1)/3 − π/2 of the paper (Eq. 4), in rad.
PAPER_PHI: tuple[float, float, float] = (
    -math.pi / 2.0,
    2.0 * math.pi / 3.0 - math.pi / 2.0,
    4.0 * math.pi / 3.0 - math.pi / 2.0,
)


def _check_angle(key: str, value: float, low: float, high: float) -> None:
    check_finite(key, value)
    if not low <= value <= high:
        raise HeadDescriptionError(
            key,
            value,
            f"must lie in [{math.degrees(low):g}, {math.degrees(high):g}] deg "
            f"(got {math.degrees(value):g} deg)",
        )


@dataclass(frozen=True)
class Limits:
    """The constraints of Table 1.

    Attributes:
        q_min, q_max: stroke of each active prismatic joint, in m.
        theta_i_min, theta_i_max: range of each revolute joint angle θ_i, in rad; θ_i is the
            leg's angle from ez in its radial plane, positive outward.
        alpha_max: largest |α_i| of each spherical joint (tilt towards the platform tangent), rad.
        beta_max: largest |β_i| of each spherical joint (tilt towards the platform radius), rad.
        delta_min: smallest allowed distance δ_i between the spindle axis and leg i's axis, m.
        z_tool_max: largest z of the tool point (the table), in m.
    """

    q_min: float = 0.4
    q_max: float = 0.915
    theta_i_min: float = math.radians(-12.0)
    theta_i_max: float = math.radians(3.0)
    alpha_max: float = math.radians(45.0)
    beta_max: float = math.radians(90.0)
    delta_min: float = 0.15
    z_tool_max: float = 1.250

    def __post_init__(self) -> None:
        check_positive("limits.q_min", self.q_min)
        check_positive("limits.q_max", self.q_max)
        if self.q_min >= self.q_max:
            raise HeadDescriptionError(
                "limits.q_min", self.q_min, f"must be below limits.q_max = {self.q_max!r} m"
            )
        half = math.pi / 2.0
        _check_angle("limits.theta_i_min", self.theta_i_min, -half, half)
        _check_angle("limits.theta_i_max", self.theta_i_max, -half, half)
        if self.theta_i_min >= self.theta_i_max:
            raise HeadDescriptionError(
                "limits.theta_i_min",
                self.theta_i_min,
                f"must be below limits.theta_i_max = {self.theta_i_max!r} rad",
            )
        _check_angle("limits.alpha_max", self.alpha_max, 1e-9, half)
        _check_angle("limits.beta_max", self.beta_max, 1e-9, half)
        check_finite("limits.delta_min", self.delta_min)
        if self.delta_min < 0.0:
            raise HeadDescriptionError("limits.delta_min", self.delta_min, "must be >= 0 m")
        check_positive("limits.z_tool_max", self.z_tool_max)


@dataclass(frozen=True)
class Head:
    """One 1T2R power head.

    Attributes:
        a: circumradius of the moving platform A1A2A3, in m.
        b: circumradius of the static platform B1B2B3, in m.
        e: distance from the moving-platform centre O' to the tool point P along w, in m.
        l: length of the spindle behind O': its back end is S = O' − l·w (Eq. 10), in m.
        phi: structural angles φ_i, in rad (only the paper's arrangement is supported).
        limits: the Table 1 limits.
        collision: sizes of the collision and visual bodies.
        name: a label for files and plots.
    """

    a: float = 0.25
    b: float = 0.25
    e: float = 0.4835
    l: float = 0.10  # noqa: E741 - the paper's name
    phi: tuple[float, float, float] = PAPER_PHI
    limits: Limits = field(default_factory=Limits)
    collision: CollisionSizes = field(default_factory=CollisionSizes)
    name: str = "paper"

    def __post_init__(self) -> None:
        for key in ("a", "b", "e", "l"):
            check_positive(f"geometry.{key}", getattr(self, key))
        if not isinstance(self.name, str) or not self.name.strip():
            raise HeadDescriptionError("name", self.name, "must be a non-empty string")
        if not self.name.isprintable() or len(self.name) > 200:
            raise HeadDescriptionError(
                "name",
                self.name,
                "must be printable text (no control characters), at most 200 long",
            )
        if len(self.phi) != 3:
            raise HeadDescriptionError("geometry.phi", self.phi, "must hold three angles")
        for i, (got, want) in enumerate(zip(self.phi, PAPER_PHI, strict=True)):
            check_finite(f"geometry.phi[{i}]", got)
            if abs(got - want) > 1e-12:
                raise HeadDescriptionError(
                    "geometry.phi",
                    tuple(round(math.degrees(p), 9) for p in self.phi),
                    "must be the paper's symmetric arrangement (-90, 30, 150) deg: the closed-form "
                    "parasitic motion of Eq. (6) holds only for it",
                )
        if not isinstance(self.limits, Limits):
            raise HeadDescriptionError("limits", self.limits, "must be a Limits")
        if not isinstance(self.collision, CollisionSizes):
            raise HeadDescriptionError("collision", self.collision, "must be a CollisionSizes")
        check_clearance(self)

    def kinematics(self) -> tuple[float, float, float, float, tuple[float, ...], Limits]:
        """The geometry and Table 1 limits: everything the kinematics and the limit checks
        depend on (the name and the bodies' sizes aside)."""
        return (self.a, self.b, self.e, self.l, self.phi, self.limits)

    def same_kinematics(self, other: Head) -> bool:
        """Whether ``other`` has this head's :meth:`kinematics`."""
        return self.kinematics() == other.kinematics()


def paper_head() -> Head:
    """The head of the paper: a = b = 0.25 m, e = 0.4835 m, l = 0.10 m and Table 1.

    a and b come from Table 3 (Q'_max(9°) = √3·a·sin 9°), e from Section 5's experiment
    (z_tool = 1.1687 m at z_platform = 0.75 m, θ = 30°); l is an assumption (docs/conventions.md).
    """
    return Head()
