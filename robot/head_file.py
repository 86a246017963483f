"""TOML reading and writing of a :class:`~powerhead.robot.head.Head`.

The file has a top-level ``name`` and three tables, every key required but
``collision.density``::

    name = "paper"
    [geometry]      # a, b, e, l in m; phi_deg = [-90.0, 30.0, 150.0]
    [limits]        # q_min, q_max, delta_min, z_tool_max in m; *_deg angles in degrees
    [collision]     # radii and lengths in m; optional density in kg/m³
    [machine]       # optional: the 5-axis machine around the head (table, leg speeds, rapids)
    [joints]        # optional: the head as built (powerhead calibrate writes it)

A file with a ``[joints]`` table describes a head as built (:mod:`powerhead.robot.as_built`):
:func:`load_as_built` reads it, and :func:`load`, whose callers work on the drawing's closed
forms, refuses it rather than drop the joints.

An angle may be given as ``<key>_deg`` or ``<key>_rad`` (never both). The writer uses degrees
whenever they convert back to the same radians bit for bit, so ``loads(dumps(head)) == head``.
Reading validates the whole file before it makes a Head: an error names the key and the range.
"""

from __future__ import annotations

import json
import math
import stat
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from powerhead._atomic import write_text_atomic
from powerhead.exceptions import HeadDescriptionError, shown
from powerhead.numbers import finite_value
from powerhead.robot.as_built import AsBuiltHead, JointGeometry
from powerhead.robot.head import PAPER_PHI, CollisionSizes, Head, Limits
from powerhead.robot.machine import Machine

#: The largest head file read, bytes.
MAX_HEAD_BYTES = 2**20
_GEOMETRY_LENGTHS = ("a", "b", "e", "l")
_LIMIT_ANGLES = ("theta_i_min", "theta_i_max", "alpha_max", "beta_max")
_LIMIT_LENGTHS = ("q_min", "q_max", "delta_min", "z_tool_max")


