"""The one interface of every limit check: legs in, a decision (and its margins) out.

A check judges the three measured leg lengths (q1, q2, q3), in m. Every check of powerhead (the
paper's Q/Q' check, the exact FK check, the certified closed form) and any check added later (a
C-backed one, a table-based one) has

- ``name``: a short name ("paper", "exact", "certified");
- ``inside(q)``: the vectorised decision of legs ``q`` (N, 3) → (N,) bool;
- ``evaluate(q1, q2, q3)``: one sample's :class:`CheckResult`, by the same arithmetic as
  ``inside`` (the guard runs it every servo cycle).

A check never answers inside when it does not know: NaN or inf legs, or a forward kinematics
that does not converge, are outside (and ``converged`` is False for the latter).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Unit = Literal["m", "rad", "m/s", "m/s2"]


@dataclass(frozen=True)
class CheckResult:
    """The verdict on one sample.

    Attributes:
        inside: the decision; False whenever the check cannot judge.
        converged: False when the check needed a forward kinematics that did not converge (its
            margins are then empty); True for checks that need none.
        margins: each margin by name, >= 0 inside its limit, in SI units (see ``units``).
        units: the unit of each margin: "m" or "rad" (or "m/s", "m/s2" for speed rows).
        pose: the pose the check found, where it computes one (the exact check's FK):
            z_platform (m), theta and psi (rad); empty otherwise.
    """

    inside: bool
    converged: bool = True
    margins: Mapping[str, float] = field(default_factory=dict)
    units: Mapping[str, Unit] = field(default_factory=dict)
    pose: Mapping[str, float] = field(default_factory=dict)

    def smallest(self) -> tuple[str, float] | None:
        """(name, value) of the smallest margin, or None when there are none. A NaN margin is
        the smallest of all (it is unknown)."""
        if not self.margins:
            return None
        name = min(
            self.margins,
            key=lambda k: -math.inf if math.isnan(self.margins[k]) else self.margins[k],
        )
        return name, self.margins[name]

    def describe(self, name: str) -> str:
        """One margin for people: "delta1 = 12.345 mm" or "theta2_max = 1.234 deg"."""
        return f"{name} = {format_margin(self.margins[name], self.units.get(name, 'm'))}"


def format_margin(value: float, unit: Unit) -> str:
    """A margin in SI units as text for people: "-3.210 mm", "0.052 deg", "12.5 mm/s"."""
    if unit == "rad":
        return f"{math.degrees(value):.3f} deg"
    if unit == "m/s":
        return f"{1000.0 * value:.1f} mm/s"
    if unit == "m/s2":
        return f"{value:.3f} m/s2"
    return f"{1000.0 * value:.3f} mm"


def angle_unit(name: str) -> Unit:
    """The unit of a margin by its name: rad for joint-angle and tilt rows, m otherwise."""
    return "rad" if name.startswith(("theta", "alpha", "beta", "box_theta")) else "m"


@runtime_checkable
class Check(Protocol):
    """A limit check on leg lengths (see the module docstring)."""

    @property
    def name(self) -> str: ...

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for legs ``q`` (N, 3) in m."""
        ...

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """The verdict and margins of one sample (legs in m)."""
        ...
