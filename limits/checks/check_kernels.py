"""The paper's Q/Q' decision, written once in the core subset
(:mod:`powerhead.limits.controller.core`): numba runs it on both cores (:func:`paper_batch`),
plain Python for one sample (:meth:`~powerhead.limits.checks.paper_check.PaperCheck.evaluate`
calls its ``py_func``), and the translator renders it as the exported C and Structured Text
(:func:`powerhead_check`). So its cost compares like for like with the certified check's kernel
(:mod:`powerhead.limits.checks.certified_kernel`), and every form decides alike.

The table ``p`` is (Q_min, Q_max, Q'_max) in m (:func:`paper_params`)."""

from __future__ import annotations

import numpy as np

from powerhead.kernels import kernel, prange

#: Offsets in the table p.
P_QMIN, P_QMAX, P_QPMAX = 0, 1, 2


def paper_params(q_min: float, q_max: float, qp_max: float) -> np.ndarray:
    """The table p of :func:`paper_decide`: thresholds in m."""
    return np.array([q_min, q_max, qp_max], dtype=float)


@kernel(cache=True, error_model="numpy")
def paper_decide(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """1 when legs q1..q3 (m) pass the paper's Q/Q' check, else 0 (0 for NaN).

    Inside: Q_min <= q1 + q2 + q3 <= Q_max and every difference of two legs within Q'_max;
    a NaN fails every comparison."""
    total = (q1 + q2) + q3
    if (
        p[P_QMIN] <= total
        and total <= p[P_QMAX]
        and abs(q1 - q2) <= p[P_QPMAX]
        and abs(q2 - q3) <= p[P_QPMAX]
        and abs(q3 - q1) <= p[P_QPMAX]
    ):
        return 1
    return 0


@kernel(cache=True, error_model="numpy")
def powerhead_check(p, q1, q2, q3):  # type: ignore[no-untyped-def]
    """The paper's check as export-check writes it: 1 inside, 0 outside (0 for NaN)."""
    return paper_decide(p, q1, q2, q3)


@kernel(cache=True, parallel=True, error_model="numpy")
def paper_batch(q, p, out):  # type: ignore[no-untyped-def]
    """out[k] = the decision of legs q[k] (N, 3), m."""
    for k in prange(q.shape[0]):
        out[k] = paper_decide(p, q[k, 0], q[k, 1], q[k, 2]) == 1
