"""Derivation and proof of the certified check (:mod:`powerhead.limits.checks.certified_check`).

**Claim.** Every pose x = (z_platform, θ, ψ) of the working mode (z ≥ 0, 0 ≤ θ ≤ 75°, which
contains every converged FK solution) whose legs q(x) the check accepts satisfies every Table 1
limit (and the box). It needs no FK uniqueness. The check is judged on measured legs within
1e-11 m (LEG_SLOP) of q(x), since the exact check's FK matches the measured legs to 1e-12 m.

**Symmetry.** The head is D3-symmetric: turning a pose by ψ → ψ + 120° turns the head onto
itself and cycles the legs, and ψ → −ψ mirrors it and swaps legs 2 and 3. Every Table 1 limit is
the same for every leg, and the check depends on the legs only through s, ρ and
c = 3√6·d1·d2·d3/ρ³, which are symmetric functions of the legs in exact arithmetic (the
rounding budget below holds for any order). So the claim on ψ ∈ [0°, 60°] implies it for every
ψ; the tests check the symmetry of the legs and margins numerically.

**Covering.** The domain z ∈ [0, s_hi] (an accepted pose has z ≤ s ≤ s_hi, since each leg is
at least its A_i's height and the heights average to z), θ ∈ [0, 75°], ψ ∈ [0°, 60°] is covered
by cells (boxes). A cell is settled when either

- every non-stroke margin (the check tests the stroke itself) is proven ≥ 0 on the whole cell:
  m(x) ≥ m(x_c) − B_m, with B_m a rigorous bound of the margin's change over the cell; or
- the check is proven to reject every leg triple within ε of the legs of any pose of the cell.

Unsettled cells are halved along the coordinate whose halves settle most (weighed against how
far each coordinate moves the joints), chunk by chunk; the proof succeeds when no cell is left,
and fails past a cell count or a time limit.

**Bounds** (cell half-widths h, θ⁺ = the cell's largest θ; each is a sup of a derivative over
the cell, so the mean-value theorem makes it a bound of the change):

- |∂A_i/∂z| = 1, |∂A_i/∂θ| ≤ a/2·sin θ⁺ + a, |∂A_i/∂ψ| ≤ a(1 − cos θ⁺) + 4a·sin(θ⁺/2)
  (R = Rz(ψ)Rx(θ)Rz(−ψ): ∂R/∂θ is a unit-rate rotation, ∂R/∂ψ = [ez]×E − E[ez]× with
  |E| = |R − I| = 2 sin(θ/2); the platform centre's parasitic motion adds the a/2 and
  a(1 − cos θ) terms);
- S = O' − l·w and P = O' + e·w likewise with l or e in place of a (|∂w/∂θ| = 1,
  |∂w/∂ψ| = sin θ); the platform frame turns by at most φ_R = h_θ + 2 sin(θ⁺/2)·h_ψ;
- every leg changes by at most ε_A = h_z + m_A, m_A = |∂A/∂θ|h_θ + |∂A/∂ψ|h_ψ; the leg
  direction turns by at most φ_w = atan(h_z·sin Θ_i/(q_i − h_z)) + asin(m_A/(q_i − h_z)) (the z
  move first, of which only the part across the leg, Θ_i its angle from ez at the centre, turns
  it; then the rest, from a leg at least q_i − h_z long); θ_i (an angle in the leg's plane) by
  φ_w, or, where that does not settle the cell, from its values at the cell's 8 corners less
  the multilinear interpolation remainder Σ_j h_j²/2·sup|∂²θ_i/∂x_j²| (θ_i is the angle of the
  leg vector d in its plane, so |∂²θ_i| ≤ |∂²d|/|d| + 2|∂d|²/|d|², with |d| ≥ q_i − ε_A and the
  bounds of ∂A and ∂²A above and below; the turn bound was 9 to 17 times θ_i's real change where
  θ_max binds on the a > b head of benchmarks/bench_heads.py); α_i (a latitude) by
  φ_w + φ_R; β_i (a longitude) by (φ_w + φ_R)/cos(|α_i| + φ_w + φ_R);
  δ_i (a distance between segments) by h_z (a z move translates S, P and A_i alike and leaves
  B_i: as if B_i alone moved by h_z) plus the θ, ψ displacements of the ends,
  max(ε_S, ε_P) − h_z + ε_A − h_z; or, where that does not settle the cell, from the centre's
  closest points p* = (μ*, t*) of the spindle X(μ) and the leg Y(t) = B_i + t(A_i − B_i):
  X − Y moves by (1 − t)ΔO' + s_μ·Δw − t·Δ(R a_i), at most E(p) = (1 − t)ε_O + |s_μ|φ_w' +
  t·a·φ_a' (s_μ the point's place on the axis, ε_O the platform centre's move, φ_w' and φ_a'
  the turns of w and of R a_i per unit length), Lipschitz in p with constant g; D² is
  quadratic in p, so D² ≥ δ_c² + λ|p − p*|² (λ the smallest eigenvalue of its Hessian's half),
  and δ ≥ δ_c·sqrt(1 − g²/λ) − E(p*) when 4g² < λ (about 2.2 times tighter at the cells that
  bounded the paper head's proof, which take a third of the cells and of the time);
  z_tool by h_z + e·sin θ⁺·h_θ.

On the check's side, with ε = ε_A + LEG_SLOP: each leg within ε; s by its extremes at the
cell's 8 corners widened by the tensor-product interpolation remainder Σ_j h_j²/2·sup|∂²s/∂x_j²|
(|∂²q/∂x²| ≤ |∂²A/∂x²| + |∂A/∂x|²/q, with |∂²A/∂θ²| ≤ 1.5a and
|∂²A/∂ψ²| ≤ 2a(1 − cos θ⁺) + 8a·sin(θ⁺/2)), and never wider than ε; the deviation
vector d (|d| = ρ) within √(8/3)·(ε_A − h_z + LEG_SLOP) + (√3/2)·h_z·(1 − cos Θ), where the
common z motion enters only through the spread of ∂q_i/∂z ∈ [cos Θ, 1] (Θ bounds the legs'
angle from ez); r = ρ/√(3/2) within that over √(3/2); the phase 3γ within 3·asin(|Δd|/ρ), and
c = cos 3γ within the exact range of cos over that arc, and the check's warped phase
w = c/(1 + √(1 − c²)) between its values at c's ends (it is monotone in c), widened by ROUND_W =
1e-9 for the check's rounding of w. In every table cell the (s, w) rectangle touches, one of
r > R, r < R_in or R < R_in must hold throughout, by the exact extremes of R, R_in and R − R_in
there (a bilinear function's extremes on a rectangle lie at its corners;
over many table cells, one of the three must hold over all of them, bounded by the node columns
interpolated in s at each table row's clipped ends: on a table cell the bilinear value is linear
in c's coordinate between two node columns and linear in s's).

**Rounding.** The check's arithmetic is bounded per operation (relative error u = 2⁻⁵³, legs in
[0.4, 1] m): s and d_i within 3u; ρ within 4u·|q| ≈ 1e-15 m; c within 10u + 4e-15 m/ρ, and w
within 20u + 2e-15 m/ρ (measured against 40-digit arithmetic by the tests); the table
coordinate within 1e-13 and the bilinear value within 1e-14 m. The proof widens r, R and R_in by
ROUND_R = 1e-9 m, c by ROUND_C = 1e-9 where ρ ≥ 1e-5 m (elsewhere c may be anything in
[−1, 1]), and s by 1e-12 m; its own centre margins are required ≥ ROUND_M = 1e-12.

**Repair.** When the proof fails, the table cells where unsettled cells lie get a doubled local
slack and the tables are fitted again, up to FitSettings.max_tries times.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from powerhead.exceptions import CertificationError, MemoryStopped, ProofStopped
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.certificate.cell_kernel import (
    G_A,
    G_AMAX,
    G_E,
    G_L,
    N_GEO,
    settle_cells,
)
from powerhead.limits.certificate.fit import (
    LAST_RESORT_SHARE,
    Boundary,
    FitSettings,
    fit_check,
    sample_boundary,
    settings_for,
    within_memory,
)
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX, ExactCheck
from powerhead.limits.checks.exact_kernel import kernel_params
from powerhead.resident import peak_resident_mb
from powerhead.robot.head import Head

#: Largest nutation of the proof's domain, rad: the exact check's working mode.
THETA_DOMAIN = float(WORKING_MODE_THETA_MAX)
#: The ψ range the proof covers (the head's D3 symmetry gives the rest).
PSI_DOMAIN = math.pi / 3.0
#: Cells refined at a time.
PROOF_CHUNK = 500_000
#: Tries of a derivation that may stop at a false accept before the fit's own tries (each is
#: cheap: it ends where the refinement first meets a pose the check must not accept).
MAX_EARLY_STOPS = 8
#: The most unsettled cells the proof keeps (48 bytes each: about 0.2 GB): past it the region
#: does not settle at this slack, and the proof stops rather than grow without bound.
MAX_OPEN_CELLS = 4_000_000

Progress = Callable[[float, str], None]


def _geometry(head: Head) -> np.ndarray:
    geo = np.zeros(N_GEO)
    geo[G_A], geo[G_E], geo[G_L], geo[G_AMAX] = head.a, head.e, head.l, head.limits.alpha_max
    return geo


def _split_weights(head: Head, cells: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Per cell and coordinate, how much its half-width moves the joints (m)."""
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
    progress: Progress | None = None,
    deadline: float = math.inf,
    open_cells: tuple[np.ndarray, np.ndarray] | None = None,
    stop_at_counterexample: bool = False,
) -> dict[str, Any]:
    """Cover the domain and settle every cell (see the module docstring); returns a summary
    with ``"proven": True``, or False with the unsettled cells (centres, half-widths).

    ``open_cells`` (centres, half-widths) resumes a proof: only they are settled, the rest of
    the domain being settled already for a check that accepts at least what ``check``
    accepts (see :func:`_last_resort`).

    With ``stop_at_counterexample``, the legs at the centres of the cells each split leaves
    open are judged by the check and by the exact check; at the first that the check accepts
    and the exact check rejects (a false accept: no proof of this check can succeed), the
    proof stops (``"stopped_by": "counterexample"``) and the summary's
    ``"counterexample_cells"`` are the open cells with such centres, for the slack's repair."""
    p = kernel_params(head, box, THETA_DOMAIN)
    geo = _geometry(head)
    ct = check.ct
    z_hi = check.s_hi
    nz = max(4, math.ceil(z_hi / 0.01))
    nt = math.ceil(math.degrees(THETA_DOMAIN))
    npsi = 24
    h0 = np.array([z_hi / (2 * nz), THETA_DOMAIN / (2 * nt), PSI_DOMAIN / (2 * npsi)])
    cz, ct_, cp = np.meshgrid(
        h0[0] * (2 * np.arange(nz) + 1),
        h0[1] * (2 * np.arange(nt) + 1),
        h0[2] * (2 * np.arange(npsi) + 1),
        indexing="ij",
    )
    cells = np.stack([cz.ravel(), ct_.ravel(), cp.ravel()], axis=1)
    h = np.tile(h0, (len(cells), 1))
    volume = float(np.prod(2 * h0)) * len(cells)
    if open_cells is not None:
        cells, h = open_cells
        if time.perf_counter() > deadline:  # no time to resume: all of them stay open
            return {
                "proven": False,
                "stopped_by": "time",
                "cells_checked": 0,
                "seconds": 0.0,
                "unsettled": len(cells),
                "unsettled_volume_fraction": float(np.prod(2 * h, axis=1).sum()) / volume,
                "unsettled_cells": (cells, h),
            }
    start = time.perf_counter()
    code = np.empty(len(cells), dtype=np.int64)
    settle_cells(p, geo, ct, cells, h, code)
    total = len(cells)
    open_volume = float(np.prod(2 * h[code == 0], axis=1).sum())
    # A work list of unsettled chunks, refined chunk by chunk (newest first), so that memory
    # stays bounded by the refinement front of a chunk rather than of the whole domain.
    work = [(cells[code == 0], h[code == 0])]
    peak_open = int((code == 0).sum())  # the most cells open at once
    reported = start
    stopped = ""
    exact = ExactCheck(head, box) if stop_at_counterexample else None
    counterexamples: tuple[np.ndarray, np.ndarray] | None = None
    pending = len(work[0][0])
    while work:
        c, hh = work.pop()
        if len(c) > PROOF_CHUNK:
            work.extend(
                (c[k : k + PROOF_CHUNK], hh[k : k + PROOF_CHUNK])
                for k in range(0, len(c), PROOF_CHUNK)
            )
            continue
        now = time.perf_counter()
        within_memory(fit, f"the proof of {head.name!r}")
        if total > fit.max_cells or now > deadline or pending > MAX_OPEN_CELLS:
            work.append((c, hh))
            stopped = "cells" if total > fit.max_cells else "time" if now > deadline else "memory"
            break
        left, left_h, tested = _split(p, geo, ct, head, c, hh)
        if exact is not None and len(left):
            if _accepted_wrongly(head, check, exact, left).any():
                work.append((left, left_h))
                stopped = "counterexample"
                counterexamples = _false_accepts(head, check, exact, work)
                total += tested
                break
        pending += len(left) - len(c)
        total += tested
        open_volume -= float(np.prod(2 * hh, axis=1).sum() - np.prod(2 * left_h, axis=1).sum())
        peak_open = max(peak_open, pending)
        if len(left):
            work.append((left, left_h))
        if progress is not None and (now - reported > 0.5 or not work):
            reported = now
            progress(1.0 - open_volume / volume, f"{total} cells tested, {pending} open")
    seconds = time.perf_counter() - start
    if not work:
        return {
            "proven": True,
            "cells_checked": total,
            "seconds": seconds,
            "peak_open_cells": peak_open,
        }
    left = np.concatenate([w[0] for w in work])
    left_h = np.concatenate([w[1] for w in work])
    out = {
        "proven": False,
        "stopped_by": stopped,
        "cells_checked": total,
        "seconds": seconds,
        "unsettled": len(left),
        "unsettled_volume_fraction": float(np.prod(2 * left_h, axis=1).sum()) / volume,
        "unsettled_cells": (left, left_h),
        "peak_open_cells": max(peak_open, len(left)),
    }
    if counterexamples is not None:
        out["counterexamples"] = len(counterexamples[0])
        out["counterexample_cells"] = counterexamples
    return out


