"""Reading a powerhead URDF back: its loop joints, and the head description it was made from.

The parser is the writer's pair (:mod:`powerhead.robot.urdf_writer`): every number the writer
puts in is read from the same element, so ``head_from_urdf(write_urdf(h)) == h`` exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from powerhead.exceptions import HeadDescriptionError, UrdfError
from powerhead.numbers import parse_float
from powerhead.robot import urdf_writer as w
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import PAPER_PHI, CollisionSizes, Head, Limits

#: Loop joint types the reference model can close.
LOOP_TYPES = ("spherical", "fixed")


@dataclass(frozen=True)
class LoopJoint:
    """A robot-level ``<loop_joint>``: a cut joint between two links of the spanning tree.

    Attributes:
        name: joint name.
        kind: "spherical" (3-D point anchor) or "fixed" (6-D weld).
        link1, link2: the two links.
        xyz1, rpy1, xyz2, rpy2: the anchor frame in each link's frame (m, rad).
    """

    name: str
    kind: str
    link1: str
    xyz1: tuple[float, float, float]
    rpy1: tuple[float, float, float]
    link2: str
    xyz2: tuple[float, float, float]
    rpy2: tuple[float, float, float]


def _parse(path: str | Path) -> etree._Element:
    path = Path(path)
    try:
        tree = etree.parse(str(path))
    except OSError as exc:
        raise UrdfError(f"URDF {path}: cannot be read ({exc})") from exc
    except etree.XMLSyntaxError as exc:
        raise UrdfError(f"URDF {path}: not well-formed XML ({exc})") from exc
    root = tree.getroot()
    if root.tag != "robot":
        raise UrdfError(f"URDF {path}: the root element is <{root.tag}>, expected <robot>")
    _check_numbers(root, path)
    return root


#: The numeric attributes of URDF elements (each a list of decimal numbers), by element.
_NUMERIC = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
    "box": ("size",),
    "mesh": ("scale",),
}


def _check_numbers(root: etree._Element, path: Path) -> None:
    """UrdfError naming the element and attribute of the first number that is not a finite
    decimal number (before any parser that would stop on it with a traceback)."""
    for tag, keys in _NUMERIC.items():
        for el in root.iter(tag):
            for key in keys:
                text = el.get(key)
                if text is None:
                    continue
                for part in text.split() or [""]:
                    try:
                        parse_float(part)
                    except ValueError as exc:
                        owner = next(
                            (e.get("name") for e in el.iterancestors() if e.get("name")), ""
                        )
                        raise UrdfError(f"URDF {path}: <{tag} {key}> in {owner!r}: {exc}") from None


def _triple(text: str | None, where: str) -> tuple[float, float, float]:
    if text is None:
        return (0.0, 0.0, 0.0)
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise UrdfError(f"{where} = {text!r}: must be three numbers") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{where} = {text!r}: must be three finite numbers")
    return values


def read_loop_joints(path: str | Path, root: etree._Element | None = None) -> list[LoopJoint]:
    """The ``<loop_joint>`` elements of a URDF, checked against its links.

    Raises:
        UrdfError: no loop joint; a loop joint naming an unknown link; a type other than
            spherical or fixed; a malformed anchor.
    """
    root = _parse(path) if root is None else root
    links = {el.get("name") for el in root.findall("link")}
    loops: list[LoopJoint] = []
    for el in root.findall("loop_joint"):
        name = el.get("name") or "<unnamed>"
        kind = el.get("type")
        if kind not in LOOP_TYPES:
            raise UrdfError(
                f"loop joint {name}: type {kind!r} is not supported (use one of {LOOP_TYPES})"
            )
        ends = []
        for tag in ("link1", "link2"):
            end = el.find(tag)
            if end is None or end.get("link") is None:
                raise UrdfError(f"loop joint {name}: missing <{tag} link=...>")
            link = end.get("link")
            if link not in links:
                raise UrdfError(f"loop joint {name}: {tag} names unknown link {link!r}")
            ends.append(
                (
                    link,
                    _triple(end.get("xyz"), f"loop joint {name} {tag} xyz"),
                    _triple(end.get("rpy"), f"loop joint {name} {tag} rpy"),
                )
            )
        (l1, x1, r1), (l2, x2, r2) = ends
        loops.append(LoopJoint(name, kind, str(l1), x1, r1, str(l2), x2, r2))
    if not loops:
        raise UrdfError(
            f"URDF {path}: has no <loop_joint>; a closed-loop head needs its cut spherical joints"
        )
    return loops


def _find(root: etree._Element, tag: str, name: str) -> etree._Element:
    el = root.find(f"{tag}[@name='{name}']")
    if el is None:
        raise UrdfError(f"URDF: missing <{tag} name={name!r}> of a powerhead head")
    return el


def _attr(el: etree._Element | None, key: str, where: str) -> float:
    if el is None or el.get(key) is None:
        raise UrdfError(f"URDF: missing {where} {key}")
    try:
        value = float(el.get(key))
    except ValueError:
        raise UrdfError(f"URDF: {where} {key} = {el.get(key)!r} is not a number") from None
    return value


def _origin(joint: etree._Element, which: str) -> tuple[float, float, float]:
    origin = joint.find("origin")
    return _triple(
        None if origin is None else origin.get(which), f"joint {joint.get('name')} {which}"
    )


def _cylinder(root: etree._Element, link_name: str) -> tuple[float, float]:
    link = _find(root, "link", link_name)
    cyl = link.find("collision/geometry/cylinder")
    if cyl is None:
        raise UrdfError(f"URDF: link {link_name} has no collision cylinder")
    where = f"link {link_name} cylinder"
    return _attr(cyl, "radius", where), _attr(cyl, "length", where)


def _same(values: list[float], what: str) -> float:
    if any(v != values[0] for v in values):
        raise UrdfError(
            f"URDF: {what} differs between legs ({values}); powerhead heads are symmetric"
        )
    return values[0]


def head_frame_xml(text: str) -> str:
    """A powerhead URDF's text rooted at ``static_platform`` (the head frame): a ``world``
    root and its fixed ``world_joint`` are dropped, so frames read in the head frame."""
    root = etree.fromstring(text.encode("utf-8"))
    joint = root.find(f"joint[@name='{w.WORLD_JOINT}']")
    if joint is None:
        return text
    child = joint.find("child")
    parent = joint.find("parent")
    if (
        joint.get("type") != "fixed"
        or child is None
        or child.get("link") != w.BASE_LINK
        or parent is None
    ):
        raise UrdfError(f"URDF: joint {w.WORLD_JOINT!r} must be a fixed joint to {w.BASE_LINK!r}")
    root_link = root.find(f"link[@name='{parent.get('link')}']")
    if root_link is not None:
        root.remove(root_link)
    root.remove(joint)
    data: bytes = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    return data.decode("utf-8")


def head_from_urdf(path: str | Path) -> Head:
    """Recover the head description a powerhead URDF was generated from, exactly.

    Raises:
        UrdfError: the file is not a powerhead head (missing joints, links or loop joints,
            unsupported loop types) or its loops cannot close.
    """
    root = _parse(path)
    if root.find("powerhead/joints") is not None:
        raise UrdfError(
            f"URDF {path}: it describes a head as built (a <powerhead><joints> element): read "
            "it with as_built_from_urdf"
        )
    return _head_of(root, path)


def as_built_from_urdf(path: str | Path) -> AsBuiltHead:
    """The head as built a powerhead URDF was generated from (``write_urdf(..., joints=)``),
    exactly; a drawing's URDF gives its drawing's joints."""
    from powerhead.robot.as_built import JointGeometry, as_built

    root = _parse(path)
    built = root.find("powerhead/joints")
    if built is None:
        return as_built(_head_of(root, path))
    drawing = {k: _attr(built, k, "powerhead joints") for k in ("a", "b", "e", "l")}
    legs = sorted(built.findall("leg"), key=lambda leg: leg.get("index") or "")
    if [leg.get("index") for leg in legs] != ["1", "2", "3"]:
        raise UrdfError(f"URDF {path}: <powerhead><joints> needs legs 1, 2 and 3")
    tool = built.find("tool")
    if tool is None:
        raise UrdfError(f"URDF {path}: <powerhead><joints> has no <tool>")

    def vec(el: etree._Element, key: str) -> tuple[float, float, float]:
        text = el.get(key)
        parts = [] if text is None else text.split()
        if len(parts) != 3:
            raise UrdfError(f"URDF {path}: <powerhead><joints> {key} must be three numbers")
        try:
            x, y, z = (parse_float(v) for v in parts)
        except ValueError as exc:
            raise UrdfError(f"URDF {path}: <powerhead><joints> {key}: {exc}") from None
        return (x, y, z)

    try:
        joints = JointGeometry(
            static_B=tuple(vec(leg, "static_B") for leg in legs),  # type: ignore[arg-type]
            static_n=tuple(vec(leg, "static_n") for leg in legs),  # type: ignore[arg-type]
            platform_A=tuple(vec(leg, "platform_A") for leg in legs),  # type: ignore[arg-type]
            leg_offset=tuple(_attr(leg, "leg_offset", "joints leg") for leg in legs),  # type: ignore[arg-type]
            platform_P=vec(tool, "platform_P"),
            platform_w=vec(tool, "platform_w"),
        )
        return AsBuiltHead(_head_of(root, path, drawing), joints)
    except HeadDescriptionError as exc:
        raise UrdfError(f"URDF {path}: {exc}") from exc


def _head_of(
    root: etree._Element, path: str | Path, drawing: dict[str, float] | None = None
) -> Head:
    """The head of a parsed powerhead URDF; its a, b, e, l from ``drawing`` when given (a head
    as built), else from the joints' origins."""
    loops = read_loop_joints(path, root)
    for loop in loops:
        if loop.kind != "spherical":
            raise UrdfError(
                f"loop joint {loop.name}: type {loop.kind!r}, but a 3-RPS head's cut joints "
                "S2 and S3 are spherical"
            )
    by_name = {loop.name: loop for loop in loops}
    if sorted(by_name) != ["S2", "S3"]:
        raise UrdfError(f"URDF: expected loop joints S2 and S3, found {sorted(by_name)}")
    for i in (2, 3):
        loop = by_name[f"S{i}"]
        ends = (w.rod_link(i), w.anchor_link(i))
        if (loop.link1, loop.link2) != ends:
            raise UrdfError(
                f"loop joint S{i} joins {loop.link1} and {loop.link2}: it cannot close leg {i} "
                f"(a 3-RPS head's cut joint S{i} joins {ends[0]} and {ends[1]})"
            )

    mounts = [_find(root, "joint", w.revolute_joint(i)) for i in (1, 2, 3)]
    for joint in mounts:
        parent = joint.find("parent")
        if parent is None or parent.get("link") != w.BASE_LINK:
            raise UrdfError(
                f"URDF: joint {joint.get('name')} must hang from {w.BASE_LINK!r} "
                f"(a powerhead URDF of format {w.FORMAT_VERSION})"
            )
    if drawing is not None:
        a, b, e, l_back = drawing["a"], drawing["b"], drawing["e"], drawing["l"]
        phi: tuple[float, ...] = PAPER_PHI
    else:
        b = _same([math.hypot(*_origin(j, "xyz")[:2]) for j in mounts], "b")
        a_values = [by_name[f"S{i}"].xyz2[0] for i in (2, 3)]
        a_values.append(-_origin(_find(root, "joint", "platform_joint"), "xyz")[0])
        a = _same(a_values, "a")
        e = _origin(_find(root, "joint", "tool_joint"), "xyz")[2]
        l_back = -_origin(_find(root, "joint", "spindle_joint"), "xyz")[2]
        phi = tuple(_origin(j, "rpy")[2] for j in mounts)
        if all(abs(p - q) < 1e-9 for p, q in zip(phi, PAPER_PHI, strict=True)):
            phi = PAPER_PHI

    def limit(joint: str, key: str) -> float:
        return _attr(_find(root, "joint", joint).find("limit"), key, f"joint {joint} limit")

    theta_lo = _same([limit(w.revolute_joint(i), "lower") for i in (1, 2, 3)], "R lower limit")
    theta_hi = _same([limit(w.revolute_joint(i), "upper") for i in (1, 2, 3)], "R upper limit")
    q_lo = _same([limit(w.prismatic_joint(i), "lower") for i in (1, 2, 3)], "P lower limit")
    q_hi = _same([limit(w.prismatic_joint(i), "upper") for i in (1, 2, 3)], "P upper limit")
    version = root.find("powerhead")
    if version is None or version.get("version") != w.FORMAT_VERSION:
        found = None if version is None else version.get("version")
        raise UrdfError(
            f"URDF: <powerhead version={found!r}>: this powerhead reads format "
            f"{w.FORMAT_VERSION!r}; regenerate the file with `powerhead urdf`"
        )
    extra = root.find("powerhead/limits")
    if extra is None:
        raise UrdfError("URDF: missing <powerhead><limits .../></powerhead> (Table 1 rows)")
    density = _attr(root.find("powerhead/bodies"), "density", "powerhead bodies")
    spindle_r, _ = _cylinder(root, w.SPINDLE_LINK)
    cyl = [_cylinder(root, w.cylinder_link(i)) for i in (1, 2, 3)]
    rod = [_cylinder(root, w.rod_link(i)) for i in (1, 2, 3)]
    _, thickness = _cylinder(root, w.BASE_LINK)
    try:
        head = Head(
            a=a,
            b=b,
            e=e,
            l=l_back,
            phi=phi,  # type: ignore[arg-type]
            name=root.get("name") or "",
            limits=Limits(
                q_min=q_lo,
                q_max=q_hi,
                theta_i_min=theta_lo,
                theta_i_max=theta_hi,
                alpha_max=_attr(extra, "alpha_max", "powerhead limits"),
                beta_max=_attr(extra, "beta_max", "powerhead limits"),
                delta_min=_attr(extra, "delta_min", "powerhead limits"),
                z_tool_max=_attr(extra, "z_tool_max", "powerhead limits"),
            ),
            collision=CollisionSizes(
                spindle_radius=spindle_r,
                leg_rod_radius=_same([r for r, _ in rod], "rod radius"),
                leg_cylinder_radius=_same([r for r, _ in cyl], "cylinder radius"),
                leg_cylinder_length=_same([x for _, x in cyl], "cylinder length"),
                leg_rod_length=_same([x for _, x in rod], "rod length"),
                platform_thickness=thickness,
                density=density,
            ),
        )
    except HeadDescriptionError as exc:
        raise UrdfError(f"URDF {path}: {exc}") from exc
    return head
