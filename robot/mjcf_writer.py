"""The head as a closed-loop MJCF model: MuJoCo (and Pinocchio's MJCF reader) run it as written.

The kinematic tree is the URDF's (:mod:`powerhead.robot.urdf_writer`), written in the start
state :func:`~powerhead.robot.bodies.home_state` so that MuJoCo's ``qpos0`` is a closed, valid
pose. Leg i is the body ``leg{i}_cylinder`` (hinge ``R{i}`` about the tangent at B_i, ``ref``
θ_home, range θ_i_min…θ_i_max) carrying ``leg{i}_rod`` (slide ``P{i}`` along the leg, ``ref``
q_home, range q_min…q_max), frame at A_i. Leg 1's rod carries ``moving_platform`` through the
ball joint ``S1`` at A_1; the platform carries the ``spindle`` body (frame S), the massless
``tool`` body (frame P, with a site of the same name) and a site ``platform_anchor{i}`` at each
A_i. The cut joints S_2 and S_3 are ``<equality><connect>`` constraints between ``leg{i}_rod``
and ``moving_platform`` at A_i, stiff (``solref`` twice the time step, ``solimp`` 0.9999).

Each leg has a position actuator ``P{i}`` (``ctrlrange`` the stroke, ``forcerange``
±``leg_force_max``, gains below); MJCF has no joint speed limit, so ``leg_speed_max`` and the
Table 1 rows without an MJCF element are ``<custom><numeric>`` entries. Bodies are the URDF's
solid cylinders with the same inertials. Contacts stay on: every pair of bodies that no joint
connects is apart in every valid pose (:func:`~powerhead.robot.bodies.check_clearance`); the
only bodies that touch, each cylinder and its rod, are parent and child, which MuJoCo skips.

The world frame has z up and gravity −9.81 m/s² along it (the head hangs from the base, its z
towards the table); with ``z_up=False`` the world is the head frame and gravity points +z.
Lengths in m, angles in rad, masses in kg.
"""

from __future__ import annotations

import math
from pathlib import Path

from lxml import etree

from powerhead._atomic import write_bytes_atomic
from powerhead.robot import bodies
from powerhead.robot import urdf_writer as w
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

#: Simulation time step, s.
TIME_STEP = 0.001
#: Position-servo stiffness of each leg, N/m, and its damping, N·s/m.
LEG_KP = 2.0e6
LEG_KV = 4.0e4
#: The S1 ball joint's name (the URDF splits it into S1_y, S1_x, S1_z).
BALL_JOINT = "S1"

_num = w.xml_number
_vec = w.xml_vector


