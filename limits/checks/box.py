"""The operating box a user protects: a z_platform range and a largest nutation θ."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.exceptions import InputError
from powerhead.types import FloatArray, Unit

#: The smallest θ_max (rad) and z span (m) of a box: below them the box is degenerate.
MIN_THETA = math.radians(0.1)
MIN_SPAN = 1e-4
#: Names of the box's three margins: z_platform above z_min, below z_max, θ below θ_max.
BOX_NAMES = ("box_z_min", "box_z_max", "box_theta_max")
#: The units of the box's margins.
BOX_UNITS: dict[str, Unit] = {"box_z_min": "m", "box_z_max": "m", "box_theta_max": "rad"}


@dataclass(frozen=True)
class OperatingBox:
    """z_platform ∈ [z_min, z_max] (m) and θ ≤ theta_max (rad); None means unbounded.

    The whole Table 1 workspace is ``OperatingBox()``. The paper's box is
    :data:`PAPER_BOX`: z_platform 0.624 to 0.754 m and θ ≤ 39°.
    """

    z_min: float | None = None
    z_max: float | None = None
    theta_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("z_min", "z_max", "theta_max"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise InputError(name, value, "must be finite")
        if (self.z_min is None) != (self.z_max is None):
            raise InputError("z_platform range", (self.z_min, self.z_max), "give both ends")
        if self.z_min is not None and self.z_max is not None and not 0.0 < self.z_min < self.z_max:
            raise InputError(
                "z_platform range", (self.z_min, self.z_max), "must satisfy 0 < A < B (m)"
            )
        if self.theta_max is not None and not MIN_THETA <= self.theta_max < math.pi / 2:
            raise InputError(
                "theta_max",
                f"{math.degrees(self.theta_max):g} deg",
                f"must lie in [{math.degrees(MIN_THETA):g}, 90) deg",
            )
        if self.z_min is not None and self.z_max is not None and self.z_max - self.z_min < MIN_SPAN:
            raise InputError(
                "z_platform range", (self.z_min, self.z_max), f"must span at least {MIN_SPAN} m"
            )

    def margins(self, z_platform: FloatArray, theta: FloatArray) -> FloatArray:
        """(3, N) margins of poses against the box, rows :data:`BOX_NAMES` (m, m, rad); +inf
        where the box is unbounded."""
        z = np.asarray(z_platform, dtype=float)
        inf = np.full(z.shape, np.inf)
        return np.stack(
            [
                z - self.z_min if self.z_min is not None else inf,
                self.z_max - z if self.z_max is not None else inf,
                self.theta_max - np.asarray(theta) if self.theta_max is not None else inf,
            ]
        )

    @property
    def is_whole_workspace(self) -> bool:
        return self.z_min is None and self.theta_max is None

    def describe(self) -> str:
        parts = []
        if self.z_min is not None:
            parts.append(f"z_platform {self.z_min:g}..{self.z_max:g} m")
        if self.theta_max is not None:
            parts.append(f"theta <= {math.degrees(self.theta_max):g} deg")
        return ", ".join(parts) if parts else "the whole Table 1 workspace"


PAPER_BOX = OperatingBox(0.624, 0.754, math.radians(39.0))
