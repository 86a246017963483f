"""Inverse and forward kinematics of the head as built (:mod:`powerhead.robot.as_built`), by a
vectorised Newton iteration on the pose.

The pose is the tool point P (static frame, m) and the platform rotation R = static_R_platform.
With d_i = platform_A_i − platform_P (platform frame), A_i = P + R·d_i and the leg vector
L_i = A_i − B_i (static frame). The equations are

- the revolute joints: f_i = L_i·n_i = 0, i = 1, 2, 3 (leg i stays in its plane);
- inverse kinematics: P_z = z_tool and the tool axis w = R·platform_w equal to the one asked
  for, as w·e_1 = w·e_2 = 0 with e_1, e_2 orthonormal and normal to it;
- forward kinematics: g_i = |L_i|² − q_i² = 0, with q_i = ρ_i + leg_offset_i.

Newton steps on the increments (δP, ω), R ← exp([ω]×)·R, with the analytic derivatives
δf_i = n_i·δP + (R·d_i × n_i)·ω, δg_i = 2·L_i·δP + 2·(R·d_i × L_i)·ω, δ(w·e_k) = (w × e_k)·ω.
The parasitic motions (P_x, P_y and the spin about w, closed-form on the drawing: Eq. 6) come
out of the solve. Both start from the drawing's closed-form solution, and a sample is
``converged`` only when every equation holds to ``tol`` (1e-12 m) with the platform below the
base and the tool axis pointing down (θ < 90°): nothing else is reported as a solution.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from powerhead.exceptions import ConvergenceError
from powerhead.kinematics.attitude import nutation_from_tilt, tool_axis
from powerhead.kinematics.forward import forward_kinematics_numpy, leg_rows
from powerhead.kinematics.inverse import InverseSolution, inverse_kinematics, resolve_pose
from powerhead.robot.as_built import AsBuiltHead
from powerhead.types import FloatArray

NDArrayBool = NDArray[np.bool_]

#: Residual tolerance of every equation, in m (f_i, |L_i| − q_i) and dimensionless (w·e_k).
AS_BUILT_TOLERANCE = 1e-12
#: Newton steps before a sample is given up.
MAX_ITER = 30
_POLISHED = 1e-15


def skew(v: FloatArray) -> FloatArray:
    """[v]× of vectors (N, 3) → (N, 3, 3)."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_exp(omega: FloatArray) -> FloatArray:
    """exp([ω]×) of rotation vectors ω (N, 3) in rad → rotations (N, 3, 3) (Rodrigues)."""
    th = np.linalg.norm(omega, axis=-1)
    small = th < 1e-6
    ts = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th * th / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - th * th / 24.0, (1.0 - np.cos(ts)) / (ts * ts))
    k = skew(omega)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def align_to_z(w: FloatArray) -> FloatArray:
    """The smallest rotation (3, 3) taking the unit vector ``w`` (3,) to ez."""
    axis = np.cross(w, [0.0, 0.0, 1.0])
    s = float(np.linalg.norm(axis))
    angle = float(np.arctan2(s, w[2]))
    if s == 0.0:
        return np.eye(3) if w[2] > 0.0 else np.diag([1.0, -1.0, -1.0])
    return rotation_exp((axis / s * angle)[None, :])[0]


@dataclass(frozen=True)
class AsBuiltPose:
    """Solved poses of an as-built head, N samples (static frame).

    Attributes:
        tool_point: (N, 3) P, in m.
        static_R_platform: (N, 3, 3) the platform's rotation.
        q: (N, 3) leg lengths |A_i − B_i|, in m.
        converged: (N,) True where every equation holds to the tolerance in the working mode.
        residual: (N,) largest |equation residual| (m), inf where it diverged.
        iterations: Newton steps taken by the slowest sample.
    """

    tool_point: FloatArray
    static_R_platform: FloatArray
    q: FloatArray
    converged: NDArrayBool
    residual: FloatArray
    iterations: int


