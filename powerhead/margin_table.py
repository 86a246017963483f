"""The one shape of margins: N samples' signed margins, one named row per margin, each row with
its declared unit.

Every producer of margins for many samples returns a :class:`MarginTable` (or a subclass that
fixes its rows: :class:`~powerhead.constraints.margins.Margins`, Table 1's 22 rows;
:class:`~powerhead.limits.checks.exact_check.ExactMargins`, those and the box's three), so a
consumer reads any check's margins the same way; one sample's margins are the mapping
:meth:`MarginTable.at` gives (as :class:`~powerhead.limits.checks.check.CheckResult` holds
them). The smallest margin is :mod:`powerhead.margin_rule`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from powerhead.exceptions import InternalError
from powerhead.margin_rule import smallest_rows
from powerhead.types import FloatArray, Unit


@dataclass(frozen=True)
class MarginTable:
    """Margins of N samples.

    Attributes:
        values: (R, N) margins, m or rad (≥ 0 inside; NaN unknown), rows in ``names`` order.
        names: the R row names.
        units: the R rows' units, in order.
    """

    values: FloatArray
    names: tuple[str, ...]
    units: tuple[Unit, ...]

    def __post_init__(self) -> None:
        rows = np.shape(self.values)[0] if np.ndim(self.values) == 2 else -1
        if not (rows == len(self.names) == len(self.units)):
            raise InternalError(
                "margin table", np.shape(self.values), f"must be ({len(self.names)}, N) with "
                f"one unit per row ({len(self.units)} given)",
            )  # fmt: skip

    def unit_of(self) -> dict[str, Unit]:
        """Each row's unit by name."""
        return dict(zip(self.names, self.units, strict=True))

    def smallest(self) -> tuple[NDArray[np.intp], FloatArray]:
        """(N,) row index and value of each sample's smallest margin (NaN first)."""
        return smallest_rows(self.values)

    def min(self) -> FloatArray:
        """(N,) the smallest margin of each sample (NaN where one is unknown)."""
        return self.smallest()[1]

    def binding_index(self) -> NDArray[np.intp]:
        """(N,) row index of each sample's smallest margin."""
        return self.smallest()[0]

    def binding(self) -> list[str]:
        """Name of each sample's smallest margin."""
        return [self.names[i] for i in self.binding_index()]

    def feasible(self) -> NDArray[np.bool_]:
        """(N,) True where every margin is ≥ 0; False where one is negative or unknown."""
        return np.all(self.values >= 0.0, axis=0)

    def as_dict(self) -> dict[str, FloatArray]:
        """Margins by name, (N,) each."""
        return {n: self.values[k] for k, n in enumerate(self.names)}

    def at(self, i: int) -> dict[str, float]:
        """Sample i's margins by name."""
        return {n: float(self.values[k, i]) for k, n in enumerate(self.names)}
