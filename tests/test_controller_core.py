"""The generated C core, compiled with gcc and called through ctypes, against powerhead's Python.

On 10⁵ random samples each, including near-boundary and bad ones:
- machine IK to 1e-9 mm and the same reachability;
- machine FK to 1e-9 mm and 1e-9°, with the same convergence verdicts;
- exact-check decisions equal to the numpy reference's wherever every margin is >= 1e-9 from 0;
- guard states, reasons and directions equal to LimitGuard's on replayed streams with faults.
And the Structured Text of the exact check and the guard step against golden files.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from powerhead.exceptions import CoreSubsetError
from powerhead.kinematics.inverse import leg_lengths
from powerhead.kinematics.machine_kinematics import machine_forward, machine_inverse
from powerhead.limits.checks.box import PAPER_BOX
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.controller.core import CoreProgram
from powerhead.limits.controller.core_files import core_files, core_st, exact_check_c
from powerhead.limits.guard.guard_kernel import N_GUARD_OUT, REASON_NAMES, STATE_NAMES
from powerhead.limits.guard.limit_guard import GuardConfig, LimitGuard
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from tests.conftest import DATA, build_core_library, compile_c_check, run_c_check
from tests.regenerate_golden import GOLDEN_BOX

HEAD = Head()
MACHINE = Machine()
N = 100_000
D = ctypes.POINTER(ctypes.c_double)


class Core:
    """The compiled core: ctypes wrappers of its public functions."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        self.lib = lib
        lib.powerhead_inverse.argtypes = [D, D]
        lib.powerhead_forward.argtypes = [D, D, ctypes.POINTER(ctypes.c_int)]
        lib.powerhead_check_exact.argtypes = [ctypes.c_double] * 3
        lib.powerhead_margins.argtypes = [*[ctypes.c_double] * 3, D]
        lib.powerhead_guard_reset.argtypes = [D]
        lib.powerhead_guard_step.argtypes = [D, *[ctypes.c_double] * 7, ctypes.c_int, D]

    def inverse(self, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        joints = np.empty_like(world)
        ok = np.empty(len(world), dtype=int)
        w, j = (ctypes.c_double * 5)(), (ctypes.c_double * 5)()
        for k in range(len(world)):
            w[:] = world[k].tolist()
            ok[k] = self.lib.powerhead_inverse(w, j)
            joints[k] = j[:]
        return joints, ok

    def forward(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        world = np.empty_like(joints)
        ok = np.empty(len(joints), dtype=int)
        iters = np.empty(len(joints), dtype=int)
        j, w, it = (ctypes.c_double * 5)(), (ctypes.c_double * 5)(), ctypes.c_int()
        for k in range(len(joints)):
            j[:] = joints[k].tolist()
            ok[k] = self.lib.powerhead_forward(j, w, ctypes.byref(it))
            world[k] = w[:]
            iters[k] = it.value
        return world, ok, iters

    def check(self, q: np.ndarray) -> np.ndarray:
        f = self.lib.powerhead_check_exact
        return np.array([f(*row) for row in q.tolist()]) == 1


@pytest.fixture(scope="module")
def core(tmp_path_factory: pytest.TempPathFactory) -> Core:
    files = core_files(HEAD, machine=MACHINE)
    lib = build_core_library(tmp_path_factory.mktemp("core"), files.header, files.source)
    return Core(ctypes.CDLL(str(lib)))


def _world_samples(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    world = np.column_stack(
        [
            rng.uniform(-200, 200, n),
            rng.uniform(-200, 200, n),
            rng.uniform(-150, 150, n),
            rng.uniform(-50, 50, n),
            rng.uniform(-50, 50, n),
        ]
    )
    bad = rng.choice(n, n // 50, replace=False)
    world[bad[: len(bad) // 3], 3] = np.nan
    world[bad[len(bad) // 3 : 2 * len(bad) // 3], 4] = 95.0  # tool axis pointing up
    world[bad[2 * len(bad) // 3 :], 2] = -2e3  # platform above the base
    world[:4, 3:] = [[0.0, 0.0], [90.0, 0.0], [-90.0, 10.0], [1e-300, -1e-300]]
    return world


def test_inverse_equals_python(core: Core) -> None:
    world = _world_samples(N, 1)
    joints_c, ok_c = core.inverse(world)
    py = machine_inverse(HEAD, MACHINE, world)
    assert ((ok_c == 0) == py.reachable).all()
    assert py.reachable.mean() > 0.9
    assert np.isnan(joints_c[ok_c != 0]).all()
    np.testing.assert_allclose(joints_c[py.reachable], py.joints[py.reachable], rtol=0, atol=1e-9)


def test_forward_equals_python(core: Core) -> None:
    world = _world_samples(N, 2)
    joints = machine_inverse(HEAD, MACHINE, world).joints
    rng = np.random.default_rng(3)
    lost = np.isnan(joints).any(axis=1)
    joints[lost] = np.column_stack(
        [np.zeros((lost.sum(), 2)), rng.uniform(400, 915, (lost.sum(), 3))]
    )
    # Bad and unreachable joints too: NaN, inf, negative, legs no head can have.
    k = rng.choice(N, N // 20, replace=False)
    joints[k[0::4], 2] = np.nan
    joints[k[1::4], 3] = np.inf
    joints[k[2::4], 4] = -500.0
    joints[k[3::4], 2:] = [[300.0, 900.0, 400.0]]
    world_c, ok_c, iters = core.forward(joints)
    world_py, conv = machine_forward(HEAD, MACHINE, joints, reference=True)
    assert ((ok_c == 0) == conv).all()
    assert 0.8 < conv.mean() < 1.0
    assert np.isnan(world_c[ok_c != 0]).all()
    np.testing.assert_allclose(world_c[conv], world_py[conv], rtol=0, atol=1e-9)
    assert iters[conv].max() <= 30 and iters[conv].min() >= 0


def _exact_samples(n: int, seed: int) -> np.ndarray:
    """Legs over and around the workspace, pushed to within 1e-8..1e-6 m of the boundary along
    random segments for a third of them, and some bad ones."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.45, 0.9, n)
    th = np.radians(rng.uniform(0.0, 70.0, n))
    ps = rng.uniform(0.0, 2 * np.pi, n)
    q = leg_lengths(HEAD, z, th, ps)
    exact = ExactCheck(HEAD)
    m = n // 3
    a, b = q[:m], q[m : 2 * m]
    ia, ib = exact.inside(a), exact.inside(b)
    cross = ia != ib
    lo, hi = np.where(ia[:, None], a, b)[cross], np.where(ia[:, None], b, a)[cross]
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        inside = exact.inside(mid)
        lo = np.where(inside[:, None], mid, lo)
        hi = np.where(inside[:, None], hi, mid)
    direction = (hi - lo) / np.maximum(np.linalg.norm(hi - lo, axis=1), 1e-300)[:, None]
    offset = rng.choice([-1e-6, -1e-7, -2e-8, 2e-8, 1e-7, 1e-6], len(lo))
    q[: len(lo)] = lo + offset[:, None] * direction
    bad = rng.choice(n, 60, replace=False)
    q[bad[:20], 0] = np.nan
    q[bad[20:40], 1] = np.inf
    q[bad[40:], 2] = -0.1
    return q


def test_exact_check_equals_python(core: Core, tmp_path: Path) -> None:
    q = _exact_samples(N, 4)
    ref = ExactCheck(HEAD).margins(q)
    clear = ~ref.converged | (np.abs(ref.values).min(axis=0) >= 1e-9)
    assert clear.mean() > 0.95
    near = np.abs(ref.values).min(axis=0) < 1e-5
    assert (near & clear).sum() > 10_000, "the near-boundary samples are too few"
    decision = core.check(q)
    assert (decision[clear] == ref.inside[clear]).all()
    assert not decision[~np.isfinite(q).all(axis=1)].any()
    # The stand-alone export: the same decisions through int powerhead_check(...).
    exe = compile_c_check(tmp_path, exact_check_c(HEAD))
    assert (run_c_check(exe, q) == decision).all()


def test_exact_check_in_a_box(tmp_path: Path) -> None:
    q = _exact_samples(20_000, 5)
    ref = ExactCheck(HEAD, PAPER_BOX).margins(q)
    clear = ~ref.converged | (np.abs(ref.values).min(axis=0) >= 1e-9)
    exe = compile_c_check(tmp_path, exact_check_c(HEAD, PAPER_BOX))
    assert (run_c_check(exe, q)[clear] == ref.inside[clear]).all()
    assert 0.05 < ref.inside.mean() < 0.6


def _stream(seed: int, n: int) -> list[tuple[float, ...]]:
    """A guard input stream: a path that wanders in and out of the workspace at 1 kHz, with
    NaN, infinite, out-of-stroke, jumping, stale, backward-time and frozen samples injected, and
    leg speeds given on some samples."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    z = 0.69 + 0.05 * np.sin(2 * np.pi * t / 3.7 + seed)
    th = np.radians(34 + 8 * np.sin(2 * np.pi * t / 4.3))
    ps = 2 * np.pi * t / 6.1
    q = leg_lengths(HEAD, z, th, ps)
    rows: list[tuple[float, ...]] = []
    for k in range(n):
        row = [float(t[k]), *map(float, q[k])]
        r = rng.random()
        if r < 0.004:
            row[1 + rng.integers(3)] = math.nan
        elif r < 0.006:
            row[1 + rng.integers(3)] = math.inf
        elif r < 0.008:
            row[1 + rng.integers(3)] = 1.2
        elif r < 0.012:
            row[1 + rng.integers(3)] += 0.01  # a one-sample jump
        elif r < 0.014 and rows:
            row[0] = rows[-1][0]  # stale
        elif r < 0.016:
            row[0] -= 0.01  # time going backwards
        elif r < 0.03 and rows:
            row = [row[0], *rows[-1][1:4]]  # frozen legs
        if rng.random() < 0.2:
            row += [float(x) for x in rng.normal(0, 0.1, 3)]
        rows.append(tuple(row))
    return rows


def _python_reason(text: str) -> int:
    for code, name in enumerate(REASON_NAMES):
        if code and name in text:
            return code
    if text.startswith("within"):
        return REASON_NAMES.index("within the warning band")
    if "repeated" in text and "times" in text:
        return REASON_NAMES.index("sensor looks frozen")
    if text.startswith("non-finite"):
        return 1
    if "timestamp" in text:
        return REASON_NAMES.index("stale sample")
    return 0


@pytest.mark.parametrize("stuck", [0, 3])
def test_guard_equals_python(core: Core, stuck: int, tmp_path: Path) -> None:
    config = GuardConfig(stuck_samples=stuck)
    lib = core.lib
    if stuck:
        files = core_files(HEAD, machine=MACHINE, guard=config)
        (tmp_path / "powerhead_core.h").write_text(files.header)
        (tmp_path / "powerhead_core.c").write_text(files.source)
        so = tmp_path / "lib.so"
        subprocess.run(
            ["gcc", "-std=c99", "-O2", "-shared", "-fPIC", str(tmp_path / "powerhead_core.c"),
             "-lm", "-o", str(so)],
            check=True,
        )  # fmt: skip
        lib = Core(ctypes.CDLL(str(so))).lib
    guard = LimitGuard(ExactCheck(HEAD), HEAD.limits.q_min, HEAD.limits.q_max, config)
    state = (ctypes.c_double * 6)()
    out = (ctypes.c_double * N_GUARD_OUT)()
    lib.powerhead_guard_reset(state)
    seen: set[str] = set()
    labels = [("q1", "+"), ("q1", "-"), ("q2", "+"), ("q2", "-"), ("q3", "+"), ("q3", "-")]
    for row in _stream(7 + stuck, 40_000 if stuck == 0 else 10_000):
        t, q1, q2, q3 = row[:4]
        v = row[4:] if len(row) == 7 else None
        py = guard.step(t, q1, q2, q3, v)  # type: ignore[arg-type]
        code = lib.powerhead_guard_step(
            state, t, q1, q2, q3, *(v or (0.0, 0.0, 0.0)), 1 if v else 0, out
        )
        assert STATE_NAMES[code] == py.state, (row, py)
        assert int(out[1]) == _python_reason(py.reason), (row, py.reason)
        seen.add(py.state)
        if py.state != "FAULT":
            assert out[2] == pytest.approx(py.margin, abs=1e-9)
            bits = int(out[3])
            dirs = {leg: tuple(s for (lg, s), b in zip(labels, range(6), strict=True)
                               if lg == leg and bits >> b & 1) for leg in ("q1", "q2", "q3")}  # fmt: skip
            assert dirs == py.directions, (row, py)
    assert seen == {"OK", "WARN", "LIMIT", "FAULT"}


def test_structured_text_golden_files() -> None:
    assert core_st(HEAD) == (DATA / "golden_core_paper.st").read_text()
    assert core_st(HEAD, GOLDEN_BOX) == (DATA / "golden_core_box.st").read_text()


def test_core_subset_refuses_python_it_cannot_render() -> None:
    from numba import njit

    @njit
    def tuple_return(p, q1):  # type: ignore[no-untyped-def]
        return q1, q1

    @njit
    def uses_min(p, q1):  # type: ignore[no-untyped-def]
        return min(q1, 0.0)

    for fn in (tuple_return, uses_min):
        with pytest.raises(CoreSubsetError, match="core function"):
            CoreProgram((fn,), {"p": np.zeros(1)})


def test_the_translator_renders_the_same_core_from_several_threads_at_once() -> None:
    # CPython 3.11's ast.parse can fail when threads parse at once (it did for the concurrent
    # test machines on a loaded fresh clone; the failure depends on timing); the translator
    # serialises it.
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=6) as pool:
        sources = list(pool.map(lambda _: core_files(HEAD, machine=MACHINE).source, range(12)))
    assert len(set(sources)) == 1
