"""The head in the simulators that read powerhead's files: the URDF in yourdfpy, Pinocchio,
pybullet and MuJoCo, the MJCF in MuJoCo and Pinocchio's MJCF reader. With the loops closed
(pybullet constraints, the MJCF's equality constraints) the legs are driven to 50 valid leg
sets and the tool must sit where ``powerhead fk`` puts it (1e-6 m), with self-collision on and
no contact between bodies that no joint connects. Coal checks the bodies' clearance proof."""

from __future__ import annotations

import math
import re
from pathlib import Path

import coal
import mujoco
import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest
import yourdfpy
from lxml import etree

from powerhead.collision.segment_distance import segment_distance
from powerhead.exceptions import HeadDescriptionError
from powerhead.kinematics.forward import forward_kinematics, forward_pose
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.kinematics.reference import ReferenceModel
from powerhead.limits.checks.evaluation import draw
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.robot import bodies
from powerhead.robot import urdf_writer as w
from powerhead.robot.bodies import CollisionSizes
from powerhead.robot.head import Head, Limits
from powerhead.robot.machine import Machine
from powerhead.robot.mjcf_writer import mjcf_string, mjcf_tree, write_mjcf

HEAD = Head()
#: The world frame of a z-up file: the head frame turned half a turn about x.
WORLD_R_HEAD = np.diag([1.0, -1.0, -1.0])


def _valid_legs(n: int, seed: int) -> np.ndarray:
    s = draw(HEAD, 8 * n, seed)
    q = s.q[ExactCheck(HEAD).inside(s.q)][:n]
    assert q.shape == (n, 3)
    return q


def test_urdf_loads_in_every_reader_with_its_names_masses_and_limits(tmp_path: Path) -> None:
    path = tmp_path / "head.urdf"
    machine = Machine(leg_speed_max=0.2, leg_force_max=15000.0)
    w.write_urdf(HEAD, path, machine)
    robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
    assert sorted(robot.actuated_joint_names) == sorted(
        ["R1", "R2", "R3", "P1", "P2", "P3", *w.S1_JOINTS]
    )
    for i in (1, 2, 3):
        limit = robot.joint_map[w.prismatic_joint(i)].limit
        assert (limit.velocity, limit.effort) == (0.2, 15000.0)
        assert robot.joint_map[w.revolute_joint(i)].limit.effort == 0.0  # passive
    mass = robot.link_map[w.PLATFORM_LINK].inertial.mass
    plate = bodies.moving_plate(HEAD)
    assert mass == pytest.approx(7850.0 * math.pi * plate.radius**2 * plate.length, rel=1e-12)

    # Pinocchio reads the z-up file as written: its tool frame is the head's, turned.
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    ref = ReferenceModel.from_head(HEAD)
    sol = ref.inverse(0.7, math.radians(20.0), math.radians(40.0))
    names = [model.names[j] for j in range(1, model.njoints)]
    cfg = np.array(
        [sol.configuration[ref.model.joints[ref.model.getJointId(n)].idx_q] for n in names]
    )
    pin.framesForwardKinematics(model, data, cfg)
    tool = data.oMf[model.getFrameId(w.TOOL_LINK)].translation
    assert np.abs(tool - WORLD_R_HEAD @ sol.tool_point).max() < 1e-12

    # MuJoCo's URDF compiler keeps every named body (the <mujoco> element stops its fusing).
    m = mujoco.MjModel.from_xml_path(str(path))
    kept = {m.body(i).name for i in range(m.nbody)}
    assert {
        w.PLATFORM_LINK,
        w.SPINDLE_LINK,
        w.TOOL_LINK,
        *(w.anchor_link(i) for i in (1, 2, 3)),
    } <= kept
    assert m.body(w.SPINDLE_LINK).mass[0] == pytest.approx(bodies.spindle(HEAD).mass(7850.0))

    # pybullet: the legs' limits and no phantom 1 kg frame links.
    cid = pb.connect(pb.DIRECT)
    try:
        rob = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
        info = {
            pb.getJointInfo(rob, j, physicsClientId=cid)[1].decode(): j
            for j in range(pb.getNumJoints(rob, physicsClientId=cid))
        }
        p1 = pb.getJointInfo(rob, info["P1"], physicsClientId=cid)
        assert (p1[8], p1[9], p1[10], p1[11]) == (
            HEAD.limits.q_min,
            HEAD.limits.q_max,
            15000.0,
            0.2,
        )
        tool_link = info["tool_joint"]
        assert pb.getDynamicsInfo(rob, tool_link, physicsClientId=cid)[0] == 0.0
    finally:
        pb.disconnect(cid)


