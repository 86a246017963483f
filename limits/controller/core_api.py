"""The controller core's public functions, in the core subset (see :mod:`.core`).

These are the functions ``powerhead_core.h`` declares; the generator renders them, and every
core function they call, as C99 (and the check and the guard step as Structured Text). The
parameter vectors ``p`` (the head and its box: :func:`~powerhead.limits.checks.exact_kernel.kernel_params`),
``mc`` (the machine: :func:`~powerhead.limits.paths.machine_kernel.machine_vector`) and ``g``
(the guard: :func:`~powerhead.limits.guard.guard_kernel.guard_vector`) become constant tables
of the generated file, so the C signatures do not have them. numba compiles the same functions
for Python, which is how the tests call the identical arithmetic.

Units: world X, Y, Z in mm and A, B in degrees; joints tx, ty, q1..q3 in mm; the checks and the
guard take legs in m, times in s and speeds in m/s.
"""

from __future__ import annotations

import numpy as np

from powerhead.kernels import kernel
from powerhead.limits.checks.as_built_kernel import N_AB_STATE, ab_exact_decide
from powerhead.limits.checks.exact_kernel import (
    N_FK,
    N_MARGINS,
    N_OUT,
    N_WORK,
)
from powerhead.limits.checks.head_kernel import head_decide, head_eval
from powerhead.limits.controller.machine_guard_kernel import (
    N_MACHINE_OUT,
    N_MACHINE_STATE,
    machine_guard_reset,
    machine_guard_step,
)
from powerhead.limits.guard.guard_kernel import N_GUARD_OUT, N_SCRATCH, guard_reset, guard_step
from powerhead.limits.paths.machine_kernel import (
    kins_inverse_into,
    machine_forward_into,
    machine_forward_tool_into,
    machine_inverse_into,
)


@kernel(cache=True, error_model="numpy")
def powerhead_inverse(p, mc, world, joints):  # type: ignore[no-untyped-def]
    """world[5] (X, Y, Z mm; A, B deg) → joints[5] (tx, ty, q1, q2, q3 mm): 0 ok, -1
    unreachable (joints NaN)."""
    wk = np.empty(N_WORK)
    return machine_inverse_into(p, mc, world, joints, wk)


@kernel(cache=True, error_model="numpy")
def powerhead_forward(p, mc, joints, world, iters):  # type: ignore[no-untyped-def]
    """joints[5] (mm) → world[5] (mm, deg) by the Newton FK: 0 ok, -1 not converged (world
    NaN, never a pose); iters[0] gets the Newton steps taken."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    r = machine_forward_into(p, mc, joints, world, wk, x)
    iters[0] = int(x[4])
    return r


@kernel(cache=True, error_model="numpy")
def powerhead_check_exact(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """The exact check of legs q1..q3 (m; of a head as built, the readings): 1 inside, 0
    outside, NaN or not converged."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    return head_decide(p, q1, q2, q3, wk, x)


@kernel(cache=True, error_model="numpy")
def powerhead_check_as_built(p, r1, r2, r3):  # type: ignore[no-untyped-def]
    """The exact check of a head as built (``p``: :func:`~powerhead.limits.checks.as_built_kernel.as_built_params`)
    from the legs' readings r1..r3 (m): 1 inside, 0 outside, NaN or not converged."""
    x = np.empty(N_FK)
    s = np.empty(N_AB_STATE)
    out = np.empty(N_MARGINS)
    return ab_exact_decide(p, r1, r2, r3, x, s, out)


