"""The Meshcat visual check: the head in a pose or along a path, coloured by its margins.

Scene (under ``/meshcat/powerhead``, whose transform turns the static frame so that the head
hangs from its base as on the machine):

- ``static_platform``, ``moving_platform``, ``spindle`` (S to P), ``tool`` (a sphere at P);
- ``leg{i}/cylinder`` and ``leg{i}/rod``, the bodies of the URDF, and the joint markers
  ``joint_B{i}`` (revolute) and ``joint_A{i}`` (spherical); each exists in three colours
  (``green``, ``amber``, ``red`` children) of which one is visible: green inside, amber within
  the guard's warning band of a limit, red outside. The leg takes the worst of its stroke,
  revolute, spherical and δ rows; B_i its revolute rows; A_i its spherical rows;
- ``label``: a panel naming the binding constraint and its margin;
- ``workspace``: the envelope of ``powerhead workspace`` (translucent), when given;
- ``tool_path``: the tool point's path, for replays and paths, which are animated.

Live mode serves on 127.0.0.1 only (:mod:`powerhead.app.browser.meshcat_server`) and always stops the server.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import meshcat
import meshcat.geometry as g
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from powerhead._atomic import write_text_atomic
from powerhead.app.browser.meshcat_server import LoopbackServer
from powerhead.app.browser.scene_animation import (
    Command,
    Poses,
    align_y,
    animation_command,
    body_transforms,
)
from powerhead.app.browser.static_scene import StaticScene
from powerhead.constraints.margins import MARGIN_NAMES, MARGIN_UNITS, constraint_margins
from powerhead.exceptions import InputError
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.robot import bodies
from powerhead.robot.head import Head
from powerhead.types import FloatArray

if TYPE_CHECKING:  # trimesh takes over a second to import; only an envelope needs it
    import trimesh

COLORS = {"green": 0x2CA02C, "amber": 0xFF9F1A, "red": 0xD62728}
ROOT = "powerhead"
#: The root's transform: the static frame's z (towards the tool) points down on screen.
ROOT_TRANSFORM = np.diag([1.0, -1.0, -1.0, 1.0])
#: What the colours mean, for the page's legend.
LEGEND = (
    ("#2ca02c", "inside: every margin beyond the warning band"),
    ("#ff9f1a", "warning: inside, within the band of a limit"),
    ("#d62728", "outside: a Table 1 limit is broken"),
    ("#3d7dd8", "reachable tool-point workspace (envelope)"),
    ("#8c8f94", "static platform; bronze: moving platform; dark: spindle"),
)


def root_transform(head: Head) -> FloatArray:
    """The root's placement: z down on screen, and the head's middle (half way from the base
    to the tool at mid-stroke) on the camera's orbit target, the world origin."""
    out = ROOT_TRANSFORM.copy()
    out[2, 3] = 0.5 * (0.5 * (head.limits.q_min + head.limits.q_max) + head.e)
    return out


@dataclass(frozen=True)
class PoseFrame:
    """What the scene shows for one pose (static frame, m)."""

    a_points: FloatArray  # (3, 3)
    b_points: FloatArray  # (3, 3)
    leg_axes: FloatArray  # (3, 3)
    center: FloatArray  # (3,)
    static_R_platform: FloatArray  # (3, 3)
    spindle_back: FloatArray  # (3,)
    tool: FloatArray  # (3,)
    leg_state: tuple[str, str, str]
    b_state: tuple[str, str, str]
    a_state: tuple[str, str, str]
    tool_state: str
    binding: str
    margin: float


def _state(
    values: Mapping[str, FloatArray], rows: list[str], k: int, bands: Mapping[str, float]
) -> str:
    """The colour of pose k by margin rows ``rows``: red when one is below 0 (or unknown),
    amber when one is within the warning band of its unit (m or rad), else green."""
    margins = [float(values[r][k]) for r in rows]
    if not all(m >= 0.0 for m in margins):
        return "red"
    near = any(m < bands[MARGIN_UNITS[r]] for r, m in zip(rows, margins, strict=True))
    return "amber" if near else "green"


