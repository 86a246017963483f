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
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from powerhead._atomic import write_bytes_atomic
from powerhead.robot import bodies
from powerhead.robot.as_built import JointGeometry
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


Matrix = tuple[tuple[float, float, float], ...]


def rpy_of(m: Matrix) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad) of a rotation matrix given by rows: R = Rz(y)·Ry(p)·Rx(r)."""
    pitch = math.asin(max(-1.0, min(1.0, -m[2][0])))
    return (math.atan2(m[2][1], m[2][2]), pitch, math.atan2(m[1][0], m[0][0]))


def _cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(a: tuple[float, ...]) -> tuple[float, float, float]:
    n = math.sqrt(sum(x * x for x in a))
    return (a[0] / n, a[1] / n, a[2] / n)


def _columns(x: tuple[float, ...], y: tuple[float, ...], z: tuple[float, ...]) -> Matrix:
    return tuple((x[k], y[k], z[k]) for k in range(3))


def revolute_frame(n: tuple[float, ...]) -> Matrix:
    """The frame of a revolute joint with axis ``n`` (static frame): y along n, z along the leg
    at θ_i = 0 (ez in the plane normal to n), x = y × z (outward). On the drawing, Rz(φ_i)."""
    z0 = _unit(tuple(e - n[2] * c for e, c in zip((0.0, 0.0, 1.0), n, strict=True)))
    return _columns(_cross(n, z0), n, z0)


def axis_frame(w: tuple[float, ...]) -> Matrix:
    """A frame whose z is the unit vector ``w``: the identity turned by the smallest rotation."""
    c = w[2]
    if c > 1.0 - 1e-15:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    k = 1.0 / (1.0 + c)
    u, v = -w[1], w[0]  # s = ez × w
    return (
        (c + k * u * u, k * u * v, v),
        (k * u * v, c + k * v * v, -u),
        (-v, u, c),
    )


def urdf_tree(
    head: Head,
    machine: Machine | None = None,
    z_up: bool = True,
    joints: JointGeometry | None = None,
) -> etree._Element:
    """The URDF of ``head`` on ``machine`` (default :class:`Machine`) as an lxml element tree
    (root ``<robot>``); rooted at ``world`` with z up, or at ``static_platform`` in the head
    frame when ``z_up`` is false. With ``joints`` (the head as built,
    :mod:`powerhead.robot.as_built`), every joint sits where they put it: R_i at B_i about n_i,
    A_i and the tool point P and spindle axis in the platform frame; the prismatic joints' values
    are then the leg lengths q_i (readings plus offsets), and a ``<joints>`` element keeps the
    geometry."""
    machine = machine or Machine()
    place = _placements(head) if joints is None else _as_built_placements(head, joints)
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
    for i in (1, 2, 3):
        cyl = etree.SubElement(robot, "link", name=cylinder_link(i))
        _add_body(cyl, bodies.leg_cylinder(head), density, "cylinder")
        _joint(
            robot,
            revolute_joint(i),
            "revolute",
            BASE_LINK,
            cylinder_link(i),
            xyz=place.mount_xyz[i - 1],
            rpy=place.mount_rpy[i - 1],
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
        xyz=place.platform_xyz,
        rpy=place.platform_rpy,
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
        robot,
        "spindle_joint",
        "fixed",
        PLATFORM_LINK,
        SPINDLE_LINK,
        xyz=place.spindle_xyz,
        rpy=place.tool_rpy,
    )
    _frame_link(robot, TOOL_LINK)
    _joint(
        robot,
        "tool_joint",
        "fixed",
        PLATFORM_LINK,
        TOOL_LINK,
        xyz=place.tool_xyz,
        rpy=place.tool_rpy,
    )

    for i in (2, 3):
        loop = etree.SubElement(robot, "loop_joint", name=f"S{i}", type="spherical")
        etree.SubElement(loop, "link1", link=rod_link(i), xyz="0 0 0", rpy="0 0 0")
        etree.SubElement(
            loop, "link2", link=anchor_link(i), xyz=place.anchor_xyz[i - 1], rpy="0 0 0"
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
    if joints is not None:
        # The drawing the joints were built to (its a, b, e, l): the reader needs it, since
        # the joints' origins no longer give it.
        built = etree.SubElement(
            extra, "joints", a=_num(head.a), b=_num(head.b), e=_num(head.e), l=_num(head.l)
        )
        for k in range(3):
            etree.SubElement(
                built,
                "leg",
                index=str(k + 1),
                static_B=_vec(*joints.static_B[k]),
                static_n=_vec(*joints.static_n[k]),
                platform_A=_vec(*joints.platform_A[k]),
                leg_offset=_num(joints.leg_offset[k]),
            )
        etree.SubElement(
            built, "tool", platform_P=_vec(*joints.platform_P), platform_w=_vec(*joints.platform_w)
        )
    home = etree.SubElement(extra, "home")
    for name, value in home_joint_values(head).items():
        etree.SubElement(home, "joint", name=name, value=_num(value))
    mujoco = etree.SubElement(robot, "mujoco")
    etree.SubElement(mujoco, "compiler", fusestatic="false", discardvisual="false")
    return robot


@dataclass(frozen=True)
class _Placements:
    """The joint origins (URDF ``xyz``/``rpy`` text) that the geometry sets."""

    mount_xyz: tuple[str, str, str]
    mount_rpy: tuple[str, str, str]
    anchor_xyz: tuple[str, str, str]
    platform_xyz: str
    platform_rpy: str
    spindle_xyz: str
    tool_xyz: str
    tool_rpy: str


def _placements(head: Head) -> _Placements:
    """The drawing's: R_i at b·r_i turned by φ_i, A_i at (a, 0, 0) in anchor i."""
    mounts = [_vec(head.b * math.cos(p), head.b * math.sin(p), 0.0) for p in head.phi]
    turns = [_vec(0.0, 0.0, p) for p in head.phi]
    anchor = _vec(head.a, 0.0, 0.0)
    return _Placements(
        mount_xyz=(mounts[0], mounts[1], mounts[2]),
        mount_rpy=(turns[0], turns[1], turns[2]),
        anchor_xyz=(anchor, anchor, anchor),
        platform_xyz=_vec(-head.a, 0.0, 0.0),
        platform_rpy=_vec(0.0, 0.0, -head.phi[0]),
        spindle_xyz=_vec(0.0, 0.0, -head.l),
        tool_xyz=_vec(0.0, 0.0, head.e),
        tool_rpy="0 0 0",
    )


