"""The proven check is the check that runs: the proof's score, the kernels and the generated C
decide alike on 10⁶ samples, a third of them within 1e-9 m of the check's own boundary."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import compile_c_check, run_c_check

from powerhead.app.check_store import certified_check_for
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.controller.codegen import certified_program, render_c
from powerhead.robot.head import Head

N = 1_000_000


def _score_decision(check: CertifiedCheck, q: np.ndarray) -> np.ndarray:
    ok, r, bound, _ = check.score(q)
    return ok & (r <= bound)


def _on_the_boundary(check: CertifiedCheck, n: int, rng: np.random.Generator) -> np.ndarray:
    """Legs whose r lies within 1e-9 m of the outer bound R(s, cos 3γ), or of the inner one."""
    knots = np.asarray(check.s_knots)
    s = rng.uniform(knots[0], knots[-1], n)
    s[: n // 20] = rng.choice(knots, n // 20)  # exactly on the knots, where the chain switches
    gamma = rng.uniform(0.0, 2.0 * np.pi, n)
    phases = 2.0 * np.pi * np.arange(3) / 3.0
    unit = np.cos(gamma[:, None] - phases[None, :])  # r = 1 direction in leg space
    # R depends on the direction and s only: score a point at r = 1 mm to read it.
    _, r0, bound, ri = check.score(s[:, None] + 1e-3 * unit)
    target = np.where((rng.random(n) < 0.2) & (ri > 0.0), ri, bound)
    target = np.maximum(target, 0.0) + rng.uniform(-1e-9, 1e-9, n)
    scale = np.maximum(target, 0.0) / (r0 / 1e-3)
    return s[:, None] + scale[:, None] * unit


@pytest.fixture(scope="module")
def samples() -> np.ndarray:
    rng = np.random.default_rng(2024)
    check = certified_check_for(Head())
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
                [
                    check.q_min + rng.uniform(-1e-9, 1e-9, 100),
                    np.full(100, 0.7),
                    np.full(100, 0.7),
                ]
            ),
            np.column_stack(
                [
                    np.full(100, 0.7),
                    check.q_max + rng.uniform(-1e-9, 1e-9, 100),
                    np.full(100, 0.8),
                ]
            ),
            np.tile(
                [[np.nan, 0.7, 0.7], [0.7, np.inf, 0.7], [0.7, 0.7, -np.inf], [0.6, 0.6, 0.6]],
                (50, 1),
            ),
        ]
    )
    return np.ascontiguousarray(q)


def test_near_boundary_samples_are_near_the_boundary(samples: np.ndarray) -> None:
    check = certified_check_for(Head())
    near = samples[N - N // 3 - 400 : N - 400]
    ok, r, bound, ri = check.score(near)
    gap = np.minimum(np.abs(r - bound), np.abs(r - np.where(ri > 0, ri, -1.0)))
    # Where the check accepts anything at that s (R > 0), the sample sits on its boundary.
    assert np.quantile(gap[bound > 1e-6], 0.99) <= 2e-9
    # Both sides of the boundary are there.
    decided = ok & (r <= bound)
    assert 0.2 < decided.mean() < 0.9


def test_score_kernel_scalar_and_c_decide_alike(samples: np.ndarray, tmp_path: Path) -> None:
    check = certified_check_for(Head())
    batch = check.inside(samples)
    score = _score_decision(check, samples)
    assert (batch == score).all(), np.flatnonzero(batch != score)[:10]
    every = samples[::50]
    scalar = np.array([check.evaluate(*row).inside for row in every])
    assert (scalar == batch[::50]).all()
    c = run_c_check(compile_c_check(tmp_path, render_c(certified_program(check))), samples)
    assert c.shape == batch.shape and (c == batch).all(), np.flatnonzero(c != batch)[:10]
