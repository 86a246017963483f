"""Generation of the closed-loop URDF of a head.

The URDF is a spanning tree rooted at ``world`` (z up, REP 103), whose fixed joint
``world_joint`` turns the head frame O-xyz half a turn about x (the head frame's z points from
the base to the tool, down to the table); ``z_up=False`` roots the tree at ``static_platform``
in the head frame instead. Each leg i has

- ``R{i}``: revolute about the tangent axis at B_i = (b cos φ_i, b sin φ_i, 0), in a frame
  turned by φ_i about z (local x radial, y tangent); its value is θ_i (positive outward),
  limited to Table 1's range;
- ``P{i}``: prismatic along the leg (local z), from q_min to q_max; the ``leg{i}_rod`` frame
  sits at A_i.

Leg 1 continues through S_1 = three revolute joints ``S1_y``, ``S1_x``, ``S1_z`` (axes y, x, z of
the rod frame; the middle angle is the tilt towards the tangent, far from ±90° in the
workspace) to the ``moving_platform`` at O'. The platform carries the ``spindle`` (frame at its
back end S = O' − l·w, body from S to P) and the ``tool`` frame at P = O' + e·w, and one
``platform_anchor{i}`` frame per leg turned by φ_i, with A_i at (a, 0, 0) in it.

The bodies, their inertials (solid, of the head's density) and their clearance come from
:mod:`powerhead.robot.bodies`. The legs' effort and velocity limits are the machine's
``leg_force_max`` and ``leg_speed_max``; the passive joints have no actuator (effort 0).

The cut spherical joints S_2 and S_3 are robot-level loop joints in the syntax of Isaac Sim's
URDF importer (yourdfpy and Pinocchio skip them while loading)::

    <loop_joint name="S2" type="spherical">
      <link1 link="leg2_rod" xyz="0 0 0" rpy="0 0 0"/>
      <link2 link="platform_anchor2" xyz="a 0 0" rpy="0 0 0"/>
    </loop_joint>

Table 1 rows with no URDF element (α_max, β_max, δ_min, z_tool_max), the bodies' density and
the start state (``<home>``: every joint's value at :func:`~powerhead.robot.bodies.home_state`)
are kept in a robot-level ``<powerhead>`` element, so
:func:`~powerhead.robot.urdf_reader.head_from_urdf` recovers the head exactly. A ``<mujoco>``
element keeps MuJoCo's URDF compiler from fusing the fixed links away. Every number is written
with ``repr`` and reads back bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path

from lxml import etree

from powerhead._atomic import write_bytes_atomic
from powerhead.robot import bodies
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

#: Names shared by the writer, the reader and the reference model.
WORLD_LINK = "world"
WORLD_JOINT = "world_joint"
BASE_LINK = "static_platform"
PLATFORM_LINK = "moving_platform"
SPINDLE_LINK = "spindle"
TOOL_LINK = "tool"
S1_JOINTS = ("S1_y", "S1_x", "S1_z")
S1_AXES = ("0 1 0", "1 0 0", "0 0 1")
FORMAT_VERSION = "2"
#: Velocity limit written for the passive joints (R_i, S_1), in rad/s: no actuator limits them;
#: at the legs' speed limit, R_i and the platform turn at under half of it in the paper's
#: workspace (test).
PASSIVE_JOINT_SPEED = 10.0


def revolute_joint(i: int) -> str:
    """Name of leg i's revolute joint (i = 1, 2, 3)."""
    return f"R{i}"


def prismatic_joint(i: int) -> str:
    """Name of leg i's prismatic joint."""
    return f"P{i}"


def cylinder_link(i: int) -> str:
    """Leg i's cylinder body, frame at B_i, z along the leg."""
    return f"leg{i}_cylinder"


def rod_link(i: int) -> str:
    """Leg i's rod body, frame at A_i, z along the leg."""
    return f"leg{i}_rod"


def anchor_link(i: int) -> str:
    """Platform frame turned by φ_i, holding A_i at (a, 0, 0)."""
    return f"platform_anchor{i}"


def xml_number(x: float) -> str:
    """A number as an XML attribute: Python's ``repr``, which reads back bit for bit."""
    return repr(float(x))


def xml_vector(*xs: float) -> str:
    """Numbers as one space-separated XML attribute (see :func:`xml_number`)."""
    return " ".join(xml_number(x) for x in xs)


def xml_text(root: etree._Element) -> str:
    """An element tree as UTF-8 XML text with its declaration, indented."""
    data: bytes = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    return data.decode("utf-8")


_num = xml_number
_vec = xml_vector

