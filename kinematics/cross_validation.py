"""Cross-validation of the analytic kinematics against the Pinocchio reference model, and of
Pinocchio against yourdfpy, on seeded random poses.

For each pose (z_platform, θ, ψ):

1. the analytic IK (Eq. 1-9) and Pinocchio's constrained IK must agree on the leg lengths, the
   platform centre (parasitic x, y included), the tool point, R (with spin = −ψ) and the joint
   angles θ_i, α_i, β_i;
2. Pinocchio's constrained FK of those leg lengths must give the pose back;
A head as built (a reference model made by ``ReferenceModel.from_as_built``) is compared the
same way, its IK the Newton solve of :mod:`powerhead.kinematics.as_built_model` against
Pinocchio's IK of the tool frame (the spin, which its joints change, is compared through R).

3. yourdfpy's forward kinematics of Pinocchio's joint values (its parsed joints and joint
   transforms) must put the tool frame where Pinocchio does, and close the cut joints S_2, S_3.

Bounds (real units): 1e-9 m on lengths and points, 1e-9 on rotation-matrix entries and on the
spin, 1e-8 rad on joint angles, 1e-12 m for yourdfpy.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import yourdfpy

from powerhead.kinematics.as_built_model import inverse_solution
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.kinematics.reference import ReferenceModel, ReferenceSolution
from powerhead.robot import urdf_writer as w

BOUNDS = {
    "max_err_q_m": 1e-9,
    "max_err_platform_m": 1e-9,
    "max_err_tool_m": 1e-9,
    "max_err_rot": 1e-9,
    "max_err_spin_rad": 1e-9,
    "max_err_joint_angles_rad": 1e-8,
    "max_err_fk_m": 1e-9,
    "max_err_yourdfpy_m": 1e-12,
    "max_loop_gap_yourdfpy_m": 1e-12,
}

#: Poses are drawn over this box (z_platform in m, θ in degrees).
POSE_BOX = {"z_platform": (0.55, 0.80), "theta_deg": (0.0, 45.0)}


@dataclass(frozen=True)
class CrossValidation:
    """Largest error of each comparison over ``n_poses`` poses (units in the key names)."""

    n_poses: int
    max_err_q_m: float
    max_err_platform_m: float
    max_err_tool_m: float
    max_err_rot: float
    max_err_spin_rad: float
    max_err_joint_angles_rad: float
    max_err_fk_m: float
    max_err_yourdfpy_m: float
    max_loop_gap_yourdfpy_m: float

    def failures(self) -> list[str]:
        """The comparisons whose error exceeds its bound (empty when everything agrees)."""
        values = asdict(self)
        return [k for k, bound in BOUNDS.items() if not values[k] <= bound]

    @property
    def passed(self) -> bool:
        return not self.failures()


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def random_poses(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n seeded poses over :data:`POSE_BOX`, ψ over [0, 2π): (z_platform m, θ rad, ψ rad)."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(*POSE_BOX["z_platform"], n)
    theta = np.radians(rng.uniform(*POSE_BOX["theta_deg"], n))
    psi = rng.uniform(0.0, 2.0 * math.pi, n)
    return z, theta, psi


def cross_validate(
    ref: ReferenceModel,
    n_poses: int = 1000,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> CrossValidation:
    """Run the three comparisons on ``n_poses`` seeded poses (see the module docstring)."""
    head = ref.head
    z, theta, psi = random_poses(n_poses, seed)
    asb = ref.as_built
    if asb is None:
        ana = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
        origin = ana.platform_center
    else:
        # The head as built: the Newton IK on its joints; Pinocchio solves the tool frame's
        # task, and the platform frame's origin is P − R·platform_P.
        ana = inverse_solution(asb, z_platform=z, theta=theta, psi=psi)
        origin = ana.tool_point - ana.static_R_platform @ asb.joints.arrays()[4]
    robot = yourdfpy.URDF.load(
        io.BytesIO(ref.urdf_xml.encode("utf-8")), load_meshes=False, build_scene_graph=False
    )
    joint_names = [n for n in robot.actuated_joint_names]
    err = dict.fromkeys(BOUNDS, 0.0)

    def bump(key: str, value: float) -> None:
        err[key] = max(err[key], value) if math.isfinite(value) else math.inf

    for k in range(n_poses):
        if asb is None:
            sol = ref.inverse(float(z[k]), float(theta[k]), float(psi[k]))
        else:
            sol = ref.inverse_tool(float(ana.z_tool[k]), float(theta[k]), float(psi[k]))
        bump("max_err_q_m", float(np.abs(sol.q - ana.q[k]).max()))
        bump("max_err_platform_m", float(np.abs(sol.platform_center - origin[k]).max()))
        bump("max_err_tool_m", float(np.abs(sol.tool_point - ana.tool_point[k]).max()))
        bump("max_err_rot", float(np.abs(sol.static_R_platform - ana.static_R_platform[k]).max()))
        rot = sol.static_R_platform
        if asb is None and math.sin(theta[k]) > 0.05:  # the spin is undefined at θ = 0
            spin = math.atan2(rot[2, 0], rot[2, 1])
            bump("max_err_spin_rad", abs(_wrap(spin + psi[k])))
        angles = np.concatenate(
            [
                sol.theta_i - ana.theta_i[k],
                sol.alpha_i - ana.alpha_i[k],
                sol.beta_i - ana.beta_i[k],
            ]
        )
        bump("max_err_joint_angles_rad", float(np.abs(angles).max()))

        fk = ref.forward(sol.q)
        bump("max_err_fk_m", _pose_error(fk, origin[k], ana.tool_point[k]))
        bump("max_err_fk_m", float(np.abs(fk.static_R_platform - ana.static_R_platform[k]).max()))

        gap_tool, gap_loop = _yourdfpy_errors(ref, robot, joint_names, sol)
        bump("max_err_yourdfpy_m", gap_tool)
        bump("max_loop_gap_yourdfpy_m", gap_loop)
        if progress is not None:
            progress(1)
    return CrossValidation(n_poses=n_poses, **err)


def _pose_error(sol: ReferenceSolution, center: np.ndarray, tool: np.ndarray) -> float:
    return float(
        max(np.abs(sol.platform_center - center).max(), np.abs(sol.tool_point - tool).max())
    )


def _yourdfpy_chain(robot: yourdfpy.URDF, link: str, cfg: dict[str, float]) -> np.ndarray:
    """Static-frame transform (4, 4) of ``link``: yourdfpy's joint transforms composed from the
    base.

    yourdfpy's own ``get_transform`` goes through trimesh's scene graph, which drops every joint
    transform within 1e-8 of the identity while composing a path, so it cannot be compared at
    1e-12 m near the home pose. The per-joint transforms are yourdfpy's (parsed origins and
    axes, its joint formulas); only the product is taken here.
    """
    by_child = {j.child: j for j in robot.robot.joints}
    chain = []
    while link in by_child and link != w.BASE_LINK:  # a z-up file's world root aside
        joint = by_child[link]
        chain.append(joint)
        link = joint.parent
    out = np.eye(4)
    for joint in reversed(chain):
        matrix, _ = robot._forward_kinematics_joint(joint, q=cfg.get(joint.name))
        out = out @ matrix
    return out


def _yourdfpy_errors(
    ref: ReferenceModel, robot: yourdfpy.URDF, joint_names: list[str], sol: ReferenceSolution
) -> tuple[float, float]:
    """(tool-frame gap to Pinocchio, largest S_2/S_3 loop gap), both in m."""
    cfg = {}
    for name in joint_names:
        jid = ref.model.getJointId(name)
        cfg[name] = float(sol.configuration[ref.model.joints[jid].idx_q])
    frames = ref.frames(sol.configuration)
    tool = _yourdfpy_chain(robot, w.TOOL_LINK, cfg)
    pin_tool = frames[w.TOOL_LINK]
    gap_tool = max(
        float(np.abs(tool[:3, 3] - pin_tool.translation).max()),
        float(np.abs(tool[:3, :3] - pin_tool.rotation).max()),
    )
    gap_loop = 0.0
    for loop in ref.loops:
        t1 = _yourdfpy_chain(robot, loop.link1, cfg)
        t2 = _yourdfpy_chain(robot, loop.link2, cfg)
        p1 = t1[:3, :3] @ np.asarray(loop.xyz1) + t1[:3, 3]
        p2 = t2[:3, :3] @ np.asarray(loop.xyz2) + t2[:3, 3]
        gap_loop = max(gap_loop, float(np.abs(p1 - p2).max()))
    return gap_tool, gap_loop
