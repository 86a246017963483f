"""Generation of the closed-loop URDF of a head.

The URDF is a spanning tree rooted at ``static_platform``. Each leg i has a fixed mount at
the base centre turned by φ_i about z, then

- ``R{i}``: revolute about the tangent axis (local y) at B_i = mount · (b, 0, 0); its value is
  θ_i (positive outward), limited to Table 1's range;
- ``P{i}``: prismatic along the leg (local z), from q_min to q_max; the ``leg{i}_rod`` frame
  sits at A_i.

Leg 1 continues through S_1 = three revolute joints ``S1_y``, ``S1_x``, ``S1_z`` (axes y, x, z of
the rod frame; the middle angle is the tilt towards the tangent, far from ±90° in the
workspace) to the ``moving_platform`` at O'. The platform carries the ``spindle`` (frame at its
back end S = O' − l·w, body from S to P) and the ``tool`` frame at P = O' + e·w, and one
``platform_anchor{i}`` frame per leg turned by φ_i, with A_i at (a, 0, 0) in it.

The cut spherical joints S_2 and S_3 are robot-level loop joints in the syntax of Isaac Sim's
URDF importer (yourdfpy and Pinocchio skip them while loading)::

    <loop_joint name="S2" type="spherical">
      <link1 link="leg2_rod" xyz="0 0 0" rpy="0 0 0"/>
      <link2 link="platform_anchor2" xyz="a 0 0" rpy="0 0 0"/>
    </loop_joint>

Table 1 rows with no URDF element (α_max, β_max, δ_min, z_tool_max) are kept in a robot-level
``<powerhead>`` element, so :func:`~powerhead.robot.urdf_reader.head_from_urdf` recovers the
head exactly. Every number is written with ``repr`` and reads back bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path

from lxml import etree

from powerhead._atomic import write_bytes_atomic
from powerhead.robot.head import Head

#: Names shared by the writer, the reader and the reference model.
BASE_LINK = "static_platform"
PLATFORM_LINK = "moving_platform"
SPINDLE_LINK = "spindle"
TOOL_LINK = "tool"
S1_JOINTS = ("S1_y", "S1_x", "S1_z")
S1_AXES = ("0 1 0", "1 0 0", "0 0 1")
FORMAT_VERSION = "1"


def revolute_joint(i: int) -> str:
    """Name of leg i's revolute joint (i = 1, 2, 3)."""
    return f"R{i}"


def prismatic_joint(i: int) -> str:
    """Name of leg i's prismatic joint."""
    return f"P{i}"


def mount_link(i: int) -> str:
    """Fixed frame at the base centre turned by φ_i."""
    return f"leg{i}_mount"


def cylinder_link(i: int) -> str:
    """Leg i's cylinder body, frame at B_i, z along the leg."""
    return f"leg{i}_cylinder"


def rod_link(i: int) -> str:
    """Leg i's rod body, frame at A_i, z along the leg."""
    return f"leg{i}_rod"


def anchor_link(i: int) -> str:
    """Platform frame turned by φ_i, holding A_i at (a, 0, 0)."""
    return f"platform_anchor{i}"


def _num(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _material(name: str, rgba: str) -> etree._Element:
    mat = etree.Element("material", name=name)
    etree.SubElement(mat, "color", rgba=rgba)
    return mat


def _add_cylinder(
    link: etree._Element, radius: float, length: float, z_center: float, material: str
) -> None:
    """Visual and collision cylinder along the link's z, centred at z_center."""
    for tag in ("visual", "collision"):
        el = etree.SubElement(link, tag)
        etree.SubElement(el, "origin", xyz=_vec(0.0, 0.0, z_center), rpy="0 0 0")
        geo = etree.SubElement(el, "geometry")
        etree.SubElement(geo, "cylinder", radius=_num(radius), length=_num(length))
        if tag == "visual":
            etree.SubElement(el, "material", name=material)


def _add_inertial(link: etree._Element, mass: float = 1e-3) -> None:
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=_num(mass))
    etree.SubElement(
        inertial, "inertia", ixx="1e-06", ixy="0", ixz="0", iyy="1e-06", iyz="0", izz="1e-06"
    )


