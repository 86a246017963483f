"""``powerhead bench``: measured speed, in one run on the same seeded samples, against targets.

Each figure is the best of a few repeats (wall clock, ``time.perf_counter``). Targets are for
the 2-core machine of the project; ``--quick`` shrinks the sizes so that the run takes well
under a minute. Timed assertions stay out of the tests: a smoke test runs this at tiny sizes.
"""

from __future__ import annotations

import math
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from powerhead.kinematics.forward import forward_kinematics
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.evaluation import draw
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.controller.core_files import (
    certified_check_c,
    core_files,
    exact_check_c,
    paper_check_c,
)
from powerhead.limits.controller.linuxcnc import linuxcnc_files
from powerhead.limits.guard.limit_guard import LimitGuard
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.timing import best_seconds

#: (key, comparison, target, unit)
TARGETS: list[tuple[str, str, float, str]] = [
    ("ik_poses_per_s", ">=", 10e6, "poses/s"),
    ("fk_solves_per_s", ">=", 5e6, "solves/s"),
    ("paper_samples_per_s", "", math.nan, "samples/s"),
    ("certified_samples_per_s", "", math.nan, "samples/s"),
    ("exact_samples_per_s", "", math.nan, "samples/s"),
    ("ratio_certified_paper", "<=", 2.0, "x"),
    ("ratio_exact_paper", "<=", 10.0, "x"),
    ("guard_step_us", "<=", 20.0, "µs, certified, open"),
    ("guard_near_us", "<=", 20.0, "µs, certified, near limits"),
    ("guard_step_exact_us", "<=", 20.0, "µs, exact, open"),
    ("guard_near_exact_us", "<=", 20.0, "µs, exact, near limits"),
    ("c_check_ns", "<=", 50.0, "ns/sample"),
    ("c_exact_check_ns", "<=", 1000.0, "ns/sample, C core"),
    ("c_guard_step_ns", "<=", 2000.0, "ns, C core, open"),
    ("c_guard_near_ns", "<=", 2000.0, "ns, C core, near limits"),
    ("c_machine_guard_ns", "<=", 10000.0, "ns, LinuxCNC guard per servo period, near limits"),
    ("ratio_exact_paper_c", "", math.nan, "x, in C"),
    ("c_paper_check_ns", "", math.nan, "ns/sample"),
    ("ratio_certified_paper_c", "<=", 2.0, "x, in C"),
    ("reference_ik_ms", "<=", 0.2, "ms"),
    ("reference_fk_ms", "<=", 0.2, "ms"),
    ("workspace_s", "<=", 60.0, "s"),
    ("workspace_peak_mb", "<=", 2000.0, "MB"),
    ("nc_samples_per_s", ">=", 1e6, "samples/s, after rs274"),
    ("nc_program_s", "<=", 30.0, "s, 1e5 lines, end to end, in process"),
    ("nc_cli_10_lines_s", "<=", 0.5, "s, `powerhead nc` on 10 lines, warm"),
    ("proof_s", "<=", 300.0, "s, paper box's check derived and proven (full run only)"),
    ("proof_peak_mb", "<=", 2000.0, "MB, that derivation's peak"),
    ("nc_cli_1e5_lines_out_s", "<=", 3.0, "s, `powerhead nc --out` on 1e5 lines, warm"),
    ("calibration_40_s", "<=", 10.0, "s, calibrate from 40 measurements"),
    ("calibration_400_s", "<=", 60.0, "s, calibrate from 400 measurements"),
]