def _number(key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HeadDescriptionError(key, value, "must be a number")
    out = finite_value(value)
    if out is None:
        raise HeadDescriptionError(key, shown(value), "must be a finite number")
    return out


def _take_table(doc: dict[str, Any], name: str) -> dict[str, Any]:
    if name not in doc:
        raise HeadDescriptionError(name, None, f"missing table [{name}]")
    table = doc.pop(name)
    if not isinstance(table, dict):
        raise HeadDescriptionError(name, table, f"must be a table [{name}]")
    return dict(table)


def _take_length(table: dict[str, Any], section: str, key: str) -> float:
    if key not in table:
        raise HeadDescriptionError(f"{section}.{key}", None, "missing key (a length in m)")
    return _number(f"{section}.{key}", table.pop(key))


def _take_angle(table: dict[str, Any], section: str, key: str) -> float:
    deg, rad = f"{key}_deg", f"{key}_rad"
    if deg in table and rad in table:
        raise HeadDescriptionError(f"{section}.{key}", None, f"give {deg} or {rad}, not both")
    if deg in table:
        return math.radians(_number(f"{section}.{deg}", table.pop(deg)))
    if rad in table:
        return _number(f"{section}.{rad}", table.pop(rad))
    raise HeadDescriptionError(f"{section}.{deg}", None, "missing key (an angle in degrees)")


def _reject_unknown(table: dict[str, Any], section: str) -> None:
    if table:
        key = sorted(table)[0]
        raise HeadDescriptionError(
            f"{section}.{key}" if section else key, table[key], "unknown key"
        )


def head_from_mapping(doc: dict[str, Any], joints: bool = False) -> Head:
    """Build a Head from a parsed TOML document; raises HeadDescriptionError on any defect,
    and on a ``[joints]`` table unless ``joints`` (the caller reads it: a head as built)."""
    doc = dict(doc)
    if "joints" in doc and not joints:
        raise HeadDescriptionError(
            "joints",
            None,
            "a head as built (a [joints] table) is read by load_as_built; the drawing's head has "
            "no [joints]",
        )
    name = doc.pop("name", None)
    if name is None:
        raise HeadDescriptionError("name", None, "missing key (a label such as 'paper')")
    geometry = _take_table(doc, "geometry")
    limits_t = _take_table(doc, "limits")
    collision_t = _take_table(doc, "collision")
    doc.pop("machine", None)  # the machine around the head: see machine_from_mapping
    doc.pop("joints", None)  # the head as built: see joints_from_mapping
    _reject_unknown(doc, "")

    lengths = {k: _take_length(geometry, "geometry", k) for k in _GEOMETRY_LENGTHS}
    if "phi_deg" not in geometry:
        raise HeadDescriptionError("geometry.phi_deg", None, "missing key ([-90.0, 30.0, 150.0])")
    phi_raw = geometry.pop("phi_deg")
    if not isinstance(phi_raw, list) or len(phi_raw) != 3:
        raise HeadDescriptionError("geometry.phi_deg", phi_raw, "must be a list of three angles")
    phi = tuple(math.radians(_number("geometry.phi_deg", p)) for p in phi_raw)
    # Only the paper's arrangement is supported; snap to it bit for bit when it is the one meant.
    if all(abs(p - q) < 1e-9 for p, q in zip(phi, PAPER_PHI, strict=True)):
        phi = PAPER_PHI
    _reject_unknown(geometry, "geometry")

    limit_values: dict[str, float] = {}
    for key in _LIMIT_LENGTHS:
        limit_values[key] = _take_length(limits_t, "limits", key)
    for key in _LIMIT_ANGLES:
        limit_values[key] = _take_angle(limits_t, "limits", key)
    _reject_unknown(limits_t, "limits")

    collision_values = {
        f.name: _take_length(collision_t, "collision", f.name)
        for f in fields(CollisionSizes)
        if f.name != "density"
    }
    if "density" in collision_t:  # optional, kg/m³ (default steel)
        collision_values["density"] = _number("collision.density", collision_t.pop("density"))
    _reject_unknown(collision_t, "collision")

    return Head(
        name=name,
        phi=phi,  # type: ignore[arg-type]
        limits=Limits(**limit_values),
        collision=CollisionSizes(**collision_values),
        **lengths,
    )


#: The keys of a ``[joints]`` table: three vectors per leg, one value per leg, two vectors.
JOINT_KEYS = ("static_B", "static_n", "platform_A", "leg_offset", "platform_P", "platform_w")


def joints_from_mapping(doc: dict[str, Any]) -> JointGeometry | None:
    """The optional ``[joints]`` table of a head file (every key required), or None."""
    if "joints" not in doc:
        return None
    table = _take_table(dict(doc), "joints")
    values: dict[str, Any] = {}
    for key in JOINT_KEYS:
        if key not in table:
            raise HeadDescriptionError(f"joints.{key}", None, "missing key")
        values[key] = _numbers(f"joints.{key}", table.pop(key))
    _reject_unknown(table, "joints")
    return JointGeometry(**values)


def _numbers(key: str, value: object) -> object:
    """A TOML list of numbers (or of lists of numbers) with every number checked."""
    if isinstance(value, list):
        return [_numbers(f"{key}[{i}]", v) for i, v in enumerate(value)]
    return _number(key, value)


def as_built_from_mapping(doc: dict[str, Any]) -> AsBuiltHead:
    """The head as built of a parsed head file: its joints, or the drawing's without them."""
    from powerhead.robot.as_built import as_built

    head = head_from_mapping(doc, joints=True)
    joints = joints_from_mapping(doc)
    return as_built(head) if joints is None else AsBuiltHead(head, joints)


def machine_from_mapping(doc: dict[str, Any]) -> Machine:
    """The optional ``[machine]`` table of a head file; every key is optional (see
    :class:`~powerhead.robot.machine.Machine` for the defaults, in m, m/s and m/s²)."""
    table = doc.get("machine", {})
    if not isinstance(table, dict):
        raise HeadDescriptionError("machine", table, "must be a table [machine]")
    table = dict(table)
    values = {
        f.name: _number(f"machine.{f.name}", table.pop(f.name))
        for f in fields(Machine)
        if f.name in table
    }
    _reject_unknown(table, "machine")
    return Machine(**values)


def load_machine(path: str | Path | None) -> Machine:
    """The machine of a head file (its ``[machine]`` table), or the defaults when ``path`` is
    None."""
    if path is None:
        return Machine()
    path = Path(path)
    doc = _read_document(path)
    try:
        head_from_mapping(doc, joints=True)  # the whole file must be a valid head description first
        return machine_from_mapping(doc)
    except HeadDescriptionError as exc:
        raise _in_file(path, exc) from exc


def loads(text: str) -> Head:
    """Parse a head description from TOML text (a head as built is refused, see
    :func:`loads_as_built`)."""
    return head_from_mapping(_parse_toml(text, "<toml>"))


def loads_as_built(text: str) -> AsBuiltHead:
    """Parse a head as built (or a drawing's head, as built to its drawing) from TOML text."""
    return as_built_from_mapping(_parse_toml(text, "<toml>"))


def _parse_toml(text: str, where: str) -> dict[str, Any]:
    """TOML text parsed; HeadDescriptionError when it is not TOML or nests too deep to read."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HeadDescriptionError("file", where, f"is not valid TOML ({exc})") from exc
    except RecursionError as exc:
        raise HeadDescriptionError("file", where, "nests arrays or tables too deeply") from exc


def _read_document(path: Path) -> dict[str, Any]:
    """The parsed TOML of a head file; HeadDescriptionError when it cannot be read or parsed
    (a FIFO or a device, which would block or never end, and a file over a MiB are refused
    before reading)."""
    try:
        st = path.stat()
    except OSError as exc:
        raise HeadDescriptionError("file", str(path), f"cannot be read ({exc.strerror})") from exc
    if not stat.S_ISREG(st.st_mode):
        raise HeadDescriptionError("file", str(path), "is not a regular file (a FIFO or device?)")
    if st.st_size > MAX_HEAD_BYTES:
        raise HeadDescriptionError(
            "file", str(path), f"is {st.st_size} bytes; a head file is at most {MAX_HEAD_BYTES}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise HeadDescriptionError("file", str(path), f"cannot be read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise HeadDescriptionError("file", str(path), "is not UTF-8 text") from exc
    return _parse_toml(text, str(path))


def _in_file(path: Path, exc: HeadDescriptionError) -> HeadDescriptionError:
    return HeadDescriptionError(exc.key, exc.value, f"{exc.requirement} (in {path})")


#: The commands that take a head as built (a head file with ``[joints]``).
AS_BUILT_COMMANDS = (
    "calibrate, head, ik, fk, check --method exact, export-check --method exact, "
    "export-linuxcnc, nc, evaluate, report, urdf, validate and workspace"
)


def load(path: str | Path) -> Head:
    """Read a head description from a TOML file; a head as built (``[joints]``) is refused:
    see :func:`load_as_built`."""
    path = Path(path)
    doc = _read_document(path)
    if "joints" in doc:
        raise HeadDescriptionError(
            "joints",
            None,
            f"{path} describes a head as built; this takes the drawing's head only (the head "
            f"as built is taken by {AS_BUILT_COMMANDS}): remove [joints] to use the drawing",
        )
    try:
        return head_from_mapping(doc)
    except HeadDescriptionError as exc:
        raise _in_file(path, exc) from exc


def load_as_built(path: str | Path) -> AsBuiltHead:
    """Read a head as built from a TOML file (a file without ``[joints]`` is its drawing)."""
    path = Path(path)
    doc = _read_document(path)
    try:
        return as_built_from_mapping(doc)
    except HeadDescriptionError as exc:
        raise _in_file(path, exc) from exc


def _angle_line(key: str, value: float) -> str:
    deg = math.degrees(value)
    for candidate in (round(deg, 9), deg):
        if math.radians(candidate) == value:
            return f"{key}_deg = {candidate!r}"
    return f"{key}_rad = {value!r}"


def _joint_lines(joints: JointGeometry) -> list[str]:
    def vec(v: tuple[float, ...]) -> str:
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    lines = [
        "[joints]  # the head as built: static frame (B, n) and platform frame (A, P, w), m;"
        " q_i = reading_i + leg_offset_i",
    ]
    for key in JOINT_KEYS:
        value = getattr(joints, key)
        if isinstance(value[0], tuple):
            lines.append(f"{key} = [" + ", ".join(vec(v) for v in value) + "]")
        else:
            lines.append(f"{key} = {vec(value)}")
    return [*lines, ""]


def dumps(head: Head, machine: Machine | None = None, joints: JointGeometry | None = None) -> str:
    """Render a head description (its machine, its joints as built) as TOML;
    ``loads(dumps(h)) == h`` exactly, and :func:`load_as_built` reads the joints back bit for
    bit."""
    lim = head.limits
    lines = [
        "# powerhead head description. Lengths in m, angles in degrees (or *_rad in radians).",
        f"name = {_toml_string(head.name)}",
        "",
        "[geometry]",
        *(f"{k} = {getattr(head, k)!r}" for k in _GEOMETRY_LENGTHS),
        "phi_deg = [" + ", ".join(repr(round(math.degrees(p), 9)) for p in head.phi) + "]",
        "",
        "[limits]",
        *(f"{k} = {getattr(lim, k)!r}" for k in _LIMIT_LENGTHS),
        *(_angle_line(k, getattr(lim, k)) for k in _LIMIT_ANGLES),
        "",
        "[collision]",
        *(f"{f.name} = {getattr(head.collision, f.name)!r}" for f in fields(CollisionSizes)),
        "",
    ]
    if machine is not None:
        lines += [
            "[machine]  # z_zero and the table's travel in m, leg speed m/s, acceleration m/s²,"
            " force N, rapid feed m/s",
            *(f"{f.name} = {getattr(machine, f.name)!r}" for f in fields(Machine)),
            "",
        ]
    if joints is not None:
        lines += _joint_lines(joints)
    return "\n".join(lines)


def _toml_string(text: str) -> str:
    # A JSON string (with \uXXXX escapes) is a valid TOML basic string.
    return json.dumps(text)


def save(
    head: Head,
    path: str | Path,
    machine: Machine | None = None,
    joints: JointGeometry | None = None,
) -> None:
    """Write a head description (its machine, its joints as built) to a TOML file, atomically."""
    write_text_atomic(Path(path), dumps(head, machine, joints))


#: The names the public API gives these (``powerhead.load_head`` and so on).
load_head = load
parse_head = loads
dump_head = dumps
save_head = save
