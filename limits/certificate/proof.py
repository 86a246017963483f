"""Derivation and proof of the certified check (:mod:`powerhead.limits.checks.certified_check`).

**Fit.** Leg space is swept by rays: for knots s_k and phases γ, the legs
q_i = s + r·cos(γ − 2π(i−1)/3) are judged by the exact check (FK, then every margin) along r,
and the first feasible interval [r_in, r_out] of each ray is found by grid and bisection. At each
knot the polynomial R(s_k, ·) in cos 3γ is chosen by a linear programme to maximise its mean over
γ subject to R ≤ r_out − slack for every γ of the knot; R_in is the largest r_in of the knot
and its neighbours plus the slack. The fit only proposes: the proof decides.

**Proof.** The claim is: every pose x = (z_platform, θ, ψ) of the working mode (z > 0, θ < 85°,
which contains every converged FK solution) whose legs q(x) the check accepts satisfies every
Table 1 limit (and the box). It needs no FK uniqueness. Pose space is covered by boxes
(cells); a cell is settled when either

- every non-stroke margin (the stroke is tested by the check itself) is proven >= 0 on the whole
  cell: m(x) >= m(x_c) − B_m, with B_m a rigorous bound of the margin's change over the cell; or
- the check is proven to reject the whole cell: its inequalities fail at the centre by more than
  their change over the cell.

The exact check's FK matches the measured legs to 1e-12 m, not exactly, so the check's side
is proven for every leg triple within 1e-11 m of the pose's legs, and the check's stroke is
Table 1's narrowed by 1e-9 m. Unsettled cells are halved along the coordinate that adds most
to their bounds and retried; the proof succeeds when no cell is left.

The change bounds come from bounds of the partial derivatives of every joint point over the
cell (θ⁺ = the cell's largest θ; h the half-widths):

- |∂A_i/∂z| = 1, |∂A_i/∂θ| ≤ a/2·sin θ⁺ + a, |∂A_i/∂ψ| ≤ a(1 − cos θ⁺) + 4a·sin(θ⁺/2)
  (R = Rz(ψ)Rx(θ)Rz(−ψ): ∂R/∂θ is a unit-rate rotation, ∂R/∂ψ = [ez]×E − E[ez]× with
  |E| = |R − I| = 2 sin(θ/2));
- S = O' − l·w and P = O' + e·w likewise with l or e in place of a (|∂w/∂θ| = 1,
  |∂w/∂ψ| = sin θ); the platform frame turns by at most φ_R = h_θ + 2 sin(θ⁺/2)·h_ψ;
- q_i changes by at most ε_A = h_z + |∂A/∂θ|h_θ + |∂A/∂ψ|h_ψ; the leg direction turns by at
  most φ_w = asin(ε_A/q_i(x_c)); θ_i by φ_w; α_i (a latitude) by φ_w + φ_R; β_i (a longitude)
  by (φ_w + φ_R)/cos(|α_i| + φ_w + φ_R); δ_i (a segment distance) by max(ε_S, ε_P) + ε_A;
  z_tool by h_z + e·sin θ⁺·h_θ.

On the check's side, with every leg moving by at most ε_A: s by ε_A, r by √2·ε_A, cos 3γ by
min(2, 3·asin(√2·ε_A/r)), the coefficients C_j and R_in by their largest slope in s
times ε_A, and R by at most Σ_j slope_j·ε_A + (Σ_j j·|C_j|)·Δcos 3γ.

If the proof fails the slack is doubled and the fit redone.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.optimize import linprog  # type: ignore[import-untyped]

from powerhead.chunks import CHUNK
from powerhead.constraints.margins import spindle_leg_distance
from powerhead.exceptions import CertificationError
from powerhead.kinematics.inverse import solution_from_tilt
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX, ExactCheck
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: The check's stroke is Table 1's, narrowed by this much (m), so that the legs of the exact
#: check's FK pose (within FK_TOLERANCE of the measured ones) are inside the stroke too.
STROKE_GUARD = 1e-9
#: How far (m) the measured legs may differ from the legs of the pose the proof speaks of.
LEG_SLOP = 1e-11

#: Largest nutation of the proof's domain, rad: the exact check's working mode.
THETA_DOMAIN = float(WORKING_MODE_THETA_MAX)


@dataclass(frozen=True)
class FitSettings:
    """Sampling of the fit: knots, phases, radial grid, bisection steps; first slack in m."""

    n_knots: int = 96
    n_gamma: int = 180
    n_r: int = 96
    r_max: float = 0.35
    bisect: int = 30
    slack: float = 0.0015
    max_tries: int = 3
    max_level: int = 40
    max_cells: int = 8_000_000
    degree: int = 2


def _ray_legs(s: FloatArray, r: FloatArray, gamma: FloatArray) -> FloatArray:
    phases = 2.0 * np.pi * np.arange(3) / 3.0
    return s[:, None] + r[:, None] * np.cos(gamma[:, None] - phases[None, :])


def sample_boundary(
    exact: ExactCheck, s_knots: FloatArray, gammas: FloatArray, fit: FitSettings
) -> tuple[FloatArray, FloatArray]:
    """First feasible interval [r_in, r_out] of every (knot, γ) ray; NaN where none. (K, G)."""
    grid_k, grid_g = np.meshgrid(np.arange(s_knots.size), np.arange(gammas.size), indexing="ij")
    ks, gs = grid_k.ravel(), grid_g.ravel()
    r_grid = np.linspace(0.0, fit.r_max, fit.n_r)
    s_all = np.repeat(s_knots[ks], fit.n_r)
    g_all = np.repeat(gammas[gs], fit.n_r)
    r_all = np.tile(r_grid, ks.size)
    ok = exact.inside(_ray_legs(s_all, r_all, g_all)).reshape(ks.size, fit.n_r)
    has = ok.any(axis=1)
    first = np.argmax(ok, axis=1)
    # End of the first feasible run: first infeasible grid point after `first`.
    after = np.where(np.arange(fit.n_r)[None, :] > first[:, None], ~ok, False)
    end = np.where(after.any(axis=1), np.argmax(after, axis=1), fit.n_r - 1)
    step = r_grid[1] - r_grid[0]

    def bisect(inside: FloatArray, outside: FloatArray, rows: np.ndarray) -> FloatArray:
        for _ in range(fit.bisect):
            mid = 0.5 * (inside + outside)
            m_ok = exact.inside(_ray_legs(s_knots[ks[rows]], mid, gammas[gs[rows]]))
            inside = np.where(m_ok, mid, inside)
            outside = np.where(m_ok, outside, mid)
        return inside

    r_in = np.full(ks.size, np.nan)
    r_out = np.full(ks.size, np.nan)
    rows = np.flatnonzero(has)
    start_in = r_grid[first[rows]]
    # Entry: refine between the last infeasible grid point and the first feasible one.
    entry = rows[first[rows] > 0]
    r_in[rows] = start_in
    if entry.size:
        r_in[entry] = bisect(r_grid[first[entry]], r_grid[first[entry]] - step, entry)
    r_out[rows] = bisect(r_grid[end[rows] - 1], r_grid[end[rows]], rows)
    return r_in.reshape(s_knots.size, gammas.size), r_out.reshape(s_knots.size, gammas.size)


def fit_check(
    head: Head,
    r_in: FloatArray,
    r_out: FloatArray,
    s_knots: FloatArray,
    gammas: FloatArray,
    slack: float,
    degree: int = 2,
) -> CertifiedCheck:
    """The table C_j, R_in at the knots (see the module docstring).

    At each knot a linear programme maximises the mean over γ of R(s_k, cos 3γ) subject to
    R ≤ r_out − slack at every sampled γ of the knot. Between knots the table is linear; the
    proof, not the fit, guarantees that it stays inside (a fit that does not is refused and
    redone with a larger slack).
    """
    c3 = np.cos(3.0 * gammas)
    powers = c3[:, None] ** np.arange(degree + 1)[None, :]
    objective = -powers.mean(axis=0)
    k_n = s_knots.size
    coef = np.zeros((k_n, degree + 1))
    coef[:, 0] = -1.0
    ri = np.zeros(k_n)
    for k in range(k_n):
        nb = slice(max(0, k - 1), min(k_n, k + 2))
        # A phase with no feasible ray gets R ≤ −slack there: it is rejected.
        outer = np.where(np.isnan(r_out[k]), 0.0, r_out[k])
        if not (outer > slack).any():
            continue
        # The inner radius: the largest entry of the knot and its neighbours (the hole grows
        # like a square root in s, faster than a chord), among the phases that have a ray.
        inner = float(np.nanmax(r_in[nb]))
        res = linprog(
            objective, A_ub=powers, b_ub=outer - slack, bounds=(None, None), method="highs"
        )
        if not res.success:
            continue
        coef[k] = res.x
        ri[k] = 0.0 if inner <= 0.0 else inner + slack
    # Keep every knot where some phase has room between R_in and R.
    highest = np.array([np.max(powers @ row) for row in coef])
    good = np.flatnonzero((highest > ri) & (highest > 0.0))
    if good.size < 2:
        raise CertificationError(
            f"head {head.name!r}: too few leg-space slices are feasible to fit a check"
        )
    lo, hi = good[0], good[-1] + 1
    return CertifiedCheck(
        q_min=head.limits.q_min + STROKE_GUARD,
        q_max=head.limits.q_max - STROKE_GUARD,
        s_knots=tuple(float(x) for x in s_knots[lo:hi]),
        coef=tuple(tuple(float(x) for x in row) for row in coef[lo:hi]),
        r_in=tuple(float(x) for x in ri[lo:hi]),
        slack=slack,
    )


# -- the proof ---------------------------------------------------------------------------------


def _cell_bounds(
    head: Head,
    z: FloatArray,
    th: FloatArray,
    ps: FloatArray,
    hz: FloatArray,
    ht: FloatArray,
    hp: FloatArray,
    box: OperatingBox,
    check: CertifiedCheck,
) -> tuple[np.ndarray, np.ndarray]:
    """(proven feasible, proven rejected) for cells centred at (z, θ, ψ) with half-widths h."""
    a, e, l_back = head.a, head.e, head.l
    lim = head.limits
    t_sup = np.minimum(th + ht, 0.5 * np.pi)
    sin_t, cos_t = np.sin(t_sup), np.cos(t_sup)
    half = np.sin(0.5 * t_sup)
    d_theta_o = 0.5 * a * sin_t
    d_psi_o = a * (1.0 - cos_t)
    eps_a = hz + (d_theta_o + a) * ht + (d_psi_o + 4.0 * a * half) * hp
    eps_s = hz + (d_theta_o + l_back) * ht + (d_psi_o + l_back * sin_t) * hp
    eps_p = hz + (d_theta_o + e) * ht + (d_psi_o + e * sin_t) * hp
    phi_r = ht + 2.0 * half * hp

    s_ = np.sin(th)
    u, v = s_ * np.cos(ps), s_ * np.sin(ps)
    sol = solution_from_tilt(head, z, u, v, th, ps)
    q = sol.q.T  # (3, N)
    theta_i, alpha_i, beta_i = sol.theta_i.T, sol.alpha_i.T, sol.beta_i.T
    delta = spindle_leg_distance(head, sol)
    z_tool = sol.z_tool

    with np.errstate(invalid="ignore", divide="ignore"):
        phi_w = np.where(eps_a < q, np.arcsin(np.minimum(eps_a / q, 1.0)), np.pi)
        b_alpha = phi_w + phi_r
        lat = np.minimum(np.abs(alpha_i) + b_alpha, 0.5 * np.pi)
        b_beta = np.where(lat < 0.5 * np.pi - 1e-12, b_alpha / np.cos(lat), np.inf)
        feas = np.all(theta_i - phi_w >= lim.theta_i_min, axis=0)
        feas &= np.all(theta_i + phi_w <= lim.theta_i_max, axis=0)
        feas &= np.all(np.abs(alpha_i) + b_alpha <= lim.alpha_max, axis=0)
        feas &= np.all(np.abs(beta_i) + b_beta <= lim.beta_max, axis=0)
        feas &= np.all(delta - (np.maximum(eps_s, eps_p) + eps_a) >= lim.delta_min, axis=0)
        feas &= z_tool + hz + e * sin_t * ht <= lim.z_tool_max
        if box.z_min is not None and box.z_max is not None:
            feas &= (z - hz >= box.z_min) & (z + hz <= box.z_max)
        if box.theta_max is not None:
            feas &= th + ht <= box.theta_max
        feas &= np.isfinite(q).all(axis=0)

        # The check's side: legs move by at most eps_a; their differential part (which moves r)
        # gets from z only the spread of ∂q_i/∂z = cos(leg angle from ez) ∈ [cos Θ, 1].
        leg_tilt = np.minimum(np.max(np.abs(theta_i), axis=0) + np.max(phi_w, axis=0), 0.5 * np.pi)
        # The FK's solution matches the measured legs to FK_TOLERANCE, not exactly: the check
        # side is proven for every leg triple within LEG_SLOP of the pose's legs.
        eps_diff = eps_a - hz * np.cos(leg_tilt) + LEG_SLOP
        eps_a = eps_a + LEG_SLOP
        qt = q.T
        rej = ((qt + eps_a[:, None] < check.q_min) | (qt - eps_a[:, None] > check.q_max)).any(
            axis=1
        )
        ok, r, bound, ri = check.score(qt)
        s_c = qt.mean(axis=1)
        knots = np.asarray(check.s_knots)
        rej |= (s_c + eps_a < knots[0]) | (s_c - eps_a > knots[-1])
        slope = _local_slopes(check, s_c - eps_a, s_c + eps_a)
        dr = math.sqrt(2.0) * eps_diff
        dgamma = np.where(r > dr, np.arcsin(np.minimum(dr / np.maximum(r, 1e-300), 1.0)), np.pi)
        dc3 = np.minimum(2.0, 3.0 * dgamma)
        coef = np.asarray(check.coef)
        knots_arr = np.asarray(check.s_knots)
        d_bound = np.zeros_like(s_c)
        d_poly = np.zeros_like(s_c)
        for j in range(coef.shape[1]):
            c_abs = np.abs(np.interp(s_c, knots_arr, coef[:, j])) + slope["c"][j] * eps_a
            d_bound += slope["c"][j] * eps_a  # |cos 3γ|^j ≤ 1
            d_poly += j * c_abs  # |dR/dc| ≤ Σ j·|C_j|
        d_bound += d_poly * dc3
        rej |= r - dr > bound + d_bound
        ri_c = _interp(check, check.r_in, s_c)
        ri_lo = ri_c - slope["r_in"] * eps_a
        rej |= (
            (ri_lo > 0.0)
            & (r + dr < ri_lo)
            & (_interp(check, check.r_in, s_c - eps_a) > 0)
            & (_interp(check, check.r_in, s_c + eps_a) > 0)
        )
        del ok, ri
    return feas, rej


def _interp(check: CertifiedCheck, values: tuple[float, ...], s: FloatArray) -> FloatArray:
    return np.interp(s, np.asarray(check.s_knots), np.asarray(values))


def _local_slopes(check: CertifiedCheck, s_lo: FloatArray, s_hi: FloatArray) -> dict[str, Any]:
    """Largest |slope| in s of each C_j and of R_in over the knot intervals [s_lo, s_hi] touches."""
    knots = np.asarray(check.s_knots)
    ds = np.diff(knots)
    k_lo = np.clip(np.searchsorted(knots, s_lo, side="right") - 1, 0, ds.size - 1)
    k_hi = np.clip(np.searchsorted(knots, s_hi, side="right") - 1, 0, ds.size - 1)
    span = k_hi - k_lo

    def worst(vals: FloatArray) -> FloatArray:
        slopes = np.abs(np.diff(vals)) / ds
        best = np.maximum(slopes[k_lo], slopes[k_hi])
        for extra in range(1, int(span.max(initial=0))):
            idx = np.minimum(k_lo + extra, ds.size - 1)
            best = np.where(span > extra, np.maximum(best, slopes[idx]), best)
        return best

    coef = np.asarray(check.coef)
    return {
        "c": [worst(coef[:, j]) for j in range(coef.shape[1])],
        "r_in": worst(np.asarray(check.r_in)),
    }


def _split_weights(head: Head, cells: FloatArray, h: FloatArray) -> FloatArray:
    """Per cell and coordinate, how much its half-width adds to the bounds (m)."""
    a = head.a
    t_sup = np.minimum(cells[:, 1] + h[:, 1], 0.5 * np.pi)
    half = np.sin(0.5 * t_sup)
    lever = 0.5 * (head.limits.q_min + head.limits.q_max)
    w_z = np.ones(len(cells))
    w_t = 0.5 * a * np.sin(t_sup) + a + lever
    w_p = a * (1.0 - np.cos(t_sup)) + 4.0 * a * half + 2.0 * half * lever
    return np.stack([w_z, w_t, w_p], axis=1) * h


def prove(
    head: Head,
    check: CertifiedCheck,
    box: OperatingBox,
    fit: FitSettings,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Cover pose space and settle every cell (see the module docstring); returns a summary
    with ``"proven": True`` or the number of unsettled cells left.

    Unsettled cells are halved along the coordinate that adds most to their bounds.
    """
    z_hi = float(check.s_knots[-1])  # an accepted pose has z ≤ s ≤ s_hi
    z_lo = 1e-6
    nz = max(4, math.ceil((z_hi - z_lo) / 0.01))
    nt = math.ceil(THETA_DOMAIN / math.radians(1.0))
    npsi = 144
    hz0 = (z_hi - z_lo) / (2 * nz)
    ht0 = THETA_DOMAIN / (2 * nt)
    hp0 = math.pi / npsi
    cz, ct, cp = np.meshgrid(
        z_lo + hz0 * (2 * np.arange(nz) + 1),
        ht0 * (2 * np.arange(nt) + 1),
        hp0 * (2 * np.arange(npsi) + 1),
        indexing="ij",
    )
    cells = np.stack([cz.ravel(), ct.ravel(), cp.ravel()], axis=1)
    h = np.tile([hz0, ht0, hp0], (len(cells), 1))
    rounds = []
    total = 0
    left = cells
    for level in range(fit.max_level + 1):
        keep_c, keep_h = [], []
        for start in range(0, len(cells), CHUNK):
            c, hh = cells[start : start + CHUNK], h[start : start + CHUNK]
            feas, rej = _cell_bounds(
                head, c[:, 0], c[:, 1], c[:, 2], hh[:, 0], hh[:, 1], hh[:, 2], box, check
            )
            bad = ~(feas | rej)
            keep_c.append(c[bad])
            keep_h.append(hh[bad])
        left = np.concatenate(keep_c)
        left_h = np.concatenate(keep_h)
        total += len(cells)
        rounds.append({"round": level, "cells": len(cells), "unsettled": len(left)})
        if progress is not None:
            progress(f"round {level}: {len(cells)} cells, {len(left)} unsettled")
        if len(left) == 0:
            return {"proven": True, "rounds": rounds, "cells_checked": total}
        if level == fit.max_level or 2 * len(left) > fit.max_cells:
            break
        dim = np.argmax(_split_weights(head, left, left_h), axis=1)
        step = np.zeros_like(left_h)
        step[np.arange(len(left)), dim] = 0.5 * left_h[np.arange(len(left)), dim]
        new_h = left_h.copy()
        new_h[np.arange(len(left)), dim] *= 0.5
        cells = np.concatenate([left - step, left + step])
        h = np.concatenate([new_h, new_h])
    return {
        "proven": False,
        "rounds": rounds,
        "cells_checked": total,
        "unsettled": len(left),
        "unsettled_cells": (left, left_h),
    }


