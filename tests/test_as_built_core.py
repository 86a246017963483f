"""The controller core of a head as built: its generated C, compiled with gcc and called through
ctypes, against the numpy Newton solvers and the as-built exact check, and against its own
numba form; and the drawing's core, which holds none of the as-built code.

- machine IK (world → tx, ty and the legs' readings) to 1e-7 mm of the numpy Newton IK, with
  the same reachability; machine FK back to the world to 1e-7 mm and 1e-7°;
- the exact check on readings, and ``kinematicsInverse``'s refusal, equal to the numpy
  as-built exact check wherever every margin is 1e-9 from 0;
- the machine guard's verdicts and outputs, step by step, bit-identical to numba's.
"""

from __future__ import annotations

import ctypes
import itertools
import math

import numpy as np
import pytest

from powerhead.calibration.simulation import BuildErrors, built_with_errors
from powerhead.kinematics.machine_kinematics import machine_forward, machine_inverse
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.controller import core_api
from powerhead.limits.controller.core_files import _tables, core_files, core_st, reading_stroke
from powerhead.limits.controller.machine_guard_kernel import (
    LATENCY_PERIODS,
    N_MACHINE_OUT,
    N_MACHINE_STATE,
    OUT_STOP,
    SERVO_PERIOD_NS,
    StopModel,
)
from powerhead.limits.guard.guard_kernel import N_GUARD_STATE
from powerhead.limits.guard.limit_guard import GuardConfig
from powerhead.limits.paths.axis_limits import derive_axis_limits
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from tests.conftest import build_core_library

HEAD, MACHINE = Head(), Machine()
ASB = built_with_errors(HEAD, BuildErrors(), np.random.default_rng(11))[0]
N = 4000
D = ctypes.POINTER(ctypes.c_double)
LIMITS = derive_axis_limits(ASB, MACHINE)
STOP = StopModel(
    axis_accel=tuple(float(a) for a in LIMITS.acceleration),  # type: ignore[arg-type]
    latency=LATENCY_PERIODS * SERVO_PERIOD_NS * 1e-9,
)
TABLES = _tables(ASB, OperatingBox(), MACHINE, GuardConfig(), 0.0, STOP)
P, G, MC = TABLES["p"], TABLES["g"], TABLES["mc"]


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    files = core_files(ASB, machine=MACHINE, stop=STOP)
    so = build_core_library(tmp_path_factory.mktemp("as-built-core"), files.header, files.source)
    cdll = ctypes.CDLL(str(so))
    cdll.powerhead_inverse.argtypes = [D, D]
    cdll.powerhead_forward.argtypes = [D, D, ctypes.POINTER(ctypes.c_int)]
    cdll.powerhead_check_exact.argtypes = [ctypes.c_double] * 3
    cdll.powerhead_kins_inverse.argtypes = [D, ctypes.c_double, D]
    cdll.powerhead_machine_guard_step.argtypes = [D, D, *[ctypes.c_double] * 4, D, ctypes.c_int, D]
    return cdll


def _world(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    world = np.column_stack(
        [rng.uniform(-200, 200, n), rng.uniform(-200, 200, n), rng.uniform(-150, 300, n),
         rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)]
    )  # fmt: skip
    world[:3] = [[0, 0, 0, np.nan, 0], [0, 0, 0, 0, 95.0], [0, 0, -2e3, 0, 0]]  # no head pose
    return world


def test_the_drawing_core_holds_no_as_built_code() -> None:
    drawing = core_files(HEAD).source
    built = core_files(ASB).source
    assert "ph_ab_" not in drawing and "as_built" not in drawing
    assert "ph_ab_fk" in built and "ph_ab_ik" in built
    assert "ph_ab_" not in core_st(HEAD)


def test_inverse_and_forward_equal_the_newton_solvers(lib: ctypes.CDLL) -> None:
    world = _world(N, 1)
    py = machine_inverse(ASB, MACHINE, world)
    assert 0.5 < py.reachable.mean() < 1.0
    joints = np.empty_like(world)
    ok = np.empty(N, dtype=int)
    w, j = (ctypes.c_double * 5)(), (ctypes.c_double * 5)()
    for k in range(N):
        w[:] = world[k].tolist()
        ok[k] = lib.powerhead_inverse(w, j)
        joints[k] = j[:]
    assert ((ok == 0) == py.reachable).all()
    assert np.isnan(joints[ok != 0]).all()
    np.testing.assert_allclose(joints[py.reachable], py.joints[py.reachable], rtol=0, atol=1e-7)
    # The legs are the readings: the lengths less the offsets, not the lengths.
    lengths = 1e3 * py.head_pose.q[py.reachable]
    offsets = 1e3 * ASB.joints.arrays()[3]
    np.testing.assert_allclose(joints[py.reachable, 2:], lengths - offsets, rtol=0, atol=1e-7)
    # Forward, from the joints the IK gave, back to the world (C and numpy).
    back = np.empty_like(world)
    it = ctypes.c_int()
    for k in np.flatnonzero(py.reachable):
        j[:] = joints[k].tolist()
        assert lib.powerhead_forward(j, w, ctypes.byref(it)) in (0, -1)
        back[k] = w[:]
    world_py, conv = machine_forward(ASB, MACHINE, joints[py.reachable])
    good = py.reachable.copy()
    good[py.reachable] = conv
    assert conv.mean() > 0.9
    np.testing.assert_allclose(back[good], world[good], rtol=0, atol=1e-7)
    np.testing.assert_allclose(world_py[conv], world[good], rtol=0, atol=1e-7)