@kernel(cache=True, error_model="numpy")
def powerhead_check(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """The exact check as export-check writes it: powerhead_check_exact."""
    return powerhead_check_exact(p, q1, q2, q3)


@kernel(cache=True, error_model="numpy")
def powerhead_margins(p, q1, q2, q3, margins):  # type: ignore[no-untyped-def]
    """The 25 margins (m or rad) and the FK pose (z m, u, v) of legs q1..q3 (m) into
    margins[28]: 1 inside, 0 outside, -1 FK not converged (margins NaN). Of a head as built,
    q1..q3 are the readings and the pose is its O' height and tool axis."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    return head_eval(p, q1, q2, q3, wk, x, margins)


@kernel(cache=True, error_model="numpy")
def powerhead_guard_reset(st):  # type: ignore[no-untyped-def]
    """Start (or restart) a guard: forget the previous sample. Returns 0."""
    return guard_reset(st)


@kernel(cache=True, error_model="numpy")
def powerhead_guard_step(p, g, st, t, q1, q2, q3, v1, v2, v3, has_v, out):  # type: ignore[no-untyped-def]
    """One guard step (the order of its tests is in powerhead_core.h): returns 0 OK, 1 WARN,
    2 LIMIT, 3 FAULT; out[29] gets state, reason, smallest margin, direction bits, margins."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    m = np.empty(N_OUT)
    scratch = np.empty(N_SCRATCH)
    return guard_step(p, g, st, t, q1, q2, q3, v1, v2, v3, has_v, out, wk, x, m, scratch)


@kernel(cache=True, error_model="numpy")
def powerhead_kins_inverse(p, mc, world, tool_mm, joints):  # type: ignore[no-untyped-def]
    """LinuxCNC's kinematicsInverse: world[5] is the controlled point that LinuxCNC plans, the
    tool tip (X, Y, Z mm; A, B deg) shifted up by the tool length ``tool_mm`` along Z, as G43
    shifts it (``motion.tooloffset.z``); the tip is at the tool length along the tool axis
    beyond the gauge point. joints[5] (mm) get the joints; returns 0, -1 when the pose has no
    head pose, -2 when the pose lies outside the protected set (the exact check and the box):
    LinuxCNC then refuses the move, or stops motion."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    tip = np.empty(5)
    for j in range(5):
        tip[j] = world[j]
    tip[2] = world[2] - tool_mm
    return kins_inverse_into(p, mc, tip, 1e-3 * tool_mm, joints, wk, x)


@kernel(cache=True, error_model="numpy")
def powerhead_kins_forward(p, mc, joints, tool_mm, world, iters):  # type: ignore[no-untyped-def]
    """LinuxCNC's kinematicsForward, the inverse of :func:`powerhead_kins_inverse`: joints[5]
    (mm) → world[5], the tip shifted up by ``tool_mm``; 0, or -1 when the FK did not converge
    (world NaN); iters[0] gets the Newton steps taken."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    r = machine_forward_tool_into(p, mc, joints, 1e-3 * tool_mm, world, wk, x)
    iters[0] = int(x[4])
    world[2] = world[2] + tool_mm
    return r


@kernel(cache=True, error_model="numpy")
def powerhead_machine_guard_reset(st, ms):  # type: ignore[no-untyped-def]
    """Start (or restart) the machine's guard: forget every sample, release any stop."""
    return machine_guard_reset(st, ms)


@kernel(cache=True, error_model="numpy")
def powerhead_machine_guard_step(p, g, mc, st, ms, t, q1, q2, q3, axes, homed, out):  # type: ignore[no-untyped-def]
    """One step of the machine's guard: time t (s), legs q (m), commanded axes[5] (mm, deg),
    homed 1/0; returns 0 OK, 1 WARN, 2 LIMIT, 3 FAULT; out gets the guard's outputs, then the
    stop and abort requests, the way the legs would still travel (m) and the stop time (s)."""
    return machine_guard_step(p, g, mc, st, ms, t, q1, q2, q3, axes, homed, out)


#: Sizes of the public functions' array parameters, for the C prototypes (doubles; iters: int).
PUBLIC_ARRAYS: dict[str, dict[str, int]] = {
    "powerhead_inverse": {"world": 5, "joints": 5},
    "powerhead_forward": {"joints": 5, "world": 5, "iters": 1},
    "powerhead_margins": {"margins": N_OUT},
    "powerhead_guard_step": {"out": N_GUARD_OUT},
    "powerhead_kins_inverse": {"world": 5, "joints": 5},
    "powerhead_kins_forward": {"joints": 5, "world": 5, "iters": 1},
    "powerhead_machine_guard_reset": {"ms": N_MACHINE_STATE},
    "powerhead_machine_guard_step": {"ms": N_MACHINE_STATE, "axes": 5, "out": N_MACHINE_OUT},
}
