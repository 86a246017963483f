"""Table 1 margins, δ_i against Coal and against Eq. (10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powerhead.collision.coal_distance import CoalDelta
from powerhead.collision.segment_distance import segment_distance
from powerhead.constraints.margins import (
    MARGIN_NAMES,
    constraint_margins,
    delta_paper,
    spindle_leg_distance,
)
from powerhead.kinematics.inverse import inverse_kinematics, leg_lengths
from powerhead.kinematics.reference import ReferenceModel
from powerhead.robot.head import Head


@pytest.fixture(scope="module")
def coal_delta() -> CoalDelta:
    return CoalDelta(ReferenceModel.from_head(Head()))


def test_margin_rows_and_units(head: Head) -> None:
    assert len(MARGIN_NAMES) == 22 and len(set(MARGIN_NAMES)) == 22
    sol = inverse_kinematics(head, z_platform=0.7, theta=math.radians(30), psi=0.4)
    m = constraint_margins(head, 0.7, math.radians(30), 0.4).as_dict()
    lim = head.limits
    for i in range(3):
        assert m[f"q{i + 1}_min"][0] == pytest.approx(sol.q[0, i] - lim.q_min, abs=1e-15)
        assert m[f"q{i + 1}_max"][0] == pytest.approx(lim.q_max - sol.q[0, i], abs=1e-15)
        assert m[f"theta{i + 1}_min"][0] == pytest.approx(
            sol.theta_i[0, i] - lim.theta_i_min, abs=1e-14
        )
        assert m[f"alpha{i + 1}"][0] == pytest.approx(
            lim.alpha_max - abs(sol.alpha_i[0, i]), abs=1e-14
        )
        assert m[f"beta{i + 1}"][0] == pytest.approx(
            lim.beta_max - abs(sol.beta_i[0, i]), abs=1e-14
        )
    assert m["z_tool"][0] == pytest.approx(lim.z_tool_max - sol.z_tool[0], abs=1e-15)


def test_theta_zero_hand_derived(head: Head) -> None:
    # θ = 0: the legs are vertical and parallel to the spindle, b from its axis.
    sol = inverse_kinematics(head, z_platform=0.7, theta=0.0, psi=0.0)
    assert np.all(sol.theta_i == 0.0) and np.all(sol.alpha_i == 0.0) and np.all(sol.beta_i == 0.0)
    delta = spindle_leg_distance(head, sol)
    np.testing.assert_allclose(delta[:, 0], head.b, rtol=0, atol=1e-15)
    m = constraint_margins(head, 0.7, 0.0, 0.0)
    assert m.feasible()[0]


def test_longest_leg_at_paper_box_corner(head: Head) -> None:
    psi = np.linspace(0, 2 * np.pi, 7201)
    q = leg_lengths(head, 0.754, math.radians(39.0), psi)
    assert q.max() == pytest.approx(head.limits.q_max, abs=1e-3)


def test_infeasible_and_nan_poses(head: Head) -> None:
    m = constraint_margins(head, [0.7, 0.95, 0.7], [0.0, 0.0, math.radians(60)], [0.0, 0.0, 0.0])
    assert m.feasible().tolist() == [True, False, False]
    assert m.binding()[1] in ("q1_max", "z_tool")
    nan = constraint_margins(head, [np.nan], [0.1], [0.0])
    assert not nan.feasible()[0]


def _random(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.5, 0.85, n),
        np.radians(rng.uniform(0.5, 55, n)),
        rng.uniform(0, 2 * np.pi, n),
    )


def test_analytic_delta_matches_coal_on_10k_poses(head: Head, coal_delta: CoalDelta) -> None:
    z, theta, psi = _random(10_000, 11)
    fast = spindle_leg_distance(head, inverse_kinematics(head, z_platform=z, theta=theta, psi=psi))
    ref = coal_delta.ref
    worst = 0.0
    for k in range(z.size):
        sol = ref.inverse(float(z[k]), float(theta[k]), float(psi[k]))
        worst = max(worst, float(np.abs(coal_delta.delta(sol.configuration) - fast[:, k]).max()))
    assert worst <= 1e-9


def _spindle_leg_segments(head: Head, z: np.ndarray, theta: np.ndarray, psi: np.ndarray):  # type: ignore[no-untyped-def]
    """Exact δ, the closest-point parameters on spindle and leg, and Eq. (10), each (N, 3)."""
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    s_pt = sol.platform_center - head.l * sol.tool_axis
    comps = [
        tuple(np.moveaxis(x, -1, 0))
        for x in (s_pt[:, None], sol.tool_point[:, None], sol.b_points, sol.a_points)
    ]
    exact, s_par, t_par = segment_distance(*comps)
    return exact, s_par, t_par, delta_paper(head, sol).T


def test_eq10_equals_exact_where_nearest_point_is_s(head: Head) -> None:
    z, theta, psi = _random(20_000, 12)
    exact, s_par, t_par, paper = _spindle_leg_segments(head, z, theta, psi)
    at_s = (s_par == 0.0) & (t_par > 0.0) & (t_par < 1.0)
    assert at_s.sum() > 1000
    np.testing.assert_allclose(paper[at_s], exact[at_s], rtol=0, atol=1e-12)
    # Elsewhere Eq. (10) measures something else and differs from the segment distance.
    assert (np.abs(paper[~at_s] - exact[~at_s]) > 1e-6).sum() > 100


def test_coal_matches_delta_paper_where_it_should(head: Head, coal_delta: CoalDelta) -> None:
    z, theta, psi = _random(300, 13)
    _, s_par, t_par, paper = _spindle_leg_segments(head, z, theta, psi)
    checked = 0
    for k in range(z.size):
        for i in range(3):
            if s_par[k, i] == 0.0 and 0.0 < t_par[k, i] < 1.0:
                conf = coal_delta.ref.inverse(
                    float(z[k]), float(theta[k]), float(psi[k])
                ).configuration
                assert coal_delta.delta(conf)[i] == pytest.approx(paper[k, i], abs=1e-9)
                checked += 1
    assert checked > 20