#: Each body's colour (RGBA) by material name, in the URDF and the MJCF alike.
MATERIALS = {
    "frame": "0.55 0.57 0.60 1",
    "cylinder": "0.25 0.45 0.75 1",
    "rod": "0.80 0.82 0.85 1",
    "platform": "0.70 0.55 0.30 1",
    "spindle": "0.30 0.30 0.32 1",
}


def _material(name: str, rgba: str) -> etree._Element:
    mat = etree.Element("material", name=name)
    etree.SubElement(mat, "color", rgba=rgba)
    return mat


def _add_body(link: etree._Element, body: bodies.Cylinder, density: float, material: str) -> None:
    """Inertial, visual and collision of a solid cylinder along the link's z."""
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz=_vec(0.0, 0.0, body.z_center), rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=_num(body.mass(density)))
    ixx, iyy, izz = body.inertia(density)
    etree.SubElement(
        inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy), iyz="0", izz=_num(izz)
    )
    for tag in ("visual", "collision"):
        el = etree.SubElement(link, tag)
        etree.SubElement(el, "origin", xyz=_vec(0.0, 0.0, body.z_center), rpy="0 0 0")
        geo = etree.SubElement(el, "geometry")
        etree.SubElement(geo, "cylinder", radius=_num(body.radius), length=_num(body.length))
        if tag == "visual":
            etree.SubElement(el, "material", name=material)


def _add_token_inertial(link: etree._Element) -> None:
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=_num(bodies.TOKEN_MASS))
    i = _num(bodies.TOKEN_INERTIA)
    etree.SubElement(inertial, "inertia", ixx=i, ixy="0", ixz="0", iyy=i, iyz="0", izz=i)


def _frame_link(robot: etree._Element, name: str) -> etree._Element:
    """A link that is only a frame: an explicit zero inertial (a missing one is 1 kg in
    pybullet)."""
    link = etree.SubElement(robot, "link", name=name)
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    etree.SubElement(inertial, "mass", value="0.0")
    etree.SubElement(
        inertial, "inertia", ixx="0.0", ixy="0", ixz="0", iyy="0.0", iyz="0", izz="0.0"
    )
    return link


def _joint(
    robot: etree._Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: str = "0 0 0",
    rpy: str = "0 0 0",
    axis: str | None = None,
    limits: tuple[float, float, float, float] | None = None,
) -> etree._Element:
    """A joint; ``limits`` = (lower, upper, effort, velocity) in m or rad, N or N·m, m/s or
    rad/s."""
    joint = etree.SubElement(robot, "joint", name=name, type=kind)
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    etree.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    if axis is not None:
        etree.SubElement(joint, "axis", xyz=axis)
    if limits is not None:
        lower, upper, effort, velocity = limits
        etree.SubElement(
            joint,
            "limit",
            lower=_num(lower),
            upper=_num(upper),
            effort=_num(effort),
            velocity=_num(velocity),
        )
    return joint


def home_joint_values(head: Head) -> dict[str, float]:
    """Every non-fixed joint's value (m or rad) at the start state
    :func:`~powerhead.robot.bodies.home_state`: legs equal, platform level, so S_1 only
    undoes the leg's tilt (S1_y = −θ)."""
    home = bodies.home_state(head)
    out: dict[str, float] = {}
    for i in (1, 2, 3):
        out[revolute_joint(i)] = home.theta
        out[prismatic_joint(i)] = home.q
    out.update({S1_JOINTS[0]: -home.theta, S1_JOINTS[1]: 0.0, S1_JOINTS[2]: 0.0})
    return out


