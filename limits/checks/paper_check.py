"""The paper's simplified check (Section 4), replicated faithfully.

Inside when the active limit Q_min ≤ q1 + q2 + q3 ≤ Q_max holds and the preventive limit
|q_i − q_j| ≤ Q'_max holds for every pair. That is all the paper's PLC program does; it says
nothing about each leg's stroke, the joint angles or the spindle-leg distance, and Q'_max is a
maximum over ψ, so at a favourable ψ it lets θ go past the box (see ``powerhead evaluate``).
A NaN leg is outside.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.check import CheckResult, Judgement, MarginSummary
from powerhead.limits.checks.check_kernels import paper_batch, paper_decide, paper_params
from powerhead.limits.checks.thresholds import (
    PAPER_THRESHOLDS,
    Thresholds,
    derive_thresholds,
    is_paper_head,
)
from powerhead.margin_table import MarginTable
from powerhead.robot.head import Head

#: The paper's three conditions, the rows of :meth:`PaperCheck.margins`.
PAPER_NAMES = ("Q_min", "Q_max", "Qp_max")


@dataclass(frozen=True)
class PaperCheck:
    """Q/Q' check with the given thresholds (m)."""

    thresholds: Thresholds
    box: OperatingBox = PAPER_BOX
    name: str = "paper"

    def describe(self) -> str:
        """What the check judges against: its thresholds' operating box."""
        return f"the Q/Q' thresholds of {self.box.describe()}"

    @classmethod
    def for_head(
        cls, head: Head, box: OperatingBox | None = None, thresholds: Thresholds | None = None
    ) -> PaperCheck:
        """The paper's published thresholds for the paper's head and box, unless others are
        given; derived thresholds for any other head or box. No box, or the whole workspace,
        means the paper's box: the paper check has no thresholds for a workspace without one."""
        if box is None or box.is_whole_workspace:
            box = PAPER_BOX
        if thresholds is not None:
            return cls(thresholds, box)
        if is_paper_head(head) and box == PAPER_BOX:
            return cls(PAPER_THRESHOLDS, box)
        return cls(derive_thresholds(head, box), box)

    @cached_property
    def params(self) -> np.ndarray:
        """The decision's table (Q_min, Q_max, Q'_max), m (:mod:`.check_kernels`)."""
        t = self.thresholds
        return paper_params(t.Q_min, t.Q_max, t.Qp_max)

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for legs ``q`` (N, 3) in m, by the compiled kernel on both cores."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        out = np.empty(q.shape[0], dtype=np.bool_)
        paper_batch(q, self.params, out)
        return out

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One sample's decision (the form a PLC runs: the kernel's own Python) and its three
        margins (m); NaN is outside."""
        inside = paper_decide.py_func(self.params, float(q1), float(q2), float(q3)) == 1
        with np.errstate(invalid="ignore"):
            table = self.margins([[q1, q2, q3]])
        return CheckResult(inside, True, table.at(0), table.unit_of())

    def _summary(self, q: ArrayLike) -> MarginSummary:
        """(judged, inside, smallest margin) of samples (N, 3): what ``evaluate`` says of each
        row (the smallest of Q_min, Q_max, Qp_max, the first kept where they tie)."""
        rows = np.atleast_2d(np.asarray(q, dtype=float))
        with np.errstate(invalid="ignore"):
            small = self.margins(rows).min()
        return np.ones(len(rows), dtype=np.bool_), self.inside(rows), small

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate(q1, q2, q3)`` and the summary of ``rows``; no predicted directions."""
        return Judgement(self.evaluate(q1, q2, q3), self._summary(rows), None)

    def margins(self, q: ArrayLike) -> MarginTable:
        """Signed margins of the paper's three conditions for legs q (N, 3): rows Q_min, Q_max,
        Qp_max, (3, N), m."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        t = self.thresholds
        total = q.sum(axis=1)
        diff = np.abs(q - np.roll(q, 1, axis=1)).max(axis=1)
        values = np.stack([total - t.Q_min, t.Q_max - total, t.Qp_max - diff])
        return MarginTable(values, PAPER_NAMES, ("m", "m", "m"))