def machine() -> dict[str, Any]:
    """CPU model, cores, numpy version and BLAS threads."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    threads: Any = None
    try:
        from threadpoolctl import threadpool_info  # type: ignore[import-untyped]

        threads = [(i.get("internal_api"), i.get("num_threads")) for i in threadpool_info()]
    except ImportError:
        threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas_threads": threads,
    }


def near_boundary(check: Any, head: Head, steps: int) -> np.ndarray:
    """Legs (steps, 3) along an arc of ψ at z_platform 0.75 m, 0.05° of θ inside the largest θ
    ``check`` accepts there (found by bisection): a guard run that stays within its warning
    band."""
    psi = np.linspace(0.3, 0.5, steps)
    lo, hi = np.full(steps, math.radians(10.0)), np.full(steps, math.radians(70.0))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        ok = check.inside(leg_lengths(head, 0.75, mid, psi))
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return leg_lengths(head, 0.75, lo - math.radians(0.05), psi)


def _guard_us(check: Any, head: Head, legs: np.ndarray, repeat: int, dt: float) -> float:
    """Best mean time (µs) of a LimitGuard step over ``legs`` sampled every ``dt`` s; a FAULT
    is an error."""
    guard = LimitGuard(check, head.limits.q_min, head.limits.q_max)
    rows = legs.tolist()

    def run() -> None:
        guard.reset()
        for k, (q1, q2, q3) in enumerate(rows):
            r = guard.step(k * dt, q1, q2, q3)
            if r.state == "FAULT":
                raise RuntimeError(f"benchmark trajectory faulted: {r.reason}")

    return best_seconds(run, max(repeat, 3)) / len(rows) * 1e6


_HARNESS = """#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
{prelude}
int main(int argc, char **argv) {{
  long n = atol(argv[1]); double dt = argc > 2 ? atof(argv[2]) : 0.0;
  double *q = malloc(sizeof(double) * 3 * n);
  if (fread(q, sizeof(double), 3 * n, stdin) != (size_t)(3 * n)) return 1;
  struct timespec a, b; long count = 0; double best = 1e30;
  {declare}
  for (int rep = 0; rep < 5; ++rep) {{
    {reset}
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < n; ++i) count += {call};
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n;
    if (ns < best) best = ns; }}
  printf("%f %ld\\n", best, count); (void)dt; return 0; }}
"""


def _time_c(
    tmp: Path,
    sources: dict[str, str],
    legs: np.ndarray,
    *,
    prelude: str,
    call: str,
    declare: str = "",
    reset: str = "",
    dt: float = 0.0,
) -> tuple[float, int]:
    """(best ns per call, the summed results of the last run) of ``call`` on every row i of
    ``legs`` (q[3*i..3*i+2], time dt*i), the C ``sources`` and a timing harness compiled with
    gcc -O2; NaN without gcc."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return math.nan, 0
    for name, text in sources.items():
        (tmp / name).write_text(text)
    harness = _HARNESS.format(prelude=prelude, declare=declare, reset=reset, call=call)
    (tmp / "timing.c").write_text(harness)
    exe = tmp / "timing"
    c_files = [str(tmp / name) for name in sources if name.endswith(".c")]
    subprocess.run(
        [gcc, "-std=c99", "-O2", *c_files, str(tmp / "timing.c"), "-lm", "-o", str(exe)],
        check=True,
        capture_output=True,
    )
    out = subprocess.run(
        [str(exe), str(len(legs)), repr(dt)],
        input=np.ascontiguousarray(legs, dtype="<f8").tobytes(),
        capture_output=True,
        check=True,
    ).stdout.decode()
    ns, count = out.split()
    return float(ns), int(count)


def _c_guard_ns(head: Head, legs: np.ndarray, tmp: Path, dt: float) -> float:
    """Best time per step (ns) of the C core's guard over ``legs`` every ``dt`` s (gcc -O2)."""
    files = core_files(head)
    ns, faults = _time_c(
        tmp,
        {"powerhead_core.h": files.header, "powerhead_core.c": files.source},
        legs,
        prelude='#include "powerhead_core.h"',
        declare="double out[POWERHEAD_GUARD_OUT]; powerhead_guard_state st;",
        reset="powerhead_guard_reset(&st);",
        call="(powerhead_guard_step(&st, dt * i, q[3*i], q[3*i+1], q[3*i+2], 0, 0, 0, 0, out) == 3)",
        dt=dt,
    )
    if faults:
        raise RuntimeError("the C guard faulted on the benchmark trajectory")
    return ns


def _c_machine_guard_ns(head: Head, legs: np.ndarray, tmp: Path, dt: float) -> float:
    """Best time per servo period (ns) of the exported LinuxCNC machine's guard step over
    ``legs`` every ``dt`` s (gcc -O2): the guard's tests and, while the legs move, the four
    braking probes of the stop rule (their cost does not depend on the axes' speeds)."""
    files = linuxcnc_files(head, Machine()).files
    ns, faults = _time_c(
        tmp,
        {
            "powerhead_core.h": files["powerhead_core.h"],
            "powerhead_core.c": files["powerhead_core.c"],
        },
        legs,
        prelude='#include "powerhead_core.h"',
        declare="double out[POWERHEAD_MACHINE_OUT]; double ms[POWERHEAD_MACHINE_STATE]; "
        "double axes[5] = {0, 0, 0, 0, 0}; powerhead_guard_state st;",
        reset="powerhead_machine_guard_reset(&st, ms);",
        call="(powerhead_machine_guard_step(&st, ms, dt * i, q[3*i], q[3*i+1], q[3*i+2], axes, 1, "
        "out) == 3)",
        dt=dt,
    )
    if faults:
        raise RuntimeError("the machine guard faulted on the benchmark trajectory")
    return ns


