"""The exact check of whichever head the parameter vector describes, in the core subset: the
drawing (:mod:`~powerhead.limits.checks.exact_kernel`) or a head as built
(:mod:`~powerhead.limits.checks.as_built_kernel`), chosen by ``p[P_KIND]``.

The guards and the machine's kinematics call these, so that one source (and one C core) serves
both heads. On the drawing each function is the exact kernel's, unchanged. On a head as built
the legs are the encoders' readings (m); its forward kinematics starts from the drawing's
closed form every time (a warm start is a speed-up the drawing's FK takes, not a different
answer), and the margins' gradients in the legs are forward differences in the readings
(1e-7 m), where the drawing's go through its pose Jacobian. The pose written after the margins
(``out[N_MARGINS..+2]``: z_platform m, u, v) is the as-built pose's O' height and tool axis
(w = (v, −u, c)), NaN where the FK did not converge.
"""

from __future__ import annotations

import math

import numpy as np

from powerhead.kernels import kernel, prange, table_predicate
from powerhead.kinematics.fk_kernel import N_FK, N_WORK
from powerhead.limits.checks.as_built_kernel import (
    AB_E,
    N_AB_STATE,
    S_P,
    S_W,
    ab_exact_decide,
    ab_exact_eval,
    as_built_params,
)
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.exact_kernel import (
    N_MARGINS,
    N_OUT,
    P_KIND,
    direction_bits,
    exact_decide,
    exact_decide_from,
    exact_directions,
    exact_eval,
    exact_eval_from,
    kernel_params,
)
from powerhead.robot.as_built import AsBuiltHead, built_only, drawing_of
from powerhead.robot.head import Head
from powerhead.types import FloatArray

#: Forward-difference step of the as-built margins' gradients in the readings, m.
AB_GRADIENT_STEP = 1e-7


def head_params(head: Head | AsBuiltHead, box: OperatingBox) -> FloatArray:
    """The check's parameter vector p of a drawing or of a head as built (its legs are then
    the encoders' readings)."""
    from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX

    asb = built_only(head)
    if asb is None:
        return kernel_params(drawing_of(head), box, float(WORKING_MODE_THETA_MAX))
    return as_built_params(asb, box, float(WORKING_MODE_THETA_MAX))


@kernel(cache=True, inline="always", error_model="numpy")
@table_predicate
def is_as_built(p):  # type: ignore[no-untyped-def]
    """1 when ``p`` describes a head as built, else 0 (the generator takes its value from the
    head's table: a drawing's core holds no as-built code, and the other way round)."""
    if p[P_KIND] > 0.5:
        return 1
    return 0


@kernel(cache=True, error_model="numpy")
def as_built_eval(p, r1, r2, r3, x, out):  # type: ignore[no-untyped-def]
    """The as-built exact check of readings r1..r3 (m), margins and pose into out[0..27]:
    1 inside, 0 outside, -1 not converged (margins and pose NaN)."""
    s = np.empty(N_AB_STATE)
    r = ab_exact_eval(p, r1, r2, r3, x, s, out)
    if r == -1:
        for j in range(3):
            out[N_MARGINS + j] = math.nan
        return -1
    out[N_MARGINS] = s[S_P + 2] - p[AB_E] * s[S_W + 2]
    out[N_MARGINS + 1] = -s[S_W + 1]
    out[N_MARGINS + 2] = s[S_W]
    return r


@kernel(cache=True, error_model="numpy")
def head_eval(p, q1, q2, q3, wk, x, out):  # type: ignore[no-untyped-def]
    """:func:`~powerhead.limits.checks.exact_kernel.exact_eval` of the head ``p`` describes."""
    if is_as_built(p) == 1:
        return as_built_eval(p, q1, q2, q3, x, out)
    return exact_eval(p, q1, q2, q3, wk, x, out)


@kernel(cache=True, error_model="numpy")
def head_eval_from(p, q1, q2, q3, z, u, v, wk, x, out):  # type: ignore[no-untyped-def]
    """:func:`~powerhead.limits.checks.exact_kernel.exact_eval_from` of the head ``p``
    describes (a head as built starts from the drawing's closed form)."""
    if is_as_built(p) == 1:
        return as_built_eval(p, q1, q2, q3, x, out)
    return exact_eval_from(p, q1, q2, q3, z, u, v, wk, x, out)


