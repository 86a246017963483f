"""The guard's step in the core subset: :class:`~powerhead.limits.guard.limit_guard.LimitGuard`'s
semantics with the exact check, for the controller.

Written in the core subset of Python (see :mod:`powerhead.limits.controller.core`), so that
the same functions are rendered as C99 and Structured Text, and compiled by numba for the
tests. Its state is a small record the caller owns (``st``: whether a previous sample exists,
its time in s and legs in m, and how many times in a row the legs repeated); its settings are
the vector ``g`` of :func:`guard_vector`. One call judges one sample, in this order:

1. FAULT on a non-finite time, leg or given speed, and on a leg outside the stroke widened by
   the stroke tolerance (no state change);
2. with a previous sample: FAULT when time went backwards or repeated (a stale sample), when a
   leg jumped faster than the fastest credible speed (+1e-9 m), and, when ``stuck_samples`` is
   set, when the legs repeated that many times (the time is kept); without given speeds, the
   speeds are the backward differences;
3. the sample becomes the previous one; the exact check (FK, then every margin) judges it:
   FAULT when the FK does not converge, LIMIT outside; with speeds, LIMIT when the legs moved
   on by their braking distance v²/(2·deceleration) are not inside; WARN when the smallest
   margin is within the warning band of its unit (m for lengths, rad for angles); otherwise
   OK.

With the state come the margins and, as bits, the directions of each leg that lead back
inside (bit 2i: leg i+1 lengthening, bit 2i+1: shortening): beyond the warning band all six;
else a direction is free when a probe step that way keeps every margin >= 0 or raises the
smallest one, to first order (:func:`~powerhead.limits.checks.exact_kernel.exact_directions`:
the margins' gradients through the FK Jacobian). The braking point's FK starts from the
sample's pose, and it is judged by the exact decision without trigonometry (the same verdict
as its margins' signs wherever no margin is within rounding of zero).
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel
from powerhead.limits.checks.exact_kernel import N_MARGINS
from powerhead.limits.checks.head_kernel import head_decide_from, head_directions, head_eval
from powerhead.margin_rule import smallest_of

# States and reasons (the return value and out[_GO_REASON]).
OK, WARN, LIMIT, FAULT = 0, 1, 2, 3
STATE_NAMES = ("OK", "WARN", "LIMIT", "FAULT")
(
    R_NONE,
    R_NONFINITE,
    R_STROKE,
    R_BACKWARDS,
    R_STALE,
    R_JUMP,
    R_STUCK,
    R_FK,
    R_OUTSIDE,
    R_BRAKING,
    R_WARN,
    R_NOT_HOMED,
) = range(12)
REASON_NAMES = (
    "",
    "non-finite input",
    "not a physical length",
    "time went backwards",
    "stale sample",
    "legs jumped",
    "sensor looks frozen",
    "forward kinematics did not converge",
    "outside the protected set",
    "would leave within the braking distance",
    "within the warning band",
    "the machine is not homed",
)
ALL_DIRECTIONS = 63

# Settings vector g: the warning bands (m for lengths, rad for angles), the speed, deceleration,
# tolerance and probe, the stuck count, the stroke, then each exact margin row's band (its unit's).
G_WARN, G_WARN_ANGLE, G_SPEED, G_DECEL, G_TOL, G_PROBE, G_STUCK, G_QMIN, G_QMAX = range(9)
G_BANDS = 9
N_GUARD_PARAMS = G_BANDS + N_MARGINS
# State record st.
ST_HAVE, ST_T, ST_Q1, ST_Q2, ST_Q3, ST_REPEATS = range(6)
N_GUARD_STATE = 6
#: Field names of the state record, in order (the C struct and the ST type use them).
STATE_FIELDS = ("have_last", "last_t", "last_q1", "last_q2", "last_q3", "repeats")
# Output vector: state, reason, smallest margin, direction bits, then the 25 margins.
GO_STATE, GO_REASON, GO_MARGIN, GO_DIRS, GO_M = 0, 1, 2, 3, 4
N_GUARD_OUT = 4 + N_MARGINS
#: Doubles of the step's scratch: a margins vector and two more rows of margins.
N_SCRATCH = N_MARGINS + 3 + 2 * N_MARGINS


def guard_vector(
    warn_band: float,
    warn_band_angle: float,
    max_leg_speed: float,
    deceleration: float,
    stroke_tolerance: float,
    probe: float,
    stuck_samples: int,
    q_min: float,
    q_max: float,
) -> np.ndarray:
    """The settings vector g (m, rad, m/s, m/s², m, m, samples, m, m, then N_MARGINS bands):
    each exact margin row gets the band of its declared unit."""
    from powerhead.limits.checks.exact_check import EXACT_UNITS

    bands = [warn_band_angle if unit == "rad" else warn_band for unit in EXACT_UNITS]
    return np.array(
        [
            warn_band,
            warn_band_angle,
            max_leg_speed,
            deceleration,
            stroke_tolerance,
            probe,
            stuck_samples,
            q_min,
            q_max,
            *bands,
        ],
        dtype=float,
    )


@kernel(cache=True, error_model="numpy")
def guard_reset(st):  # type: ignore[no-untyped-def]
    """Forget the previous sample; returns 0."""
    st[ST_HAVE] = 0.0
    st[ST_T] = 0.0
    st[ST_Q1] = 0.0
    st[ST_Q2] = 0.0
    st[ST_Q3] = 0.0
    st[ST_REPEATS] = 0.0
    return 0


@kernel(cache=True, inline="always", error_model="numpy")
def set_verdict(out, state, reason):  # type: ignore[no-untyped-def]
    out[GO_STATE] = state
    out[GO_REASON] = reason
    return state


#: guard_judge's return value for an inside sample whose verdict waits for the braking test.
PENDING = -1


@kernel(cache=True, error_model="numpy")
def sample_tests(g, st, t, q1, q2, q3, v1, v2, v3, has_v, w):  # type: ignore[no-untyped-def]
    """Steps 1 and 2 of the guard's order (the module docstring), for every guard (this
    module's, and :class:`~powerhead.limits.guard.limit_guard.LimitGuard` with any check):
    returns the reason of the FAULT, or R_NONE when the sample may be judged, having made it
    the previous one. w[0..2] get the leg speeds (m/s: given, or the backward differences) and
    w[3] 1 when they are known, else 0."""
    w[3] = 0.0
    if not (math.isfinite(t) and math.isfinite(q1) and math.isfinite(q2) and math.isfinite(q3)):
        return R_NONFINITE
    if has_v == 1:
        if not (math.isfinite(v1) and math.isfinite(v2) and math.isfinite(v3)):
            return R_NONFINITE
    lo = g[G_QMIN] - g[G_TOL]
    hi = g[G_QMAX] + g[G_TOL]
    if not (lo <= q1 and q1 <= hi and lo <= q2 and q2 <= hi and lo <= q3 and q3 <= hi):
        return R_STROKE
    w[0] = v1
    w[1] = v2
    w[2] = v3
    w[3] = 1.0 if has_v == 1 else 0.0
    if st[ST_HAVE] == 1.0:
        dt = t - st[ST_T]
        if dt < 0.0:
            return R_BACKWARDS
        if dt == 0.0:
            return R_STALE
        j1 = abs(q1 - st[ST_Q1])
        j2 = abs(q2 - st[ST_Q2])
        j3 = abs(q3 - st[ST_Q3])
        jump = j1
        if j2 > jump:
            jump = j2
        if j3 > jump:
            jump = j3
        if jump > g[G_SPEED] * dt + 1e-9:
            return R_JUMP
        if q1 == st[ST_Q1] and q2 == st[ST_Q2] and q3 == st[ST_Q3]:
            st[ST_REPEATS] = st[ST_REPEATS] + 1.0
        else:
            st[ST_REPEATS] = 0.0
        if g[G_STUCK] > 0.0 and st[ST_REPEATS] >= g[G_STUCK]:
            st[ST_T] = t
            return R_STUCK
        if has_v == 0:
            w[0] = (q1 - st[ST_Q1]) / dt
            w[1] = (q2 - st[ST_Q2]) / dt
            w[2] = (q3 - st[ST_Q3]) / dt
            w[3] = 1.0
    st[ST_HAVE] = 1.0
    st[ST_T] = t
    st[ST_Q1] = q1
    st[ST_Q2] = q2
    st[ST_Q3] = q3
    return R_NONE


@kernel(cache=True, inline="always", error_model="numpy")
def in_band(m, first_row, g, first_band, count):  # type: ignore[no-untyped-def]
    """1 when a margin m[first_row + j] lies below its warning band g[first_band + j]
    (j < count; each band in its margin's unit: m or rad; g the settings vector, or any
    vector of bands), else 0."""
    for j in range(count):
        if m[first_row + j] < g[first_band + j]:
            return 1
    return 0


@kernel(cache=True, inline="always", error_model="numpy")
def judged_reason(inside, braking_inside, near):  # type: ignore[no-untyped-def]
    """Step 3 of the guard's order once its check has judged the sample (for every guard):
    R_OUTSIDE when it is not inside (1), then R_BRAKING when its braking point is not
    (braking_inside 0; 1 when the speeds are unknown or the point was not needed), then R_WARN
    when a margin is within its warning band (near 1, :func:`in_band`), else R_NONE (OK)."""
    if inside != 1:
        return R_OUTSIDE
    if braking_inside != 1:
        return R_BRAKING
    if near == 1:
        return R_WARN
    return R_NONE


#: The state of each reason of :func:`sample_tests` and :func:`judged_reason`.
REASON_STATES = (OK, FAULT, FAULT, FAULT, FAULT, FAULT, FAULT, FAULT, LIMIT, LIMIT, WARN, FAULT)


@kernel(cache=True, error_model="numpy")
def guard_judge(p, g, st, t, q1, q2, q3, v1, v2, v3, has_v, out, wk, x, m, scratch, w):  # type: ignore[no-untyped-def]
    """Every test of :func:`guard_step` before the braking test, in its order: returns FAULT
    or LIMIT (outside) with the verdict in out, or PENDING for an inside sample (margins,
    smallest margin and directions in out, pose in m). w as in :func:`sample_tests`."""
    out[GO_MARGIN] = math.nan
    out[GO_DIRS] = 0.0
    for j in range(N_MARGINS):
        out[GO_M + j] = math.nan
    reason = sample_tests(g, st, t, q1, q2, q3, v1, v2, v3, has_v, w)
    if reason != R_NONE:
        return set_verdict(out, FAULT, reason)
    r = head_eval(p, q1, q2, q3, wk, x, m)
    if r == -1:
        return set_verdict(out, FAULT, R_FK)
    margin = smallest_of(m, N_MARGINS)
    for j in range(N_MARGINS):
        out[GO_M + j] = m[j]
    out[GO_MARGIN] = margin
    if r == 1 and in_band(m, 0, g, G_BANDS, N_MARGINS) == 0:
        out[GO_DIRS] = ALL_DIRECTIONS
    else:
        out[GO_DIRS] = head_directions(p, q1, q2, q3, m, g[G_PROBE], wk, scratch)
    if r == 0:
        return set_verdict(out, LIMIT, judged_reason(0, 1, 0))
    return PENDING


@kernel(cache=True, error_model="numpy")
def guard_inside(g, out):  # type: ignore[no-untyped-def]
    """The verdict on an inside sample whose braking test passed: WARN when a margin is within
    its unit's warning band, else OK."""
    if judged_reason(1, 1, in_band(out, GO_M, g, G_BANDS, N_MARGINS)) == R_WARN:
        return set_verdict(out, WARN, R_WARN)
    return set_verdict(out, OK, R_NONE)


