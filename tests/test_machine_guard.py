"""The LinuxCNC machine's pieces without LinuxCNC: its kinematics (the G43 convention and the
refusal outside the protected set), its guard's stop rule, and the axis limits derived from the
Jacobian; the generated C of the kinematics and the guard against the numba-compiled source."""

from __future__ import annotations

import ctypes
import itertools
import math

import numpy as np
import pytest

from powerhead.constraints.margins import margins_of
from powerhead.kinematics.machine_kinematics import machine_inverse
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.controller import core_api
from powerhead.limits.controller.core_files import _tables, core_files
from powerhead.limits.controller.machine_guard_kernel import (
    LATENCY_PERIODS,
    N_MACHINE_OUT,
    N_MACHINE_STATE,
    OUT_ABORT,
    OUT_DIST,
    OUT_STOP,
    SERVO_PERIOD_NS,
    StopModel,
)
from powerhead.limits.guard.guard_kernel import (
    FAULT,
    LIMIT,
    N_GUARD_STATE,
    OK,
    REASON_NAMES,
)
from powerhead.limits.guard.limit_guard import GuardConfig
from powerhead.limits.paths.axis_limits import derive_axis_limits, fair_share
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from tests.conftest import build_core_library

HEAD, MACHINE = Head(), Machine()
LIMITS = derive_axis_limits(HEAD, MACHINE, tool_length=100.0)
STOP = StopModel(
    axis_accel=tuple(float(a) for a in LIMITS.acceleration),  # type: ignore[arg-type]
    latency=LATENCY_PERIODS * SERVO_PERIOD_NS * 1e-9,
)
TABLES = _tables(HEAD, OperatingBox(), MACHINE, GuardConfig(), 0.0, STOP)
P, G, MC = TABLES["p"], TABLES["g"], TABLES["mc"]
DT = 1e-3


def _inside(world: np.ndarray, tool: float = 0.0) -> np.ndarray:
    inv = machine_inverse(HEAD, MACHINE, world, tool)
    m = margins_of(HEAD, inv.head_pose).values
    return inv.reachable & (m >= 0).all(axis=0)


def test_kins_inverse_puts_the_tip_along_the_tool_axis_and_refuses_outside() -> None:
    rng = np.random.default_rng(5)
    world = np.column_stack(
        [rng.uniform(-50, 50, 3000), rng.uniform(-50, 50, 3000), rng.uniform(-80, 300, 3000),
         rng.uniform(-45, 50, 3000), rng.uniform(-45, 45, 3000)]
    )  # fmt: skip
    for tool in (0.0, 50.0):
        inside = _inside(world, tool)
        assert 0.2 < inside.mean() < 0.9
        want = machine_inverse(HEAD, MACHINE, world, tool)
        joints, back = np.empty(5), np.empty(5)
        iters = np.zeros(1, dtype=np.int64)
        for k in range(len(world)):
            shifted = world[k].copy()
            shifted[2] += tool  # G43 hands the kinematics the tip shifted up by the length
            r = core_api.powerhead_kins_inverse(P, MC, shifted, tool, joints)
            assert r == (0 if inside[k] else -2 if want.reachable[k] else -1)
            if r == 0:
                np.testing.assert_allclose(joints, want.joints[k], rtol=0, atol=1e-9)
                assert core_api.powerhead_kins_forward(P, MC, joints, tool, back, iters) == 0
                np.testing.assert_allclose(back, shifted, rtol=0, atol=1e-7)


def _guard() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros(N_GUARD_STATE), np.zeros(N_MACHINE_STATE), np.zeros(N_MACHINE_OUT)


def _drive(world: np.ndarray, homed: int = 1) -> list[tuple[int, np.ndarray]]:
    """The guard's verdicts on the servo samples of a world path (N, 5), legs from the IK."""
    legs = 1e-3 * machine_inverse(HEAD, MACHINE, world).joints[:, 2:]
    st, ms, out = _guard()
    got = []
    for k in range(len(world)):
        s = core_api.powerhead_machine_guard_step(
            P, G, MC, st, ms, k * DT, *legs[k], world[k], homed, out
        )
        got.append((int(s), out.copy()))
    return got


def _line(a: list[float], b: list[float], speed: float) -> np.ndarray:
    """Servo samples from a to b at ``speed`` in the fastest axis's units per second."""
    a_, b_ = np.array(a), np.array(b)
    n = int(np.ceil(np.abs(b_ - a_).max() / (speed * DT))) + 1
    return a_ + (b_ - a_) * np.linspace(0.0, 1.0, n)[:, None]