def pose_frames(
    head: Head,
    z_platform: FloatArray,
    theta: FloatArray,
    psi: FloatArray,
    warn_band: float = 0.005,
    warn_band_angle: float = 0.005,
) -> list[PoseFrame]:
    """The scene content of N poses (m, rad), with their margin colours (warning bands in m
    for length margins and rad for angle margins)."""
    sol = inverse_kinematics(head, z_platform=z_platform, theta=theta, psi=psi)
    m = constraint_margins(head, sol.z_platform, sol.theta, sol.psi)
    values = m.as_dict()
    binding = m.binding()
    bands = {"m": warn_band, "rad": warn_band_angle}
    frames = []
    for k in range(sol.q.shape[0]):
        leg_state, b_state, a_state = [], [], []
        for i in (1, 2, 3):
            rows = [
                f"q{i}_min",
                f"q{i}_max",
                f"theta{i}_min",
                f"theta{i}_max",
                f"alpha{i}",
                f"beta{i}",
                f"delta{i}",
            ]
            leg_state.append(_state(values, rows, k, bands))
            b_state.append(_state(values, [f"theta{i}_min", f"theta{i}_max"], k, bands))
            a_state.append(_state(values, [f"alpha{i}", f"beta{i}"], k, bands))
        frames.append(
            PoseFrame(
                a_points=sol.a_points[k],
                b_points=sol.b_points[k],
                leg_axes=sol.leg_axes[k],
                center=sol.platform_center[k],
                static_R_platform=sol.static_R_platform[k],
                spindle_back=sol.platform_center[k] - head.l * sol.tool_axis[k],
                tool=sol.tool_point[k],
                leg_state=tuple(leg_state),  # type: ignore[arg-type]
                b_state=tuple(b_state),  # type: ignore[arg-type]
                a_state=tuple(a_state),  # type: ignore[arg-type]
                tool_state=_state(values, ["z_tool"], k, bands),
                binding=binding[k],
                margin=float(m.values[MARGIN_NAMES.index(binding[k]), k]),
            )
        )
    return frames


def _poses(frames: list[PoseFrame]) -> Poses:
    """The frames' body poses, stacked (static frame, m)."""
    return Poses(
        a_points=np.array([f.a_points for f in frames]),
        b_points=np.array([f.b_points for f in frames]),
        leg_axes=np.array([f.leg_axes for f in frames]),
        center=np.array([f.center for f in frames]),
        static_R_platform=np.array([f.static_R_platform for f in frames]),
        spindle_back=np.array([f.spindle_back for f in frames]),
        tool=np.array([f.tool for f in frames]),
    )


def _colored(vis: meshcat.Visualizer, geometry: g.Geometry, opacity: float = 1.0) -> None:
    for name, color in COLORS.items():
        vis[name].set_object(geometry, g.MeshLambertMaterial(color=color, opacity=opacity))


def _states(f: PoseFrame) -> dict[str, str]:
    out = {}
    for i in range(3):
        out[f"leg{i + 1}/cylinder"] = f.leg_state[i]
        out[f"leg{i + 1}/rod"] = f.leg_state[i]
        out[f"joint_B{i + 1}"] = f.b_state[i]
        out[f"joint_A{i + 1}"] = f.a_state[i]
    out["tool"] = f.tool_state
    return out


def _visible(frames: list[PoseFrame]) -> dict[str, list[bool]]:
    """Each coloured body's visibility over the frames, by its path under the scene root."""
    states = [_states(f) for f in frames]
    return {
        f"{path}/{name}": [st[path] == name for st in states]
        for path in states[0]
        for name in COLORS
    }


#: The in-scene label panel (width, height) in m, and the scale bar drawn on it, m.
LABEL_SIZE = (0.9, 0.26)
SCALE_BAR = 0.2


