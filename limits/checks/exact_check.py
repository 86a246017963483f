"""The exact check: forward kinematics of the measured legs, then every Table 1 margin.

This is the truth the cheap checks are judged by. A sample is inside only when the FK converged
in the working mode (θ < 75°) and every margin is >= 0 (and, when an operating box is set, the pose lies
in it). It never answers inside when it does not know: a NaN leg, a leg outside the stroke or
an FK that does not converge is outside.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.chunks import CHUNK
from powerhead.constraints.margins import MARGIN_NAMES, MARGIN_UNITS, margins_of
from powerhead.kinematics.fk_kernel import nutation_of_tilt
from powerhead.kinematics.forward import forward_kinematics_numpy
from powerhead.kinematics.inverse import InverseSolution
from powerhead.limits.checks.box import BOX_NAMES, BOX_UNITS, OperatingBox
from powerhead.limits.checks.check import CheckResult, Judgement
from powerhead.margin_table import MarginTable
from powerhead.robot.head import Head
from powerhead.types import FloatArray, Unit

#: The working mode the exact check accepts: θ below 75° (rad). The head's other assembly
#: with the same legs has its platform nearly flipped (θ > 80° for the paper's head).
WORKING_MODE_THETA_MAX = np.radians(75.0)


#: Names of the exact check's 25 margins, in row order, and their units.
EXACT_NAMES: tuple[str, ...] = (*MARGIN_NAMES, *BOX_NAMES)
EXACT_UNITS: tuple[Unit, ...] = (*MARGIN_UNITS.values(), *BOX_UNITS.values())


@dataclass(frozen=True)
class ExactMargins(MarginTable):
    """Margins of N samples by the numpy reference, a
    :class:`~powerhead.margin_table.MarginTable` of (25, N) rows :data:`EXACT_NAMES`, NaN
    where the FK failed, with the FK poses (z_platform [m], θ, ψ [rad], (N,) each)."""

    names: tuple[str, ...] = EXACT_NAMES
    units: tuple[Unit, ...] = EXACT_UNITS
    converged: NDArray[np.bool_] = field(kw_only=True)
    z_platform: FloatArray = field(kw_only=True)
    theta: FloatArray = field(kw_only=True)
    psi: FloatArray = field(kw_only=True)

    @property
    def inside(self) -> NDArray[np.bool_]:
        return self.converged & np.all(self.values >= 0.0, axis=0)

    def margins(self, i: int = 0) -> dict[str, float]:
        """Sample i's margins by name (:meth:`~powerhead.margin_table.MarginTable.at`)."""
        return self.at(i)