def _turn_z(angle: float, x: tuple[float, ...]) -> tuple[float, float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return (c * x[0] - s * x[1], s * x[0] + c * x[1], x[2])


def _as_built_placements(head: Head, joints: JointGeometry) -> _Placements:
    """The as-built head's: R_i at B_i in :func:`revolute_frame` of n_i, A_i in anchor i (the
    platform turned by φ_i), the spindle's back end S = P − (e + l)·w and the tool at P, both
    with z along w."""
    mounts = tuple(_vec(*b) for b in joints.static_B)
    turns = tuple(_vec(*rpy_of(revolute_frame(n))) for n in joints.static_n)
    anchors = tuple(
        _vec(*_turn_z(-phi, a)) for phi, a in zip(head.phi, joints.platform_A, strict=True)
    )
    # The S_1 chain ends in a frame at A_1 turned by φ_1 in the platform; the platform's origin
    # in it is −Rz(−φ_1)·A_1.
    back = _turn_z(-head.phi[0], joints.platform_A[0])
    p, w = joints.platform_P, joints.platform_w
    length = head.e + head.l
    return _Placements(
        mount_xyz=mounts,  # type: ignore[arg-type]
        mount_rpy=turns,  # type: ignore[arg-type]
        anchor_xyz=anchors,  # type: ignore[arg-type]
        platform_xyz=_vec(-back[0], -back[1], -back[2]),
        platform_rpy=_vec(0.0, 0.0, -head.phi[0]),
        spindle_xyz=_vec(*(pk - length * wk for pk, wk in zip(p, w, strict=True))),
        tool_xyz=_vec(*p),
        tool_rpy=_vec(*rpy_of(axis_frame(w))),
    )


def urdf_string(
    head: Head,
    machine: Machine | None = None,
    z_up: bool = True,
    joints: JointGeometry | None = None,
) -> str:
    """The URDF of ``head`` as text (UTF-8 XML with declaration); see :func:`urdf_tree`."""
    return xml_text(urdf_tree(head, machine, z_up, joints))


def write_urdf(
    head: Head,
    path: str | Path,
    machine: Machine | None = None,
    z_up: bool = True,
    joints: JointGeometry | None = None,
) -> None:
    """Write the URDF of ``head`` to ``path`` atomically; see :func:`urdf_tree`."""
    write_bytes_atomic(Path(path), urdf_string(head, machine, z_up, joints).encode("utf-8"))
