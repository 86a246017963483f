"""The batch forms of the compiled kernels against the scalar core, bit for bit.

The FK and the exact check run in Python as blocks of samples in lockstep, written without
branches so that they vectorise; the controller core is the scalar form. These tests hold the
two to identical results on samples over and around the workspace, random legs (many of them
unreachable), NaN, infinite and negative legs, and samples within 1e-9 m of the boundary, and
hold the compiled FK to the numpy reference.
"""

from __future__ import annotations

import numpy as np

from powerhead.kinematics.fk_kernel import fk_batch, fk_batch_scalar, fk_params
from powerhead.kinematics.forward import forward_kinematics, forward_kinematics_numpy
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.evaluation import draw
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.exact_kernel import exact_batch, exact_batch_scalar
from powerhead.robot.head import Head

HEAD = Head()


def _legs(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = [draw(HEAD, n, seed).q, rng.uniform(0.3, 1.0, (n // 2, 3))]
    bad = np.full((6, 3), 0.7)
    bad[0, 0], bad[1, 1], bad[2, 2] = np.nan, np.inf, -0.2
    bad[3], bad[4, 0], bad[5, 2] = 0.0, -np.inf, 1e300
    q.append(bad)
    # Pairs straddling the exact check's boundary, bisected to 1e-12 m, then moved 1e-9 m.
    exact = ExactCheck(HEAD)
    a, b = q[0][: n // 4], q[0][n // 4 : n // 2]
    cross = exact.inside(a) != exact.inside(b)
    lo, hi = a[cross], b[cross]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        same = exact.inside(mid) == exact.inside(lo)
        lo = np.where(same[:, None], mid, lo)
        hi = np.where(same[:, None], hi, mid)
    q += [lo, lo + 1e-9, lo - 1e-9]
    return np.ascontiguousarray(np.vstack(q))


def test_lockstep_fk_is_the_scalar_fk_bit_for_bit() -> None:
    q = _legs(40_000, 1)
    p = fk_params(HEAD)
    x, c = np.empty((len(q), 7)), np.empty(len(q), dtype=bool)
    xs, cs = np.empty((len(q), 5)), np.empty(len(q), dtype=bool)
    for tol, sin_wm in ((1e-12, 1.0), (1e-14, np.sin(np.radians(75.0)))):
        fk_batch(p, q, tol, 30, sin_wm, x, c)
        fk_batch_scalar(p, q, tol, 30, sin_wm, xs, cs)
        assert (c == cs).all()
        assert np.array_equal(x[:, :5], xs, equal_nan=True)
        assert 0.5 < c.mean() < 0.95


def test_compiled_fk_follows_the_numpy_reference() -> None:
    q = _legs(100_000, 2)
    fast, ref = forward_kinematics(HEAD, q), forward_kinematics_numpy(HEAD, q)
    assert (fast.converged == ref.converged).all()
    ok = fast.converged
    for name in ("z_platform", "u", "v", "theta", "psi"):
        np.testing.assert_allclose(
            getattr(fast, name)[ok], getattr(ref, name)[ok], rtol=0, atol=1e-13
        )
    assert (fast.residual[ok] <= 1e-12).all()
    assert np.isnan(fast.z_platform[~np.isfinite(q).all(axis=1)]).all()


def test_lockstep_exact_check_is_the_scalar_check() -> None:
    q = _legs(200_000, 3)
    for box in (OperatingBox(), PAPER_BOX):
        check = ExactCheck(HEAD, box)
        out, ref = np.empty(len(q), dtype=bool), np.empty(len(q), dtype=bool)
        exact_batch(check._params, q, out)
        exact_batch_scalar(check._params, q, ref)
        assert (out == ref).all()
        assert 0.05 < out.mean() < 0.8


def test_scalar_nutation_is_the_vector_one() -> None:
    from powerhead.kinematics.attitude import nutation_from_tilt
    from powerhead.kinematics.fk_kernel import nutation_of_tilt

    rng = np.random.default_rng(5)
    u, v = rng.uniform(-0.7, 0.7, (2, 2000))
    u[:3], v[:3] = [0.0, -1e-300, 0.3], [0.0, -0.0, -1e-17]
    theta, psi = nutation_from_tilt(u, v)
    scalar = np.array([nutation_of_tilt(a, b) for a, b in zip(u, v, strict=True)])
    # numpy's vectorised arctan2 and hypot may differ from the C library's in the last bit.
    np.testing.assert_allclose(scalar[:, 0], theta, rtol=0, atol=1e-15)
    np.testing.assert_allclose(scalar[:, 1], psi, rtol=0, atol=4e-15)
    assert scalar[0, 1] == 0.0 and (scalar[:, 1] < 2 * np.pi).all()