def chunked_margins(
    head: Head,
    box: OperatingBox,
    q: ArrayLike,
    solve: Callable[[FloatArray], tuple[InverseSolution, NDArray[np.bool_]]],
) -> ExactMargins:
    """The exact margins of legs (or readings) ``q`` (N, 3), m, :data:`~powerhead.chunks.CHUNK`
    rows at a time: ``solve`` gives the finite rows' poses and which of them stand (converged
    in the working mode); ``head``'s Table 1 limits and ``box`` give the margins. Rows that
    do not stand, and rows with a NaN or infinite value, are NaN and not converged."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    values = np.full((len(EXACT_NAMES), n), np.nan)
    conv = np.zeros(n, dtype=bool)
    z, th, ps = (np.full(n, np.nan) for _ in range(3))
    finite = np.isfinite(q).all(axis=1)
    for start in range(0, n, CHUNK):
        idx = np.flatnonzero(finite[start : start + CHUNK]) + start
        if idx.size == 0:
            continue
        sol, ok = solve(q[idx])
        rows = np.vstack([margins_of(head, sol).values, box.margins(sol.z_platform, sol.theta)])
        values[:, idx] = np.where(ok, rows, np.nan)
        conv[idx] = ok
        z[idx], th[idx], ps[idx] = sol.z_platform, sol.theta, sol.psi
    return ExactMargins(values, converged=conv, z_platform=z, theta=th, psi=ps)


@dataclass(frozen=True)
class ExactCheck:
    """FK + margins check of a head, optionally narrowed to an operating box.

    ``inside`` and ``evaluate`` run the compiled kernel (:mod:`.exact_kernel`); ``margins`` is
    the numpy reference (:func:`~powerhead.kinematics.forward.forward_kinematics_numpy` and
    :func:`~powerhead.constraints.margins.margins_of`) that the tests hold the kernel to.
    """

    head: Head
    box: OperatingBox = field(default_factory=OperatingBox)
    name: str = "exact"

    def margins(self, q: ArrayLike) -> ExactMargins:
        """Margins and decision of legs ``q`` (N, 3) in m by numpy, processed in chunks."""

        def solve(legs: FloatArray) -> tuple[InverseSolution, NDArray[np.bool_]]:
            fk = forward_kinematics_numpy(self.head, legs, theta_max=WORKING_MODE_THETA_MAX)
            return fk.inverse(self.head), fk.converged

        return chunked_margins(self.head, self.box, q, solve)

    @cached_property
    def _params(self) -> FloatArray:
        from powerhead.limits.checks.exact_kernel import kernel_params

        return kernel_params(self.head, self.box, float(WORKING_MODE_THETA_MAX))

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for legs ``q`` (N, 3) in m, by the compiled kernel on both cores."""
        from powerhead.limits.checks.exact_kernel import exact_batch

        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        out = np.empty(q.shape[0], dtype=np.bool_)
        exact_batch(self._params, q, out)
        return out

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One sample's decision, its 25 margins (m or rad) and FK pose, by the compiled kernel.

        When the FK does not converge, ``converged`` is False, the sample is outside and it has
        no margins."""
        return self.judge(q1, q2, q3, _NO_ROWS).result

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate(q1, q2, q3)`` and the summary of ``rows`` in one compiled call, the rows'
        FK started from the sample's pose when it converged; with ``probe`` > 0 (m), the
        directions back inside, predicted from the margins' gradients
        (:func:`~powerhead.limits.checks.exact_kernel.exact_directions`)."""
        exact_judge, n_out = _judge_kernel()
        q = np.asarray(rows, dtype=float).reshape(-1, 3)
        n = q.shape[0]
        conv, ins, small = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_), np.empty(n)
        out = np.empty(n_out)
        code = exact_judge(
            self._params, float(q1), float(q2), float(q3), q, float(probe), out, conv, ins, small
        )
        summary = (conv, ins, small)
        if code < 0:
            return Judgement(CheckResult(False, False), summary, None)
        values = out.tolist()
        margins = dict(zip(EXACT_NAMES, values, strict=False))
        result = CheckResult(code % 4 == 1, True, margins, EXACT_UNIT_OF, pose_of(values))
        return Judgement(result, summary, code // 4 if probe > 0.0 else None)


_NO_ROWS = np.empty((0, 3))


@cache
def _judge_kernel() -> tuple[Any, int]:
    """The compiled judge and its output size, imported on first use (numba compiles then)."""
    from powerhead.limits.checks.exact_kernel import N_OUT, exact_judge

    return exact_judge, N_OUT


#: Units of the exact check's margins, by name.
EXACT_UNIT_OF: dict[str, Unit] = dict(zip(EXACT_NAMES, EXACT_UNITS, strict=True))


def pose_of(out: Sequence[float]) -> dict[str, float]:
    """The FK pose the kernel leaves after the margins (z_platform, u, v): z_platform (m), θ
    and ψ (rad), as :func:`~powerhead.kinematics.attitude.nutation_from_tilt` gives them."""
    z, u, v = out[-3], out[-2], out[-1]
    theta, psi = nutation_of_tilt(u, v)
    return {"z_platform": float(z), "theta": float(theta), "psi": float(psi)}
