"""The certified fast check: a closed form on (q1, q2, q3) that never accepts an infeasible pose.

With s = (q1 + q2 + q3)/3, deviations d_i = q_i − s and ρ² = Σ d_i², the legs are a point
(s, r, γ) of leg space: r = ρ/√(3/2) is the amplitude of the three-phase deviation (≈ a·sin θ)
and γ its phase (≈ ψ). The head's 3-fold and mirror symmetry make every boundary in leg space an
even, 3-periodic function of γ, i.e. a function of c = cos 3γ = 3√6·d1·d2·d3/ρ³, which needs no
trigonometry. The check accepts when

1. q_min ≤ q_i ≤ q_max for every leg (Table 1's stroke, tested on the legs themselves);
2. s lies in the table's range [s_lo, s_hi] (the workspace's, or the box's, ends in s);
3. R_in(s, c) ≤ r ≤ R(s, c), where R and R_in are bilinear interpolants of two node tables on a
   uniform grid in (s, w), w = c/(1 + |sin 3γ|) = tan(45° − 3γ/2) (nearly uniform in γ, where c
   itself compresses γ near c = ±1): R follows the outer boundary,
   R_in the hole the table limit cuts around θ = 0 at large s and the box's top face (R_in ≤ 0
   where there is no hole).

The arithmetic is :mod:`powerhead.limits.checks.certified_kernel`, written once: numba runs it
here, the proof scores it, and the controller code generator translates it into C and
Structured Text. The tables are fitted per head and box by
:mod:`powerhead.limits.certificate.fit` and proven by :mod:`powerhead.limits.certificate.proof`
(every pose whose legs this check accepts satisfies every Table 1 limit, and the box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.limits.checks.check import CheckResult, Judgement, Unit
from powerhead.types import FloatArray

_NO_ROWS = np.empty((0, 3))
_UNITS: dict[str, Unit] = {"stroke": "m", "s_range": "m", "outer": "m", "inner": "m"}


@cache
def _kernels() -> Any:
    """The compiled kernels, imported on first use (numba compiles them then)."""
    from powerhead.limits.checks import certified_kernel

    return certified_kernel


#: The check's form, in its stored dict: bilinear tables in (s, w(cos 3γ)).
FORM = "bilinear-s-warped-cos3gamma"


def c_of_columns(v: FloatArray, n_c: int) -> FloatArray:
    """c = cos 3γ = 2w/(1 + w²) at table coordinates v ∈ [0, n_c], w = 2v/n_c − 1 being the
    check's warped phase w = c/(1 + √(1 − c²)) (:mod:`~powerhead.limits.checks.certified_kernel`)."""
    w = np.clip(np.asarray(v, dtype=float) * 2.0 / n_c - 1.0, -1.0, 1.0)
    return 2.0 * w / (1.0 + w * w)