def _c_check_ns(source: str, q: np.ndarray, tmp: Path) -> float:
    """Best time per sample (ns) of a generated C check over ``q``, compiled with gcc -O2."""
    return _time_c(
        tmp,
        {"check.c": source},
        q,
        prelude="int powerhead_check(double, double, double);",
        call="powerhead_check(q[3*i], q[3*i+1], q[3*i+2])",
    )[0]


def reference_timing(n: int, seed: int = 3) -> dict[str, float]:
    """Mean time per Pinocchio reference IK and FK solve, in ms, over n seeded poses."""
    from powerhead.kinematics.cross_validation import random_poses
    from powerhead.kinematics.reference import ReferenceModel

    ref = ReferenceModel.from_head(Head())
    z, th, ps = random_poses(n, seed)
    t0 = time.perf_counter()
    sols = [ref.inverse(float(z[k]), float(th[k]), float(ps[k])) for k in range(n)]
    t1 = time.perf_counter()
    for sol in sols:
        ref.forward(sol.q)
    t2 = time.perf_counter()
    return {"reference_ik_ms": (t1 - t0) / n * 1e3, "reference_fk_ms": (t2 - t1) / n * 1e3}


def proof_timing(box: str) -> tuple[float, float, int]:
    """Seconds, peak RSS (MB) and cells tested of deriving and proving the paper's head's
    certified check over ``box`` ("paper" or "whole"), from nothing, in a fresh process."""
    code = (
        "import time, resource\n"
        "from powerhead.limits.certificate.proof import derive_certified_check\n"
        "from powerhead.limits.checks.box import PAPER_BOX, OperatingBox\n"
        "from powerhead.robot.head import Head\n"
        f"box = PAPER_BOX if {box!r} == 'paper' else OperatingBox()\n"
        "t = time.perf_counter(); c = derive_certified_check(Head(), box)\n"
        "dt = time.perf_counter() - t\n"
        "print(dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,"
        " c.certificate['cells_checked'])\n"
    )
    return _fresh_process(code)


def workspace_timing(resolution: str) -> tuple[float, float, int]:
    """Seconds, peak RSS (MB) and poses evaluated of one workspace run, in a fresh process."""
    code = (
        "import time, resource\n"
        "from powerhead.workspace.boundary_search import compute_workspace\n"
        "from powerhead.robot.head import Head\n"
        f"t = time.perf_counter(); ws = compute_workspace(Head(), {resolution!r}); dt = time.perf_counter() - t\n"
        "print(dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, ws.n_evaluated)\n"
    )
    return _fresh_process(code)


def _fresh_process(code: str) -> tuple[float, float, int]:
    """Run ``code``, which prints seconds, peak RSS (MB) and a count, in a fresh Python."""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    seconds, peak, count = out.split()
    return float(seconds), float(peak), int(count)


def nc_program_text(lines: int) -> str:
    """A G-code program of ``lines`` feed moves: a raster in X, Y, Z with A and B turning."""
    out = ["G21 G90 G94", "G0 X0 Y0 Z0 A0 B0", "F3000"]
    k = np.arange(lines)
    x, y = 50.0 * np.sin(k / 50.0), (k % 200) - 100.0
    z, a, b = 5.0 * np.cos(k / 30.0), 20.0 * np.sin(k / 400.0), 20.0 * np.cos(k / 300.0)
    out += [
        f"G1 X{x_:.3f} Y{y_:.3f} Z{z_:.3f} A{a_:.3f} B{b_:.3f}"
        for x_, y_, z_, a_, b_ in zip(x, y, z, a, b, strict=True)
    ]
    return "\n".join([*out, "M2", ""])


def nc_timing(lines: int, repeat: int) -> tuple[float, float, int]:
    """(checked samples per second after interpreting, seconds end to end from the file,
    samples) of :func:`nc_program_text` at the default steps; NaN without rs274."""
    import shutil

    from powerhead.app.external.rs274 import interpret
    from powerhead.limits.paths.canonical import program_from_calls
    from powerhead.limits.paths.nc_program import check_program

    if shutil.which("rs274") is None:
        return math.nan, math.nan, 0
    head, mach = Head(), Machine()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "raster.ngc"
        path.write_text(nc_program_text(lines), encoding="utf-8")
        start = time.perf_counter()
        program = program_from_calls(interpret(path))
        result = check_program(head, mach, program)
        end_to_end = time.perf_counter() - start
    n = int(result.samples.t.size)
    return n / best_seconds(lambda: check_program(head, mach, program), repeat), end_to_end, n