def _label_png(text: str) -> bytes:
    """The label panel's texture: the text, and under it a bar SCALE_BAR long at the panel's
    true size (the panel is LABEL_SIZE in the scene, so the bar is a ruler at its depth)."""
    width, height = LABEL_SIZE
    fig = Figure(figsize=(10 * width, 10 * height), dpi=120)  # Agg, without pyplot's import
    FigureCanvasAgg(fig)
    fig.text(0.5, 0.68, text, fontsize=34, ha="center", va="center", weight="bold")
    x0, x1, y = 0.06, 0.06 + SCALE_BAR / width, 0.24
    fig.add_artist(Line2D([x0, x1], [y, y], color="black", lw=5, transform=fig.transFigure))
    for x in (x0, x1):
        fig.add_artist(
            Line2D([x, x], [y - 0.08, y + 0.08], color="black", lw=3, transform=fig.transFigure)
        )
    fig.text(x1 + 0.03, y, f"{1e3 * SCALE_BAR:.0f} mm at this panel", fontsize=28, va="center")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor="white")
    return buf.getvalue()


#: The default camera, in meshcat's y-up camera frame, and where that puts it in the world.
CAMERA_POSITION = (1.1, 0.35, 1.25)


def label_transform(head: Head) -> FloatArray:
    """The label panel in the root's frame: upright in the world, above the base, its face
    turned towards the default camera (a yaw about the world's z)."""
    cx, _, cz = CAMERA_POSITION
    yaw = math.atan2(cx, cz)  # the camera's world position is (cx, −cz, cy)
    world = np.eye(4)
    world[:3, :3] = [[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0],
                     [0.0, 0.0, 1.0]]  # fmt: skip
    world[:3, 3] = [0.0, 0.0, 0.3]
    root = root_transform(head)
    world[:3, 3] += root[:3, 3]
    return np.linalg.inv(root) @ world


def build_scene(
    vis: meshcat.Visualizer,
    head: Head,
    frames: list[PoseFrame],
    envelope: trimesh.Trimesh | None = None,
    fps: int = 20,
) -> None:
    """Draw the head (first frame), the envelope and the path; animate when several frames."""
    root = vis[ROOT]
    root.delete()
    root.set_transform(root_transform(head))
    col = head.collision
    base = root["static_platform"]
    base.set_object(
        g.Cylinder(col.platform_thickness, head.b + col.leg_cylinder_radius),
        g.MeshLambertMaterial(color=0x8C8F94),
    )
    t = np.eye(4)
    t[:3, :3] = align_y(np.array([[0.0, 0.0, 1.0]]))[0]
    t[2, 3] = bodies.static_plate(head).z_center
    base.set_transform(t)
    root["moving_platform"].set_object(
        g.Cylinder(col.platform_thickness, head.a + col.leg_rod_radius),
        g.MeshLambertMaterial(color=0xB38C4D),
    )
    root["spindle"].set_object(
        g.Cylinder(head.e + head.l, col.spindle_radius), g.MeshLambertMaterial(color=0x4D4D52)
    )
    _colored(root["tool"], g.Sphere(0.015))
    for i in (1, 2, 3):
        _colored(
            root[f"leg{i}/cylinder"], g.Cylinder(col.leg_cylinder_length, col.leg_cylinder_radius)
        )
        _colored(root[f"leg{i}/rod"], g.Cylinder(col.leg_rod_length, col.leg_rod_radius))
        _colored(root[f"joint_B{i}"], g.Sphere(1.2 * col.leg_cylinder_radius))
        _colored(root[f"joint_A{i}"], g.Sphere(1.4 * col.leg_rod_radius))
    if envelope is not None:
        root["workspace"].set_object(
            g.TriangularMeshGeometry(np.asarray(envelope.vertices), np.asarray(envelope.faces)),
            g.MeshLambertMaterial(color=0x3D7DD8, opacity=0.22, transparent=True),
        )
    if len(frames) > 1:
        pts = np.array([f.tool for f in frames]).T.astype(np.float32)
        root["tool_path"].set_object(
            g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x111111))
        )
    transforms = body_transforms(head, _poses(frames))
    visible = _visible(frames)
    for path, tr in transforms.items():
        root[path].set_transform(tr[0])
    for path, flags in visible.items():
        root[path].set_property("visible", flags[0])
    text = label_text(frames)
    label = root["label"]
    label.set_object(
        g.Box([LABEL_SIZE[0], 0.002, LABEL_SIZE[1]]),
        g.MeshBasicMaterial(map=g.ImageTexture(image=g.PngImage(_label_png(text)))),
    )
    label.set_transform(label_transform(head))
    # Look at the head from the side and a little from above, close enough to fill the view.
    vis["/Cameras/default/rotated/<object>"].set_property("position", list(CAMERA_POSITION))
    if len(frames) > 1:
        command = animation_command(root.path, transforms, visible, fps)
        vis.window.send(Command(command))


