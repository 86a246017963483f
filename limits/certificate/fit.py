"""The fit of the certified check's tables (:mod:`powerhead.limits.checks.certified_check`).

Leg space is swept by rays: at samples (s, w) of a grid four times finer than the table's (w the
check's warped phase, c = cos 3γ = 2w/(1 + w²)), the legs q_i = s + r·cos(γ − 2π(i−1)/3),
γ = acos(c)/3, are judged by the exact check (FK, then every
margin, and the box) along r, and the first feasible interval [r_in, r_out] of each ray is found
on a radial grid and refined by bisection. The table's s range is where any ray is feasible,
found by bisection in s, so that the grid's first and last knots sit at the ends of the
workspace (of the box, for a box check).

The two node tables come from one linear programme (:func:`fit_check`): the outer table's
interpolant is made as large, and the inner one's as small, as the constraints at the samples
allow (R ≤ r_out − slack − chord allowance; R_in ≥ r_in + slack + chord allowance where a hole
opens; the accepted interval empty where a ray has no feasible point). The fit only proposes;
:mod:`powerhead.limits.certificate.proof` decides, and locally doubles the slack where it cannot.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp  # type: ignore[import-untyped]
from scipy.optimize import linprog  # type: ignore[import-untyped]

from powerhead.exceptions import CertificationError, FitFailed, MemoryStopped, ProofStopped
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck, c_of_columns
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.resident import resident_mb
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: The check's stroke is Table 1's, narrowed by this much (m), so that the legs of the exact
#: check's FK pose (within FK_TOLERANCE of the measured ones) are inside the stroke too.
STROKE_GUARD = 1e-9


@dataclass(frozen=True)
class FitSettings:
    """Table resolution, sampling and the first slack (m); the proof's limits.

    Attributes:
        ds: target table step in s (m); the step is the s range divided evenly.
        n_c: table intervals in c = cos 3γ over [−1, 1].
        sub: samples per table interval, in s and in c.
        n_r: radial grid points of a ray, up to the largest r the stroke allows.
        bisect: bisection steps of a ray's ends and of the s range's ends.
        slack: the fit's margin from the sampled boundary (m, in r).
        max_tries: fits tried, the slack doubled after a failed proof.
        max_cells: the most cells the proof tests.
        max_seconds: the proof's time limit per try (s).
        total_seconds: the whole derivation's time budget (s): the boundary sampling, every
            try and the last resort. The tries stop early enough to leave the last resort
            :data:`LAST_RESORT_SHARE` of it; past it the derivation stops (ProofStopped: no
            property of the head, never cached).
        last_resort: when no try proves, prove a smaller check (see
            :func:`~powerhead.limits.certificate.proof.derive_certified_check`).
        max_memory_mb: the process's resident-memory limit during the derivation (MB), read
            between chunks of the boundary sampling and of the proof; past it the derivation
            stops (MemoryStopped: no property of the head, never cached).
        outer_envelope: fit the outer table below each sample's and its neighbours' r_out in
            s (see :func:`fit_check`): a box's z faces are steep in s.
    """

    ds: float = 0.002
    n_c: int = 16
    sub: int = 4
    n_r: int = 128
    bisect: int = 32
    slack: float = 0.0002
    max_tries: int = 3
    max_cells: int = 2_000_000_000
    max_seconds: float = 600.0
    total_seconds: float = 1800.0
    last_resort: bool = True
    max_memory_mb: float = 2048.0
    outer_envelope: bool = False


#: The share of a derivation's time budget kept for the last resort.
LAST_RESORT_SHARE = 0.3


def settings_for(box: OperatingBox) -> FitSettings:
    """The table resolution for a box: the whole workspace's boundary kinks in c, so it gets 32
    intervals in c at 1 mm in s; a box's faces need 0.5 mm in s and 8 intervals in c do
    (measured, docs/certified_check.md)."""
    if box.z_min is None:
        return FitSettings(ds=0.001, n_c=32)
    return FitSettings(ds=0.0005, n_c=8, outer_envelope=True)


def ray_legs(s: FloatArray, r: FloatArray, gamma: FloatArray) -> FloatArray:
    """(N, 3) legs (m) of the leg-space points (s, r, γ)."""
    phases = 2.0 * np.pi * np.arange(3) / 3.0
    return s[:, None] + r[:, None] * np.cos(gamma[:, None] - phases[None, :])


def r_limit(head: Head) -> float:
    """The largest r (m) of legs inside the stroke: (2/3)·(q_max − q_min)."""
    return 2.0 / 3.0 * (head.limits.q_max - head.limits.q_min)


#: Rays judged at a time on the radial grid (with n_r = 128: 2.6·10⁶ legs, about 60 MB).
RAY_CHUNK = 20_000


def ray_intervals(
    exact: ExactCheck,
    s: FloatArray,
    gamma: FloatArray,
    r_max: float,
    fit: FitSettings,
    deadline: float = math.inf,
) -> tuple[FloatArray, FloatArray]:
    """First feasible interval [r_in, r_out] (m) of every ray (s_n, γ_n); NaN where none.

    Raises:
        ProofStopped: the clock (``time.perf_counter``) passed ``deadline``.
    """
    n = s.size
    r_grid = np.linspace(0.0, r_max, fit.n_r)
    ok = np.empty((n, fit.n_r), dtype=bool)
    for a in range(0, n, RAY_CHUNK):  # bounded memory: RAY_CHUNK rays' legs at a time
        _in_time(deadline)
        within_memory(fit, "the boundary sampling")
        b = min(n, a + RAY_CHUNK)
        legs = ray_legs(
            np.repeat(s[a:b], fit.n_r), np.tile(r_grid, b - a), np.repeat(gamma[a:b], fit.n_r)
        )
        ok[a:b] = exact.inside(legs).reshape(b - a, fit.n_r)
    has = ok.any(axis=1)
    first = np.argmax(ok, axis=1)
    after = (np.arange(fit.n_r)[None, :] > first[:, None]) & ~ok
    end = np.where(after.any(axis=1), np.argmax(after, axis=1), fit.n_r - 1)
    step = r_grid[1] - r_grid[0]

    def bisect(inside: FloatArray, outside: FloatArray, rows: np.ndarray) -> FloatArray:
        for _ in range(fit.bisect):
            _in_time(deadline)
            mid = 0.5 * (inside + outside)
            m_ok = exact.inside(ray_legs(s[rows], mid, gamma[rows]))
            inside = np.where(m_ok, mid, inside)
            outside = np.where(m_ok, outside, mid)
        return inside

    r_in = np.full(n, np.nan)
    r_out = np.full(n, np.nan)
    rows = np.flatnonzero(has)
    r_in[rows] = r_grid[first[rows]]
    entry = rows[first[rows] > 0]
    if entry.size:
        r_in[entry] = bisect(r_grid[first[entry]], r_grid[first[entry]] - step, entry)
    closed = rows[ok[rows, end[rows]] == 0]
    r_out[rows] = r_grid[end[rows]]
    if closed.size:
        r_out[closed] = bisect(r_grid[end[closed] - 1], r_grid[end[closed]], closed)
    return r_in, r_out


def _in_time(deadline: float) -> None:
    if time.perf_counter() > deadline:
        raise ProofStopped("the boundary sampling passed its deadline")


def within_memory(fit: FitSettings, where: str) -> None:
    """MemoryStopped when this process's resident memory is past ``fit.max_memory_mb``."""
    now = resident_mb()
    if now is not None and now > fit.max_memory_mb:
        raise MemoryStopped(
            f"{where} stopped at {now:.0f} MB resident, past the derivation's memory limit of "
            f"{fit.max_memory_mb:g} MB (more memory may prove it: --max-memory)"
        )


