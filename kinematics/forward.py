"""Analytic forward kinematics: the pose from three leg lengths, by a vectorised Newton iteration.

The unknowns are the tilt coordinates x = (z_platform, u, v) of ``leg_model``; the equations
are |L_i(x)|² = q_i² for the measured q_i (squared, so that a Newton step needs no square
root). The start is closed-form: with a = b the legs' z components are
z + a·(u·sin φ_i − v·cos φ_i), so the mean leg gives z and the leg deviations give (u, v) by
least squares. Newton then converges quadratically (2 to 5 steps over the workspace); the
iteration stops when every leg |L_i(x)| is within ``tol`` of q_i.

The working mode is the assembly with the platform below the base (z > 0) and θ < 90°. A
sample is ``converged`` only when every leg matches to ``tol`` (default 1e-12 m) inside that
mode; nothing else is ever reported as a solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.chunks import CHUNK
from powerhead.exceptions import ConvergenceError, InputError, UnreachableError
from powerhead.kinematics.attitude import nutation_from_tilt

#: FK_TOLERANCE: default residual tolerance on each leg, in m (1e-12); MAX_TILT: largest
#: |s| = sin θ a Newton step may reach (0.995, θ ≈ 84°); FK_MAX_ITER: Newton steps before the
#: FK gives up (30; it needs 2 to 5 from the closed-form start). Shared with the compiled kernel.
from powerhead.kinematics.fk_kernel import FK_MAX_ITER, FK_TOLERANCE, MAX_TILT, fk_batch, fk_params
from powerhead.kinematics.inverse import InverseSolution, solution_from_tilt
from powerhead.kinematics.leg_model import (
    leg_directions,
    leg_lengths_and_jacobian,
    leg_squares_and_half_gradient,
)
from powerhead.robot.head import Head
from powerhead.types import FloatArray

NDArrayBool = NDArray[np.bool_]


@dataclass(frozen=True)
class ForwardSolution:
    """Result of :func:`forward_kinematics` for N samples.

    Attributes:
        z_platform: (N,) height of O', in m.
        u, v: (N,) tilt vector sin θ·[cos ψ, sin ψ].
        theta, psi: (N,) nutation θ ∈ [0, π/2) and precession ψ ∈ [0, 2π), in rad.
        converged: (N,) True where the solution meets the tolerance in the working mode.
        residual: (N,) largest |q_i(pose) − q_i| over the legs, in m (inf where it diverged).
        iterations: Newton steps taken by the slowest sample.
    """

    z_platform: FloatArray
    u: FloatArray
    v: FloatArray
    theta: FloatArray
    psi: FloatArray
    converged: NDArrayBool
    residual: FloatArray
    iterations: int

    def inverse(self, head: Head) -> InverseSolution:
        """The full pose (tool point, joint angles...) of every sample, NaN where not converged."""
        ok = self.converged
        nan = np.where(ok, 0.0, np.nan)
        return solution_from_tilt(
            head,
            self.z_platform + nan,
            self.u + nan,
            self.v + nan,
            self.theta + nan,
            self.psi + nan,
        )


def _solve3(jac: FloatArray, rhs: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Solve jac[:, :, n] @ x = rhs[:, n] by Cramer's rule; returns (x (3, N), det (N,))."""
    (a, b, c), (d, e, f), (g, h, i) = jac
    co0 = e * i - f * h
    co1 = f * g - d * i
    co2 = d * h - e * g
    det = a * co0 + b * co1 + c * co2
    inv = 1.0 / np.where(det == 0.0, np.nan, det)
    r0, r1, r2 = rhs
    x0 = (r0 * co0 + r1 * (c * h - b * i) + r2 * (b * f - c * e)) * inv
    x1 = (r0 * co1 + r1 * (a * i - c * g) + r2 * (c * d - a * f)) * inv
    x2 = (r0 * co2 + r1 * (b * g - a * h) + r2 * (a * e - b * d)) * inv
    return np.stack([x0, x1, x2]), det


