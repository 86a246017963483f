"""Analytic kinematics against the paper's tables, against itself (IK↔FK) and against finite
differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import read_table

from powerhead.exceptions import ConvergenceError, InputError, UnreachableError
from powerhead.kinematics.attitude import attitude_from_nutation, nutation_from_attitude
from powerhead.kinematics.forward import forward_kinematics, forward_pose
from powerhead.kinematics.inverse import inverse_kinematics, leg_lengths
from powerhead.kinematics.jacobian import leg_jacobian
from powerhead.robot.head import Head

PSI_GRID = np.linspace(0.0, 2.0 * np.pi, 72_001)


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_table2_leg_sum(head: Head) -> None:
    rows = read_table("paper_table2_leg_sum.csv")
    assert len(rows) == 25
    for row in rows:
        q = leg_lengths(head, row["z_platform"], np.radians(row["theta_deg"]), PSI_GRID)
        total = q.sum(axis=1)
        assert total.max() == pytest.approx(row["Q_max"], abs=1e-6), row
        assert total.min() == pytest.approx(row["Q_min"], abs=1e-6), row


def test_table3_leg_difference(head: Head) -> None:
    rows = read_table("paper_table3_leg_difference.csv")
    assert len(rows) == 25
    for row in rows:
        q = leg_lengths(head, row["z_platform"], np.radians(row["theta_deg"]), PSI_GRID)
        diff = np.abs(q - np.roll(q, 1, axis=1)).max()
        # The paper's maxima are low (a coarse ψ grid): ours is >= the printed value, less its
        # print rounding of 5e-7 m, and within 2e-5 m of it.
        assert diff >= row["Qp_max"] - 5e-7, row
        assert diff - row["Qp_max"] <= 2e-5, row


def test_eq6_parasitic_motion_and_rotation(head: Head, random_poses) -> None:
    z, theta, psi = random_poses
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    a, e = head.a, head.e
    xp = a / 2 * np.sin(2 * psi) * (1 - np.cos(theta)) + e * np.sin(psi) * np.sin(theta)
    yp = a / 2 * np.cos(2 * psi) * (1 - np.cos(theta)) - e * np.cos(psi) * np.sin(theta)
    np.testing.assert_allclose(sol.tool_point[:, 0], xp, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sol.tool_point[:, 1], yp, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sol.z_tool, z + e * np.cos(theta), rtol=0, atol=1e-14)
    for i in range(0, len(z), 997):
        ref = _rz(psi[i]) @ _rx(theta[i]) @ _rz(-psi[i])
        np.testing.assert_allclose(sol.static_R_platform[i], ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sol.spin, -psi, rtol=0, atol=0)


def test_revolute_constraint_and_joint_centres(head: Head, random_poses) -> None:
    z, theta, psi = random_poses
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    phi = np.asarray(head.phi)
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    tangent = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1)
    a_ref = sol.platform_center[:, None, :] + head.a * np.einsum(
        "nij,kj->nki", sol.static_R_platform, radial
    )
    np.testing.assert_allclose(sol.a_points, a_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sol.b_points[0], head.b * radial, rtol=0, atol=1e-15)
    legs = sol.a_points - sol.b_points
    # Eq. (5) with the tangent axis: no leg leaves its radial plane.
    np.testing.assert_allclose(np.einsum("nki,ki->nk", legs, tangent), 0.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(legs, axis=2), sol.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sol.leg_axes * sol.q[..., None], legs, rtol=0, atol=1e-14)


def test_joint_angles_from_their_definitions(head: Head, random_poses) -> None:
    z, theta, psi = random_poses
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    phi = np.asarray(head.phi)
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    tangent = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1)
    w = sol.leg_axes
    theta_i = np.arctan2(np.einsum("nki,ki->nk", w, radial), w[..., 2])
    np.testing.assert_allclose(sol.theta_i, theta_i, rtol=0, atol=1e-13)
    local = np.einsum("nji,nkj->nki", sol.static_R_platform, w)  # Rᵀ·w_i
    alpha = np.arcsin(np.einsum("nki,ki->nk", local, tangent))
    beta = np.arctan2(np.einsum("nki,ki->nk", local, radial), local[..., 2])
    np.testing.assert_allclose(sol.alpha_i, alpha, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sol.beta_i, beta, rtol=0, atol=1e-13)


def test_theta_zero_is_symmetric(head: Head) -> None:
    sol = inverse_kinematics(head, z_platform=0.7, theta=0.0, psi=1.0)
    np.testing.assert_allclose(sol.q[0], 0.7, rtol=0, atol=1e-15)
    for arr in (sol.theta_i, sol.alpha_i, sol.beta_i):
        np.testing.assert_allclose(arr, 0.0, rtol=0, atol=1e-15)


def test_z_tool_and_attitude_inputs_agree(head: Head, random_poses) -> None:
    z, theta, psi = random_poses
    by_platform = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    by_tool = inverse_kinematics(head, z_tool=by_platform.z_tool, theta=theta, psi=psi)
    np.testing.assert_allclose(by_tool.q, by_platform.q, rtol=0, atol=1e-14)
    alpha, beta = attitude_from_nutation(theta, psi)
    by_attitude = inverse_kinematics(head, z_platform=z, alpha=alpha, beta=beta)
    np.testing.assert_allclose(by_attitude.q, by_platform.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(
        by_attitude.static_R_platform, by_platform.static_R_platform, rtol=0, atol=1e-13
    )
    th2, ps2 = nutation_from_attitude(alpha, beta)
    np.testing.assert_allclose(th2, theta, rtol=0, atol=1e-13)
    tilted = theta > 1e-3
    dpsi2 = np.angle(np.exp(1j * (ps2 - psi)))[tilted]
    np.testing.assert_allclose(dpsi2, 0.0, rtol=0, atol=1e-9)
    # Eq. (2) as printed, away from θ = 0 where it is 0/0.
    ok = theta > 1e-3
    eq2_theta = np.arccos(np.cos(alpha) * np.cos(beta))
    np.testing.assert_allclose(eq2_theta[ok], theta[ok], rtol=0, atol=1e-7)
    s = np.sin(eq2_theta[ok])
    eq2_psi = np.arctan2(np.cos(alpha[ok]) * np.sin(beta[ok]) / s, np.sin(alpha[ok]) / s)
    dpsi = np.angle(np.exp(1j * (eq2_psi - psi[ok])))
    np.testing.assert_allclose(dpsi, 0.0, rtol=0, atol=1e-9)


def test_ik_fk_round_trip(head: Head, random_poses) -> None:
    z, theta, psi = random_poses
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    fk = forward_kinematics(head, sol.q)
    assert fk.converged.all()
    assert fk.residual.max() <= 1e-12
    back = fk.inverse(head)
    np.testing.assert_allclose(fk.z_platform, z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fk.theta, theta, rtol=0, atol=1e-10)
    np.testing.assert_allclose(back.static_R_platform, sol.static_R_platform, rtol=0, atol=1e-10)
    np.testing.assert_allclose(back.tool_point, sol.tool_point, rtol=0, atol=1e-10)
    np.testing.assert_allclose(back.platform_center, sol.platform_center, rtol=0, atol=1e-10)
    # ψ is undefined at θ = 0 and ill-conditioned near it (error ~ residual / sin θ).
    tilted = np.sin(theta) > 0.05
    dpsi = np.angle(np.exp(1j * (fk.psi - psi)))[tilted]
    np.testing.assert_allclose(dpsi, 0.0, rtol=0, atol=1e-10)
    assert ((fk.psi >= 0.0) & (fk.psi < 2 * np.pi)).all()


def test_table4_experiment(head: Head) -> None:
    rows = read_table("paper_table4_experiment_legs.csv")
    q = np.array([[r["q1"], r["q2"], r["q3"]] for r in rows])
    fk = forward_kinematics(head, q)
    assert fk.converged.all()
    sol = fk.inverse(head)
    np.testing.assert_allclose(np.degrees(fk.theta), 30.0, rtol=0, atol=0.1)
    np.testing.assert_allclose(sol.z_tool, 1.1687, rtol=0, atol=1e-3)


def test_jacobian_against_central_differences(head: Head) -> None:
    rng = np.random.default_rng(7)
    n = 200
    z = rng.uniform(0.55, 0.8, n)
    th = np.radians(rng.uniform(1.0, 45.0, n))
    ps = rng.uniform(0.0, 2 * np.pi, n)
    jac = leg_jacobian(head, z, th, ps)
    h = 1e-6
    for j, (dz, dt, dp) in enumerate([(h, 0, 0), (0, h, 0), (0, 0, h)]):
        plus = leg_lengths(head, z + dz, th + dt, ps + dp)
        minus = leg_lengths(head, z - dz, th - dt, ps - dp)
        fd = (plus - minus) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, rtol=0, atol=1e-8)


def test_fk_flags_unreachable_and_non_finite(head: Head) -> None:
    q = np.array([[0.4, 0.915, 0.915], [np.nan, 0.7, 0.7], [0.7, -0.7, 0.7], [0.7, 0.7, 0.7]])
    fk = forward_kinematics(head, q)
    assert fk.converged.tolist() == [False, False, False, True]
    back = fk.inverse(head)
    assert np.isnan(back.tool_point[:3]).all()
    assert np.isfinite(back.tool_point[3]).all()


def test_fk_scalar_raises(head: Head) -> None:
    with pytest.raises(UnreachableError, match="no assembly"):
        forward_pose(head, 0.4, 0.915, 0.915)
    with pytest.raises(InputError, match="q2"):
        forward_pose(head, 0.7, float("nan"), 0.7)
    with pytest.raises(ConvergenceError):
        # A reachable pose with an unattainable tolerance cannot meet it.
        forward_pose(head, 0.7, 0.71, 0.72, tol=1e-30)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"z_platform": 0.7, "theta": 1.7, "psi": 0.0}, "theta"),
        ({"z_platform": 0.7, "theta": -0.1, "psi": 0.0}, "theta"),
        ({"z_platform": -0.1, "theta": 0.1, "psi": 0.0}, "z_platform"),
        ({"z_platform": float("nan"), "theta": 0.1, "psi": 0.0}, "finite"),
        ({"z_platform": 0.7, "z_tool": 1.1, "theta": 0.1, "psi": 0.0}, "exactly one"),
        ({"z_platform": 0.7, "theta": 0.1}, "both"),
        ({"z_platform": 0.7, "theta": 0.1, "psi": 0.0, "alpha": 0.1}, "either"),
    ],
)
def test_ik_rejects_bad_pose(head: Head, kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(InputError, match=match):
        inverse_kinematics(head, **kwargs)