@kernel(cache=True, error_model="numpy")
def as_built_decide(p, r1, r2, r3, x):  # type: ignore[no-untyped-def]
    """The as-built exact check's decision alone (:func:`~powerhead.limits.checks.
    as_built_kernel.ab_exact_decide`) on readings r1..r3 (m): 1 inside, else 0."""
    s = np.empty(N_AB_STATE)
    out = np.empty(N_MARGINS)
    return ab_exact_decide(p, r1, r2, r3, x, s, out)


@kernel(cache=True, error_model="numpy")
def head_decide(p, q1, q2, q3, wk, x):  # type: ignore[no-untyped-def]
    """:func:`~powerhead.limits.checks.exact_kernel.exact_decide` of the head ``p``
    describes: 1 inside, else 0."""
    if is_as_built(p) == 1:
        return as_built_decide(p, q1, q2, q3, x)
    return exact_decide(p, q1, q2, q3, wk, x)


@kernel(cache=True, error_model="numpy")
def head_decide_from(p, q1, q2, q3, z, u, v, wk, x):  # type: ignore[no-untyped-def]
    """:func:`~powerhead.limits.checks.exact_kernel.exact_decide_from` of the head ``p``
    describes: 1 inside, else 0."""
    if is_as_built(p) == 1:
        return as_built_decide(p, q1, q2, q3, x)
    return exact_decide_from(p, q1, q2, q3, z, u, v, wk, x)


@kernel(cache=True, error_model="numpy")
def head_directions(p, q1, q2, q3, margins, h, wk, m):  # type: ignore[no-untyped-def]
    """:func:`~powerhead.limits.checks.exact_kernel.exact_directions` of the head ``p``
    describes, for the sample q1..q3 (m) whose margins are ``margins``: bit 2i when leg i+1
    may lengthen by h (m), bit 2i+1 when it may shorten, by the same first-order rule. On a
    head as built the gradients are forward differences in the readings; returns 0 when one
    of the three evaluations did not converge. m: N_OUT + 2·N_MARGINS doubles of scratch."""
    if is_as_built(p) == 0:
        return exact_directions(p, margins, h, wk, m)
    x = np.empty(N_FK)
    eps = AB_GRADIENT_STEP
    # m rows: margins at q1 + eps (N_OUT..), q2 + eps (N_OUT + N_MARGINS..), q3 + eps (0..).
    if as_built_eval(p, q1 + eps, q2, q3, x, m) == -1:
        return 0
    for j in range(N_MARGINS):
        m[N_OUT + j] = m[j]
    if as_built_eval(p, q1, q2 + eps, q3, x, m) == -1:
        return 0
    for j in range(N_MARGINS):
        m[N_OUT + N_MARGINS + j] = m[j]
    if as_built_eval(p, q1, q2, q3 + eps, x, m) == -1:
        return 0
    for j in range(N_MARGINS):
        m0 = margins[j]
        if math.isfinite(m0):
            m[N_OUT + j] = (m[N_OUT + j] - m0) / eps
            m[N_OUT + N_MARGINS + j] = (m[N_OUT + N_MARGINS + j] - m0) / eps
            m[j] = (m[j] - m0) / eps
    return direction_bits(margins, m, h)


# -- the batch form (numba only, not part of the controller core) ------------------------------


@kernel(cache=True, parallel=True, error_model="numpy")
def head_way_stops(p, legs, speed, reach, fractions, stops):  # type: ignore[no-untyped-def]
    """Whether each of N leg triples ``legs`` (N, 3), m, moved on by ``speed`` (N, 3), m/s,
    for f·``reach`` (N,), s, leaves what :func:`head_decide` accepts at some fraction f of
    ``fractions`` (the machine guard's way ahead), into ``stops`` (N,), in parallel; the way's
    legs are legs + speed·(f·reach), as numpy computes them."""
    for k in prange(legs.shape[0]):
        wk = np.empty(N_WORK)
        x = np.empty(N_FK)
        out = False
        for i in range(fractions.shape[0]):
            t = fractions[i] * reach[k]
            q1 = legs[k, 0] + speed[k, 0] * t
            q2 = legs[k, 1] + speed[k, 1] * t
            q3 = legs[k, 2] + speed[k, 2] * t
            if head_decide(p, q1, q2, q3, wk, x) != 1:
                out = True
                break
        stops[k] = out