def urdf_tree(head: Head, machine: Machine | None = None, z_up: bool = True) -> etree._Element:
    """The URDF of ``head`` on ``machine`` (default :class:`Machine`) as an lxml element tree
    (root ``<robot>``); rooted at ``world`` with z up, or at ``static_platform`` in the head
    frame when ``z_up`` is false."""
    machine = machine or Machine()
    lim = head.limits
    density = head.collision.density
    robot = etree.Element("robot", name=head.name)
    robot.append(
        etree.Comment(" powerhead closed-loop URDF of a 1T2R (3-RPS) head: see urdf/README.md ")
    )
    for name, rgba in MATERIALS.items():
        robot.append(_material(name, rgba))

    if z_up:
        _frame_link(robot, WORLD_LINK)
        _joint(robot, WORLD_JOINT, "fixed", WORLD_LINK, BASE_LINK, rpy=_vec(math.pi, 0.0, 0.0))
    base = etree.SubElement(robot, "link", name=BASE_LINK)
    _add_body(base, bodies.static_plate(head), density, "frame")

    passive = (0.0, PASSIVE_JOINT_SPEED)
    leg = (machine.leg_force_max, machine.leg_speed_max)
    for i, phi in enumerate(head.phi, start=1):
        cyl = etree.SubElement(robot, "link", name=cylinder_link(i))
        _add_body(cyl, bodies.leg_cylinder(head), density, "cylinder")
        _joint(
            robot,
            revolute_joint(i),
            "revolute",
            BASE_LINK,
            cylinder_link(i),
            xyz=_vec(head.b * math.cos(phi), head.b * math.sin(phi), 0.0),
            rpy=_vec(0.0, 0.0, phi),
            axis="0 1 0",
            limits=(lim.theta_i_min, lim.theta_i_max, *passive),
        )
        rod = etree.SubElement(robot, "link", name=rod_link(i))
        _add_body(rod, bodies.leg_rod(head), density, "rod")
        _joint(
            robot,
            prismatic_joint(i),
            "prismatic",
            cylinder_link(i),
            rod_link(i),
            axis="0 0 1",
            limits=(lim.q_min, lim.q_max, *leg),
        )

    parent = rod_link(1)
    for j, (name, axis) in enumerate(zip(S1_JOINTS, S1_AXES, strict=True)):
        child = f"leg1_{name.lower()}_link"
        _add_token_inertial(etree.SubElement(robot, "link", name=child))
        bound = math.pi / 2.0 if j == 1 else math.pi
        _joint(robot, name, "revolute", parent, child, axis=axis, limits=(-bound, bound, *passive))
        parent = child

    plat = etree.SubElement(robot, "link", name=PLATFORM_LINK)
    _add_body(plat, bodies.moving_plate(head), density, "platform")
    _joint(
        robot,
        "platform_joint",
        "fixed",
        parent,
        PLATFORM_LINK,
        xyz=_vec(-head.a, 0.0, 0.0),
        rpy=_vec(0.0, 0.0, -head.phi[0]),
    )
    for i, phi in enumerate(head.phi, start=1):
        _frame_link(robot, anchor_link(i))
        _joint(
            robot,
            f"{anchor_link(i)}_joint",
            "fixed",
            PLATFORM_LINK,
            anchor_link(i),
            rpy=_vec(0.0, 0.0, phi),
        )

    spindle = etree.SubElement(robot, "link", name=SPINDLE_LINK)
    _add_body(spindle, bodies.spindle(head), density, "spindle")
    _joint(
        robot, "spindle_joint", "fixed", PLATFORM_LINK, SPINDLE_LINK, xyz=_vec(0.0, 0.0, -head.l)
    )
    _frame_link(robot, TOOL_LINK)
    _joint(robot, "tool_joint", "fixed", PLATFORM_LINK, TOOL_LINK, xyz=_vec(0.0, 0.0, head.e))

    for i in (2, 3):
        loop = etree.SubElement(robot, "loop_joint", name=f"S{i}", type="spherical")
        etree.SubElement(loop, "link1", link=rod_link(i), xyz="0 0 0", rpy="0 0 0")
        etree.SubElement(
            loop, "link2", link=anchor_link(i), xyz=_vec(head.a, 0.0, 0.0), rpy="0 0 0"
        )

    extra = etree.SubElement(robot, "powerhead", version=FORMAT_VERSION)
    etree.SubElement(
        extra,
        "limits",
        alpha_max=_num(lim.alpha_max),
        beta_max=_num(lim.beta_max),
        delta_min=_num(lim.delta_min),
        z_tool_max=_num(lim.z_tool_max),
    )
    etree.SubElement(extra, "bodies", density=_num(density))
    home = etree.SubElement(extra, "home")
    for name, value in home_joint_values(head).items():
        etree.SubElement(home, "joint", name=name, value=_num(value))
    mujoco = etree.SubElement(robot, "mujoco")
    etree.SubElement(mujoco, "compiler", fusestatic="false", discardvisual="false")
    return robot


def urdf_string(head: Head, machine: Machine | None = None, z_up: bool = True) -> str:
    """The URDF of ``head`` as text (UTF-8 XML with declaration); see :func:`urdf_tree`."""
    return xml_text(urdf_tree(head, machine, z_up))


def write_urdf(
    head: Head, path: str | Path, machine: Machine | None = None, z_up: bool = True
) -> None:
    """Write the URDF of ``head`` to ``path`` atomically; see :func:`urdf_tree`."""
    write_bytes_atomic(Path(path), urdf_string(head, machine, z_up).encode("utf-8"))
