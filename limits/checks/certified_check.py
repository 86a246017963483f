"""The certified fast check: a closed form on (q1, q2, q3) that never accepts an infeasible pose.

With s = (q1 + q2 + q3)/3, deviations d_i = q_i − s, ρ² = Σ d_i², X = √(3/2)·d_1, the legs are
a point (s, r, γ) in leg space: r = ρ/√(3/2) is the amplitude of the three-phase deviation
(≈ a·sin θ) and γ its phase (≈ ψ), with cos γ = X/ρ. The check accepts when

1. q_min ≤ q_i ≤ q_max for every leg (Table 1's stroke, measured directly);
2. s_lo ≤ s ≤ s_hi;
3. r ≥ R_in(s) (the hole the table limit makes at large s, where R_in > 0);
4. r ≤ R(s, c) = C0(s) + c·(C1(s) + c·(C2(s) + ...)), a polynomial (Horner form) in
   c = cos 3γ = X·(4X² − 3ρ²)/ρ³ (0 at ρ = 0): the head's 3-fold and mirror symmetry make the
   boundary an even, 3-periodic function of γ, i.e. a function of cos 3γ;

the coefficients C_j and R_in are linear in s between knots s_k of a fixed table. The operations are +, −, ×, ÷,
comparisons and one square root (ρ), with no iteration: a fixed comparison chain finds the knot
interval. A NaN leg fails the first comparison and is outside.

The table is derived per head and box by :mod:`powerhead.limits.certificate.proof`, which also proves
(by a covering of pose space with Lipschitz bounds) that every pose whose legs this check
accepts satisfies every Table 1 limit (and the box). The compiled kernel
(:mod:`powerhead.limits.checks.check_kernels`) decides for ``inside`` and ``evaluate``;
:meth:`CertifiedCheck.score` is its numpy form, which the proof scores; the generated C and
Structured Text follow the same operations in the same order, and the tests hold all of them
to the same decisions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.limits.checks.check import CheckResult, Judgement, Unit
from powerhead.limits.checks.leg_space import INV_SQRT_3_2, SQRT_3_2
from powerhead.types import FloatArray

_NO_ROWS = np.empty((0, 3))


@cache
def _judge_kernel() -> Any:
    """The compiled judge, imported on first use (numba compiles it then)."""
    from powerhead.limits.checks.check_kernels import certified_judge

    return certified_judge


_UNITS: dict[str, Unit] = {"stroke": "m", "s_range": "m", "outer": "m", "inner": "m"}


@dataclass(frozen=True)
class CertifiedCheck:
    """Parameters of the closed form (all in m).

    Attributes:
        q_min, q_max: stroke.
        s_knots: (K,) increasing knots of s; s_lo = s_knots[0], s_hi = s_knots[-1].
        coef: (K, D+1) polynomial coefficients C_0..C_D in cos 3γ at the knots.
        r_in: (K,) inner radius at the knots.
        slack: the margin (m, in r) kept from the sampled boundary when fitting.
        certificate: summary of the proof (cells, levels, result), see certificate.py.
        name: "certified".
    """

    q_min: float
    q_max: float
    s_knots: tuple[float, ...]
    coef: tuple[tuple[float, ...], ...]
    r_in: tuple[float, ...]
    slack: float
    certificate: dict[str, Any] = field(default_factory=dict, compare=False)
    name: str = "certified"

    # Derived constants, in the form the code generators print.
    @property
    def degree(self) -> int:
        return len(self.coef[0]) - 1

    @cached_property
    def _segs(self) -> list[dict[str, Any]]:
        return self.segments()

    def segments(self) -> list[dict[str, Any]]:
        """Per knot interval k: lower knot, 1/width, values and increments of C_j and R_in."""
        out = []
        for k in range(len(self.s_knots) - 1):
            out.append(
                {
                    "s0": self.s_knots[k],
                    "inv_w": 1.0 / (self.s_knots[k + 1] - self.s_knots[k]),
                    "c": tuple(self.coef[k]),
                    "dc": tuple(b - a for a, b in zip(self.coef[k], self.coef[k + 1], strict=True)),
                    "ri": self.r_in[k],
                    "dri": self.r_in[k + 1] - self.r_in[k],
                }
            )
        return out

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One sample's decision and margins (m), by the compiled kernel that ``inside`` runs.

        The margins are ``stroke``, ``s_range``, ``outer`` (R − r) and, where R_in > 0,
        ``inner`` (r − R_in). NaN legs are outside, with NaN margins.
        """
        return self.judge(q1, q2, q3, _NO_ROWS).result

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate(q1, q2, q3)`` and the summary of ``rows`` in one compiled call (judged is
        always True: no FK); with ``probe`` > 0 (m), the directions by the guard's probe rule,
        evaluated in the kernel."""
        q = np.asarray(rows, dtype=float).reshape(-1, 3)
        n = q.shape[0]
        ins, small = np.empty(n, dtype=np.bool_), np.empty(n)
        m = np.empty(4)
        code = _judge_kernel()(
            float(q1), float(q2), float(q3), q, float(probe), self.q_min, self.q_max,
            *self._tables, m, ins, small,
        )  # fmt: skip
        stroke, s_range, outer, inner = m.tolist()
        margins = {"stroke": stroke, "s_range": s_range, "outer": outer}
        if not math.isnan(inner):
            margins["inner"] = inner
        result = CheckResult(code % 2 == 1, True, margins, _UNITS)
        bits = code // 2 if probe > 0.0 else None
        return Judgement(result, (np.ones(n, dtype=np.bool_), ins, small), bits)

    def score(self, q: ArrayLike) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, FloatArray]:
        """Vectorised pieces: (stroke_and_s_ok, r, outer bound R, inner bound R_in), (N,) each."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
        lo, hi = self.q_min, self.q_max
        with np.errstate(invalid="ignore", divide="ignore"):
            ok = (lo <= q1) & (q1 <= hi) & (lo <= q2) & (q2 <= hi) & (lo <= q3) & (q3 <= hi)
            s = (q1 + q2 + q3) / 3.0
            knots, s0_k, inv_w_k, ri_k, dri_k, cc_k, dc_k = self._tables
            ok &= (knots[0] <= s) & (s <= knots[-1])
            # The comparison chain: k = number of interior knots <= s, capped at K - 2.
            s_in = np.where(np.isnan(s), knots[0], np.clip(s, knots[0], knots[-1]))
            k = np.clip(np.searchsorted(knots[1:-1], s_in, side="right"), 0, len(s0_k) - 1)
            cc, dc = cc_k[k], dc_k[k]
            # Outside [s_lo, s_hi] the decision is already False; the bounds are then
            # those of the nearest end (the certificate relies on it).
            t = (s_in - s0_k[k]) * inv_w_k[k]
            ri = ri_k[k] + t * dri_k[k]
            d1, d2, d3 = q1 - s, q2 - s, q3 - s
            rho2 = d1 * d1 + d2 * d2 + d3 * d3
            r2 = rho2 / 1.5
            ok &= ~((r2 < ri * ri) & (ri > 0.0))
            rho = np.sqrt(rho2)
            x = SQRT_3_2 * d1
            c3 = np.where(rho > 0.0, x * (4.0 * x * x - 3.0 * rho2) / (rho2 * rho), 0.0)
            r = rho * INV_SQRT_3_2
            bound = cc[:, -1] + t * dc[:, -1]
            for j in range(cc.shape[1] - 2, -1, -1):
                bound = (cc[:, j] + t * dc[:, j]) + c3 * bound
        return ok, r, bound, ri

    @cached_property
    def _tables(self) -> tuple[FloatArray, ...]:
        """(knots, s0, inv_w, ri, dri, c (S, D+1), dc (S, D+1)) of the segments, for the kernels."""
        segs = self._segs
        return (
            np.asarray(self.s_knots, dtype=float),
            np.array([g["s0"] for g in segs]),
            np.array([g["inv_w"] for g in segs]),
            np.array([g["ri"] for g in segs]),
            np.array([g["dri"] for g in segs]),
            np.array([g["c"] for g in segs]),
            np.array([g["dc"] for g in segs]),
        )

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decision for legs ``q`` (N, 3) in m; equal to :meth:`evaluate` sample by sample.

        Runs the compiled kernel (:mod:`powerhead.limits.checks.check_kernels`) on both cores;
        :meth:`score` is the numpy form of the same arithmetic."""
        from powerhead.limits.checks.check_kernels import certified_batch

        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        out = np.empty(q.shape[0], dtype=np.bool_)
        certified_batch(q, self.q_min, self.q_max, *self._tables, out)  # type: ignore[call-arg]
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "q_min": self.q_min,
            "q_max": self.q_max,
            "s_knots": list(self.s_knots),
            "coef": [list(row) for row in self.coef],
            "r_in": list(self.r_in),
            "slack": self.slack,
            "certificate": self.certificate,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CertifiedCheck:
        return cls(
            q_min=float(data["q_min"]),
            q_max=float(data["q_max"]),
            s_knots=tuple(float(x) for x in data["s_knots"]),
            coef=tuple(tuple(float(x) for x in row) for row in data["coef"]),
            r_in=tuple(float(x) for x in data["r_in"]),
            slack=float(data["slack"]),
            certificate=dict(data.get("certificate", {})),
        )