def test_check_and_kinematics_inverse_decide_as_the_as_built_exact_check(
    lib: ctypes.CDLL,
) -> None:
    world = _world(N, 2)
    inv = machine_inverse(ASB, MACHINE, world)
    rho = 1e-3 * inv.joints[inv.reachable, 2:]
    ref = AsBuiltExactCheck(ASB).margins(rho)
    clear = ref.converged & (np.abs(ref.values).min(axis=0) > 1e-9)
    assert 0.2 < ref.inside[clear].mean() < 0.8
    got = np.array([lib.powerhead_check_exact(*r) for r in rho.tolist()]) == 1
    assert (got[clear] == ref.inside[clear]).all()
    w, j = (ctypes.c_double * 5)(), (ctypes.c_double * 5)()
    codes = []
    for k in np.flatnonzero(inv.reachable):
        w[:] = world[k].tolist()
        codes.append(lib.powerhead_kins_inverse(w, 0.0, j))
    codes_a = np.array(codes)
    assert set(codes_a[clear].tolist()) <= {0, -2}
    assert ((codes_a[clear] == 0) == ref.inside[clear]).all()


def test_the_guard_stroke_is_each_reading_s_widest() -> None:
    lo, hi = reading_stroke(ASB)
    off = ASB.joints.arrays()[3]
    lim = HEAD.limits
    assert lo == lim.q_min - off.max() and hi == lim.q_max - off.min()
    assert reading_stroke(HEAD) == (lim.q_min, lim.q_max)


def _line(a: np.ndarray, b: np.ndarray, speed: float, dt: float) -> np.ndarray:
    n = int(np.ceil(np.abs(b - a).max() / (speed * dt))) + 1
    return a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]


def test_the_machine_guard_in_c_steps_as_numba(lib: ctypes.CDLL) -> None:
    dt = 1e-3
    rng = np.random.default_rng(8)
    knots = np.column_stack(
        [rng.uniform(-20, 20, 6), rng.uniform(-20, 20, 6), rng.uniform(-100, 300, 6),
         rng.uniform(-50, 50, 6), rng.uniform(-50, 50, 6)]
    )  # fmt: skip
    world = np.vstack([_line(a, b, 300.0, dt) for a, b in itertools.pairwise(knots)])
    legs = 1e-3 * machine_inverse(ASB, MACHINE, world).joints[:, 2:]
    legs[np.isnan(legs)] = 0.6
    st, ms, out = np.zeros(N_GUARD_STATE), np.zeros(N_MACHINE_STATE), np.zeros(N_MACHINE_OUT)
    st_c, ms_c = (ctypes.c_double * N_GUARD_STATE)(), (ctypes.c_double * N_MACHINE_STATE)()
    out_c, ax = (ctypes.c_double * N_MACHINE_OUT)(), (ctypes.c_double * 5)()
    lib.powerhead_machine_guard_reset(st_c, ms_c)
    stops = states = 0
    for k in range(len(world)):
        homed = 0 if k < 5 else 1
        s = core_api.powerhead_machine_guard_step(
            P, G, MC, st, ms, k * dt, *legs[k], world[k], homed, out
        )
        ax[:] = world[k].tolist()
        s_c = lib.powerhead_machine_guard_step(
            st_c, ms_c, k * dt, *legs[k].tolist(), ax, homed, out_c
        )
        assert s == s_c
        got = np.array(out_c[:])
        same = np.isnan(out) == np.isnan(got)
        assert same.all() and np.array_equal(out[~np.isnan(out)], got[~np.isnan(got)])
        stops += int(out[OUT_STOP])
        states |= 1 << s
    assert stops > 0 and states & 0b101 == 0b101  # OK and LIMIT both met
    assert math.isfinite(float(out[0]))


def test_export_linuxcnc_takes_the_head_as_built(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from powerhead.app.cli import main
    from powerhead.robot import head_file

    path = tmp_path / "built.toml"
    head_file.save(ASB.head, path, joints=ASB.joints)
    out = tmp_path / "machine"
    assert main(["export-linuxcnc", "--head", str(path), "--out", str(out)]) == 0
    assert "The head as built" in (out / "README.md").read_text()
    assert "ph_ab_ik" in (out / "powerhead_core.c").read_text()
    ini = (out / "powerhead_headless.ini").read_text()
    off = ASB.joints.arrays()[3]
    for i in range(3):
        section = ini.split(f"[JOINT_{2 + i}]")[1].split("[")[0]
        want = 1e3 * (HEAD.limits.q_min - off[i])
        assert f"MIN_LIMIT = {want:.6f}" in section, section


def test_export_linuxcnc_of_the_drawing_has_no_as_built_part(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from powerhead.app.cli import main

    out = tmp_path / "machine"
    assert main(["export-linuxcnc", "--out", str(out)]) == 0
    assert "The head as built" not in (out / "README.md").read_text()
    assert "ph_ab_" not in (out / "powerhead_core.c").read_text()
