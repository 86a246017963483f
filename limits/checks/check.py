"""The one interface of every limit check: legs in, a decision (and its margins) out.

A check judges the three measured leg lengths (q1, q2, q3), in m. Every check of powerhead (the
paper's Q/Q' check, the exact FK check, the certified closed form) and any check added later (a
C-backed one, a table-based one) has

- ``name``: a short name ("paper", "exact", "certified");
- ``inside(q)``: the vectorised decision of legs ``q`` (N, 3) → (N,) bool;
- ``evaluate(q1, q2, q3)``: one sample's :class:`CheckResult`, by the same arithmetic as
  ``inside`` (the guard runs it every servo cycle);
- ``judge(q1, q2, q3, rows, probe)``: ``evaluate`` of one sample and, for a few more samples
  ``rows`` (N, 3), whether the check could judge each, its decision and its smallest margin
  (the same numbers as ``evaluate`` gives), in one call: the guard's servo cycle. From a check
  that can, it also gives the directions back inside for probe steps of ``probe`` m (the exact
  check predicts them from its margins' gradients, and its rows start their FK from the
  sample's pose).

A check never answers inside when it does not know: NaN or inf legs, or a forward kinematics
that does not converge, are outside (and ``converged`` is False for the latter).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.constraints.margins import MARGIN_UNITS
from powerhead.exceptions import InternalError
from powerhead.limits.checks.box import BOX_UNITS
from powerhead.margin_rule import smallest_item
from powerhead.types import Unit as Unit

#: The leg-length checks by name, as the command line spells them.
METHODS = ("exact", "paper", "certified")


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
        """(name, value) of the smallest margin by the one rule
        (:mod:`powerhead.margin_rule`: a NaN margin, unknown, is the smallest of all), or None
        when there are none."""
        return smallest_item(self.margins) if self.margins else None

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


def margin_unit(name: str, *declared: Mapping[str, Unit]) -> Unit:
    """The unit of the margin ``name`` as its table declares it: the 22 Table 1 rows
    (:data:`~powerhead.constraints.margins.MARGIN_UNITS`), the box's
    (:data:`~powerhead.limits.checks.box.BOX_UNITS`), then the ``declared`` tables given (a
    check's or the NC check's own rows). InternalError for a name no table declares: a unit is
    never guessed from a name."""
    for table in (MARGIN_UNITS, BOX_UNITS, *declared):
        if name in table:
            return table[name]
    raise InternalError(f"the margin {name!r} has no declared unit")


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

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate(q1, q2, q3)``, the :data:`MarginSummary` of ``rows`` (what ``evaluate``
        says of each row, its margins reduced to the smallest, the first of the margins' order
        where they tie, NaN where there are none) and, when ``probe`` > 0 and the check predicts
        them, the direction bits (bit 2i: leg i+1 may lengthen by ``probe`` m,
        bit 2i+1: shorten), in one call where the check can."""
        ...


#: (judged, inside, smallest) arrays of the rows of :meth:`Check.judge`, (N,) each.
MarginSummary = tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]]


class Judgement(NamedTuple):
    """What :meth:`Check.judge` returns: the sample's result, the rows' summary, and the
    direction bits (None when the check does not predict them, or none were asked for)."""

    result: CheckResult
    summary: MarginSummary
    directions: int | None
