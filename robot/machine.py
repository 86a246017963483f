"""The 5-axis machine around the head: an X/Y table under the 1T2R head.

The machine frame is the head frame turned 180° about x: X = x, Y = −y, Z = −z, so Z points up,
away from the table, and the frame is right-handed. Z = 0 is the plane z_tool = ``z_zero``. The
table carries the work frame, moving by (tx, ty); a program's tool point (X, Y, Z) in the work
frame sits at the head-frame point ((tx + X)/1000, (ty − Y)/1000, z_zero − Z/1000) in m, so the
table cancels the head's parasitic motion (Eq. 6). A and B are the paper's α and β of Eq. (2).
"""

from __future__ import annotations

from dataclasses import dataclass

from powerhead.exceptions import HeadDescriptionError
from powerhead.robot.values import check_finite


@dataclass(frozen=True)
class Machine:
    """Limits and set-up of the machine, in SI units (m, m/s, m/s²).

    Attributes:
        z_zero: the head-frame z_tool of the program's Z = 0 plane, m (default: the plane of the
            paper's experiment, 1.1687 m).
        tx_min, tx_max, ty_min, ty_max: the table's travel, m (default ±0.5 m, enough for the
            parasitic motion at the paper's tilts).
        leg_speed_max: the fastest a leg may move, m/s.
        leg_accel_max: the largest leg acceleration, m/s².
        leg_force_max: the largest push or pull of a leg's actuator, N (default 20 kN, an
            assumption: the paper gives none); the URDF's and MJCF's leg effort limit.
        rapid_feed: the table's fastest speed (its joints' MAX_VELOCITY), m/s; rapids run at
            the world axes' limits derived from it and the legs' (see
            :mod:`powerhead.limits.paths.axis_limits`).
    """

    z_zero: float = 1.1687
    tx_min: float = -0.5
    tx_max: float = 0.5
    ty_min: float = -0.5
    ty_max: float = 0.5
    leg_speed_max: float = 0.25
    leg_accel_max: float = 2.5
    leg_force_max: float = 20000.0
    rapid_feed: float = 10.0 / 60.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            check_finite(f"machine.{name}", getattr(self, name))
        for name in ("z_zero", "leg_speed_max", "leg_accel_max", "leg_force_max", "rapid_feed"):
            if not getattr(self, name) > 0:
                raise HeadDescriptionError(f"machine.{name}", getattr(self, name), "must be > 0")
        for axis in ("x", "y"):
            lo, hi = getattr(self, f"t{axis}_min"), getattr(self, f"t{axis}_max")
            if not lo < hi:
                raise HeadDescriptionError(
                    f"machine.t{axis}_min", lo, f"must be below machine.t{axis}_max = {hi!r} m"
                )