@kernel(cache=True, error_model="numpy")
def guard_step(p, g, st, t, q1, q2, q3, v1, v2, v3, has_v, out, wk, x, m, scratch):  # type: ignore[no-untyped-def]
    """Judge one sample at time t (s) with legs q (m) and, when ``has_v`` is 1, leg speeds v
    (m/s): returns the state (0 OK, 1 WARN, 2 LIMIT, 3 FAULT); out gets the state, the reason,
    the smallest margin, the direction bits and the 25 margins (NaN when not judged). m holds
    the sample's margins and pose (N_OUT doubles), scratch N_OUT + 50 doubles."""
    w = np.empty(4)
    r = guard_judge(p, g, st, t, q1, q2, q3, v1, v2, v3, has_v, out, wk, x, m, scratch, w)
    if r != PENDING:
        return r
    if w[3] == 1.0:
        two_dec = 2.0 * g[G_DECEL]
        d1 = w[0] * w[0] / two_dec
        d2 = w[1] * w[1] / two_dec
        d3 = w[2] * w[2] / two_dec
        if w[0] < 0.0:
            d1 = -d1
        if w[1] < 0.0:
            d2 = -d2
        if w[2] < 0.0:
            d3 = -d3
        z = m[N_MARGINS]
        u = m[N_MARGINS + 1]
        v = m[N_MARGINS + 2]
        braking = head_decide_from(p, q1 + d1, q2 + d2, q3 + d3, z, u, v, wk, x)
        if judged_reason(1, braking, 0) == R_BRAKING:
            return set_verdict(out, LIMIT, R_BRAKING)
    return guard_inside(g, out)