def _false_accepts(
    head: Head,
    check: CertifiedCheck,
    exact: ExactCheck,
    work: list[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """The open cells of the work list whose centres' legs ``check`` accepts and ``exact``
    rejects (centres, half-widths), chunk by chunk: every false accept the refinement has
    reached so far, so that one repair covers them all."""
    found, found_h = [], []
    for cells, h in work:
        for k in range(0, len(cells), PROOF_CHUNK):
            c, hh = cells[k : k + PROOF_CHUNK], h[k : k + PROOF_CHUNK]
            wrong = _accepted_wrongly(head, check, exact, c)
            found.append(c[wrong])
            found_h.append(hh[wrong])
    return np.concatenate(found), np.concatenate(found_h)


def _accepted_wrongly(
    head: Head, check: CertifiedCheck, exact: ExactCheck, cells: np.ndarray
) -> np.ndarray:
    """Which cells' centres have legs that ``check`` accepts and ``exact`` rejects."""
    q = leg_lengths(head, cells[:, 0], cells[:, 1], cells[:, 2])
    return check.inside(q) & ~exact.inside(q)


def _split(
    p: np.ndarray, geo: np.ndarray, ct: np.ndarray, head: Head, cells: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """Halve every cell along the coordinate whose halves settle most, weighed against how much
    each coordinate moves the joints; returns the halves left unsettled and the cells tested.
    (Halving along the coordinate that moves the joints most, testing two halves rather than
    six, tests four times the cells on the paper's box and takes three times as long.)"""
    n = len(cells)
    kids, kids_h = [], []
    for dim in range(3):
        step = np.zeros_like(h)
        step[:, dim] = 0.5 * h[:, dim]
        half = h.copy()
        half[:, dim] *= 0.5
        kids.append(np.concatenate([cells - step, cells + step]))
        kids_h.append(np.concatenate([half, half]))
    all_c = np.concatenate(kids)
    all_h = np.concatenate(kids_h)
    code = np.empty(len(all_c), dtype=np.int64)
    settle_cells(p, geo, ct, all_c, all_h, code)
    settled = (code != 0).reshape(3, 2, n).sum(axis=1)  # (dim, cell)
    weight = _split_weights(head, cells, h).T  # (dim, cell)
    # A halving that settles a child wins, unless another coordinate is much wider: halving
    # one coordinate for ever, settling a sliver each time, would never finish.
    best = np.argmax(settled + 1.5 * weight / weight.max(axis=0, keepdims=True), axis=0)
    pick = np.zeros((3, 2, n), dtype=bool)
    pick[best, :, np.arange(n)] = True
    keep = pick.ravel() & (code == 0)
    return all_c[keep], all_h[keep], len(all_c)


def _table_indices(
    head: Head, check: CertifiedCheck, cells: np.ndarray
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per chunk of pose ``cells`` (bounded memory: a chunk's legs at a time), the table cells
    (j, k) where the centres map, and the rows j of the centres whose c is undefined (ρ ≈ 0)."""
    n_s, n_c = check.n_s, check.n_c
    for start in range(0, len(cells), PROOF_CHUNK):
        part = cells[start : start + PROOF_CHUNK]
        _, pieces = check.pieces(leg_lengths(head, part[:, 0], part[:, 1], part[:, 2]))
        u, w = pieces[:, 5], pieces[:, 2]
        ok = np.isfinite(u) & np.isfinite(w)
        j = np.clip(np.floor(u[ok]).astype(int), 0, n_s - 1)
        k = np.clip(np.floor((w[ok] + 1.0) * 0.5 * n_c).astype(int), 0, n_c - 1)
        rows = np.clip(np.floor(u[np.isfinite(u) & ~np.isfinite(w)]).astype(int), 0, n_s - 1)
        yield j, k, rows


def _with_neighbours(marked: np.ndarray) -> np.ndarray:
    """The marked (n_s, n_c) table cells and the eight around each."""
    n_s, n_c = marked.shape
    grown = np.zeros((n_s + 2, n_c + 2), dtype=bool)
    for dj in (0, 1, 2):
        for dk in (0, 1, 2):
            grown[dj : dj + n_s, dk : dk + n_c] |= marked
    return grown[1:-1, 1:-1]


def _table_cells_hit(head: Head, check: CertifiedCheck, cells: np.ndarray) -> np.ndarray:
    """(n_s, n_c) the table cells where the centres of pose ``cells`` map, and their
    neighbours; a centre whose c is undefined (ρ ≈ 0) marks its whole row of c."""
    hit = np.zeros((check.n_s, check.n_c), dtype=bool)
    for j, k, rows in _table_indices(head, check, cells):
        hit[j, k] = True
        hit[rows, :] = True
    return _with_neighbours(hit)


def _repair_slack(
    head: Head, check: CertifiedCheck, bd: Boundary, slack: np.ndarray, cells: np.ndarray
) -> np.ndarray:
    """The samples' slack (m) doubled in the table cells (and their neighbours) where the
    unsettled cells' centres lie."""
    hit = _table_cells_hit(head, check, cells)
    return np.where(_samples_in(bd, hit), 2.0 * slack, slack)


def _samples_in(bd: Boundary, cells: np.ndarray) -> np.ndarray:
    """Which of the fit's boundary samples lie in the marked (n_s, n_c) table cells (a sample
    on a cell's edge belongs to both sides)."""
    sj = np.clip(np.floor(bd.u).astype(int), 0, bd.n_s - 1)
    sk = np.clip(np.floor(bd.v).astype(int), 0, bd.n_c - 1)
    mark = cells[sj, sk] | cells[np.clip(sj - (bd.u == sj), 0, None), sk]
    mark |= cells[sj, np.clip(sk - (bd.v == sk), 0, None)]
    return mark


#: The outer table's value at the nodes of an emptied table cell (m): every r >= 0 exceeds it.
EMPTY_R = -1.0
#: The share of the open cells whose busiest table cells a last-resort round empties.
HOT_SHARE = 0.5


def _hot_table_cells(
    head: Head, check: CertifiedCheck, cells: np.ndarray, emptied: np.ndarray
) -> np.ndarray:
    """(n_s, n_c) the fewest table cells, not yet emptied, in which the centres of
    :data:`HOT_SHARE` of the open ``cells`` lie, busiest first, with their neighbours; where
    the proof is stuck, open cells crowd."""
    n_c = check.n_c
    counts = np.zeros(check.n_s * n_c)
    for j, k, _ in _table_indices(head, check, cells):
        counts += np.bincount(j * n_c + k, minlength=counts.size)
    counts[emptied.ravel()] = 0.0
    order = np.argsort(-counts, kind="stable")
    covered = np.cumsum(counts[order])
    if covered.size == 0 or covered[-1] == 0:
        return _table_cells_hit(head, check, cells)
    take = order[: int(np.searchsorted(covered, HOT_SHARE * covered[-1])) + 1]
    hot = np.zeros(counts.size, dtype=bool)
    hot[take] = True
    return _with_neighbours(hot.reshape(check.n_s, n_c))


def _emptied(check: CertifiedCheck, cells: np.ndarray) -> CertifiedCheck:
    """``check`` with the outer table at :data:`EMPTY_R` on every node of the marked
    (n_s, n_c) table cells: it rejects every leg triple there. R only decreases (a bilinear
    interpolant's weights are >= 0), so it accepts a subset of what ``check`` accepts."""
    outer = np.array(check.outer, dtype=float)
    nodes = np.zeros(outer.shape, dtype=bool)
    for dj in (0, 1):
        for dk in (0, 1):
            nodes[dj : dj + cells.shape[0], dk : dk + cells.shape[1]] |= cells
    outer[nodes] = np.minimum(outer[nodes], EMPTY_R)
    return replace(check, outer=tuple(tuple(row) for row in outer.tolist()))


def _last_resort(
    head: Head,
    check: CertifiedCheck,
    box: OperatingBox,
    fit: FitSettings,
    bd: Boundary,
    open_cells: tuple[np.ndarray, np.ndarray],
    progress: Progress | None,
    deadline: float,
) -> tuple[CertifiedCheck, dict[str, Any]]:
    """A proven check that accepts less: the table cells where the proof of ``check`` is stuck
    (where its open cells crowd, :func:`_hot_table_cells`) are emptied (:func:`_emptied`) and
    only the open cells are proven again, round after round, the emptied set grown by a ring
    when a round marks nothing new.

    Sound: the cells the earlier rounds settled stay settled for the smaller check (a cell
    proven feasible does not depend on the check; one proven rejected stays rejected, since R
    only decreases), so the resumed proof completes a proof of the whole domain. It ends:
    each round empties at least one more table cell, and a check with every cell emptied
    rejects every pose. One deadline (the derivation's budget, :attr:`FitSettings.
    total_seconds`) covers every round.

    Raises:
        ProofStopped: the rounds ran past the deadline.
    """
    emptied = np.zeros((check.n_s, check.n_c), dtype=bool)
    summary: dict[str, Any] = {}
    for rounds in range(1, check.n_s * check.n_c + 2):
        hit = _hot_table_cells(head, check, open_cells[0], emptied) | emptied
        if not (hit & ~emptied).any():  # nothing new: grow the emptied set by a ring
            hit = _with_neighbours(emptied) if emptied.any() else np.ones_like(emptied)
        emptied = hit
        check = _emptied(check, emptied)
        summary = prove(head, check, box, fit, progress, deadline, open_cells)
        if summary["proven"]:
            feasible = bd.r_out > 0
            given_up = _samples_in(bd, emptied) & feasible
            summary["last_resort"] = {
                "rounds": rounds,
                "emptied_table_cells": int(emptied.sum()),
                "table_cells": int(emptied.size),
                "feasible_rays_given_up": float(given_up.sum() / max(1, feasible.sum())),
            }
            return check, summary
        if summary["stopped_by"] == "time":
            break
        open_cells = summary.pop("unsettled_cells")
    raise ProofStopped(
        f"head {head.name!r}: the last resort (a smaller check) ran past the derivation's time "
        f"budget of {fit.total_seconds:g} s with {summary.get('unsettled')} cells open (more "
        "time may prove it: --max-seconds)"
    )


def derive_certified_check(
    head: Head,
    box: OperatingBox | None = None,
    fit: FitSettings | None = None,
    progress: Progress | None = None,
) -> CertifiedCheck:
    """Fit the tables for ``head`` and ``box`` and prove them. The whole derivation has one
    time budget, ``fit.total_seconds``: each try (fit and proof) gets at most
    ``fit.max_seconds`` of it, and the tries end early enough to leave the last resort
    :data:`~powerhead.limits.certificate.fit.LAST_RESORT_SHARE` of the budget.

    About 1 to 5 minutes for the paper's head on 2 cores (the whole workspace is the longer).

    When no try proves, the last resort (:func:`_last_resort`, unless ``fit.last_resort`` is
    off) proves a smaller check: it rejects every leg triple in the table cells where the
    proof could not settle, and its certificate's ``last_resort`` says how many, and what share
    of the fit's feasible rays it gives up (``describe()`` states it).

    Raises:
        ProofStopped: the budget ran out (in the boundary sampling, or in the last resort),
            or, without the last resort, the last try stopped at its time, cell or memory
            limit (more time may prove it: not a property of the head).
        CertificationError: no check proven and the last resort is off.
    """
    box = box or OperatingBox()
    fit = fit or settings_for(box)
    exact = ExactCheck(head, box)
    start = time.perf_counter()
    budget_end = start + fit.total_seconds
    tries_end = budget_end - (LAST_RESORT_SHARE * fit.total_seconds if fit.last_resort else 0.0)
    try:
        bd = sample_boundary(head, exact, fit, budget_end)
    except MemoryStopped:
        raise
    except ProofStopped as exc:
        raise ProofStopped(
            f"head {head.name!r}: the derivation's time budget of {fit.total_seconds:g} s ran "
            "out while sampling the boundary (more time may prove it: --max-seconds)"
        ) from exc
    slack = np.full(bd.u.size, fit.slack)
    summary: dict[str, Any] = {}
    open_cells: tuple[np.ndarray, np.ndarray] | None = None
    tries: list[dict[str, Any]] = []
    stuck = False  # two full tries in a row left the same cells open
    last_full: tuple[np.ndarray, np.ndarray] | None = None  # the open cells of the last full try
    full = 0  # tries that ran to their end (or to a limit): fit.max_tries of them at most
    early_left = MAX_EARLY_STOPS
    attempt = 0
    while full < fit.max_tries:
        deadline = min(time.perf_counter() + fit.max_seconds, tries_end)
        check = fit_check(head, bd, slack, fit.outer_envelope)
        # A try that meets a false accept stops there (no proof of it can succeed) and does
        # not count as one of the fit's tries, up to MAX_EARLY_STOPS of them; the last try,
        # whose open cells the last resort works from, runs to its end.
        early = full + 1 < fit.max_tries and early_left > 0
        summary = prove(head, check, box, fit, progress, deadline, stop_at_counterexample=early)
        summary.update(_statement(head, box, fit, slack, attempt, start))
        tries.append(_try_record(summary))
        summary["tries"] = tries
        attempt += 1
        if summary["proven"]:
            return replace(check, certificate=summary)
        open_cells = summary.pop("unsettled_cells")
        wrong = summary.pop("counterexample_cells", None)
        if wrong is None:
            full += 1
            if _same_cells(last_full, open_cells):
                # The repair changed the tables and left the very same cells open: what keeps
                # them open is not the slack there, and another repair would fail alike.
                stuck = True
                break
            last_full = open_cells
        else:
            early_left -= 1
        if time.perf_counter() >= tries_end:
            break  # the rest of the budget is the last resort's
        if full < fit.max_tries:
            where = open_cells[0] if wrong is None else wrong[0]
            slack = _repair_slack(head, check, bd, slack, where)
    what = (
        f"head {head.name!r}: no check proven at the fit's slack ({summary.get('unsettled')} "
        f"cells, {100 * summary.get('unsettled_volume_fraction', 0.0):.2g} % of the domain, "
        f"unsettled after {summary.get('attempt')} fits and {time.perf_counter() - start:.0f} s"
        + ("; a repair of the slack left the same cells open" if stuck else "")
    )
    limit = {
        "time": f"its time limit ({fit.max_seconds:g} s a try, {fit.total_seconds:g} s in all)",
        "memory": f"the bound of {MAX_OPEN_CELLS} open cells",
        "cells": f"the limit of {fit.max_cells} cells tested",
        "counterexample": "a false accept, with no time left in the budget to repair it",
    }.get(summary.get("stopped_by", ""))
    if not fit.last_resort or open_cells is None:
        if limit:  # its time, cell or memory limit: no property of the head
            raise ProofStopped(f"{what}; the last try stopped at {limit})")
        raise CertificationError(what + ")")
    smaller, last = _last_resort(head, check, box, fit, bd, open_cells, progress, budget_end)
    last.update(_statement(head, box, fit, slack, attempt - 1, start))
    last["tries"] = tries
    last["last_resort"]["why"] = what + (f"; stopped at {limit})" if limit else ")")
    return replace(smaller, certificate=last)


def _same_cells(
    a: tuple[np.ndarray, np.ndarray] | None, b: tuple[np.ndarray, np.ndarray] | None
) -> bool:
    """Whether two tries left exactly the same open cells (centres and half-widths)."""
    if a is None or b is None:
        return False
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def _try_record(summary: dict[str, Any]) -> dict[str, Any]:
    """What the certificate keeps of one try: how it ended, its cells and its time."""
    keys = ("proven", "stopped_by", "cells_checked", "seconds", "unsettled", "counterexamples",
            "peak_open_cells")  # fmt: skip
    return {k: summary[k] for k in keys if k in summary}


def _statement(
    head: Head, box: OperatingBox, fit: FitSettings, slack: np.ndarray, attempt: int, start: float
) -> dict[str, Any]:
    """The certificate's account of a try: which, its slack, the time so far, the claim."""
    return {
        "attempt": attempt + 1,
        "slack_m": fit.slack,
        "largest_slack_m": float(slack.max()),
        "repaired_samples": int((slack > fit.slack).sum()),
        "seconds": time.perf_counter() - start,
        "peak_resident_mb": round(peak_resident_mb(), 1),
        "box": box.describe(),
        "statement": "every pose (z_platform >= 0, theta <= "
        f"{math.degrees(THETA_DOMAIN):g} deg) whose legs the check accepts satisfies "
        "every Table 1 limit" + ("" if box.is_whole_workspace else " and the box"),
    }
