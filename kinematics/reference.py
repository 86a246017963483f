"""The Pinocchio reference model of a head: the closed-loop URDF, solved numerically.

The URDF's spanning tree is loaded with ``pin.buildModelFromXML``; its ``<loop_joint>``s become
``pin.PointAnchorConstraintModel``s (spherical) or ``pin.FrameAnchorConstraintModel``s (fixed)
between the two links' parent joints. Both solvers are Gauss–Newton on the stacked residuals,
with the constraints' own Jacobians (``computeJointJacobians`` first, then
``PointAnchorConstraintModel.jacobian``) and ``pin.integrate``:

- :meth:`ReferenceModel.inverse`: unknowns every R, P and S_1 joint (9); equations the two loop
  closures (6), the platform-centre height (1) and the tool axis w (2). The parasitic x, y and
  the spin are not imposed: they come out of the solve.
- :meth:`ReferenceModel.forward`: unknowns the passive joints (R_i, S_1: 6); equations the
  loop closures (6), with the prismatic joints held at the given lengths.

Both start from the home configuration (every passive joint at 0), not from the analytic
solution, so they are an independent check of it. A solve that misses its tolerance raises
:class:`~powerhead.exceptions.ConvergenceError`; nothing returns a wrong configuration silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from powerhead.exceptions import ConvergenceError, InputError, UrdfError
from powerhead.robot import urdf_writer as w
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.robot.urdf_reader import LoopJoint, head_frame_xml, read_loop_joints
from powerhead.types import FloatArray

#: Residual tolerance of the reference solvers, in m (and dimensionless for the tool axis).
REFERENCE_TOLERANCE = 1e-12
#: Residual below which a converged solve stops polishing, in m.
_POLISHED = 1e-15


@dataclass(frozen=True)
class ReferenceSolution:
    """One solved configuration of the reference model (static frame, m and rad).

    Attributes:
        configuration: (nq,) Pinocchio configuration.
        q: (3,) prismatic joint values, the leg lengths.
        platform_center: (3,) O'.
        static_R_platform: (3, 3) platform orientation.
        tool_point: (3,) P.
        theta_i: (3,) revolute joint values.
        alpha_i, beta_i: (3,) spherical angles from the leg and platform frames.
        residual: largest |residual| at the solution (loop closure in m).
        iterations: Gauss–Newton steps taken.
    """

    configuration: FloatArray
    q: FloatArray
    platform_center: FloatArray
    static_R_platform: FloatArray
    tool_point: FloatArray
    theta_i: FloatArray
    alpha_i: FloatArray
    beta_i: FloatArray
    residual: float
    iterations: int


def _se3(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(xyz, dtype=float))


class ReferenceModel:
    """Pinocchio model, data and loop constraints of a powerhead URDF."""

    def __init__(self, urdf_xml: str, head: Head, loops: list[LoopJoint]) -> None:
        self.head = head
        #: The head as built this model was made from (None: the drawing's, or a URDF file).
        self.as_built: AsBuiltHead | None = None
        self.urdf_xml = urdf_xml
        self.model = pin.buildModelFromXML(head_frame_xml(urdf_xml))
        self.data = self.model.createData()
        self.loops = loops
        self.constraints: list[pin.PointAnchorConstraintModel | pin.FrameAnchorConstraintModel] = []
        for loop in loops:
            placements = []
            for link, xyz, rpy in (
                (loop.link1, loop.xyz1, loop.rpy1),
                (loop.link2, loop.xyz2, loop.rpy2),
            ):
                if not self.model.existFrame(link):
                    raise UrdfError(f"loop joint {loop.name}: link {link!r} is not in the model")
                frame = self.model.frames[self.model.getFrameId(link)]
                placements.append((frame.parentJoint, frame.placement * _se3(xyz, rpy)))
            (j1, p1), (j2, p2) = placements
            kind = (
                pin.PointAnchorConstraintModel
                if loop.kind == "spherical"
                else pin.FrameAnchorConstraintModel
            )
            self.constraints.append(kind(self.model, j1, p1, j2, p2))
        self.constraint_datas = [cm.createData() for cm in self.constraints]
        self.n_residual = sum(3 if loop.kind == "spherical" else 6 for loop in loops)

        def qi(name: str) -> int:
            if not self.model.existJointName(name):
                raise UrdfError(f"URDF: missing joint {name!r}")
            return int(self.model.joints[self.model.getJointId(name)].idx_q)

        self.idx_r = [qi(w.revolute_joint(i)) for i in (1, 2, 3)]
        self.idx_p = [qi(w.prismatic_joint(i)) for i in (1, 2, 3)]
        self.idx_s = [qi(name) for name in w.S1_JOINTS]
        self.idx_passive = self.idx_r + self.idx_s
        self.frame_platform = self.model.getFrameId(w.PLATFORM_LINK)
        self.frame_tool = self.model.getFrameId(w.TOOL_LINK)
        self.frame_rods = [self.model.getFrameId(w.rod_link(i)) for i in (1, 2, 3)]
        self.frame_anchors = [self.model.getFrameId(w.anchor_link(i)) for i in (1, 2, 3)]

    @classmethod
    def from_head(cls, head: Head) -> ReferenceModel:
        """The reference model of a head description (through its generated URDF)."""
        xml = w.urdf_string(head, z_up=False)
        return cls(xml, head, read_loop_joints("<generated>", _xml_root(xml)))

    @classmethod
    def from_as_built(cls, asb: AsBuiltHead) -> ReferenceModel:
        """The reference model of a head as built (:mod:`powerhead.robot.as_built`), through
        its generated URDF: every joint where ``asb.joints`` puts it; the prismatic joints are
        the leg lengths."""
        xml = w.urdf_string(asb.head, z_up=False, joints=asb.joints)
        ref = cls(xml, asb.head, read_loop_joints("<generated>", _xml_root(xml)))
        ref.as_built = asb
        return ref

    @classmethod
    def from_urdf(cls, path: str | Path) -> ReferenceModel:
        """The reference model of a powerhead URDF file."""
        from powerhead.robot.urdf_reader import as_built_from_urdf

        path = Path(path)
        asb = as_built_from_urdf(path)  # a drawing's URDF gives its drawing's joints
        ref = cls(path.read_text(encoding="utf-8"), asb.head, read_loop_joints(path))
        if not asb.is_drawing():
            ref.as_built = asb
        ref.check_assembly()
        return ref

    def check_assembly(self) -> None:
        """Raise UrdfError unless the loops close at mid-stroke (every leg at (q_min+q_max)/2)."""
        lim = self.head.limits
        mid = np.full(3, 0.5 * (lim.q_min + lim.q_max))
        try:
            self.forward(mid)
        except ConvergenceError as exc:
            names = ", ".join(loop.name for loop in self.loops)
            raise UrdfError(
                f"URDF {self.head.name!r}: the loops ({names}) cannot close at mid-stroke "
                f"(gap {exc.residual:.3g} m)"
            ) from exc

    # -- residuals ---------------------------------------------------------------------------

    def home(self, leg_length: float | None = None) -> FloatArray:
        """The home configuration: passive joints at 0, every leg at ``leg_length`` (m)."""
        q = pin.neutral(self.model)
        length = (
            leg_length
            if leg_length is not None
            else 0.5 * (self.head.limits.q_min + self.head.limits.q_max)
        )
        q[self.idx_p] = length
        return np.asarray(q, dtype=float)

    def _update(self, q: FloatArray) -> None:
        # computeJointJacobians runs the forward kinematics too.
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def _loops(self) -> tuple[FloatArray, FloatArray]:
        """Stacked loop residuals (m) and their Jacobian (n_residual, nv), after _update."""
        errs, jacs = [], []
        for cm, cd in zip(self.constraints, self.constraint_datas, strict=True):
            cm.calc(self.model, self.data, cd)
            err = np.asarray(cd.constraint_position_error, dtype=float).reshape(-1)
            errs.append(err)
            jacs.append(np.asarray(cm.jacobian(self.model, self.data, cd), dtype=float))
        return np.concatenate(errs), np.vstack(jacs)

    def loop_residual(self, q: FloatArray) -> float:
        """Largest loop-closure gap of configuration ``q``, in m."""
        self._update(np.asarray(q, dtype=float))
        return float(np.abs(self._loops()[0]).max())

    # -- solvers -----------------------------------------------------------------------------

    def _gauss_newton(
        self,
        q: FloatArray,
        task: _Task | None,
        columns: list[int] | None,
        tol: float,
        max_iter: int,
    ) -> tuple[FloatArray, float, int]:
        best = math.inf
        for it in range(max_iter + 1):
            self._update(q)
            err, jac = self._loops()
            if task is not None:
                t_err, t_jac = task.residual(self)
                err = np.concatenate([err, t_err])
                jac = np.vstack([jac, t_jac])
            previous, best = best, float(np.abs(err).max())
            # Past the tolerance, polish while Newton still gains (down to round-off).
            if best <= tol and (best <= _POLISHED or best > 0.1 * previous):
                return q, best, it
            if it == max_iter or not math.isfinite(best):
                break
            sub = jac if columns is None else jac[:, columns]
            try:
                step_sub = np.linalg.solve(sub, -err)
            except np.linalg.LinAlgError:
                step_sub = np.linalg.lstsq(sub, -err, rcond=None)[0]
            if columns is None:
                step = step_sub
            else:
                step = np.zeros(self.model.nv)
                step[columns] = step_sub
            q = np.asarray(pin.integrate(self.model, q, step), dtype=float)
        raise ConvergenceError("reference solve", best, tol)

    def inverse(
        self,
        z_platform: float,
        theta: float,
        psi: float,
        *,
        tol: float = REFERENCE_TOLERANCE,
        max_iter: int = 40,
    ) -> ReferenceSolution:
        """Constrained IK: the configuration with O' at height ``z_platform`` (m) and tool axis
        w(θ, ψ) (rad). Raises ConvergenceError when the residual stays above ``tol``."""
        return self._inverse(
            "z_platform", z_platform, theta, psi, self.frame_platform, z_platform, tol, max_iter
        )

    def inverse_tool(
        self,
        z_tool: float,
        theta: float,
        psi: float,
        *,
        tol: float = REFERENCE_TOLERANCE,
        max_iter: int = 40,
    ) -> ReferenceSolution:
        """Constrained IK on the tool frame: the configuration with the tool point P at height
        ``z_tool`` (m) and the spindle axis along w(θ, ψ) (rad); the task of the head as built."""
        z_platform = z_tool - self.head.e * math.cos(theta)
        return self._inverse(
            "z_tool", z_tool, theta, psi, self.frame_tool, z_platform, tol, max_iter
        )

    def _inverse(
        self,
        height_name: str,
        height: float,
        theta: float,
        psi: float,
        frame: int,
        z_platform: float,
        tol: float,
        max_iter: int,
    ) -> ReferenceSolution:
        """IK with ``frame`` at ``height`` (m) and its z axis along w(θ, ψ), from the home
        configuration with every leg at the length that puts O' at ``z_platform`` (m)."""
        for name, value in ((height_name, height), ("theta", theta), ("psi", psi)):
            if not math.isfinite(value):
                raise InputError(name, value, "must be finite")
        target = np.array(
            [math.sin(psi) * math.sin(theta), -math.cos(psi) * math.sin(theta), math.cos(theta)]
        )
        task = _Task(height, target, frame)
        q, res, it = self._gauss_newton(
            self.home(math.hypot(z_platform, self.head.a - self.head.b)), task, None, tol, max_iter
        )
        return self._solution(q, res, it)

    def forward(
        self,
        q_legs: FloatArray,
        *,
        tol: float = REFERENCE_TOLERANCE,
        max_iter: int = 40,
    ) -> ReferenceSolution:
        """Constrained FK: the passive joints for prismatic values ``q_legs`` (3,), in m."""
        q_legs = np.asarray(q_legs, dtype=float)
        if q_legs.shape != (3,) or not np.isfinite(q_legs).all():
            raise InputError("q_legs", q_legs.tolist(), "must be three finite lengths in m")
        q = self.home()
        q[self.idx_p] = q_legs
        cols = [self._v_index(i) for i in self.idx_passive]
        q, res, it = self._gauss_newton(q, None, cols, tol, max_iter)
        return self._solution(q, res, it)

    def _v_index(self, idx_q: int) -> int:
        # Every joint here is 1-DoF revolute or prismatic: idx_v == idx_q.
        return idx_q

    # -- readout -----------------------------------------------------------------------------

    def frames(self, q: FloatArray) -> dict[str, pin.SE3]:
        """Placements (static frame) of the platform, tool, rods and anchors for ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        out = {
            w.PLATFORM_LINK: self.data.oMf[self.frame_platform].copy(),
            w.TOOL_LINK: self.data.oMf[self.frame_tool].copy(),
        }
        for i in range(3):
            out[w.rod_link(i + 1)] = self.data.oMf[self.frame_rods[i]].copy()
            out[w.anchor_link(i + 1)] = self.data.oMf[self.frame_anchors[i]].copy()
        return out

    def _solution(self, q: FloatArray, residual: float, iterations: int) -> ReferenceSolution:
        frames = self.frames(q)
        plat = frames[w.PLATFORM_LINK]
        alpha, beta = np.empty(3), np.empty(3)
        for i in range(3):
            leg_axis = frames[w.rod_link(i + 1)].rotation[:, 2]
            anchor = frames[w.anchor_link(i + 1)].rotation  # columns: R·r_i, R·t_i, w
            alpha[i] = math.asin(max(-1.0, min(1.0, float(leg_axis @ anchor[:, 1]))))
            beta[i] = math.atan2(float(leg_axis @ anchor[:, 0]), float(leg_axis @ anchor[:, 2]))
        return ReferenceSolution(
            configuration=q.copy(),
            q=q[self.idx_p].copy(),
            platform_center=np.array(plat.translation),
            static_R_platform=np.array(plat.rotation),
            tool_point=np.array(frames[w.TOOL_LINK].translation),
            theta_i=q[self.idx_r].copy(),
            alpha_i=alpha,
            beta_i=beta,
            residual=residual,
            iterations=iterations,
        )


@dataclass(frozen=True)
class _Task:
    """IK task: a frame's height (m) and z axis (unit vector): the platform's, or the tool's."""

    z_platform: float
    axis: FloatArray
    frame: int

    def residual(self, ref: ReferenceModel) -> tuple[FloatArray, FloatArray]:
        static_M_platform = ref.data.oMf[self.frame]
        jac = pin.getFrameJacobian(
            ref.model, ref.data, self.frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        w_now = np.asarray(static_M_platform.rotation[:, 2])
        # d(w) = ω × w = −[w]× ω, with ω the platform's angular velocity in the static frame.
        dw = -pin.skew(w_now) @ jac[3:6]
        err = np.array(
            [static_M_platform.translation[2] - self.z_platform, *(w_now[:2] - self.axis[:2])]
        )
        return err, np.vstack([jac[2:3], dw[:2]])


def _xml_root(xml: str):  # type: ignore[no-untyped-def]
    from lxml import etree

    return etree.fromstring(xml.encode("utf-8"))