@dataclass(frozen=True)
class CertifiedCheck:
    """Parameters of the closed form (lengths in m).

    Attributes:
        q_min, q_max: the stroke the check tests (Table 1's, narrowed by 1e-9 m).
        s_lo: the table's first knot in s; ds: its step; s_hi = s_lo + n_s·ds.
        outer: (n_s + 1) rows of (n_c + 1) nodes of R at s = s_lo + j·ds and w = −1 + 2k/n_c
            (w = tan(45° − 3γ/2), the warped phase, :mod:`~powerhead.limits.checks.certified_kernel`).
        inner: the same grid's nodes of R_in.
        slack: the margin (m, in r) the fit kept from the sampled boundary.
        certificate: summary of the proof (cells, rounds, seconds, statement).
        name: "certified".
    """

    q_min: float
    q_max: float
    s_lo: float
    ds: float
    outer: tuple[tuple[float, ...], ...]
    inner: tuple[tuple[float, ...], ...]
    slack: float
    certificate: dict[str, Any] = field(default_factory=dict, compare=False)
    name: str = "certified"

    @property
    def n_s(self) -> int:
        return len(self.outer) - 1

    @property
    def n_c(self) -> int:
        return len(self.outer[0]) - 1

    @property
    def s_hi(self) -> float:
        return self.s_lo + self.n_s * self.ds

    @property
    def table_size(self) -> int:
        """Doubles in the generated table: 8 constants and the two node tables."""
        return int(self.ct.size)

    @cached_property
    def ct(self) -> FloatArray:
        """The table vector of the kernel (see :mod:`~powerhead.limits.checks.certified_kernel`)."""
        k = _kernels()
        outer = np.asarray(self.outer, dtype=float).ravel()
        inner = np.asarray(self.inner, dtype=float).ravel()
        head = np.zeros(k.CT_HEAD)
        head[k.CT_QMIN], head[k.CT_QMAX] = self.q_min, self.q_max
        head[k.CT_SLO], head[k.CT_INVDS] = self.s_lo, 1.0 / self.ds
        head[k.CT_NS], head[k.CT_NC] = self.n_s, self.n_c
        head[k.CT_INVDC] = 0.5 * self.n_c
        head[k.CT_INNER] = outer.size
        return np.concatenate([head, outer, inner])

    def evaluate(self, q1: float, q2: float, q3: float) -> CheckResult:
        """One sample's decision and margins (m), by the kernel that ``inside`` runs.

        The margins are ``stroke``, ``s_range``, ``outer`` (R − r) and, where R_in > 0,
        ``inner`` (r − R_in), each where the decision reached it. NaN legs are outside, with
        NaN margins.
        """
        return self.judge(q1, q2, q3, _NO_ROWS).result

    def judge(
        self, q1: float, q2: float, q3: float, rows: ArrayLike, probe: float = 0.0
    ) -> Judgement:
        """``evaluate(q1, q2, q3)`` and the summary of ``rows`` in one compiled call (judged is
        always True: no FK); with ``probe`` > 0 (m), the directions by the guard's probe rule,
        evaluated in the kernel."""
        k = _kernels()
        q = np.ascontiguousarray(np.asarray(rows, dtype=float).reshape(-1, 3))
        n = q.shape[0]
        ins, small = np.empty(n, dtype=np.bool_), np.empty(n)
        first = np.empty(k.N_PIECES + k.N_MARGINS)
        code = k.certified_judge(
            self.ct, float(q1), float(q2), float(q3), q, float(probe), first, ins, small
        )
        values = dict(zip(_UNITS, first[k.N_PIECES :].tolist(), strict=True))
        # A row the kernel did not reach (or that does not apply: no inner radius) is +inf
        # there, and left out here; NaN (a NaN leg) stays: unknown.
        margins = {name: m for name, m in values.items() if m != math.inf}
        result = CheckResult(code % 2 == 1, True, margins, _UNITS)
        bits = code // 2 if probe > 0.0 else None
        return Judgement(result, (np.ones(n, dtype=np.bool_), ins, small), bits)

    def pieces(self, q: ArrayLike) -> tuple[NDArray[np.bool_], FloatArray]:
        """Decisions (N,) and pieces (N, 6): s, r, w (the warped phase), R, R_in, u, by the
        kernel."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        inside = np.empty(q.shape[0], dtype=np.bool_)
        out = np.empty((q.shape[0], 6))
        _kernels().certified_pieces_batch(self.ct, q, inside, out)
        return inside, out

    def inside(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(N,) decisions for legs ``q`` (N, 3) in m, by the compiled kernel on both cores."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        out = np.empty(q.shape[0], dtype=np.bool_)
        _kernels().certified_batch(self.ct, q, out)
        return out

    def describe(self) -> str:
        """What the check protects: the set its certificate speaks of."""
        box = self.certificate.get("box", "an unrecorded set")
        proven = "proven" if self.certificate.get("proven") is True else "NOT proven"
        last = self.certificate.get("last_resort")
        if not isinstance(last, dict):
            return f"{box}, {proven}"
        return (
            f"{box}, {proven} for a smaller set (last resort): the check rejects every leg "
            f"triple in {last.get('emptied_table_cells')} of its {last.get('table_cells')} "
            f"table cells, giving up {100 * float(last.get('feasible_rays_given_up', 0)):.3g} % "
            "of the fit's feasible rays"
        )

    def layout(self) -> str:
        """The table's grid, range, size and slack, for people."""
        return (
            f"{self.n_s + 1} x {self.n_c + 1} nodes in (s, tan(45deg - 3gamma/2)) over s "
            f"{self.s_lo:.4f}..{self.s_hi:.4f} m, {self.table_size} doubles, "
            f"slack {self.slack * 1000:g} mm"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "form": FORM,
            "q_min": self.q_min,
            "q_max": self.q_max,
            "s_lo": self.s_lo,
            "ds": self.ds,
            "outer": [list(row) for row in self.outer],
            "inner": [list(row) for row in self.inner],
            "slack": self.slack,
            "certificate": self.certificate,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CertifiedCheck:
        """The check of :meth:`to_dict`'s form; ValueError for another form (a check of an
        older powerhead, whose tables are in another coordinate)."""
        if data.get("form") != FORM:
            raise ValueError(
                f"form {data.get('form')!r} is not {FORM!r} (made by another powerhead version: "
                "derive it again)"
            )
        return cls(
            q_min=float(data["q_min"]),
            q_max=float(data["q_max"]),
            s_lo=float(data["s_lo"]),
            ds=float(data["ds"]),
            outer=tuple(tuple(float(x) for x in row) for row in data["outer"]),
            inner=tuple(tuple(float(x) for x in row) for row in data["inner"]),
            slack=float(data["slack"]),
            certificate=dict(data.get("certificate", {})),
        )
