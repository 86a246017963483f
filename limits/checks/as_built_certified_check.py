"""The certified check of a head as built: accept exactly the readings of proven cubes.

Its certificate (:mod:`powerhead.limits.certificate.as_built_proof`) cuts the legs' readings
into cubes and proves, cube by cube, that every reading of a cube it keeps has a pose of the
head as built that meets every limit (a Krawczyk enclosure of the pose the Newton FK solves at
the cube's centre, and bounds of every margin over it). A reading outside every kept cube is
rejected, NaN too. What it gives up (its false rejects) is a band of about one cube of the last
level along the boundary.

The certificate (:class:`AsBuiltCertificate`, the cubes and their lookup) is proven by
:func:`~powerhead.limits.certificate.as_built_proof.prove_as_built` and kept in the user cache
by :mod:`powerhead.limits.stores.as_built_check_store`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.check import CheckResult, Judgement
from powerhead.robot.as_built import AsBuiltHead
from powerhead.types import FloatArray


@dataclass(frozen=True)
class AsBuiltCertificate:
    """The proven cubes of a head as built's readings.

    Attributes:
        lo: (3,) the readings' box's low corner, per leg, m.
        size: the box's edge, m (the same for the three legs: the stroke).
        n0: cubes per axis at level 0.
        inside: per level, the sorted keys of its cubes proven inside.
        cells: cubes decided, per level.
        open_fraction: the fraction of the box's volume still open at the end (rejected).
        seconds: the proof's wall time, s.
    """

    lo: FloatArray
    size: float
    n0: int
    inside: tuple[NDArray[np.int64], ...]
    cells: tuple[int, ...]
    open_fraction: float
    seconds: float

    @property
    def levels(self) -> int:
        """The levels of cubes (level 0 included)."""
        return len(self.inside)

    @property
    def finest_mm(self) -> float:
        """The last level's cube edge, mm."""
        return 1e3 * self.size / (self.n0 * 2 ** (self.levels - 1))

    def accepts(self, readings: ArrayLike) -> NDArray[np.bool_]:
        """(N,) whether each reading (N, 3), m, lies in a cube proven inside (NaN: no)."""
        rho = np.atleast_2d(np.asarray(readings, dtype=float))
        u = (rho - self.lo[None, :]) / self.size  # in [0, 1] inside the box
        ok = np.all((u >= 0.0) & (u <= 1.0), axis=1)  # NaN is not
        out = np.zeros(rho.shape[0], dtype=bool)
        u = np.where(ok[:, None], u, 0.0)
        for level, keys in enumerate(self.inside):
            if keys.size == 0:
                continue
            n = self.n0 << level
            idx = np.minimum((u * n).astype(np.int64), n - 1)
            key = idx[:, 0] + n * (idx[:, 1] + n * idx[:, 2])
            pos = np.minimum(np.searchsorted(keys, key), keys.size - 1)
            out |= keys[pos] == key
        return out & ok


@dataclass(frozen=True)
class AsBuiltCertifiedCheck:
    """The certified check (readings in, m) of a head as built over ``box``."""

    head: AsBuiltHead
    certificate: AsBuiltCertificate
    box: OperatingBox = field(default_factory=OperatingBox)
    name: str = "certified"

    def describe(self) -> str:
        """What the check protects, and how it is proven."""
        c = self.certificate
        return (
            f"{self.box.describe()} of the head as built, proven over cubes of readings "
            f"(finest {c.finest_mm:.3g} mm; {100 * c.open_fraction:.3g} % of the readings' box "
            "left open, rejected)"
        )

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) whether each reading triple (N, 3), m, lies in a proven cube."""
        return self.certificate.accepts(q)

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One reading triple's decision (no margins: the check is its cubes)."""
        return CheckResult(bool(self.inside([[q1, q2, q3]])[0]), True)

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate`` of the sample and of ``rows``: judged, the decision, no margin (NaN)."""
        q = np.asarray(rows, dtype=float).reshape(-1, 3)
        inside = self.inside(q)
        summary = (np.ones(q.shape[0], dtype=bool), inside, np.full(q.shape[0], np.nan))
        return Judgement(self.evaluate(q1, q2, q3), summary, None)