def test_pybullet_closed_loops_follow_fk_without_contact(tmp_path: Path) -> None:
    path = tmp_path / "head.urdf"
    w.write_urdf(HEAD, path)
    cid = pb.connect(pb.DIRECT)
    try:
        rob = pb.loadURDF(
            str(path),
            useFixedBase=True,
            flags=pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        n = pb.getNumJoints(rob, physicsClientId=cid)
        joint = {pb.getJointInfo(rob, j, physicsClientId=cid)[1].decode(): j for j in range(n)}
        link = {pb.getJointInfo(rob, j, physicsClientId=cid)[12].decode(): j for j in range(n)}
        for name, value in w.home_joint_values(HEAD).items():
            pb.resetJointState(rob, joint[name], value, physicsClientId=cid)
        for j in range(n):  # no default motors on the passive joints
            pb.setJointMotorControl2(rob, j, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=cid)
        for i in (2, 3):
            # pybullet's pivots are in the links' inertial frames: A_i is L_rod/2 above the rod's.
            c = pb.createConstraint(
                rob, link[w.rod_link(i)], rob, link[w.anchor_link(i)], pb.JOINT_POINT2POINT,
                [0.0, 0.0, 0.0], [0.0, 0.0, 0.5 * HEAD.collision.leg_rod_length], [HEAD.a, 0.0, 0.0],
                physicsClientId=cid,
            )  # fmt: skip
            pb.changeConstraint(c, maxForce=1e7, physicsClientId=cid)
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=cid)  # the comparison is kinematic
        pb.setTimeStep(1e-3, physicsClientId=cid)
        pb.performCollisionDetection(physicsClientId=cid)
        assert pb.getContactPoints(rob, rob, physicsClientId=cid) == ()
        worst = 0.0
        for q in _valid_legs(50, 3):
            for i in (1, 2, 3):
                info = pb.getJointInfo(rob, joint[w.prismatic_joint(i)], physicsClientId=cid)
                pb.setJointMotorControl2(
                    rob, joint[w.prismatic_joint(i)], pb.POSITION_CONTROL,
                    targetPosition=float(q[i - 1]), force=info[10], maxVelocity=info[11],
                    physicsClientId=cid,
                )  # fmt: skip
            for _ in range(2500):
                pb.stepSimulation(physicsClientId=cid)
            contacts = pb.getContactPoints(rob, rob, physicsClientId=cid)
            assert contacts == (), [(c[3], c[4], c[8]) for c in contacts]
            state = pb.getLinkState(
                rob, link[w.TOOL_LINK], computeForwardKinematics=True, physicsClientId=cid
            )
            tool = WORLD_R_HEAD.T @ np.array(state[4])
            worst = max(worst, float(np.abs(tool - forward_pose(HEAD, *q).tool_point).max()))
        assert worst < 1e-6, worst
    finally:
        pb.disconnect(cid)


def _drive(m: mujoco.MjModel, d: mujoco.MjData, q: np.ndarray, steps: int) -> int:
    """Servo the legs to ``q``; the largest number of contacts on the way."""
    d.ctrl[:] = q
    most = 0
    for _ in range(steps):
        mujoco.mj_step(m, d)
        most = max(most, int(d.ncon))
    return most


def test_mujoco_runs_the_mjcf_as_written() -> None:
    m = mujoco.MjModel.from_xml_string(mjcf_string(HEAD))
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT == 0  # contacts on
    assert m.neq == 2 and m.nu == 3
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # qpos0 is the start state: closed loops, a valid pose, nothing touching.
    home = bodies.home_state(HEAD)
    legs = np.array([d.qpos[m.jnt_qposadr[m.joint(f"P{i}").id]] for i in (1, 2, 3)])
    assert np.abs(legs - home.q).max() == 0.0
    assert bool(ExactCheck(HEAD).inside(legs[None, :])[0])
    assert d.ncon == 0 and np.abs(d.efc_pos[: d.nefc]).max() < 1e-12
    tool_site = m.site(w.TOOL_LINK).id
    adr = [m.jnt_qposadr[m.joint(f"P{i}").id] for i in (1, 2, 3)]
    targets = _valid_legs(50, 5)

    # Under gravity the servos sag a little: the tool is where fk puts the legs MuJoCo holds.
    worst = 0.0
    for q in targets[:10]:
        assert _drive(m, d, q, 1200) == 0
        held = d.qpos[adr].copy()
        assert np.abs(held - q).max() < 2e-3
        tool = WORLD_R_HEAD.T @ d.site_xpos[tool_site]
        worst = max(worst, float(np.abs(tool - forward_pose(HEAD, *held).tool_point).max()))
    assert worst < 1e-6, worst

    # Without gravity the servos reach the commanded legs and the tool is fk's.
    m.opt.gravity[:] = 0.0
    worst = 0.0
    for q in targets:
        assert _drive(m, d, q, 800) == 0
        tool = WORLD_R_HEAD.T @ d.site_xpos[tool_site]
        worst = max(worst, float(np.abs(tool - forward_pose(HEAD, *q).tool_point).max()))
    assert np.isfinite(d.qpos).all() and worst < 1e-6, worst

    # The contact check can fail: a spindle as thick as the legs' gap touches them.
    tree = mjcf_tree(HEAD)
    tree.find(f".//geom[@name='{w.SPINDLE_LINK}']").set("size", f"0.3 {HEAD.e + HEAD.l}")
    fat = mujoco.MjModel.from_xml_string(etree.tostring(tree).decode())
    fd = mujoco.MjData(fat)
    mujoco.mj_forward(fat, fd)
    assert fd.ncon > 0