def derive_certified_check(
    head: Head,
    box: OperatingBox | None = None,
    fit: FitSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> CertifiedCheck:
    """Fit the closed form for ``head`` and ``box`` and prove it; raises CertificationError.

    Takes about 15-30 s for the paper's head on 2 cores.
    """
    box = box or OperatingBox()
    fit = fit or FitSettings()
    exact = ExactCheck(head, box)
    start = time.perf_counter()
    # Leg-space range of s: from the legs of the box's corners, widened.
    lim = head.limits
    s_knots = np.linspace(lim.q_min, lim.q_max, fit.n_knots)
    gammas = np.linspace(0.0, 2.0 * np.pi, fit.n_gamma, endpoint=False)
    r_in, r_out = sample_boundary(exact, s_knots, gammas, fit)
    slack = fit.slack
    for attempt in range(fit.max_tries):
        check = fit_check(head, r_in, r_out, s_knots, gammas, slack, fit.degree)
        summary = prove(head, check, box, fit, progress)
        summary.update(
            {
                "attempt": attempt + 1,
                "slack_m": slack,
                "seconds": time.perf_counter() - start,
                "box": box.describe(),
                "statement": "every pose (z_platform > 0, theta < 75 deg) whose legs the check "
                "accepts satisfies every Table 1 limit"
                + ("" if box.is_whole_workspace else " and the box"),
            }
        )
        if summary["proven"]:
            return replace(check, certificate=summary)
        summary.pop("unsettled_cells", None)
        slack *= 2.0
    raise CertificationError(
        f"head {head.name!r}: no certified check found (last slack {slack / 2:.3g} m left "
        f"{summary.get('unsettled')} cells unsettled)"
    )