def _link(robot: etree._Element, name: str) -> etree._Element:
    link = etree.SubElement(robot, "link", name=name)
    _add_inertial(link)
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
    limits: tuple[float, float] | None = None,
) -> etree._Element:
    joint = etree.SubElement(robot, "joint", name=name, type=kind)
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    etree.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    if axis is not None:
        etree.SubElement(joint, "axis", xyz=axis)
    if limits is not None:
        etree.SubElement(
            joint,
            "limit",
            lower=_num(limits[0]),
            upper=_num(limits[1]),
            effort="1000.0",
            velocity="1.0",
        )
    return joint


def urdf_tree(head: Head) -> etree._Element:
    """The URDF of ``head`` as an lxml element tree (root ``<robot>``)."""
    lim = head.limits
    col = head.collision
    robot = etree.Element("robot", name=head.name)
    robot.append(
        etree.Comment(" powerhead closed-loop URDF of a 1T2R (3-RPS) head: see urdf/README.md ")
    )
    for name, rgba in (
        ("frame", "0.55 0.57 0.60 1"),
        ("cylinder", "0.25 0.45 0.75 1"),
        ("rod", "0.80 0.82 0.85 1"),
        ("platform", "0.70 0.55 0.30 1"),
        ("spindle", "0.30 0.30 0.32 1"),
    ):
        robot.append(_material(name, rgba))

    base = _link(robot, BASE_LINK)
    _add_cylinder(
        base,
        head.b + col.leg_cylinder_radius,
        col.platform_thickness,
        -0.5 * col.platform_thickness,
        "frame",
    )

    for i, phi in enumerate(head.phi, start=1):
        _link(robot, mount_link(i))
        _joint(
            robot,
            f"{mount_link(i)}_joint",
            "fixed",
            BASE_LINK,
            mount_link(i),
            rpy=_vec(0.0, 0.0, phi),
        )
        cyl = _link(robot, cylinder_link(i))
        _add_cylinder(
            cyl,
            col.leg_cylinder_radius,
            col.leg_cylinder_length,
            0.5 * col.leg_cylinder_length,
            "cylinder",
        )
        _joint(
            robot,
            revolute_joint(i),
            "revolute",
            mount_link(i),
            cylinder_link(i),
            xyz=_vec(head.b, 0.0, 0.0),
            axis="0 1 0",
            limits=(lim.theta_i_min, lim.theta_i_max),
        )
        rod = _link(robot, rod_link(i))
        _add_cylinder(rod, col.leg_rod_radius, col.leg_rod_length, -0.5 * col.leg_rod_length, "rod")
        _joint(
            robot,
            prismatic_joint(i),
            "prismatic",
            cylinder_link(i),
            rod_link(i),
            axis="0 0 1",
            limits=(lim.q_min, lim.q_max),
        )

    parent = rod_link(1)
    for j, (name, axis) in enumerate(zip(S1_JOINTS, S1_AXES, strict=True)):
        child = f"leg1_{name.lower()}_link"
        _link(robot, child)
        bound = math.pi / 2.0 if j == 1 else math.pi
        _joint(robot, name, "revolute", parent, child, axis=axis, limits=(-bound, bound))
        parent = child

    plat = _link(robot, PLATFORM_LINK)
    _add_cylinder(plat, head.a + col.leg_rod_radius, col.platform_thickness, 0.0, "platform")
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
        _link(robot, anchor_link(i))
        _joint(
            robot,
            f"{anchor_link(i)}_joint",
            "fixed",
            PLATFORM_LINK,
            anchor_link(i),
            rpy=_vec(0.0, 0.0, phi),
        )

    spindle = _link(robot, SPINDLE_LINK)
    _add_cylinder(spindle, col.spindle_radius, head.e + head.l, 0.5 * (head.e + head.l), "spindle")
    _joint(
        robot, "spindle_joint", "fixed", PLATFORM_LINK, SPINDLE_LINK, xyz=_vec(0.0, 0.0, -head.l)
    )
    _link(robot, TOOL_LINK)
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
    return robot


def urdf_string(head: Head) -> str:
    """The URDF of ``head`` as text (UTF-8 XML with declaration)."""
    data: bytes = etree.tostring(
        urdf_tree(head), pretty_print=True, xml_declaration=True, encoding="UTF-8"
    )
    return data.decode("utf-8")


def write_urdf(head: Head, path: str | Path) -> None:
    """Write the URDF of ``head`` to ``path`` atomically."""
    write_bytes_atomic(Path(path), urdf_string(head).encode("utf-8"))