def test_before_homing_the_guard_is_fault_and_stops_nothing() -> None:
    world = _line([0, 0, 0, 0, 0], [0, 0, 0, 10, 0], 5.0)
    for state, out in _drive(world, homed=0):
        assert state == FAULT and REASON_NAMES[int(out[1])] == "the machine is not homed"
        assert out[OUT_STOP] == 0 and out[OUT_ABORT] == 0


def test_a_move_out_is_stopped_before_the_limit_by_the_braking_way() -> None:
    # Z down at A = B = 0 meets the z_tool limit at Z = −81.3 mm; at 100 mm/s the braking way
    # is |v|·(latency + T/2), T = 100 / (0.45·A_Z).
    world = _line([0, 0, 0, 0, 0], [0, 0, -120, 0, 0], 100.0)
    got = _drive(world)
    first = next(k for k, (_, out) in enumerate(got) if out[OUT_STOP] == 1)
    assert got[first][0] == LIMIT and REASON_NAMES[int(got[first][1][1])].startswith("would leave")
    assert _inside(world[first : first + 1])[0]
    t_stop = 100.0 / (STOP.brake_fraction * STOP.axis_accel[2])
    way = 100.0 * (STOP.latency + 0.5 * t_stop)  # mm
    z_limit = 1e3 * (MACHINE.z_zero - HEAD.limits.z_tool_max)
    # It asks when the way reaches the limit (to within the step between two probes).
    assert world[first, 2] - way <= z_limit + 0.25 * way + 1e-6
    assert world[first, 2] - way >= z_limit - 0.25 * way - 1.0
    np.testing.assert_allclose(got[first][1][OUT_DIST], 1e-3 * way, rtol=2e-2)


def test_at_rest_near_a_limit_nothing_is_stopped_and_the_way_back_runs() -> None:
    near = [0, 0, -80.0, 0, 0]
    rest = np.repeat(np.array([near]), 400, axis=0)
    back = _line(near, [0, 0, 0, 0, 0], 50.0)
    got = _drive(np.vstack([rest, back]))
    assert all(out[OUT_STOP] == 0 for _, out in got)
    assert all(state in (OK, 1) for state, _ in got)


def test_a_stop_holds_until_the_legs_rest_then_releases() -> None:
    out_move = _line([0, 0, -60, 0, 0], [0, 0, -75, 0, 0], 100.0)
    rest = np.repeat(out_move[-1:], int(0.5 / DT), axis=0)
    got = _drive(np.vstack([out_move, rest]))
    stops = np.array([out[OUT_STOP] for _, out in got])
    first = int(np.argmax(stops))
    assert stops[first] == 1
    # Held while moving and for hold_time at rest, released after.
    released = first + int(np.argmin(stops[first:]))
    assert released > len(out_move)
    assert (released - len(out_move)) * DT == pytest.approx(STOP.hold_time, abs=3 * DT)
    assert not stops[released:].any()


def test_a_jump_of_the_legs_stops() -> None:
    world = np.repeat(np.array([[0, 0, 0, 20.0, 0]]), 20, axis=0)
    legs = 1e-3 * machine_inverse(HEAD, MACHINE, world).joints[:, 2:]
    legs[10:, 0] += 0.005  # 5 mm in one period
    st, ms, out = _guard()
    states = []
    for k in range(len(world)):
        states.append(
            core_api.powerhead_machine_guard_step(
                P, G, MC, st, ms, k * DT, *legs[k], world[k], 1, out
            )
        )
        if k == 10:
            assert REASON_NAMES[int(out[1])] == "legs jumped" and out[OUT_STOP] == 1
    assert states[10] == FAULT


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    files = core_files(HEAD, machine=MACHINE, stop=STOP)
    so = build_core_library(tmp_path_factory.mktemp("machine-core"), files.header, files.source)
    return ctypes.CDLL(str(so))


