"""The guard's states and faults, replay, dense path checks and the generated controller code."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, compile_c_check, run_c_check

from powerhead.app.cli import main
from powerhead.exceptions import InputError
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.box import PAPER_BOX
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.controller.core_files import (
    certified_check_c,
    certified_check_st,
    paper_check_c,
    paper_check_st,
)
from powerhead.limits.guard.limit_guard import GuardConfig, LimitGuard
from powerhead.limits.paths.path_check import check_path
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.head import Head

HEAD = Head()


@pytest.fixture(scope="module")
def guard() -> LimitGuard:
    return LimitGuard(certified_check_for(HEAD), HEAD.limits.q_min, HEAD.limits.q_max)


def _legs(z: float, theta_deg: float, psi_deg: float) -> tuple[float, float, float]:
    q = leg_lengths(HEAD, z, math.radians(theta_deg), math.radians(psi_deg))[0]
    return float(q[0]), float(q[1]), float(q[2])


def test_ok_warn_limit(guard: LimitGuard) -> None:
    guard.reset()
    assert guard.step(0.0, *_legs(0.7, 20, 0)).state == "OK"
    guard.reset()
    # The certified boundary at z = 0.7 lies a little inside the dexterous θ ≈ 40°.
    thetas = np.linspace(30, 48, 400)
    states = []
    for k, th in enumerate(thetas):
        guard.reset()
        states.append(guard.step(float(k), *_legs(0.7, float(th), 0)).state)
    assert "WARN" in states and "LIMIT" in states
    assert states.index("WARN") < states.index("LIMIT")


def test_braking_distance_limit(guard: LimitGuard) -> None:
    guard.reset()
    q = _legs(0.7, 36, 0)
    assert guard.step(0.0, *q, v=(0.0, 0.0, 0.0)).state in ("OK", "WARN")
    fast = guard.step(0.001, *q, v=(-0.4, 0.4, 0.4))
    assert fast.state == "LIMIT" and "braking" in fast.reason


@pytest.mark.parametrize(
    ("samples", "needle"),
    [
        ([(0.0, float("nan"), 0.7, 0.7)], "non-finite"),
        ([(0.0, 0.7, float("inf"), 0.7)], "non-finite"),
        ([(0.0, 0.7, 0.7, 0.99)], "physical"),
        ([(0.0, 0.7, 0.7, 0.7), (0.01, 0.75, 0.7, 0.7)], "jumped"),
        ([(1.0, 0.7, 0.7, 0.7), (0.5, 0.7, 0.7, 0.7)], "backwards"),
        ([(1.0, 0.7, 0.7, 0.7), (1.0, 0.7, 0.7, 0.7)], "stale"),
    ],
)
def test_faults(guard: LimitGuard, samples: list[tuple[float, ...]], needle: str) -> None:
    guard.reset()
    results = [guard.step(*s) for s in samples]
    assert results[-1].state == "FAULT" and needle in results[-1].reason
    assert math.isnan(results[-1].margin)


def test_fk_failure_is_a_fault() -> None:
    g = LimitGuard(ExactCheck(HEAD), HEAD.limits.q_min, HEAD.limits.q_max)
    r = g.step(0.0, 0.4, 0.915, 0.915)
    assert r.state == "FAULT" and "forward kinematics" in r.reason
    assert g.step(1.0, 0.7, 0.7, 0.7).state == "OK"


def test_directions_lead_back_inside(guard: LimitGuard) -> None:
    guard.reset()
    q = _legs(0.7, 46, 0)
    r = guard.step(0.0, *q)
    assert r.state == "LIMIT"
    assert any(r.directions.values())
    moved = list(q)
    for i in range(3):
        for sign in r.directions[f"q{i + 1}"]:
            moved[i] += (1 if sign == "+" else -1) * 1e-3
            break
    guard.reset()
    assert guard.step(1.0, *moved).margin > r.margin


def test_replay_of_the_experiment(tmp_path: Path) -> None:
    out = tmp_path / "replay"
    assert main(["replay", str(DATA / "paper_table4_experiment_legs.csv"), "--out", str(out)]) == 0
    rows = (out / "states.csv").read_text().splitlines()
    header = rows[0].split(",")
    states = [r.split(",")[header.index("state")] for r in rows[1:]]
    assert len(states) == 23 and set(states) == {"OK"}
    for name in ("fig10_legs.png", "fig11_leg_sum.png", "fig12_leg_differences.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert (out / name).stat().st_size > 1000, name  # a drawn figure, not an empty canvas
    assert json.loads((out / "summary.json").read_text())["counts"]["OK"] == 23


def test_path_violation_between_waypoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Both ends lie in the z_tool annulus at z = 0.80 m; the slerp passes θ = 0, under the table.
    z = np.array([0.80, 0.80])
    theta = np.radians([25.0, 25.0])
    psi = np.radians([0.0, 180.0])
    ends = check_path(HEAD, z[:1], theta[:1], psi[:1])
    assert ends.violation is None
    res = check_path(HEAD, z, theta, psi, step=0.001)
    assert res.violation is not None and res.violation.constraint == "z_tool"
    assert 0.0 < res.violation.fraction < 0.5  # it enters the hole at θ ≈ 21.7°
    path = tmp_path / "p.csv"
    path.write_text("z_platform,theta_deg,psi_deg\n0.80,25,0\n0.80,25,180\n")
    assert main(["path", str(path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["first_violation"]["constraint"] == "z_tool"
    path.write_text("z_platform,theta_deg,psi_deg\n0.65,0,0\n0.70,30,90\n0.60,20,200\n")
    assert main(["path", str(path)]) == 0


def _test_legs(n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    z = rng.uniform(0.35, 0.95, n)
    th = np.radians(rng.uniform(0, 60, n))
    ps = rng.uniform(0, 2 * np.pi, n)
    q = leg_lengths(HEAD, z, th, ps)
    q[:50] = np.nan
    q[50:100, 1] = np.inf
    return q


def test_c_certified_equals_python(tmp_path: Path) -> None:
    check = certified_check_for(HEAD)
    exe = compile_c_check(tmp_path, certified_check_c(check))
    q = _test_legs(120_000)
    c = run_c_check(exe, q)
    py = check.inside(q)
    assert c.shape == py.shape and (c == py).all()
    assert 0.2 < py.mean() < 0.8 and not c[:100].any()


def test_c_paper_equals_python(tmp_path: Path) -> None:
    check = PaperCheck.for_head(HEAD)
    exe = compile_c_check(tmp_path, paper_check_c(check))
    q = _test_legs(100_000)
    assert (run_c_check(exe, q) == check.inside(q)).all()


def test_structured_text_golden_files() -> None:
    assert (
        certified_check_st(certified_check_for(HEAD, PAPER_BOX))
        == (DATA / "golden_certified_paper.st").read_text()
    )
    assert paper_check_st(PaperCheck.for_head(HEAD)) == (DATA / "golden_paper.st").read_text()


def test_export_check_cli(tmp_path: Path) -> None:
    out = tmp_path / "check.st"
    box = ["--z-platform-range", "0.624", "0.754", "--theta-max-deg", "39"]
    assert (
        main(["export-check", "--lang", "st", "--method", "certified", *box, "--out", str(out)])
        == 0
    )
    assert out.read_text() == (DATA / "golden_certified_paper.st").read_text()
    assert (
        main(["export-check", "--lang", "c", "--method", "paper", "--out", str(tmp_path / "p.c")])
        == 0
    )
    assert "int powerhead_check(double q1, double q2, double q3)" in (tmp_path / "p.c").read_text()


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"warn_band": -1.0}, "warn_band"),
        ({"warn_band": float("nan")}, "warn_band"),
        ({"warn_band_angle": 0.0}, "warn_band_angle"),
        ({"warn_band_angle": float("inf")}, "warn_band_angle"),
        ({"max_leg_speed": 0.0}, "max_leg_speed"),
        ({"deceleration": float("inf")}, "deceleration"),
        ({"probe": 0.01}, "probe"),  # as wide as the band: directions would be judged outside it
    ],
)
def test_guard_config_refuses_bad_settings(kwargs: dict[str, float], needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        GuardConfig(**kwargs)


def test_two_leg_speeds_are_a_fault(guard: LimitGuard) -> None:
    guard.reset()
    r = guard.step(0.0, *_legs(0.7, 20, 0), v=(0.0, 0.0))  # type: ignore[arg-type]
    assert r.state == "FAULT" and "three" in r.reason


def test_frozen_sensor_is_a_fault_only_when_asked() -> None:
    check = certified_check_for(HEAD)
    q = _legs(0.7, 20, 0)
    off = LimitGuard(check, HEAD.limits.q_min, HEAD.limits.q_max)
    assert all(off.step(k * 1e-3, *q).state == "OK" for k in range(1000))  # a head at rest
    on = LimitGuard(check, HEAD.limits.q_min, HEAD.limits.q_max, GuardConfig(stuck_samples=5))
    states = [on.step(k * 1e-3, *q).state for k in range(8)]
    assert states[:5] == ["OK"] * 5 and states[5] == "FAULT"
    moving = LimitGuard(check, HEAD.limits.q_min, HEAD.limits.q_max, GuardConfig(stuck_samples=5))
    path = [_legs(0.7, 20 + 0.001 * k, 0) for k in range(50)]
    assert all(moving.step(k * 1e-3, *p).state == "OK" for k, p in enumerate(path))


def test_path_check_in_blocks_is_the_whole_check(monkeypatch: pytest.MonkeyPatch) -> None:
    """Memory stays O(block): the dense path is checked in blocks, and blocks of 777 poses give
    exactly what one block of every pose gives (first violation, smallest margin, counts)."""
    from powerhead.limits.paths import path_check
    from powerhead.limits.stores.check_store import check_for

    rng = np.random.default_rng(2)
    z = 0.62 + 0.2 * rng.random(40)
    theta, psi = np.radians(60 * rng.random(40)), np.radians(360 * rng.random(40))
    check = check_for("paper", HEAD)
    whole = check_path(HEAD, z, theta, psi, 0.001, check=check)
    monkeypatch.setattr(path_check, "BLOCK", 777)
    blocks = check_path(HEAD, z, theta, psi, 0.001, check=check)
    assert whole.n_checked > 20 * 777 and whole.violation is not None
    assert whole.check_false_accepts > 0
    assert blocks == whole


def test_each_margin_is_held_to_the_band_of_its_unit() -> None:
    """The warning band has one value per unit: a pose whose smallest margin is an angle of
    m_a rad (every length margin clear of 1 mm) is OK under an angle band below m_a and WARN,
    naming that angle row, under one above it, whatever the length band; the settings vector
    gives each exact margin row its unit's band, as the controller reads it."""
    from powerhead.limits.checks.check import margin_unit
    from powerhead.limits.checks.exact_check import EXACT_NAMES
    from powerhead.limits.guard import guard_kernel as gk
    from powerhead.limits.stores.check_store import check_for

    check = check_for("exact", HEAD)
    pose = None
    for th in np.linspace(20.0, 45.0, 120):
        result = check.evaluate(*_legs(0.7, float(th), 10.0))
        lengths = [v for n, v in result.margins.items() if result.units[n] == "m"]
        name, value = result.smallest() or ("", 0.0)
        if result.inside and result.units[name] == "rad" and min(lengths) > 1e-3:
            pose, angle_row, m_a = _legs(0.7, float(th), 10.0), name, value
            break
    assert pose is not None

    def state(band_angle: float) -> tuple[str, str]:
        cfg = GuardConfig(warn_band=5e-4, warn_band_angle=band_angle)
        guard = LimitGuard(check, HEAD.limits.q_min, HEAD.limits.q_max, cfg)
        r = guard.step(0.0, *pose)
        return r.state, r.reason

    assert state(0.5 * m_a)[0] == "OK"
    warn, reason = state(2.0 * m_a)
    assert warn == "WARN" and reason.endswith(f"rad of {angle_row}"), reason
    g = gk.guard_vector(0.004, 0.03, 0.5, 2.0, 0.002, 1e-4, 0, 0.5, 0.9)
    bands = g[gk.G_BANDS :]
    assert len(bands) == len(EXACT_NAMES)
    for name, band in zip(EXACT_NAMES, bands, strict=True):
        assert band == (0.03 if margin_unit(name) == "rad" else 0.004), name