def nc_cli_seconds(lines: int, out: bool, repeat: int, warm: bool = True) -> float:
    """Best wall seconds of ``powerhead nc`` (a fresh process, as a user runs it) on
    :func:`nc_program_text` of ``lines`` lines, with ``--out`` or not, after one warm-up run
    (numba's and the axis limits' caches filled; ``warm=False`` skips it); NaN without rs274."""
    if shutil.which("rs274") is None:
        return math.nan
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "program.ngc"
        path.write_text(nc_program_text(lines), encoding="utf-8")
        argv = [sys.executable, "-m", "powerhead.app.cli", "nc", str(path)]
        best = math.inf
        for k in range(repeat + 1) if warm else range(1, repeat + 1):
            extra = ["--out", str(Path(tmp) / f"out{k}")] if out else []
            start = time.perf_counter()
            subprocess.run([*argv, *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if k:
                best = min(best, time.perf_counter() - start)
    return best


def calibration_timing(count: int, seed: int = 5) -> float:
    """Seconds of :func:`~powerhead.calibration.identification.calibrate` on ``count``
    simulated measurements (a head with the acceptance's build errors, 10 um noise) at feasible
    poses of the plan's candidates."""
    from powerhead.calibration import identification, plan, simulation
    from powerhead.robot.as_built import as_built

    head = Head()
    rng = np.random.default_rng(seed)
    truth, tracker = simulation.built_with_errors(head, simulation.BuildErrors(), rng)
    machine = plan.Machine()
    settings = plan.PlanSettings(candidates=count, seed=seed)
    world = plan.candidate_poses(as_built(head), machine, settings)[:count]
    z, th, ps = plan._world_poses(machine, world)
    rho = simulation.commanded_readings(head, z, th, ps)
    meas = simulation.simulated_measurements(truth, tracker, rho, 10e-6, rng)
    return best_seconds(lambda: identification.calibrate(head, meas), 1)


def run_bench(quick: bool = False, tiny: bool = False) -> dict[str, Any]:
    """Every figure of the table (see TARGETS), plus scaling."""
    head = Head()
    n = 20_000 if tiny else (1_000_000 if quick else 4_000_000)
    repeat = 1 if tiny else 3
    samples = draw(head, n, seed=0)
    q = samples.q
    res: dict[str, Any] = {"machine": machine(), "samples": n}

    t = best_seconds(
        lambda: leg_lengths(head, samples.z_platform, samples.theta, samples.psi), repeat
    )
    res["ik_poses_per_s"] = n / t
    t = best_seconds(lambda: forward_kinematics(head, q), repeat)
    fk = forward_kinematics(head, q)
    res["fk_solves_per_s"] = n / t
    res["fk_converged_fraction"] = float(fk.converged.mean())
    res["fk_max_residual_m"] = float(fk.residual[fk.converged].max())

    paper = PaperCheck.for_head(head)
    certified = certified_check_for(head, OperatingBox())
    exact = ExactCheck(head)
    res["paper_samples_per_s"] = n / best_seconds(lambda: paper.inside(q), repeat)
    res["certified_samples_per_s"] = n / best_seconds(lambda: certified.inside(q), repeat)
    n_exact = min(n, 1_000_000)
    res["exact_samples_per_s"] = n_exact / best_seconds(lambda: exact.inside(q[:n_exact]), repeat)
    res["ratio_certified_paper"] = res["paper_samples_per_s"] / res["certified_samples_per_s"]
    res["ratio_exact_paper"] = res["paper_samples_per_s"] / res["exact_samples_per_s"]

    steps = 200 if tiny else 5000
    # A smooth servo trajectory inside the workspace (the experiment's circle) and one that
    # hugs the exact check's boundary, 0.05° inside it (at 1 kHz).
    circle = leg_lengths(head, 0.75, math.radians(30.0), np.linspace(0.0, 2.0 * math.pi, steps))
    dt_circle = 5.0 / steps  # one turn in 5 s: legs below 0.2 m/s
    res["guard_step_us"] = _guard_us(certified, head, circle, repeat, dt_circle)
    res["guard_step_exact_us"] = _guard_us(exact, head, circle, repeat, dt_circle)
    near_cert = near_boundary(certified, head, steps)
    res["guard_near_us"] = _guard_us(certified, head, near_cert, repeat, 1e-3)
    near = near_boundary(exact, head, steps)
    res["guard_near_exact_us"] = _guard_us(exact, head, near, repeat, 1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        q_c = q[: min(n, 1_000_000)]
        res["c_check_ns"] = _c_check_ns(certified_check_c(certified), q_c, Path(tmp))
        res["c_paper_check_ns"] = _c_check_ns(paper_check_c(paper), q_c, Path(tmp))
        res["c_exact_check_ns"] = _c_check_ns(exact_check_c(head), q_c, Path(tmp))
        res["c_guard_step_ns"] = _c_guard_ns(head, circle, Path(tmp), dt_circle)
        res["c_guard_near_ns"] = _c_guard_ns(head, near, Path(tmp), 1e-3)
        res["c_machine_guard_ns"] = _c_machine_guard_ns(head, near, Path(tmp), 1e-3)
    res["ratio_certified_paper_c"] = res["c_check_ns"] / res["c_paper_check_ns"]
    res["ratio_exact_paper_c"] = res["c_exact_check_ns"] / res["c_paper_check_ns"]

    res.update(reference_timing(20 if tiny else 500))

    res["workspace_s"], res["workspace_peak_mb"], res["workspace_poses"] = workspace_timing(
        "coarse" if tiny else "default"
    )

    res["nc_samples_per_s"], res["nc_program_s"], res["nc_samples"] = nc_timing(
        1_000 if tiny else 100_000, repeat
    )

    # The program's header is 3 lines: 7 moves make a 10-line program.
    res["nc_cli_10_lines_s"] = nc_cli_seconds(7, False, 1 if tiny else 3, warm=not tiny)
    res["nc_cli_1e5_lines_out_s"] = nc_cli_seconds(100 if tiny else 100_000, True, 1, not tiny)

    res["calibration_40_s"] = calibration_timing(40)
    # 400 measurements take seconds: measured by the quick and the full runs only.
    res["calibration_400_s"] = math.nan if tiny else calibration_timing(400)

    # Scaling with N (IK, FK, exact) and with the workspace resolution.
    sizes = (
        [1_000, 10_000]
        if tiny
        else ([10**3, 10**4, 10**5, 10**6] if quick else [10**3, 10**4, 10**5, 10**6, 10**7])
    )
    scaling = []
    for size in sizes:
        scaling.append(_scaling_row(head, exact, size))
    res["scaling"] = scaling
    res["proof_s"] = res["proof_peak_mb"] = math.nan
    if not (quick or tiny):
        # Deriving a head's certified check from nothing: minutes, so only in the full run.
        res["proof_s"], res["proof_peak_mb"], res["proof_cells"] = proof_timing("paper")
        res["workspace_scaling"] = {
            r: workspace_timing(r)[0] for r in ("coarse", "default", "fine")
        }
    res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["verdicts"] = verdicts(res)
    return res


def _scaling_row(head: Head, exact: ExactCheck, size: int) -> dict[str, float]:
    """Seconds of IK, FK and the exact check on ``size`` fresh samples."""
    s = draw(head, size, seed=1)
    row = {"n": float(size)}
    row["ik_s"] = best_seconds(lambda: leg_lengths(head, s.z_platform, s.theta, s.psi), 1)
    row["fk_s"] = best_seconds(lambda: forward_kinematics(head, s.q), 1)
    row["exact_s"] = best_seconds(lambda: exact.inside(s.q), 1)
    return row


def verdicts(res: dict[str, Any]) -> dict[str, str]:
    out = {}
    for key, op, target, _ in TARGETS:
        value = res.get(key, math.nan)
        if not op:
            out[key] = "reference"
        elif not math.isfinite(value):
            out[key] = "not measured"
        else:
            met = value >= target if op == ">=" else value <= target
            out[key] = "met" if met else "MISSED"
    return out


def render(res: dict[str, Any]) -> str:
    m = res["machine"]
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
        f"BLAS threads {m['blas_threads']}; {res['samples']} seeded samples",
        f"{'figure':<26} {'value':>14}  {'target':<22} verdict",
    ]
    for key, op, target, unit in TARGETS:
        value = res.get(key, math.nan)
        tgt = f"{op} {target:.3g} {unit}" if op else f"({unit})"
        lines.append(f"{key:<26} {value:>14.4g}  {tgt:<22} {res['verdicts'][key]}")
    lines.append("scaling (seconds):")
    for row in res["scaling"]:
        lines.append("  " + ", ".join(f"{k} {v:.3g}" for k, v in row.items()))
    if "workspace_scaling" in res:
        lines.append(
            "workspace by resolution (s): "
            + ", ".join(f"{k} {v:.2f}" for k, v in res["workspace_scaling"].items())
        )
    return "\n".join(lines)