def test_generated_c_decides_as_the_source(lib: ctypes.CDLL) -> None:
    D = ctypes.POINTER(ctypes.c_double)
    lib.powerhead_machine_guard_step.argtypes = [D, D, *[ctypes.c_double] * 4, D, ctypes.c_int, D]
    lib.powerhead_kins_inverse.argtypes = [D, ctypes.c_double, D]
    rng = np.random.default_rng(8)
    # A wandering path through and out of the workspace, with rests and a jump.
    knots = np.column_stack(
        [rng.uniform(-20, 20, 12), rng.uniform(-20, 20, 12), rng.uniform(-100, 300, 12),
         rng.uniform(-50, 50, 12), rng.uniform(-50, 50, 12)]
    )  # fmt: skip
    world = np.vstack([_line(list(a), list(b), 200.0) for a, b in itertools.pairwise(knots)])
    legs = 1e-3 * machine_inverse(HEAD, MACHINE, world).joints[:, 2:]
    legs[np.isnan(legs)] = 0.6
    st, ms, out = _guard()
    st_c, ms_c = (ctypes.c_double * N_GUARD_STATE)(), (ctypes.c_double * N_MACHINE_STATE)()
    out_c, ax = (ctypes.c_double * N_MACHINE_OUT)(), (ctypes.c_double * 5)()
    lib.powerhead_machine_guard_reset(st_c, ms_c)
    stops = 0
    for k in range(len(world)):
        homed = 0 if k < 5 else 1
        s = core_api.powerhead_machine_guard_step(
            P, G, MC, st, ms, k * DT, *legs[k], world[k], homed, out
        )
        ax[:] = world[k].tolist()
        s_c = lib.powerhead_machine_guard_step(
            st_c, ms_c, k * DT, *legs[k].tolist(), ax, homed, out_c
        )
        assert s == s_c
        got = np.array(out_c[:])
        same = np.isnan(out) == np.isnan(got)
        assert same.all() and np.array_equal(out[~np.isnan(out)], got[~np.isnan(got)])
        stops += int(out[OUT_STOP])
    assert stops > 0
    joints, j_c = np.empty(5), (ctypes.c_double * 5)()
    for k in range(0, len(world), 7):
        w = (ctypes.c_double * 5)(*world[k].tolist())
        r = core_api.powerhead_kins_inverse(P, MC, world[k], 25.0, joints)
        assert r == lib.powerhead_kins_inverse(w, 25.0, j_c)
        if r == 0:
            assert np.array_equal(joints, np.array(j_c[:]))


def test_fair_share_spends_each_budget_and_no_more() -> None:
    gain = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 1.0], [3.0, 1.0, 0.0]])
    budget = np.array([10.0, 4.0, 9.0])
    v = fair_share(gain, budget)
    assert (gain @ v <= budget * (1 + 1e-12)).all()
    # Every axis is held by a joint whose budget is spent.
    for a in range(3):
        tight = np.isclose(gain @ v, budget, rtol=1e-12) & (gain[:, a] > 0)
        assert tight.any()


def test_axis_limits_bound_every_joint_speed_at_poses_off_the_grid() -> None:
    rng = np.random.default_rng(21)
    n = 40_000
    world = np.column_stack(
        [np.zeros(n), np.zeros(n), rng.uniform(LIMITS.lower[2], LIMITS.upper[2], n),
         rng.uniform(LIMITS.lower[3], LIMITS.upper[3], n), rng.uniform(LIMITS.lower[4], LIMITS.upper[4], n)]
    )  # fmt: skip
    world = world[_inside(world)]
    assert len(world) > 5_000
    h = np.array([1e-4, 1e-5, 1e-5])
    jac = np.empty((len(world), 5, 3))
    for j in range(3):
        up, down = world.copy(), world.copy()
        up[:, 2 + j] += h[j]
        down[:, 2 + j] -= h[j]
        jac[:, :, j] = (
            machine_inverse(HEAD, MACHINE, up).joints - machine_inverse(HEAD, MACHINE, down).joints
        ) / (2 * h[j])
    assert (np.abs(jac) <= LIMITS.gain[:, 2:][None] + 1e-9).all()
    # With every axis at its limit, no leg runs past leg_speed_max, the table past rapid_feed.
    speed = (
        np.abs(jac) @ LIMITS.velocity[2:] + np.array([1, 1, 0, 0, 0]) * LIMITS.velocity[:2].max()
    )
    budget = 1e3 * np.array([MACHINE.rapid_feed] * 2 + [MACHINE.leg_speed_max] * 3)
    assert (speed <= budget * (1 + 1e-9)).all()
    # The travel is the protected set's bounding box: every inside pose lies within it.
    assert (world[:, 2:] >= LIMITS.lower[2:]).all() and (world[:, 2:] <= LIMITS.upper[2:]).all()


def test_axis_limits_of_another_head_and_a_box() -> None:
    head = Head(a=0.27, b=0.25, e=0.5, name="other")
    box = OperatingBox(0.62, 0.76, math.radians(30.0))
    lim = derive_axis_limits(head, MACHINE, box)
    assert (lim.joint_speed[2:] <= 1e3 * MACHINE.leg_speed_max * (1 + 1e-9)).all()
    assert (lim.joint_accel[2:] <= 1e3 * MACHINE.leg_accel_max * (1 + 1e-9)).all()
    # The box narrows the travel: θ ≤ 30° bounds A and B (to within a grid step).
    assert lim.upper[3] <= 32.0 and lim.lower[3] >= -32.0
    assert lim.upper[4] <= 32.0 and lim.lower[4] >= -32.0