def s_range(head: Head, exact: ExactCheck, fit: FitSettings) -> tuple[float, float]:
    """The s range (m) where some ray is feasible, its ends found by bisection."""
    lim = head.limits
    r_max = r_limit(head)
    gammas = np.arccos(np.linspace(-1.0, 1.0, 4 * fit.n_c + 1)) / 3.0
    r_grid = np.linspace(0.0, r_max, fit.n_r)

    def feasible(s_values: FloatArray) -> np.ndarray:
        g, rr = np.meshgrid(gammas, r_grid, indexing="ij")
        n, m = s_values.size, g.size
        legs = ray_legs(np.repeat(s_values, m), np.tile(rr.ravel(), n), np.tile(g.ravel(), n))
        return np.asarray(exact.inside(legs).reshape(n, m).any(axis=1))

    grid = np.linspace(lim.q_min, lim.q_max, 1 + math.ceil((lim.q_max - lim.q_min) / 0.002))
    ok = feasible(grid)
    if not ok.any():
        raise CertificationError(
            f"head {head.name!r}: no leg triple in the stroke gives a pose that meets every "
            "Table 1 limit (the workspace is empty), so there is nothing to certify"
        )
    lo_i, hi_i = int(np.argmax(ok)), int(ok.size - 1 - np.argmax(ok[::-1]))
    ends = []
    for inside, outside in (
        (grid[lo_i], grid[max(lo_i - 1, 0)]),
        (grid[hi_i], grid[min(hi_i + 1, ok.size - 1)]),
    ):
        for _ in range(fit.bisect):
            mid = 0.5 * (inside + outside)
            if feasible(np.array([mid]))[0]:
                inside = mid
            else:
                outside = mid
        ends.append(outside)
    return float(ends[0]), float(ends[1])


