"""The exact check of a head as built: its own forward kinematics, then every Table 1 margin.

The same decision as :class:`~powerhead.limits.checks.exact_check.ExactCheck`, on the geometry
of :mod:`powerhead.robot.as_built`: the legs' readings ρ (what the controller measures) give the
lengths ρ + leg_offset, the as-built forward kinematics
(:func:`~powerhead.kinematics.as_built_model.forward_pose`) the pose, and
:func:`~powerhead.constraints.margins.margins_of` the 22 margins, with the operating box's
three. A sample is inside only when the forward kinematics converged in the working mode
(θ < 75°) and every margin is >= 0; NaN or infinite readings are outside.

``margins`` is the numpy reference; ``inside``, ``evaluate`` and ``compiled_margins`` run the
compiled kernel (:mod:`powerhead.limits.checks.as_built_kernel`, the source of the C export),
which the tests hold to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.kinematics.as_built_model import forward_pose, solution_of
from powerhead.kinematics.inverse import InverseSolution
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.check import CheckResult, Judgement
from powerhead.limits.checks.exact_check import (
    EXACT_NAMES,
    EXACT_UNIT_OF,
    WORKING_MODE_THETA_MAX,
    ExactMargins,
    chunked_margins,
)
from powerhead.margin_rule import smallest_rows
from powerhead.robot.as_built import AsBuiltHead
from powerhead.types import FloatArray


@dataclass(frozen=True)
class AsBuiltExactCheck:
    """The exact check (readings in, see the module docstring) of a head as built."""

    head: AsBuiltHead
    box: OperatingBox = field(default_factory=OperatingBox)
    name: str = "exact"

    def margins(self, readings: ArrayLike) -> ExactMargins:
        """Margins and decision of readings (N, 3), m; NaN rows where the FK failed."""

        def solve(rho: FloatArray) -> tuple[InverseSolution, NDArray[np.bool_]]:
            pose = forward_pose(self.head, rho)
            sol = solution_of(self.head, pose)
            return sol, pose.converged & (sol.theta < WORKING_MODE_THETA_MAX)

        return chunked_margins(self.head.head, self.box, readings, solve)

    @cached_property
    def _params(self) -> FloatArray:
        from powerhead.limits.checks.as_built_kernel import as_built_params

        return as_built_params(self.head, self.box, float(WORKING_MODE_THETA_MAX))

    def compiled_margins(self, q: ArrayLike) -> tuple[NDArray[np.bool_], FloatArray]:
        """(inside (N,), margins (25, N), NaN where the FK failed) of readings (N, 3), m, by
        the compiled kernel on both cores."""
        from powerhead.limits.checks.as_built_kernel import ab_exact_batch

        rho = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        inside = np.empty(rho.shape[0], dtype=np.bool_)
        values = np.empty((len(EXACT_NAMES), rho.shape[0]))
        ab_exact_batch(self._params, rho, inside, values)
        return inside, values

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for readings ``q`` (N, 3), m, by the compiled kernel."""
        return self.compiled_margins(q)[0]

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One sample's decision, its 25 margins (m or rad) and its pose (the numpy
        reference, whose decisions the kernel's equal)."""
        m = self.margins([[q1, q2, q3]])
        if not m.converged[0]:
            return CheckResult(False, False)
        pose = {
            "z_platform": float(m.z_platform[0]),
            "theta": float(m.theta[0]),
            "psi": float(m.psi[0]),
        }
        return CheckResult(bool(m.inside[0]), True, m.at(0), EXACT_UNIT_OF, pose)

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate`` of the sample and the summary of ``rows`` (no direction bits)."""
        q = np.asarray(rows, dtype=float).reshape(-1, 3)
        m = self.margins(q)
        _, small = smallest_rows(m.values) if q.shape[0] else (None, np.empty(0))
        return Judgement(self.evaluate(q1, q2, q3), (m.converged, m.inside, small), None)