def test_pinocchio_reads_the_mjcf_with_its_loop_constraints(tmp_path: Path) -> None:
    path = tmp_path / "head.xml"
    write_mjcf(HEAD, path, z_up=False)
    model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
    assert len(points) == 2 and len(frames) == 0
    data = model.createData()
    home = bodies.home_state(HEAD)
    phi1 = HEAD.phi[0]
    sol = ReferenceModel.from_head(HEAD).inverse(0.72, math.radians(25.0), math.radians(200.0))
    cfg = pin.neutral(model)
    for i in (1, 2, 3):
        cfg[model.joints[model.getJointId(f"R{i}")].idx_q] = sol.theta_i[i - 1]
        cfg[model.joints[model.getJointId(f"P{i}")].idx_q] = sol.q[i - 1]

    def rot_zy(theta: float) -> np.ndarray:
        return pin.rpy.rpyToMatrix(0.0, 0.0, phi1) @ pin.rpy.rpyToMatrix(0.0, theta, 0.0)

    # The ball joint turns the platform from its home place in rod 1's frame.
    ball = rot_zy(home.theta) @ rot_zy(sol.theta_i[0]).T @ sol.static_R_platform
    s1 = model.joints[model.getJointId("S1")].idx_q
    cfg[s1 : s1 + 4] = pin.Quaternion(ball).coeffs()
    pin.framesForwardKinematics(model, data, cfg)
    for cm in points:
        cd = cm.createData()
        cm.calc(model, data, cd)
        assert np.abs(cd.constraint_position_error).max() < 1e-12
    tool = data.oMf[model.getFrameId(w.TOOL_LINK, pin.FrameType.BODY)].translation
    assert np.abs(tool - sol.tool_point).max() < 1e-12


def _cylinder_pose(start: np.ndarray, axis: np.ndarray, body: bodies.Cylinder) -> coal.Transform3s:
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(z, x), z])
    return coal.Transform3s(rot, start + z * body.z_center)


def test_coal_finds_every_unjointed_pair_of_bodies_apart() -> None:
    # An independent check of bodies.check_clearance: Coal's distance between every pair of
    # bodies that no joint connects, on 300 valid poses.
    s = draw(HEAD, 3000, 11)
    ok = ExactCheck(HEAD).inside(s.q)
    ik = inverse_kinematics(
        HEAD, z_platform=s.z_platform[ok][:300], theta=s.theta[ok][:300], psi=s.psi[ok][:300]
    )
    shapes = {
        name: (coal.Cylinder(c.radius, c.length), c)
        for name, c in (
            ("static", bodies.static_plate(HEAD)), ("moving", bodies.moving_plate(HEAD)),
            ("spindle", bodies.spindle(HEAD)), ("cylinder", bodies.leg_cylinder(HEAD)),
            ("rod", bodies.leg_rod(HEAD)),
        )
    }  # fmt: skip
    nearest = math.inf
    for k in range(ik.q.shape[0]):
        w_axis = ik.static_R_platform[k][:, 2]
        o = ik.platform_center[k]
        placed = {
            "static": (shapes["static"], _cylinder_pose(np.zeros(3), np.array([0.0, 0.0, 1.0]), shapes["static"][1])),
            "moving": (shapes["moving"], _cylinder_pose(o, w_axis, shapes["moving"][1])),
            "spindle": (shapes["spindle"], _cylinder_pose(o - HEAD.l * w_axis, w_axis, shapes["spindle"][1])),
        }  # fmt: skip
        for i in range(3):
            b, a = ik.b_points[k][i], ik.a_points[k][i]
            placed[f"cylinder{i}"] = (
                shapes["cylinder"],
                _cylinder_pose(b, a - b, shapes["cylinder"][1]),
            )
            placed[f"rod{i}"] = (shapes["rod"], _cylinder_pose(a, a - b, shapes["rod"][1]))
        names = sorted(placed)
        for x, n1 in enumerate(names):
            for n2 in names[x + 1 :]:
                pair = {n1.rstrip("012"), n2.rstrip("012")}
                same_leg = n1[-1] == n2[-1] and n1[-1].isdigit()
                if pair == {"moving", "spindle"} or (same_leg and pair == {"cylinder", "rod"}):
                    continue  # one body / a prismatic joint
                if pair == {"static", "cylinder"}:
                    continue  # the revolute joint R_i
                (s1, _), t1 = placed[n1]
                (s2, _), t2 = placed[n2]
                d = coal.distance(s1, t1, s2, t2, coal.DistanceRequest(), coal.DistanceResult())
                nearest = min(nearest, d)
    assert nearest > 0.0