@dataclass(frozen=True)
class LegState:
    """Leg quantities of N poses (static frame, m): rd (N, 3 legs, 3) = R·d_i and
    big_l (N, 3, 3) = L_i = A_i − B_i."""

    rd: FloatArray
    big_l: FloatArray


def leg_state(asb: AsBuiltHead, p: FloatArray, r: FloatArray) -> LegState:
    b_pts, _, a_pts, _, tool, _ = asb.joints.arrays()
    rd = np.einsum("nij,kj->nki", r, a_pts - tool)
    return LegState(rd=rd, big_l=p[:, None, :] + rd - b_pts[None, :, :])


def plane_rows(asb: AsBuiltHead, legs: LegState) -> tuple[FloatArray, FloatArray]:
    """The revolute equations f_i = L_i·n_i (N, 3) and their Jacobian (N, 3, 6) in (δP, ω)."""
    n = asb.joints.arrays()[1]
    f = np.einsum("nki,ki->nk", legs.big_l, n)
    jac = np.empty((f.shape[0], 3, 6))
    jac[:, :, :3] = n[None, :, :]
    jac[:, :, 3:] = np.cross(legs.rd, n[None, :, :])
    return f, jac


def length_rows(legs: LegState, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The leg equations g_i = |L_i|² − q_i² (N, 3) and their Jacobian (N, 3, 6)."""
    g = np.einsum("nki,nki->nk", legs.big_l, legs.big_l) - q * q
    jac = np.empty((g.shape[0], 3, 6))
    jac[:, :, :3] = 2.0 * legs.big_l
    jac[:, :, 3:] = 2.0 * np.cross(legs.rd, legs.big_l)
    return g, jac


def _frame_normal_to(w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors (N, 3) normal to each other and to the unit vectors ``w`` (N, 3)."""
    helper = np.where(np.abs(w[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(w, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(w, e1)


def _newton(
    asb: AsBuiltHead,
    p: FloatArray,
    r: FloatArray,
    rows: Callable[[LegState, FloatArray, FloatArray], tuple[FloatArray, FloatArray]],
    scale: FloatArray,
    tol: float,
) -> AsBuiltPose:
    """Newton from (p, r) on the equations ``rows(legs, p, r) -> (res (N, 6), jac (N, 6, 6))``;
    ``scale`` (6,) turns each residual into m for the tolerance."""
    n = p.shape[0]
    best = np.full(n, np.inf)
    active = np.ones(n, dtype=bool)
    iterations = 0
    for it in range(MAX_ITER + 1):
        legs = leg_state(asb, p, r)
        res, jac = rows(legs, p, r)
        size = np.abs(res * scale).max(axis=1)
        size = np.where(np.isfinite(size), size, np.inf)
        improving = size < 0.5 * best
        best = np.minimum(best, size)
        active &= (size > _POLISHED) & (improving | (size > tol))
        if it == MAX_ITER or not active.any():
            break
        iterations = it + 1
        idx = np.flatnonzero(active)
        try:
            step = np.linalg.solve(jac[idx], -res[idx][..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.stack(
                [
                    np.linalg.lstsq(j, -e, rcond=None)[0]
                    for j, e in zip(jac[idx], res[idx], strict=True)
                ]
            )
        step = np.where(np.isfinite(step), step, 0.0)
        p = p.copy()
        r = r.copy()
        p[idx] += step[:, :3]
        r[idx] = rotation_exp(np.asarray(step[:, 3:], dtype=float)) @ r[idx]
    legs = leg_state(asb, p, r)
    res, _ = rows(legs, p, r)
    size = np.abs(res * scale).max(axis=1)
    size = np.where(np.isfinite(size), size, np.inf)
    q = np.linalg.norm(legs.big_l, axis=2)
    w = r @ asb.joints.arrays()[5]
    ok = (size <= tol) & (w[:, 2] > 0.0) & (legs.big_l[:, :, 2] > 0.0).all(axis=1)
    return AsBuiltPose(p, r, q, ok, size, iterations)


def _start(asb: AsBuiltHead, p: FloatArray, r_drawing: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The drawing's pose (P, R) turned into a start for the as-built head."""
    align = align_to_z(asb.joints.arrays()[5])
    return p.copy(), r_drawing @ align


def inverse_pose(
    asb: AsBuiltHead,
    *,
    z_platform: ArrayLike | None = None,
    z_tool: ArrayLike | None = None,
    theta: ArrayLike | None = None,
    psi: ArrayLike | None = None,
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
    tol: float = AS_BUILT_TOLERANCE,
) -> AsBuiltPose:
    """The poses with tool-point height ``z_tool`` (or O' = P − e·w at ``z_platform``), m, and
    tool axis w(θ, ψ) or w(α, β), rad; inputs as :func:`~powerhead.kinematics.inverse.resolve_pose`."""
    head = asb.head
    zp, th, ps = resolve_pose(
        head, z_platform=z_platform, z_tool=z_tool, theta=theta, psi=psi, alpha=alpha, beta=beta
    )
    target_z = zp + head.e * np.cos(th)
    target_w = tool_axis(th, ps)
    drawing = inverse_kinematics(head, z_platform=zp, theta=th, psi=ps)
    p, r = _start(asb, drawing.tool_point, drawing.static_R_platform)
    w_platform = asb.joints.arrays()[5]
    e1, e2 = _frame_normal_to(target_w)

    def rows(legs: LegState, p_now: FloatArray, r_now: FloatArray) -> tuple[FloatArray, FloatArray]:
        f, jf = plane_rows(asb, legs)
        w = r_now @ w_platform
        res = np.empty((p_now.shape[0], 6))
        jac = np.zeros((p_now.shape[0], 6, 6))
        res[:, :3], jac[:, :3] = f, jf
        res[:, 3] = p_now[:, 2] - target_z
        jac[:, 3, 2] = 1.0
        res[:, 4] = np.einsum("ni,ni->n", w, e1)
        res[:, 5] = np.einsum("ni,ni->n", w, e2)
        jac[:, 4, 3:] = np.cross(w, e1)
        jac[:, 5, 3:] = np.cross(w, e2)
        return res, jac

    return _newton(asb, p, r, rows, np.ones(6), tol)


def forward_pose(
    asb: AsBuiltHead, readings: ArrayLike, *, tol: float = AS_BUILT_TOLERANCE
) -> AsBuiltPose:
    """The poses of leg readings ρ (N, 3) or (3,), m: lengths q_i = ρ_i + leg_offset_i
    (a length that is not positive has no pose: not converged)."""
    rho = leg_rows(readings, "readings", finite=True)
    q = rho + asb.joints.arrays()[3][None, :]
    drawing = forward_kinematics_numpy(asb.head, np.maximum(q, 1e-3))
    sol = drawing.inverse(asb.head)
    p0, r0 = sol.tool_point.copy(), sol.static_R_platform.copy()
    miss = ~drawing.converged
    if miss.any():  # where the drawing's FK has no pose, start from the home attitude
        qm = q[miss].mean(axis=1)
        home = inverse_kinematics(
            asb.head,
            z_platform=np.sqrt(np.maximum(qm**2 - (asb.head.a - asb.head.b) ** 2, 1e-6)),
            theta=np.zeros(qm.size),
            psi=np.zeros(qm.size),
        )
        p0[miss], r0[miss] = home.tool_point, home.static_R_platform
    p, r = _start(asb, p0, r0)
    scale = np.full(6, 1.0)

    def rows(legs: LegState, p_now: FloatArray, r_now: FloatArray) -> tuple[FloatArray, FloatArray]:
        f, jf = plane_rows(asb, legs)
        g, jg = length_rows(legs, q)
        # g_i ≈ 2·q_i·(|L_i| − q_i): the tolerance is on the length.
        return np.concatenate([f, g / (2.0 * q)], axis=1), np.concatenate(
            [jf, jg / (2.0 * q)[:, :, None]], axis=1
        )

    pose = _newton(asb, p, r, rows, scale, tol)
    # A leg is a positive length: |L_i|² = q_i² also holds for −q_i, which is no leg.
    positive = (q > 0.0).all(axis=1)
    return AsBuiltPose(
        pose.tool_point,
        pose.static_R_platform,
        pose.q,
        pose.converged & positive,
        np.where(positive, pose.residual, np.inf),
        pose.iterations,
    )


def solution_of(asb: AsBuiltHead, pose: AsBuiltPose) -> InverseSolution:
    """The full solution (legs, joint angles, points) of solved poses, in the fields of the
    drawing's :class:`~powerhead.kinematics.inverse.InverseSolution` (O' = P − e·w), NaN where
    a pose did not converge."""
    head = asb.head
    b_pts, n_axes, _, _, _, w_platform = asb.joints.arrays()
    nan = np.where(pose.converged, 0.0, np.nan)
    p = pose.tool_point + nan[:, None]
    r = pose.static_R_platform + nan[:, None, None]
    legs = leg_state(asb, p, r)
    big_l = legs.big_l
    q = np.linalg.norm(big_l, axis=2)
    axes = big_l / q[:, :, None]
    w = r @ w_platform
    u, v = w[:, 1] * -1.0, w[:, 0]  # w = [v, −u, c]
    theta, psi = nutation_from_tilt(u, v)
    # θ_i in leg i's plane: from z0_i (ez in the plane) towards n_i × z0_i.
    z0 = np.array([0.0, 0.0, 1.0])[None, :] - n_axes[:, 2:3] * n_axes
    z0 /= np.linalg.norm(z0, axis=1, keepdims=True)
    out = np.cross(n_axes, z0)
    theta_i = np.arctan2(np.einsum("nki,ki->nk", axes, out), np.einsum("nki,ki->nk", axes, z0))
    phi = np.asarray(head.phi)
    r_dir = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    t_dir = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1)
    static_r = np.einsum("nij,kj->nki", r, r_dir)
    static_t = np.einsum("nij,kj->nki", r, t_dir)
    normal = r[:, :, 2]
    alpha_i = np.arcsin(np.clip(np.einsum("nki,nki->nk", axes, static_t), -1.0, 1.0))
    beta_i = np.arctan2(
        np.einsum("nki,nki->nk", axes, static_r), np.einsum("nki,ni->nk", axes, normal)
    )
    center = p - head.e * w
    return InverseSolution(
        z_platform=center[:, 2],
        z_tool=p[:, 2],
        theta=theta,
        psi=psi,
        spin=-psi,
        q=q,
        leg_axes=axes,
        a_points=b_pts[None, :, :] + big_l,
        b_points=np.broadcast_to(b_pts, big_l.shape).copy(),
        platform_center=center,
        static_R_platform=r,
        tool_axis=w,
        tool_point=p,
        theta_i=theta_i,
        alpha_i=alpha_i,
        beta_i=beta_i,
    )


def inverse_solution(asb: AsBuiltHead, **pose: ArrayLike) -> InverseSolution:
    """The full inverse solution of poses (keywords as :func:`inverse_pose`): the drawing's
    closed form (Eq. 1-9) when the joints are the drawing's, the Newton solve otherwise.

    Raises:
        ConvergenceError: a pose the head as built does not reach in its working mode.
    """
    if asb.is_drawing():
        return inverse_kinematics(asb.head, **pose)
    solved = inverse_pose(asb, **pose)  # type: ignore[arg-type]
    if not solved.converged.all():
        k = int(np.flatnonzero(~solved.converged)[0])
        raise ConvergenceError(
            f"the inverse kinematics of the head as built at pose {k + 1}",
            float(solved.residual[k]),
            AS_BUILT_TOLERANCE,
        )
    return solution_of(asb, solved)


def leg_readings(asb: AsBuiltHead, sol: InverseSolution) -> FloatArray:
    """The readings ρ_i = q_i − leg_offset_i (N, 3), m, of a solution's leg lengths."""
    return sol.q - asb.joints.arrays()[3][None, :]


#: The names the public API gives these (``powerhead.inverse_as_built``, ...).
inverse_as_built = inverse_solution
forward_as_built = forward_pose
