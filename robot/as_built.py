"""The head as built: where each of its joints really is, and each leg's encoder zero.

A drawing's head (:class:`~powerhead.robot.head.Head`) has three identical legs 120° apart. A
head on a machine does not: its joints sit tenths of a millimetre off, its revolute axes lean
by hundredths of a degree and each leg's encoder has its own zero. :class:`JointGeometry`
holds that geometry, in m and unit vectors, frames in the names:

- ``static_B`` (3, 3): the revolute joint centres B_i in the static frame O-xyz;
- ``static_n`` (3, 3): the revolute axes n_i (unit, static frame): leg i stays in the plane
  through B_i normal to n_i (on the drawing n_i is the tangent t_i);
- ``platform_A`` (3, 3): the spherical joint centres A_i in the moving platform's frame;
- ``leg_offset`` (3,): leg i's length is q_i = ρ_i + leg_offset_i for its encoder reading ρ_i;
- ``platform_P`` (3,): the tool point P in the platform frame (the drawing: (0, 0, e));
- ``platform_w`` (3,): the spindle axis (unit) in the platform frame (the drawing: ez).

The spindle's axis runs from its back end S = P − (e + l)·w to P, with the head's e and l;
O' = P − e·w is the point of the spindle axis the drawing calls the platform centre. The joint
angles of Table 1 are measured as on the drawing: θ_i in leg i's plane from the direction
z0_i = ez − (ez·n_i)·n_i (normalised), positive towards n_i × z0_i (outward); α_i and β_i against
the platform's axes at A_i that the drawing gives (radius r_i, tangent t_i and normal ez of the
platform frame, at φ_i). Table 1's stroke q_min..q_max bounds the lengths q_i, not the readings.

:class:`AsBuiltHead` pairs a head (its limits, bodies, e and l) with its joints. The drawing's
head is the special case :func:`drawing_joints`, and every solver of the as-built head gives
the closed forms' answers on it (tests, to 1e-12 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.exceptions import HeadDescriptionError
from powerhead.robot.head import Head
from powerhead.robot.values import check_finite
from powerhead.types import FloatArray

Vector = tuple[float, float, float]
Triple = tuple[Vector, Vector, Vector]

#: How far from 1 the length of a given unit vector may be.
UNIT_TOLERANCE = 1e-9
#: How far (m) a joint may sit from where the drawing puts it: beyond any build error, and
#: small enough that the drawing's pose is a start from which the solvers converge.
MAX_DEVIATION = 0.05
#: How far a unit vector (an axis) may lean from the drawing's, as the largest change of a
#: component (about 5.7°).
MAX_TURN = 0.1


def _vector(key: str, value: object) -> Vector:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise HeadDescriptionError(key, value, "must be three numbers [x, y, z]")
    x, y, z = (check_finite(f"{key}[{k}]", c) for k, c in enumerate(value))
    return (x, y, z)


def _unit(key: str, value: object) -> Vector:
    vec = _vector(key, value)
    norm = math.sqrt(sum(c * c for c in vec))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise HeadDescriptionError(
            key, list(vec), f"must be a unit vector (its length is {norm:.9g})"
        )
    return vec


def _triple(key: str, value: object, unit: bool = False) -> Triple:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise HeadDescriptionError(key, value, "must be three vectors, one per leg")
    make = _unit if unit else _vector
    a, b, c = (make(f"{key}[{i}]", v) for i, v in enumerate(value))
    return (a, b, c)


@dataclass(frozen=True)
class JointGeometry:
    """Where a head's joints are (see the module docstring); lengths in m, axes unit."""

    static_B: Triple
    static_n: Triple
    platform_A: Triple
    leg_offset: Vector = (0.0, 0.0, 0.0)
    platform_P: Vector = (0.0, 0.0, 0.4835)
    platform_w: Vector = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "static_B", _triple("joints.static_B", self.static_B))
        object.__setattr__(self, "static_n", _triple("joints.static_n", self.static_n, True))
        object.__setattr__(self, "platform_A", _triple("joints.platform_A", self.platform_A))
        object.__setattr__(self, "leg_offset", _vector("joints.leg_offset", self.leg_offset))
        object.__setattr__(self, "platform_P", _vector("joints.platform_P", self.platform_P))
        object.__setattr__(self, "platform_w", _unit("joints.platform_w", self.platform_w))

    def arrays(
        self,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """(B (3, 3), n (3, 3), A (3, 3), offset (3,), P (3,), w (3,)) as float arrays, rows
        per leg."""
        return (
            np.array(self.static_B, dtype=float),
            np.array(self.static_n, dtype=float),
            np.array(self.platform_A, dtype=float),
            np.array(self.leg_offset, dtype=float),
            np.array(self.platform_P, dtype=float),
            np.array(self.platform_w, dtype=float),
        )


def drawing_joints(head: Head) -> JointGeometry:
    """The joints where the drawing of ``head`` puts them: B_i = b·r_i, n_i = t_i, A_i = a·r_i,
    no leg offset, P = (0, 0, e), w = ez."""
    rows = [(math.cos(p), math.sin(p)) for p in head.phi]
    return JointGeometry(
        static_B=tuple((head.b * c, head.b * s, 0.0) for c, s in rows),  # type: ignore[arg-type]
        static_n=tuple((-s, c, 0.0) for c, s in rows),  # type: ignore[arg-type]
        platform_A=tuple((head.a * c, head.a * s, 0.0) for c, s in rows),  # type: ignore[arg-type]
        leg_offset=(0.0, 0.0, 0.0),
        platform_P=(0.0, 0.0, head.e),
        platform_w=(0.0, 0.0, 1.0),
    )


@dataclass(frozen=True)
class AsBuiltHead:
    """A head as built: ``head`` gives its Table 1 limits, bodies, e and l (and the drawing the
    solvers start from), ``joints`` where its joints really are."""

    head: Head
    joints: JointGeometry

    def __post_init__(self) -> None:
        if not isinstance(self.head, Head):
            raise HeadDescriptionError("head", self.head, "must be a Head")
        if not isinstance(self.joints, JointGeometry):
            raise HeadDescriptionError("joints", self.joints, "must be a JointGeometry")
        drawing = drawing_joints(self.head)
        got, want = self.joints.arrays(), drawing.arrays()
        names = ("static_B", "static_n", "platform_A", "leg_offset", "platform_P", "platform_w")
        for name, g, d in zip(names, got, want, strict=True):
            unit = name in ("static_n", "platform_w")
            limit, what = (MAX_TURN, "(unit vector)") if unit else (MAX_DEVIATION, "m")
            worst = float(np.abs(g - d).max())
            if worst > limit:
                raise HeadDescriptionError(
                    f"joints.{name}",
                    round(worst, 6),
                    f"is how far it lies from the drawing's (a = {self.head.a:g} m, "
                    f"b = {self.head.b:g} m, e = {self.head.e:g} m); an as-built head may differ "
                    f"from its drawing by at most {limit:g} {what}",
                )

    @property
    def name(self) -> str:
        """The head's name."""
        return self.head.name

    def is_drawing(self) -> bool:
        """Whether the joints are exactly where the drawing puts them."""
        return self.joints == drawing_joints(self.head)


def as_built(head: Head | AsBuiltHead) -> AsBuiltHead:
    """``head`` as an as-built head: a drawing's head with its joints where the drawing puts
    them."""
    if isinstance(head, AsBuiltHead):
        return head
    return AsBuiltHead(head, drawing_joints(head))


def drawing_of(head: Head | AsBuiltHead) -> Head:
    """The drawing's head: ``head`` itself, or a head as built's nominal one."""
    return head.head if isinstance(head, AsBuiltHead) else head


def built_only(head: Head | AsBuiltHead) -> AsBuiltHead | None:
    """The head as built, or None for a drawing (and for a head as built on the drawing's own
    joints, whose closed forms are the drawing's)."""
    if isinstance(head, AsBuiltHead) and not head.is_drawing():
        return head
    return None


def reading_stroke(head: Head | AsBuiltHead) -> tuple[float, float]:
    """The range (m) every leg's reading lies in when its length is within the stroke: the
    stroke itself on the drawing, less each leg's offset on a head as built (the widest over
    the legs; the exact check then tests each leg's own)."""
    lim = drawing_of(head).limits
    asb = built_only(head)
    if asb is None:
        return lim.q_min, lim.q_max
    off = asb.joints.arrays()[3]
    return lim.q_min - float(off.max()), lim.q_max - float(off.min())