@pytest.mark.parametrize(
    "head", [HEAD, Head(a=0.24, b=0.24), Head(a=0.2, b=0.26)], ids=["paper", "a=b=0.24", "a<b"]
)
def test_legs_apart_is_a_lower_bound_on_sampled_poses(head: Head) -> None:
    # The legs' axes never come closer than the bound on 20 000 valid poses (a different
    # derivation: the segment distance between the axes of every pair of legs).
    s = draw(head, 60_000, 17)
    ok = ExactCheck(head).inside(s.q)
    ik = inverse_kinematics(head, z_platform=s.z_platform[ok], theta=s.theta[ok], psi=s.psi[ok])
    axes = min(
        float(segment_distance(*(tuple(p.T) for p in (ik.b_points[:, i], ik.a_points[:, i],
                                                      ik.b_points[:, j], ik.a_points[:, j])))[0].min())
        for i, j in ((0, 1), (1, 2), (2, 0))
    )  # fmt: skip
    gap = bodies.legs_apart(head)
    col = head.collision
    assert gap is not None and ok.sum() > 15_000
    assert axes >= gap + 2.0 * max(col.leg_cylinder_radius, col.leg_rod_radius)


def test_head_refuses_bodies_that_can_collide() -> None:
    with pytest.raises(
        HeadDescriptionError, match=re.escape("collision.leg_cylinder_length = 0.55")
    ):
        Head(collision=CollisionSizes(leg_cylinder_length=0.55))
    with pytest.raises(HeadDescriptionError, match=re.escape("collision.spindle_radius = 0.11")):
        Head(collision=CollisionSizes(spindle_radius=0.11))
    with pytest.raises(HeadDescriptionError, match=re.escape("geometry.l = 0.5")):
        Head(l=0.5, e=0.1, limits=Limits(z_tool_max=1.0))
    with pytest.raises(HeadDescriptionError, match=re.escape("collision.density = -1.0")):
        CollisionSizes(density=-1.0)


def test_passive_rates_stay_under_the_urdf_ceiling() -> None:
    # With every leg at the speed limit, on valid poses, the revolute joints R_i and the
    # platform (whose rate relative to leg 1 is S_1's) turn well below the passive joints'
    # velocity limit in the URDF.
    q = _valid_legs(2000, 13)
    h = 1e-7
    base = forward_kinematics(HEAD, q).inverse(HEAD)
    r_rate = np.zeros(q.shape)
    w_rate = np.zeros(q.shape[0])
    for j in range(3):
        dq = q.copy()
        dq[:, j] += h
        moved = forward_kinematics(HEAD, dq).inverse(HEAD)
        r_rate += np.abs(moved.theta_i - base.theta_i) / h
        d_rot = np.einsum("nji,njk->nik", base.static_R_platform, moved.static_R_platform)
        w_rate += np.arccos(np.clip(0.5 * (np.trace(d_rot, axis1=1, axis2=2) - 1.0), -1.0, 1.0)) / h
    speed = Machine().leg_speed_max
    assert np.isfinite(r_rate).all() and np.isfinite(w_rate).all()
    assert speed * r_rate.max() < w.PASSIVE_JOINT_SPEED / 2.0, speed * r_rate.max()
    assert speed * w_rate.max() < w.PASSIVE_JOINT_SPEED / 2.0, speed * w_rate.max()


def test_cli_writes_both_files_and_says_when_legs_are_not_proven_apart(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from powerhead.app.cli import main
    from powerhead.robot import head_file

    assert main(["mjcf", "--out", str(tmp_path / "h.xml")]) == 0
    assert main(["urdf", "--frame", "head", "--out", str(tmp_path / "h.urdf")]) == 0
    assert "note:" not in capsys.readouterr().err
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "h.xml"))
    assert m.opt.gravity[2] == -9.81 and m.neq == 2
    assert "world" not in (tmp_path / "h.urdf").read_text()
    narrow = tmp_path / "narrow.toml"
    head_file.save(Head(name="narrow", collision=CollisionSizes(leg_cylinder_radius=0.08)), narrow)
    assert bodies.legs_apart(head_file.load(narrow)) is None
    assert main(["urdf", "--head", str(narrow), "--out", str(tmp_path / "n.urdf")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "do not prove two legs' bodies apart" in err
