"""The proven check is the check that runs: the kernel's pieces (what the proof reads), the
batch kernel, the scalar path and the generated C decide alike on 10⁶ samples, a third of them
within 1e-9 m of the check's own boundary; and the proof's cell test never calls rejected what
the kernel accepts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import compile_c_check, run_c_check

from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.certificate.cell_kernel import settle_cells
from powerhead.limits.certificate.fit import ray_legs
from powerhead.limits.certificate.proof import THETA_DOMAIN, _geometry
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.exact_kernel import kernel_params
from powerhead.limits.controller.core_files import certified_check_c
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.head import Head, Limits

N = 1_000_000


def _on_the_boundary(check: CertifiedCheck, n: int, rng: np.random.Generator) -> np.ndarray:
    """Legs whose r lies within 1e-9 m of R(s, cos 3γ) or of R_in(s, cos 3γ), at random s
    (a twentieth exactly on the table's knots) and phases."""
    s = rng.uniform(check.s_lo, check.s_hi, n)
    knots = check.s_lo + check.ds * np.arange(check.n_s + 1)
    s[: n // 20] = rng.choice(knots, n // 20)
    gamma = rng.uniform(0.0, 2.0 * np.pi, n)
    # R and R_in depend on s and the phase only: read them at r = 1 mm.
    _, pieces = check.pieces(ray_legs(s, np.full(n, 1e-3), gamma))
    outer, inner = pieces[:, 3], pieces[:, 4]
    target = np.where((rng.random(n) < 0.3) & (inner > 0.0), inner, outer)
    target = np.maximum(target, 0.0) + rng.uniform(-1e-9, 1e-9, n)
    return ray_legs(s, np.maximum(target, 0.0), gamma)


@pytest.fixture(scope="module")
def check() -> CertifiedCheck:
    return certified_check_for(Head())


@pytest.fixture(scope="module")
def samples(check: CertifiedCheck) -> np.ndarray:
    rng = np.random.default_rng(2024)
    n_near = N // 3
    z = rng.uniform(0.35, 0.95, N - n_near - 400)
    th = np.radians(rng.uniform(0, 60, z.size))
    ps = rng.uniform(0, 2 * np.pi, z.size)
    q = np.vstack(
        [
            leg_lengths(Head(), z, th, ps),
            _on_the_boundary(check, n_near, rng),
            # Stroke ends, within 1e-9 m, and bad values.
            np.column_stack(
                [check.q_min + rng.uniform(-1e-9, 1e-9, 100), np.full(100, 0.7), np.full(100, 0.7)]
            ),
            np.column_stack(
                [np.full(100, 0.7), check.q_max + rng.uniform(-1e-9, 1e-9, 100), np.full(100, 0.8)]
            ),
            np.tile(
                [[np.nan, 0.7, 0.7], [0.7, np.inf, 0.7], [0.7, 0.7, -np.inf], [0.6, 0.6, 0.6]],
                (50, 1),
            ),
        ]
    )
    return np.ascontiguousarray(q)


def test_near_boundary_samples_are_near_the_boundary(
    check: CertifiedCheck, samples: np.ndarray
) -> None:
    near = samples[N - N // 3 - 400 : N - 400]
    inside, pieces = check.pieces(near)
    r, outer, inner = pieces[:, 1], pieces[:, 3], pieces[:, 4]
    gap = np.minimum(np.abs(r - outer), np.abs(r - np.where(inner > 0, inner, -1.0)))
    # Where the check accepts anything at that (s, c) (R > 0), the sample sits on its boundary.
    assert np.quantile(gap[outer > 1e-6], 0.99) <= 2e-9
    assert 0.2 < inside.mean() < 0.9  # both sides of the boundary are there


def test_pieces_kernel_scalar_and_c_decide_alike(
    check: CertifiedCheck, samples: np.ndarray, tmp_path: Path
) -> None:
    batch = check.inside(samples)
    from_pieces, _ = check.pieces(samples)
    assert (batch == from_pieces).all(), np.flatnonzero(batch != from_pieces)[:10]
    every = samples[::50]
    scalar = np.array([check.evaluate(*row).inside for row in every])
    assert (scalar == batch[::50]).all()
    c = run_c_check(compile_c_check(tmp_path, certified_check_c(check)), samples)
    assert c.shape == batch.shape and (c == batch).all(), np.flatnonzero(c != batch)[:10]


def test_the_proofs_rejections_are_the_kernels(check: CertifiedCheck) -> None:
    """A pose the proof's cell test (at zero width) calls rejected, the kernel rejects; one it
    calls feasible, the exact check accepts when its legs are in the stroke (the proof leaves
    the stroke to the check itself)."""
    from powerhead.limits.checks.exact_check import ExactCheck

    head = Head()
    rng = np.random.default_rng(5)
    n = 200_000
    cells = np.column_stack(
        [rng.uniform(0.35, 0.9, n), rng.uniform(0.0, np.radians(60), n), rng.uniform(0, 7, n)]
    )
    code = np.empty(n, dtype=np.int64)
    box = OperatingBox()
    settle_cells(
        kernel_params(head, box, THETA_DOMAIN), _geometry(head), check.ct, cells,
        np.zeros((n, 3)), code,
    )  # fmt: skip
    q = leg_lengths(head, cells[:, 0], cells[:, 1], cells[:, 2])
    accepted = check.inside(q)
    assert not (accepted & (code == 2)).any()
    in_stroke = ((q >= head.limits.q_min) & (q <= head.limits.q_max)).all(axis=1)
    assert ExactCheck(head, box).inside(q)[(code == 1) & in_stroke].all()
    # Both verdicts occur, and most poses get one.
    assert (code == 1).mean() > 0.2 and (code == 2).mean() > 0.2 and (code == 0).mean() < 0.01


def test_the_head_is_d3_symmetric_as_the_proof_assumes() -> None:
    """The proof covers ψ ∈ [0°, 60°] only: turning a pose by 120° must cycle the legs (and their
    margins), mirroring it (ψ → −ψ) must swap legs 2 and 3, and cos 3γ must be the symmetric
    3√6·d1·d2·d3/ρ³ the kernel computes."""
    from powerhead.constraints.margins import constraint_margins

    head = Head(a=0.28, b=0.27, e=0.52)
    rng = np.random.default_rng(8)
    n = 20_000
    z, th, ps = rng.uniform(0.5, 0.9, n), np.radians(rng.uniform(0, 60, n)), rng.uniform(0, 7, n)
    q = leg_lengths(head, z, th, ps)
    turned = leg_lengths(head, z, th, ps + 2.0 * np.pi / 3.0)
    mirrored = leg_lengths(head, z, th, -ps)
    assert np.abs(turned[:, [1, 2, 0]] - q).max() <= 1e-12  # leg i becomes leg i + 1
    assert np.abs(mirrored[:, [0, 2, 1]] - q).max() <= 1e-12
    m = constraint_margins(head, z, th, ps).values
    for other in (ps + 2.0 * np.pi / 3.0, -ps):
        m2 = constraint_margins(head, z, th, other).values
        for family in range(0, 21, 3):  # each row family holds one row per leg
            np.testing.assert_allclose(
                np.sort(m[family : family + 3], axis=0), np.sort(m2[family : family + 3], axis=0),
                rtol=0, atol=1e-12,
            )  # fmt: skip
        np.testing.assert_allclose(m[21:], m2[21:], rtol=0, atol=1e-12)
    d = q - q.mean(axis=1, keepdims=True)
    rho = np.sqrt((d**2).sum(axis=1))
    gamma3 = 3.0 * np.arctan2((d[:, 1] - d[:, 2]) / np.sqrt(2.0), np.sqrt(1.5) * d[:, 0])
    c = 3.0 * np.sqrt(6.0) * d[:, 0] * d[:, 1] * d[:, 2] / rho**3
    assert np.abs(c - np.cos(gamma3)).max() <= 1e-10


def _pose_pool(
    head: Head, rng: np.random.Generator, m: int, theta_lo_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """``m`` random poses (z 0.45-0.85 m, θ from ``theta_lo_deg`` to 60°, ψ 0-7 rad) and their
    exact margins (rows, m)."""
    from powerhead.limits.checks.exact_check import ExactCheck

    pool = np.column_stack(
        [
            rng.uniform(0.45, 0.85, m),
            np.radians(rng.uniform(theta_lo_deg, 60, m)),
            rng.uniform(0, 7, m),
        ]
    )
    exact = ExactCheck(head, OperatingBox())
    return pool, np.asarray(
        exact.margins(leg_lengths(head, pool[:, 0], pool[:, 1], pool[:, 2])).values
    )


def _half_widths(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """(n, 3) cell half-widths of 10 µm to 10 mm in z, ``spread`` times that at most in θ, ψ."""
    scale = 10.0 ** rng.uniform(-5, -2, n)
    return np.column_stack(
        [scale, scale * rng.uniform(0.5, spread, n), scale * rng.uniform(0.5, spread, n)]
    )


def _feasible_cells(head: Head, centres: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The cells the proof's cell test calls feasible (code 1); any table will do, since only
    the feasible verdict is judged."""
    p, geo = kernel_params(head, OperatingBox(), THETA_DOMAIN), _geometry(head)
    code = np.empty(len(centres), dtype=np.int64)
    settle_cells(p, geo, certified_check_for(Head()).ct, centres, h, code)
    return np.flatnonzero(code == 1)


def _margins_at(head: Head, centres: np.ndarray, h: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The exact margins (rows, cells·k) at centre + h·offset for each cell and each of the k
    ``offsets`` (in half-widths)."""
    from powerhead.limits.checks.exact_check import ExactCheck

    poses = (centres[:, None, :] + h[:, None, :] * offsets[None]).reshape(-1, 3)
    q = leg_lengths(head, poses[:, 0], poses[:, 1], poses[:, 2])
    return np.asarray(ExactCheck(head, OperatingBox()).margins(q).values)


#: The 8 corners of a cell, in half-widths.
_CORNERS = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3, indexing="ij")).reshape(3, -1).T


@pytest.mark.parametrize(
    "head",
    [
        Head(),
        Head(a=0.22, b=0.28, e=0.56, l=0.12),
        Head(a=0.27, b=0.26, e=0.50, limits=Limits(delta_min=0.19)),
    ],
    ids=["paper", "a<b long spindle", "large delta_min"],
)
def test_a_cell_the_proof_calls_feasible_is_feasible_throughout(head: Head) -> None:
    """Cells of every size from 10 µm to 10 mm (and 0.001° to 1°) around poses near the
    limits, δ's among them: where the cell test says feasible (code 1), every margin the proof
    bounds (all but the stroke, which the check tests itself) is ≥ 0 at the cell's corners and
    at random poses inside it, by the exact check's own margins; and the closest-point bound of
    δ settles cells the endpoint bound alone cannot (so this test covers it)."""
    from powerhead.limits.checks.exact_check import ExactCheck

    rng = np.random.default_rng(12)
    exact = ExactCheck(head, OperatingBox())
    m = 60_000
    pool, pool_values = _pose_pool(head, rng, m, 15)
    # Two thirds of the cells where δ is within 3 mm of its limit (and nothing else is over).
    near = (pool_values[18:21].min(axis=0) < 3e-3) & (pool_values[6:24].min(axis=0) > 0)
    n = 6000
    take = np.concatenate(
        [rng.choice(np.flatnonzero(near), 4000), rng.choice(m, n - 4000, replace=False)]
    )
    centres = pool[take]
    h = _half_widths(rng, n, 3.0)
    feasible = _feasible_cells(head, centres, h)
    assert feasible.size > 200
    offsets = np.vstack([_CORNERS, rng.uniform(-1, 1, (16, 3))])
    values = _margins_at(head, centres[feasible], h[feasible], offsets)[6:24]
    assert values.min() >= -1e-12, values.min()
    # Some of these cells are feasible by the closest-point bound of δ alone: their centre's δ
    # margin is below the endpoint bound max(ε_S, ε_P) + ε_A − h_z (cell_kernel's words).
    c, hh = centres[feasible], h[feasible]
    t_sup = np.minimum(c[:, 1] + hh[:, 1], 0.5 * np.pi)
    sin_t, half = np.sin(t_sup), np.sin(0.5 * t_sup)
    d_t, d_p = 0.5 * head.a * sin_t, head.a * (1.0 - np.cos(t_sup))
    eps = [
        hh[:, 0] + (d_t + lever) * hh[:, 1] + (d_p + lever * sin_t) * hh[:, 2]
        for lever in (head.l, head.e)
    ]
    eps_a = hh[:, 0] + (d_t + head.a) * hh[:, 1] + (d_p + 4.0 * head.a * half) * hh[:, 2]
    endpoint = np.maximum(*eps) + eps_a - hh[:, 0]
    q_c = leg_lengths(head, c[:, 0], c[:, 1], c[:, 2])
    delta_c = np.asarray(exact.margins(q_c).values)[18:21].min(axis=0)
    assert (delta_c < endpoint).sum() > 200


def test_the_revolute_angles_corner_bound_holds_and_settles_cells() -> None:
    """On the a > b head, where θ_max binds along much of the boundary: cells of 10 µm to 10 mm
    (and 0.001° to 2°) around poses within 0.5° of a revolute limit. Where the cell test says
    feasible, every revolute margin is ≥ 0 at the corners and at random poses inside, by the
    exact check's own margins; and many of those cells are feasible only by the bound from the
    cell's corners and θ_i's curvature (their centre's margin is below the turn bound φ_w), so
    this test covers it. (With the corners' changes halved in the kernel, this test fails; the
    curvature remainder is a few µrad on these cells and no sample catches its absence.)"""
    from powerhead.limits.checks.exact_check import ExactCheck

    head = Head(a=0.28, b=0.26, e=0.40, l=0.08, limits=Limits(q_min=0.42, q_max=0.88))
    rng = np.random.default_rng(31)
    exact = ExactCheck(head, OperatingBox())
    pool, values = _pose_pool(head, rng, 80_000, 2)
    near = (values[6:12].min(axis=0) < np.radians(0.5)) & (values[6:24].min(axis=0) > 0)
    n = 6000
    centres = pool[rng.choice(np.flatnonzero(near), n)]
    h = _half_widths(rng, n, 3.5)
    feasible = _feasible_cells(head, centres, h)
    assert feasible.size > 300
    offsets = np.vstack([_CORNERS, rng.uniform(-1, 1, (24, 3)), _CORNERS * 0.999])
    inside = _margins_at(head, centres[feasible], h[feasible], offsets)[6:12]
    assert inside.min() >= -1e-12, inside.min()
    # The turn bound φ_w of each leg (cell_kernel._leg_turn), which alone would leave them open.
    c, hh = centres[feasible], h[feasible]
    t_sup = np.minimum(c[:, 1] + hh[:, 1], 0.5 * np.pi)
    move_a = (0.5 * head.a * np.sin(t_sup) + head.a) * hh[:, 1] + (
        head.a * (1.0 - np.cos(t_sup)) + 4.0 * head.a * np.sin(0.5 * t_sup)
    ) * hh[:, 2]
    q_c = leg_lengths(head, c[:, 0], c[:, 1], c[:, 2])
    turn = np.arcsin(np.minimum(1.0, move_a[:, None] / (q_c - hh[:, :1])))
    centre = np.asarray(exact.margins(q_c).values)[6:12]
    below = (centre < np.concatenate([turn, turn], axis=1).T).any(axis=0)
    assert below.sum() > 100, below.sum()


def test_the_checks_warped_phase_is_within_its_rounding_budget() -> None:
    """The kernel's w = 3√6·d1d2d3/(ρ³ + √2·|Π|) against the same formula in 40-digit decimal
    arithmetic on the same legs: within 20u + 2e-15 m/ρ (the proof's docstring), which is below
    the proof's ROUND_W for ρ ≥ RHO_C; half the legs have phases within 1e-6 rad of c = ±1."""
    from decimal import Decimal, localcontext

    from powerhead.limits.certificate.cell_kernel import RHO_C, ROUND_W

    rng = np.random.default_rng(8)
    n = 1500
    rho = 10.0 ** rng.uniform(-5, -0.6, n)
    ends = rng.choice([0.0, np.pi / 3], n) + rng.normal(0.0, 1e-6, n)
    gamma = np.where(rng.random(n) < 0.5, rng.uniform(0.0, 2.0 * np.pi, n), ends)
    q = ray_legs(rng.uniform(0.45, 0.85, n), rho / np.sqrt(1.5), gamma)
    _, pieces = CertifiedCheck(
        0.0, 2.0, 0.0, 1.0, ((0.0, 0.0), (0.0, 0.0)), ((0.0, 0.0),) * 2, 0.0
    ).pieces(q)
    worst = 0.0
    with localcontext() as ctx:
        ctx.prec = 40
        for legs, w in zip(q, pieces[:, 2], strict=True):
            exact = [Decimal(float(x)) for x in legs]
            mean = sum(exact) / 3
            d = [x - mean for x in exact]
            r2 = sum(x * x for x in d)
            spread = (d[0] - d[1]) * (d[1] - d[2]) * (d[2] - d[0])
            true = (
                3
                * Decimal(6).sqrt()
                * d[0]
                * d[1]
                * d[2]
                / (r2 * r2.sqrt() + Decimal(2).sqrt() * abs(spread))
            )
            budget = 20 * 2.0**-53 + 2e-15 / float(r2.sqrt())
            worst = max(worst, abs(float(Decimal(float(w)) - true)) / budget)
    assert worst <= 1.0, worst
    assert 20 * 2.0**-53 + 2e-15 / RHO_C < ROUND_W