def _hat_matrix(u: FloatArray, v: FloatArray, n_s: int, n_c: int) -> sp.csr_matrix:
    """(M, nodes) bilinear interpolation weights of the grid points (u, v) (table units)."""
    j = np.minimum(np.floor(u).astype(int), n_s - 1)
    k = np.minimum(np.floor(v).astype(int), n_c - 1)
    t, w = u - j, v - k
    row = n_c + 1
    rows = np.repeat(np.arange(u.size), 4)
    cols = np.stack([j * row + k, j * row + k + 1, (j + 1) * row + k, (j + 1) * row + k + 1], 1)
    vals = np.stack([(1 - t) * (1 - w), (1 - t) * w, t * (1 - w), t * w], 1)
    return sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(u.size, (n_s + 1) * row))


@dataclass(frozen=True)
class Boundary:
    """The sampled boundary: table grid, sample coordinates and the rays' intervals (m)."""

    s_lo: float
    s_hi: float
    n_s: int
    n_c: int
    u: FloatArray
    v: FloatArray
    r_in: FloatArray
    r_out: FloatArray

    def grid(self, values: np.ndarray) -> np.ndarray:
        """Per-sample ``values`` as the sample grid: (samples in s, samples in c)."""
        return values.reshape(np.unique(self.u).size, -1)


def sample_boundary(
    head: Head, exact: ExactCheck, fit: FitSettings, deadline: float = math.inf
) -> Boundary:
    """The table grid over the feasible s range and the rays of its sample grid."""
    s_lo, s_hi = s_range(head, exact, fit)
    n_s = max(2, math.ceil((s_hi - s_lo) / fit.ds))
    u1 = np.linspace(0.0, n_s, n_s * fit.sub + 1)
    v1 = np.linspace(0.0, fit.n_c, fit.n_c * fit.sub + 1)
    uu, vv = np.meshgrid(u1, v1, indexing="ij")
    u, v = uu.ravel(), vv.ravel()
    s = s_lo + u * (s_hi - s_lo) / n_s
    c = c_of_columns(v, fit.n_c)  # uniform in the check's warped phase w
    r_in, r_out = ray_intervals(exact, s, np.arccos(c) / 3.0, r_limit(head), fit, deadline)
    return Boundary(s_lo, s_hi, n_s, fit.n_c, u, v, r_in, r_out)