def _quat_zy(phi: float, theta: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of Rz(φ)·Ry(θ)."""
    cz, sz = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cy, sy = math.cos(0.5 * theta), math.sin(0.5 * theta)
    return (cz * cy, -sz * sy, cz * sy, sz * cy)


def _rot_zy(phi: float, theta: float) -> list[list[float]]:
    """Rotation matrix Rz(φ)·Ry(θ)."""
    cp, sp, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return [[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0.0, ct]]


def _geom(
    body: etree._Element, name: str, cyl: bodies.Cylinder, density: float, material: str
) -> None:
    """Inertial and geom of a solid cylinder, coloured as ``material`` of
    :data:`~powerhead.robot.urdf_writer.MATERIALS`."""
    ixx, iyy, izz = cyl.inertia(density)
    etree.SubElement(
        body,
        "inertial",
        pos=_vec(0.0, 0.0, cyl.z_center),
        mass=_num(cyl.mass(density)),
        diaginertia=_vec(ixx, iyy, izz),
    )
    etree.SubElement(
        body,
        "geom",
        name=name,
        type="cylinder",
        size=_vec(cyl.radius, 0.5 * cyl.length),
        pos=_vec(0.0, 0.0, cyl.z_center),
        rgba=w.MATERIALS[material],
    )


def mjcf_tree(head: Head, machine: Machine | None = None, z_up: bool = True) -> etree._Element:
    """The MJCF of ``head`` on ``machine`` (default :class:`Machine`), root ``<mujoco>``."""
    machine = machine or Machine()
    lim = head.limits
    density = head.collision.density
    home = bodies.home_state(head)
    root = etree.Element("mujoco", model=head.name)
    root.append(
        etree.Comment(" powerhead closed-loop MJCF of a 1T2R (3-RPS) head: see urdf/README.md ")
    )
    etree.SubElement(root, "compiler", angle="radian", autolimits="true")
    etree.SubElement(
        root,
        "option",
        timestep=_num(TIME_STEP),
        gravity=_vec(0.0, 0.0, -9.81 if z_up else 9.81),
    )
    custom = etree.SubElement(root, "custom")
    for name, value in (
        ("leg_speed_max", machine.leg_speed_max),
        ("leg_force_max", machine.leg_force_max),
        ("alpha_max", lim.alpha_max),
        ("beta_max", lim.beta_max),
        ("delta_min", lim.delta_min),
        ("z_tool_max", lim.z_tool_max),
    ):
        etree.SubElement(custom, "numeric", name=name, data=_num(value))

    world = etree.SubElement(root, "worldbody")
    base = etree.SubElement(world, "body", name=w.BASE_LINK, quat="0 1 0 0" if z_up else "1 0 0 0")
    _geom(base, w.BASE_LINK, bodies.static_plate(head), density, "frame")
    rod1: etree._Element | None = None
    for i, phi in enumerate(head.phi, start=1):
        cyl = etree.SubElement(
            base,
            "body",
            name=w.cylinder_link(i),
            pos=_vec(head.b * math.cos(phi), head.b * math.sin(phi), 0.0),
            quat=_vec(*_quat_zy(phi, home.theta)),
        )
        etree.SubElement(
            cyl,
            "joint",
            name=w.revolute_joint(i),
            type="hinge",
            axis="0 1 0",
            range=_vec(lim.theta_i_min, lim.theta_i_max),
            ref=_num(home.theta),
        )
        _geom(cyl, w.cylinder_link(i), bodies.leg_cylinder(head), density, "cylinder")
        rod = etree.SubElement(cyl, "body", name=w.rod_link(i), pos=_vec(0.0, 0.0, home.q))
        etree.SubElement(
            rod,
            "joint",
            name=w.prismatic_joint(i),
            type="slide",
            axis="0 0 1",
            range=_vec(lim.q_min, lim.q_max),
            ref=_num(home.q),
        )
        _geom(rod, w.rod_link(i), bodies.leg_rod(head), density, "rod")
        if i == 1:
            rod1 = rod
    assert rod1 is not None

    # The platform in rod 1's frame at home: R = I and O' = (0, 0, z_home) in the head frame.
    phi1 = head.phi[0]
    rot = _rot_zy(phi1, home.theta)
    a1 = (head.a * math.cos(phi1), head.a * math.sin(phi1), 0.0)
    rel = tuple(-sum(rot[k][j] * a1[k] for k in range(3)) for j in range(3))  # R_cylᵀ(O' − A_1)
    qw, qx, qy, qz = _quat_zy(phi1, home.theta)
    plat = etree.SubElement(
        rod1, "body", name=w.PLATFORM_LINK, pos=_vec(*rel), quat=_vec(qw, -qx, -qy, -qz)
    )
    etree.SubElement(plat, "joint", name=BALL_JOINT, type="ball", pos=_vec(*a1))
    _geom(plat, w.PLATFORM_LINK, bodies.moving_plate(head), density, "platform")
    for i, phi in enumerate(head.phi, start=1):
        etree.SubElement(
            plat,
            "site",
            name=w.anchor_link(i),
            pos=_vec(head.a * math.cos(phi), head.a * math.sin(phi), 0.0),
            size="0.01",
        )
    spindle = etree.SubElement(plat, "body", name=w.SPINDLE_LINK, pos=_vec(0.0, 0.0, -head.l))
    _geom(spindle, w.SPINDLE_LINK, bodies.spindle(head), density, "spindle")
    tool = etree.SubElement(plat, "body", name=w.TOOL_LINK, pos=_vec(0.0, 0.0, head.e))
    etree.SubElement(tool, "site", name=w.TOOL_LINK, size="0.01")

    equality = etree.SubElement(root, "equality")
    for i in (2, 3):
        etree.SubElement(
            equality,
            "connect",
            name=f"S{i}",
            body1=w.rod_link(i),
            body2=w.PLATFORM_LINK,
            anchor="0 0 0",
            solref=_vec(2.0 * TIME_STEP, 1.0),
            solimp="0.9999 0.9999 0.001",
        )
    actuator = etree.SubElement(root, "actuator")
    for i in (1, 2, 3):
        etree.SubElement(
            actuator,
            "position",
            name=w.prismatic_joint(i),
            joint=w.prismatic_joint(i),
            kp=_num(LEG_KP),
            kv=_num(LEG_KV),
            ctrlrange=_vec(lim.q_min, lim.q_max),
            forcerange=_vec(-machine.leg_force_max, machine.leg_force_max),
        )
    keyframe = etree.SubElement(root, "keyframe")
    etree.SubElement(keyframe, "key", name="home", ctrl=_vec(home.q, home.q, home.q))
    return root


def mjcf_string(head: Head, machine: Machine | None = None, z_up: bool = True) -> str:
    """The MJCF of ``head`` as text (UTF-8 XML with declaration); see :func:`mjcf_tree`."""
    return w.xml_text(mjcf_tree(head, machine, z_up))


def write_mjcf(
    head: Head, path: str | Path, machine: Machine | None = None, z_up: bool = True
) -> None:
    """Write the MJCF of ``head`` to ``path`` atomically; see :func:`mjcf_tree`."""
    write_bytes_atomic(Path(path), mjcf_string(head, machine, z_up).encode("utf-8"))
