"""The guard of a LinuxCNC machine, in the core subset: the guard's tests, then a stop rule
fitted to LinuxCNC's planner.

Written in the core subset (see :mod:`powerhead.limits.controller.core`): the LinuxCNC
component runs the C rendering of :func:`machine_guard_step` every servo period, and numba
compiles the same function for the tests. One call judges one sample of the legs q (m) and of
the commanded world axes X, Y, Z (mm), A, B (deg):

1. before homing the legs read no physical length: FAULT ("not homed"), no stop, the state is
   forgotten;
2. the tests of :func:`~powerhead.limits.guard.guard_kernel.guard_judge`, in their order
   (non-finite input, stroke, time, jump, frozen sensor, then the exact check);
3. the stop rule. LinuxCNC's planner brakes a coordinated move along its path at the move's
   acceleration, the largest at which no axis exceeds its ``MAX_ACCELERATION``; for a tangent
   blend or an arc it takes half of it (``tcGetTangentialMaxAccel``), and a straight move of
   Z, A and B together was measured braking at half of it too. Every axis then slows in
   proportion, so the path stops within T = max_j |ẋ_j| / (κ·A_j) (κ = ``brake_fraction``,
   0.45: half, less 10 % for the legs' curvature and the planner's profile; a teleop jog stops
   each axis at A_j, within the same T). Each leg, moving at v_i now,
   then travels at most |v_i|·(latency + T/2) more: the latency covers the periods before the
   planner sees the stop (the feedback's lag, the feed-inhibit read in the next period). The
   step tests the legs at 1/4, 1/2, 3/4 and all of that way with the exact check: when one
   of them is outside, the state is LIMIT ("would leave within the braking distance") and it
   requests a stop;
   - outside already (LinuxCNC's refusal of the end point is the last line, so this is not
     expected): it requests a stop only when the way ahead lowers the smallest margin, so a
     move back inside runs;
   - FAULT while moving, or a jump, requests a stop too: an unjudged head never moves on.
4. A stop holds (``out[STOP]``, ``out[ABORT]``: the component drives ``motion.feed-inhibit``,
   ``motion.jog-stop`` and ``halui.abort``) until the legs have been at rest for
   ``hold_time``; then it is released, and a new motion is judged afresh: one that leads back
   inside runs, one that leads out is stopped again within a few servo periods.

The settings are the machine vector ``mc`` of
:func:`~powerhead.limits.paths.machine_kernel.machine_vector`; the state is the guard's record
``st`` and this step's array ``ms`` (N_MACHINE_STATE doubles), both owned by the caller.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from powerhead.kernels import kernel
from powerhead.limits.checks.exact_kernel import (
    N_FK,
    N_MARGINS,
    N_OUT,
    N_WORK,
)
from powerhead.limits.checks.head_kernel import head_decide_from, head_eval_from
from powerhead.limits.guard.guard_kernel import (
    FAULT,
    GO_DIRS,
    GO_M,
    GO_MARGIN,
    GO_REASON,
    LIMIT,
    N_GUARD_OUT,
    N_SCRATCH,
    PENDING,
    R_BRAKING,
    R_JUMP,
    R_NOT_HOMED,
    guard_inside,
    guard_judge,
    guard_reset,
    judged_reason,
    set_verdict,
)
from powerhead.limits.paths.machine_kernel import MC_ACC, MC_HOLD, MC_KAPPA, MC_LAT, MC_STILL
from powerhead.margin_rule import smallest_of

# The step's own state ms: whether a previous sample exists, its time (s), its world axes, the
# stop being held (1/0), and how long the legs have been at rest while it is held (s).
_MSHAVE, _MST, _MSX, _MSHOLD, _MSREST = 0, 1, 2, 7, 8
N_MACHINE_STATE = 9
# Outputs after the guard's: the stop request, the abort request, the way the legs would still
# travel (m, the largest), and the stop time bound T (s).
_MOSTOP, _MOABORT, _MODIST, _MOTIME = N_GUARD_OUT, N_GUARD_OUT + 1, N_GUARD_OUT + 2, N_GUARD_OUT + 3
N_MACHINE_OUT = N_GUARD_OUT + 4
#: Output indices for callers.
OUT_STOP, OUT_ABORT, OUT_DIST, OUT_TIME = _MOSTOP, _MOABORT, _MODIST, _MOTIME


@dataclass(frozen=True)
class StopModel:
    """How the machine stops, for the stop rule (the machine vector's last entries).

    Attributes:
        axis_accel: MAX_ACCELERATION of X, Y, Z (mm/s²), A, B (deg/s²).
        latency: s from a sample of the legs to the planner braking (feedback lag, the
            feed-inhibit read in the next period, the planner's period).
        brake_fraction: the fraction of a move's acceleration the planner is sure to brake
            with: tangent blends and arcs brake at half of it, and a straight 5-axis move was
            measured braking at half of it too in LinuxCNC 2.9; 0.45 leaves 10 % for what the
            legs' curvature and the planner's profile add.
        still_speed: leg speed below which a leg is at rest, m/s.
        hold_time: how long the legs must stay at rest before a stop is released, s.
    """

    axis_accel: tuple[float, float, float, float, float]
    latency: float
    brake_fraction: float = 0.45
    still_speed: float = 1e-5
    hold_time: float = 0.25


#: The servo period of the exported machine, ns (1 kHz).
SERVO_PERIOD_NS = 1_000_000
#: Servo periods from a sample of the legs to the planner braking: the feedback's lag, the
#: feed-inhibit read in the next period, the planner's period, and one to spare.
LATENCY_PERIODS = 4


def machine_stop_model(axis_accel: Iterable[float]) -> StopModel:
    """The stop model of the exported machine's guard: its axes' MAX_ACCELERATION (X, Y, Z
    mm/s², A, B deg/s²), and LATENCY_PERIODS servo periods from a sample to the planner
    braking."""
    return StopModel(
        axis_accel=tuple(float(a) for a in axis_accel),  # type: ignore[arg-type]
        latency=LATENCY_PERIODS * SERVO_PERIOD_NS * 1e-9,
    )


@kernel(cache=True, error_model="numpy")
def machine_guard_reset(st, ms):  # type: ignore[no-untyped-def]
    """Forget every previous sample and release any stop; returns 0."""
    guard_reset(st)
    for j in range(N_MACHINE_STATE):
        ms[j] = 0.0
    return 0


@kernel(cache=True, error_model="numpy")
def stop_time(mc, ms, t, axes):  # type: ignore[no-untyped-def]
    """The bound T (s) on the time the planner takes to stop the world axes moving from the
    previous sample to ``axes`` (mm, deg): max_j |ẋ_j| / (κ·A_j); inf for a non-finite
    axis, 0 without a previous sample."""
    if not (ms[_MSHAVE] == 1.0 and t > ms[_MST]):
        return 0.0
    dt = t - ms[_MST]
    worst = 0.0
    for j in range(5):
        if not math.isfinite(axes[j]):
            return math.inf
        r = abs(axes[j] - ms[_MSX + j]) / dt / (mc[MC_KAPPA] * mc[MC_ACC + j])
        if r > worst:
            worst = r
    return worst


@kernel(cache=True, error_model="numpy")
def _way_out(p, q1, q2, q3, w, reach, m, wk, x):  # type: ignore[no-untyped-def]
    """1 when the legs moved on by w·reach·f (f = 1/4 … 1) leave the protected set, else 0;
    the FK starts from the sample's pose in m."""
    z = m[N_MARGINS]
    u = m[N_MARGINS + 1]
    v = m[N_MARGINS + 2]
    for k in range(1, 5):
        f = 0.25 * k * reach
        if head_decide_from(p, q1 + w[0] * f, q2 + w[1] * f, q3 + w[2] * f, z, u, v, wk, x) != 1:
            return 1
    return 0


@kernel(cache=True, error_model="numpy")
def _lowers_margin(p, q1, q2, q3, w, reach, m, wk, x, scratch):  # type: ignore[no-untyped-def]
    """1 when the legs moved on by w·reach have a smaller smallest margin than the sample's
    (or no FK), else 0."""
    r = head_eval_from(
        p,
        q1 + w[0] * reach,
        q2 + w[1] * reach,
        q3 + w[2] * reach,
        m[N_MARGINS],
        m[N_MARGINS + 1],
        m[N_MARGINS + 2],
        wk,
        x,
        scratch,
    )
    if r == -1:
        return 1
    if smallest_of(scratch, N_MARGINS) < smallest_of(m, N_MARGINS):
        return 1
    return 0


@kernel(cache=True, error_model="numpy")
def machine_guard_judge(p, g, mc, st, ms, t, q1, q2, q3, axes, homed, out, wk, x, m, scratch):  # type: ignore[no-untyped-def]
    """One step of the machine's guard (the module's steps 1-4) at time t (s), legs q (m),
    commanded world axes[5] (mm, deg), ``homed`` 1 once every joint is homed: returns the
    state (0 OK, 1 WARN, 2 LIMIT, 3 FAULT); out[N_MACHINE_OUT] gets the guard's outputs, then
    the stop and abort requests (1/0), the way the legs would still travel (m) and T (s)."""
    w = np.empty(4)
    for j in range(4):
        out[N_GUARD_OUT + j] = 0.0
    if homed == 0:
        machine_guard_reset(st, ms)
        out[GO_MARGIN] = math.nan
        out[GO_DIRS] = 0.0
        for j in range(N_MARGINS):
            out[GO_M + j] = math.nan
        return set_verdict(out, FAULT, R_NOT_HOMED)
    dt = 0.0
    if ms[_MSHAVE] == 1.0 and t > ms[_MST]:
        dt = t - ms[_MST]
    tstop = stop_time(mc, ms, t, axes)
    ms[_MSHAVE] = 1.0
    ms[_MST] = t
    for j in range(5):
        ms[_MSX + j] = axes[j]
    state = guard_judge(p, g, st, t, q1, q2, q3, 0.0, 0.0, 0.0, 0, out, wk, x, m, scratch, w)
    moving = 0
    if w[3] == 1.0:
        for i in range(3):
            if abs(w[i]) > mc[MC_STILL]:
                moving = 1
    reach = mc[MC_LAT] + 0.5 * tstop
    fastest = 0.0
    if moving == 1:
        for i in range(3):
            if abs(w[i]) > fastest:
                fastest = abs(w[i])
    out[_MODIST] = fastest * reach
    out[_MOTIME] = tstop
    stop = 0
    if state == PENDING:
        braking = 1
        if moving == 1 and _way_out(p, q1, q2, q3, w, reach, m, wk, x) == 1:
            braking = 0
        if judged_reason(1, braking, 0) == R_BRAKING:
            state = set_verdict(out, LIMIT, R_BRAKING)
            stop = 1
        else:
            state = guard_inside(g, out)
    elif state == LIMIT:
        if moving == 1 and _lowers_margin(p, q1, q2, q3, w, reach, m, wk, x, scratch) == 1:
            stop = 1
    elif state == FAULT:
        if moving == 1 or out[GO_REASON] == R_JUMP:
            stop = 1
    if stop == 1:
        ms[_MSHOLD] = 1.0
        ms[_MSREST] = 0.0
    elif ms[_MSHOLD] == 1.0:
        if moving == 1:
            ms[_MSREST] = 0.0
        else:
            ms[_MSREST] = ms[_MSREST] + dt
        if ms[_MSREST] >= mc[MC_HOLD]:
            ms[_MSHOLD] = 0.0
    out[_MOSTOP] = ms[_MSHOLD]
    out[_MOABORT] = ms[_MSHOLD]
    return state


@kernel(cache=True, error_model="numpy")
def machine_guard_step(p, g, mc, st, ms, t, q1, q2, q3, axes, homed, out):  # type: ignore[no-untyped-def]
    """:func:`machine_guard_judge` with its scratch arrays."""
    wk = np.empty(N_WORK)
    x = np.empty(N_FK)
    m = np.empty(N_OUT)
    scratch = np.empty(N_SCRATCH)
    return machine_guard_judge(p, g, mc, st, ms, t, q1, q2, q3, axes, homed, out, wk, x, m, scratch)