def initial_estimate(head: Head, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closed-form start (z, u, v) from leg lengths q of shape (3, N)."""
    rx, ry = leg_directions(head)
    mean = q.mean(axis=0)
    dev = q - mean
    scale = 2.0 / (3.0 * head.a)
    u = scale * (dev * ry).sum(axis=0)
    v = -scale * (dev * rx).sum(axis=0)
    s = np.hypot(u, v)
    shrink = np.where(s > 0.9, 0.9 / np.maximum(s, 1e-300), 1.0)
    u, v = u * shrink, v * shrink
    z = np.sqrt(np.maximum(mean * mean - (head.a - head.b) ** 2, 1e-6))
    return z, u, v


def leg_rows(q: ArrayLike, name: str = "q", *, finite: bool = False) -> FloatArray:
    """``q`` as (N, 3) legs (m; a (3,) row becomes one); InputError naming ``name`` for any
    other shape, and with ``finite`` for a NaN or infinite value (the drawing's FK takes them:
    no pose)."""
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(name, arr.shape, "must have shape (3,) or (N, 3): three leg values in m")
    if finite:
        bad = ~np.isfinite(arr)
        if bad.any():
            i, k = (int(x) for x in np.argwhere(bad)[0])
            raise InputError(f"{name}[{i}, {k}]", float(arr[i, k]), "must be finite (m)")
    return arr


def forward_kinematics(
    head: Head,
    q: ArrayLike,
    *,
    tol: float = FK_TOLERANCE,
    max_iter: int = FK_MAX_ITER,
    theta_max: float = 0.5 * np.pi,
) -> ForwardSolution:
    """Pose of each sample from its leg lengths ``q`` (N, 3) in m, by the compiled kernel
    (:func:`~powerhead.kinematics.fk_kernel.fk_batch`, both cores): the iteration of
    :func:`forward_kinematics_numpy`, step for step.

    ``theta_max`` (rad) bounds the working mode: a solution with θ ≥ theta_max (the other
    assembly, with the platform nearly flipped) is reported as not converged.

    Never raises for unreachable or non-finite samples: they come back with
    ``converged = False`` (and NaN pose for non-finite or non-positive legs). Use
    :func:`forward_pose` for a raising scalar call.
    """
    legs = np.ascontiguousarray(leg_rows(q))
    n = legs.shape[0]
    x = np.empty((n, 7))
    converged = np.empty(n, dtype=np.bool_)
    sin_wm = float(min(1.0, np.sin(theta_max)))
    fk_batch(fk_params(head), legs, float(tol), int(max_iter), sin_wm, x, converged)
    return ForwardSolution(
        z_platform=x[:, 0],
        u=x[:, 1],
        v=x[:, 2],
        theta=x[:, 5],
        psi=x[:, 6],
        converged=converged,
        residual=x[:, 3],
        iterations=int(x[:, 4].max(initial=0.0)),
    )


def forward_kinematics_numpy(
    head: Head,
    q: ArrayLike,
    *,
    tol: float = FK_TOLERANCE,
    max_iter: int = FK_MAX_ITER,
    theta_max: float = 0.5 * np.pi,
) -> ForwardSolution:
    """:func:`forward_kinematics` in numpy, processed in chunks: the reference the compiled
    kernel is held to (the same start, steps, pull-back and convergence test)."""
    all_legs = leg_rows(q)
    if all_legs.shape[0] > CHUNK:
        parts = [
            _forward_chunk(head, all_legs[i : i + CHUNK], tol, max_iter, theta_max)
            for i in range(0, all_legs.shape[0], CHUNK)
        ]
        joined = {f: np.concatenate([getattr(part, f) for part in parts]) for f in _ARRAY_FIELDS}
        return ForwardSolution(**joined, iterations=max(part.iterations for part in parts))
    return _forward_chunk(head, all_legs, tol, max_iter, theta_max)


_ARRAY_FIELDS = ("z_platform", "u", "v", "theta", "psi", "converged", "residual")


def _forward_chunk(
    head: Head, q: FloatArray, tol: float, max_iter: int, theta_max: float
) -> ForwardSolution:
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _iterate(head, q, tol, max_iter, theta_max)


def _iterate(
    head: Head, q: FloatArray, tol: float, max_iter: int, theta_max: float
) -> ForwardSolution:
    legs = q.T.copy()  # (3, N)
    n = legs.shape[1]
    finite = np.isfinite(legs).all(axis=0) & (legs > 0.0).all(axis=0)
    safe = np.where(finite, legs, 1.0)
    z, u, v = initial_estimate(head, safe)
    residual = np.full(n, np.inf)
    active = np.flatnonzero(finite)
    iterations = 0
    for iterations in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        if active.size == 0:
            break
        za, ua, va = z[active], u[active], v[active]
        qm = safe[:, active]
        # Newton on the squared equations |L_i(x)|² = q_i²: no square root in the step.
        l2, jac = leg_squares_and_half_gradient(head, za, ua, va)
        gap = l2 - qm * qm
        res = np.abs(np.sqrt(l2) - qm).max(axis=0)
        residual[active] = res
        done = res <= tol
        step, _ = _solve3(jac, 0.5 * gap)
        zn, un, vn = za - step[0], ua - step[1], va - step[2]
        # Keep the tilt inside the unit disc (|s| = sin θ < 1): a step that leaves it is pulled
        # back radially to halfway between the old tilt and the edge.
        s2_new = un * un + vn * vn
        over = ~(s2_new < MAX_TILT * MAX_TILT)
        if over.any():
            target = 0.5 * (np.sqrt(ua * ua + va * va) + MAX_TILT)
            shrink = np.where(over, target / np.sqrt(np.where(over, s2_new, 1.0)), 1.0)
            un, vn = np.where(over, un * shrink, un), np.where(over, vn * shrink, vn)
        keep = ~done & np.isfinite(zn) & np.isfinite(un) & np.isfinite(vn)
        keep &= np.isfinite(gap).all(axis=0)
        idx = active[keep]
        z[idx], u[idx], v[idx] = zn[keep], un[keep], vn[keep]
        active = idx
    if active.size:
        qa, _ = leg_lengths_and_jacobian(head, z[active], u[active], v[active])
        residual[active] = np.abs(qa - safe[:, active]).max(axis=0)
    residual = np.where(np.isfinite(residual), residual, np.inf)
    converged = (
        finite
        & (residual <= tol)
        & (z > 0.0)
        & (np.sqrt(u * u + v * v) < min(1.0, np.sin(theta_max)))
    )
    theta, psi = nutation_from_tilt(u, v)
    return ForwardSolution(
        z_platform=z,
        u=u,
        v=v,
        theta=theta,
        psi=psi,
        converged=converged,
        residual=residual,
        iterations=iterations,
    )


def forward_pose(
    head: Head, q1: float, q2: float, q3: float, *, tol: float = FK_TOLERANCE
) -> InverseSolution:
    """Scalar forward kinematics: the full pose of one set of leg lengths (m).

    Raises:
        InputError: a leg length is not finite or not > 0.
        UnreachableError: no assembly of the head has these leg lengths.
        ConvergenceError: Newton stopped above ``tol``.
    """
    for name, value in (("q1", q1), ("q2", q2), ("q3", q3)):
        if not np.isfinite(value) or value <= 0.0:
            raise InputError(name, value, "must be a finite leg length > 0 m")
    sol = forward_kinematics(head, [q1, q2, q3], tol=tol)
    if not sol.converged[0]:
        res = float(sol.residual[0])
        if res > 1e-6 or not np.isfinite(res):
            raise UnreachableError(
                f"legs ({q1!r}, {q2!r}, {q3!r}) m: no assembly of head {head.name!r} has these "
                f"lengths (closest found is {res:.3g} m off)"
            )
        raise ConvergenceError("forward kinematics", res, tol)
    return sol.inverse(head)