def label_text(frames: list[PoseFrame]) -> str:
    """The binding constraint of the scene's worst pose and its margin, with units."""
    from powerhead.limits.checks.check import format_margin, margin_unit

    worst = min(frames, key=lambda f: f.margin)
    margin = format_margin(worst.margin, margin_unit(worst.binding))
    state = "OUTSIDE" if worst.margin < 0 else "inside"
    return f"{state}: binding {worst.binding}, margin {margin}"


def overlay_html(frames: list[PoseFrame]) -> str:
    """The page's legend and binding-constraint label, as HTML over the 3-D view."""
    import html

    rows = "".join(
        f'<div><span style="display:inline-block;width:12px;height:12px;background:{c};'
        f'margin-right:6px;border:1px solid #333"></span>{html.escape(text)}</div>'
        for c, text in LEGEND
    )
    box = (
        "position:absolute;left:10px;background:rgba(255,255,255,0.92);padding:8px 10px;"
        "font:14px sans-serif;border-radius:4px;z-index:10"
    )
    return (
        f'<div id="powerhead-label" style="{box};top:10px;font-weight:bold;font-size:16px">'
        f"{html.escape(label_text(frames))}</div>"
        f'<div id="powerhead-legend" style="{box};bottom:10px">{rows}</div>'
    )


def load_envelope(workspace_dir: Path) -> trimesh.Trimesh:
    """The envelope mesh written by ``powerhead workspace`` (envelope.stl)."""
    import trimesh

    path = Path(workspace_dir) / "envelope.stl"
    if not path.is_file():
        raise InputError(str(path), None, "not found: run `powerhead workspace --out DIR` first")
    try:
        mesh = trimesh.load(path)
    except Exception as exc:  # trimesh raises many kinds on a damaged file
        raise InputError(str(path), None, f"cannot be read as STL ({exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(str(path), None, "is not a triangle mesh")
    return mesh


def open_visualizer(server: LoopbackServer) -> meshcat.Visualizer:
    """A meshcat Visualizer connected to ``server`` (meshcat's own URL banner is swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer(zmq_url=server.zmq_url)


def write_page(
    head: Head, frames: list[PoseFrame], envelope: trimesh.Trimesh | None, path: Path
) -> None:
    """Write the self-contained static page of a scene to ``path`` (atomically).

    The scene is kept in this process as meshcat's server keeps it
    (:class:`~powerhead.app.browser.static_scene.StaticScene`): no server runs, so the page
    can be written from any process."""
    scene = StaticScene()
    build_scene(meshcat.Visualizer(window=scene), head, frames, envelope)
    page = scene.html()
    body = page.rfind("</body>")
    if body < 0:
        raise InputError("meshcat page", None, "has no </body> to put the legend before")
    write_text_atomic(Path(path), page[:body] + overlay_html(frames) + page[body:])