def _empty_kinds(
    bd: Boundary, feasible: np.ndarray, hole: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The samples without a feasible point, split into those next to a sample with a hole
    (an annulus pinching off) and the others (the outer boundary shrinking to the axis)."""
    grid = bd.grid(hole)
    near = grid.copy()
    near[1:] |= grid[:-1]
    near[:-1] |= grid[1:]
    near[:, 1:] |= grid[:, :-1]
    near[:, :-1] |= grid[:, 1:]
    near_hole = near.ravel()
    return ~feasible & near_hole, ~feasible & ~near_hole


def _outer_envelope(bd: Boundary) -> FloatArray:
    """r_out at each sample, lowered to the smallest r_out of it and its feasible neighbours
    in s (one sample step, ds/sub, away). Near a box's z_min face r_out grows like a square
    root of s (a tilt at a fixed height raises the legs' mean only to second order), so steeply
    that a slack in r alone left the paper box's check 10-20 µm above the face at θ = 26-37°,
    and the proof halved the cells there down to 5 µm: 40 % of its 1.16·10⁸ cells."""
    grid = bd.grid(bd.r_out)
    env = grid.copy()
    env[1:] = np.fmin(env[1:], grid[:-1])
    env[:-1] = np.fmin(env[:-1], grid[1:])
    return env.ravel()


def chord_allowance(bd: Boundary, values: FloatArray, sign: float = 1.0) -> FloatArray:
    """How far the tables' bilinear interpolant between the samples may pass the sampled
    boundary ``values`` (m, one per sample) on its curved side ``sign`` (+1: a convex r_out,
    which a chord overshoots; −1: a concave r_in, which a chord undershoots), per sample: in s
    and in the warped phase w, f''·h²/8, with f'' the largest positive second divided
    difference at the sample and its two neighbours and h its longer sample step. A function of
    curvature f'' is passed by its chord over a step h by f''·h²/8, and the LP bounds the
    interpolant at the samples only (in the earlier tables in c = cos 3γ, a chord over one
    sample step passed r_out by 0.65 mm, twice the slack, near c = 1 on the a > b head of
    benchmarks/bench_heads.py). Samples with an undefined neighbour get nothing from that
    direction."""
    grid = sign * bd.grid(values)
    coords = (np.unique(bd.u), np.unique(bd.v))
    out = np.zeros(grid.shape)
    for axis in (0, 1):
        g = np.moveaxis(grid, axis, 0)
        x = coords[axis]
        h = np.diff(x)
        curv = np.zeros(g.shape)
        shape = (-1,) + (1,) * (g.ndim - 1)
        h1, h2 = h[:-1].reshape(shape), h[1:].reshape(shape)
        with np.errstate(invalid="ignore"):
            curv[1:-1] = 2.0 * ((g[2:] - g[1:-1]) / h2 - (g[1:-1] - g[:-2]) / h1) / (h1 + h2)
        curv = np.where(np.isfinite(curv) & (curv > 0.0), curv, 0.0)
        worst = curv.copy()
        worst[1:] = np.maximum(worst[1:], curv[:-1])
        worst[:-1] = np.maximum(worst[:-1], curv[1:])
        step = np.maximum(np.append(h, 0.0), np.insert(h, 0, 0.0)).reshape(shape)
        out += np.moveaxis(worst * step**2 / 8.0, 0, axis)
    return out.ravel()


def fit_check(
    head: Head, bd: Boundary, slack: float | FloatArray, envelope: bool = False
) -> CertifiedCheck:
    """The outer and inner node tables for ``slack`` (m; one value, or one per sample), by one
    linear programme; with ``envelope``, each sample's r_out is first lowered to its
    neighbours' in s (:func:`_outer_envelope`, :attr:`FitSettings.outer_envelope`).

    Variables: the outer nodes V and the inner nodes W. At a sample whose ray is feasible,
    R ≤ r_out − slack − a and, where its first feasible point is off the axis,
    R_in ≥ r_in + slack + a (a its :func:`chord_allowance`);
    at a sample whose ray has no feasible point, R ≤ −slack and R_in ≥ slack, or, next to a
    sample with a hole (where an annulus pinches off), R_in ≥ r_limit + slack: the accepted
    interval is empty, and it excludes r = 0 between such a sample and a hole too (legs with
    r → 0 may have any c, so the axis must be rejected across the whole c range).
    Objective: the largest Σ r_out·R − Σ r_in·R_in over the feasible samples.
    """
    hat = _hat_matrix(bd.u, bd.v, bd.n_s, bd.n_c)
    nodes = hat.shape[1]
    feasible = ~np.isnan(bd.r_out)
    hole = feasible & (bd.r_in > 0.0)
    pinch, empty = _empty_kinds(bd, feasible, hole)
    # The hole opens like a square root in s, so a chord between samples undershoots it: the
    # inner bound at a sample is the largest r_in of it and its neighbours in s.
    grid = bd.grid(np.where(hole, bd.r_in, 0.0))
    env = grid.copy()
    env[1:] = np.maximum(env[1:], grid[:-1])
    env[:-1] = np.maximum(env[:-1], grid[1:])
    r_in = env.ravel()
    # A hole opening between two samples: the feasible sample before it takes its neighbour's
    # hole too (a sliver of feasible poses lost, rather than a chord under the hole's edge).
    hole = hole | (feasible & (r_in > 0.0))
    r_out = _outer_envelope(bd) if envelope else bd.r_out
    sl = np.broadcast_to(np.asarray(slack, dtype=float), bd.u.shape)
    chord_out = chord_allowance(bd, r_out)
    chord_in = chord_allowance(bd, np.where(hole, r_in, np.nan), -1.0)
    rows_out = [hat[feasible], hat[empty]]
    rows_in = [hat[hole], hat[empty], hat[pinch]]
    b_ub = np.concatenate(
        [
            r_out[feasible] - sl[feasible] - chord_out[feasible],
            -sl[empty],
            -(r_in[hole] + sl[hole] + chord_in[hole]),
            -sl[empty],
            -(r_limit(head) + sl[pinch]),
        ]
    )
    # R ≤ bound rows act on V, R_in ≥ bound rows (negated) on W.
    a_ub = sp.vstack(
        [sp.hstack([m, sp.csr_matrix(m.shape)]) for m in rows_out]
        + [sp.hstack([sp.csr_matrix(m.shape), -m]) for m in rows_in]
    ).tocsr()
    w_out = hat[feasible].T @ (np.maximum(bd.r_out[feasible], 0.0) + 1e-6)
    w_in = hat[feasible].T @ (r_in[feasible] + 1e-6)
    # HiGHS's simplex first; its interior point method (with crossover) when the simplex reports
    # numerical difficulties (status 4), as it does for some valid heads. The proof checks
    # whatever the fit gives, so the solver cannot make the check unsound.
    for method in ("highs", "highs-ipm"):
        res = linprog(
            np.concatenate([-w_out, w_in]), A_ub=a_ub, b_ub=b_ub, bounds=(-1.0, 1.0), method=method
        )
        if res.success or res.status != 4:
            break
    if not res.success:
        raise FitFailed(
            f"head {head.name!r}: the tables' linear programme failed in HiGHS's simplex and "
            f"interior point ({res.message}): a defect to report, not a property of the head"
        )
    outer, inner = res.x[:nodes], res.x[nodes:]
    shape = (bd.n_s + 1, bd.n_c + 1)
    lim = head.limits
    return CertifiedCheck(
        q_min=lim.q_min + STROKE_GUARD,
        q_max=lim.q_max - STROKE_GUARD,
        s_lo=bd.s_lo,
        ds=(bd.s_hi - bd.s_lo) / bd.n_s,
        outer=tuple(tuple(float(x) for x in row) for row in outer.reshape(shape)),
        inner=tuple(tuple(float(x) for x in row) for row in inner.reshape(shape)),
        slack=float(sl.min()),
    )
