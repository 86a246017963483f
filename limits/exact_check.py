"""The exact check: forward kinematics of the measured legs, then every Table 1 margin.

This is the truth the cheap checks are judged by. A sample is inside only when the FK converged
in the working mode (θ < 75°) and every margin is >= 0 (and, when an operating box is set, the pose lies
in it). It never answers inside when it does not know: a NaN leg, a leg outside the stroke or
an FK that does not converge is outside.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.chunks import CHUNK
from powerhead.kinematics.attitude import FloatArray
from powerhead.kinematics.forward import forward_kinematics
from powerhead.limits.box import OperatingBox
from powerhead.limits.margins import MARGIN_NAMES, margins_from_tilt
from powerhead.robot.head import Head

#: The working mode the exact check accepts: θ below 75° (rad). The head's other assembly
#: with the same legs has its platform nearly flipped (θ > 80° for the paper's head).
WORKING_MODE_THETA_MAX = np.radians(75.0)

#: Names of the operating-box margins appended after the 22 Table 1 rows.
BOX_NAMES = ("box_z_min", "box_z_max", "box_theta_max")


@dataclass(frozen=True)
class ExactResult:
    """Margins of N samples: (25, N) rows MARGIN_NAMES + BOX_NAMES, NaN where FK failed."""

    values: FloatArray
    converged: NDArray[np.bool_]
    z_platform: FloatArray
    theta: FloatArray
    psi: FloatArray

    @property
    def inside(self) -> NDArray[np.bool_]:
        return self.converged & np.all(self.values >= 0.0, axis=0)

    def margins(self, i: int = 0) -> dict[str, float]:
        names = (*MARGIN_NAMES, *BOX_NAMES)
        return {n: float(self.values[k, i]) for k, n in enumerate(names)}


@dataclass(frozen=True)
class ExactCheck:
    """FK + margins check of a head, optionally narrowed to an operating box."""

    head: Head
    box: OperatingBox = field(default_factory=OperatingBox)
    name: str = "exact"

    def evaluate(self, q: ArrayLike) -> ExactResult:
        """Margins and decision of legs ``q`` (N, 3) in m, processed in chunks."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = q.shape[0]
        values = np.full((len(MARGIN_NAMES) + 3, n), np.nan)
        conv = np.zeros(n, dtype=bool)
        z = np.full(n, np.nan)
        th = np.full(n, np.nan)
        ps = np.full(n, np.nan)
        box = self.box
        for start in range(0, n, CHUNK):
            sl = slice(start, min(start + CHUNK, n))
            fk = forward_kinematics(self.head, q[sl], theta_max=WORKING_MODE_THETA_MAX)
            m = margins_from_tilt(self.head, fk.z_platform, fk.u, fk.v).values
            inf = np.full(fk.z_platform.shape, np.inf)
            extra = np.stack(
                [
                    fk.z_platform - box.z_min if box.z_min is not None else inf,
                    box.z_max - fk.z_platform if box.z_max is not None else inf,
                    box.theta_max - fk.theta if box.theta_max is not None else inf,
                ]
            )
            ok = fk.converged
            values[:, sl] = np.where(ok, np.vstack([m, extra]), np.nan)
            conv[sl] = ok
            z[sl], th[sl], ps[sl] = fk.z_platform, fk.theta, fk.psi
        return ExactResult(values, conv, z, th, ps)

    @cached_property
    def _params(self) -> FloatArray:
        from powerhead.limits.exact_kernel import kernel_params

        return kernel_params(self.head, self.box, float(WORKING_MODE_THETA_MAX))

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for legs ``q`` (N, 3) in m, by the compiled kernel on both cores."""
        from powerhead.limits.exact_kernel import exact_batch

        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        out = np.empty(q.shape[0], dtype=np.bool_)
        exact_batch(self._params, q, out)
        return out

    def evaluate_one(self, q1: float, q2: float, q3: float) -> tuple[bool, bool, dict[str, float]]:
        """(converged, inside, margins by name) of one sample, by the compiled kernel."""
        from powerhead.limits.exact_kernel import N_MARGINS, exact_one

        out = np.empty(N_MARGINS)
        converged, inside = exact_one(self._params, float(q1), float(q2), float(q3), out)
        names = (*MARGIN_NAMES, *BOX_NAMES)
        return bool(converged), bool(inside), dict(zip(names, out.tolist(), strict=True))

    def inside_one(self, q1: float, q2: float, q3: float) -> bool:
        """Scalar decision."""
        return self.evaluate_one(q1, q2, q3)[1]
