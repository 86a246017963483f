"""The Meshcat visual check: the static page in a real headless Chromium, and live mode."""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.robot.head import Head

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def _browser_or_fail():  # type: ignore[no-untyped-def]
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium package")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    return sync_playwright


SCENE_JS = """() => {
  const root = viewer.scene_tree.find(['meshcat', 'powerhead']);
  root.object.updateMatrixWorld(true);
  const rel = (node) => root.object.matrixWorld.clone().invert().multiply(node.object.matrixWorld).elements;
  const tool = rel(root.find(['tool']));
  const visible = {};
  for (const leg of ['leg1', 'leg2', 'leg3']) {
    for (const color of ['green', 'amber', 'red']) {
      visible[leg + '/' + color] = root.find([leg, 'cylinder', color]).object.visible;
    }
  }
  return {names: Object.keys(root.children), tool: [tool[12], tool[13], tool[14]], visible};
}"""


def _render(html: Path, shot: Path) -> dict:  # type: ignore[type-arg]
    sync_playwright = _browser_or_fail()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.goto(html.as_uri())
            page.wait_for_function(
                "typeof viewer !== 'undefined' && viewer.scene_tree !== undefined", timeout=30000
            )
            page.wait_for_timeout(1500)
            data = page.evaluate(SCENE_JS)
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    return data


@pytest.fixture(scope="module")
def outside_page(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:  # type: ignore[type-arg]
    tmp = tmp_path_factory.mktemp("view")
    ws = tmp / "ws"
    assert main(["workspace", "--resolution", "coarse", "--out", str(ws), "--quiet"]) == 0
    html = tmp / "view.html"
    argv = [
        "view",
        "--z-platform",
        "0.7",
        "--theta-deg",
        "46",
        "--psi-deg",
        "0",
        "--workspace",
        str(ws),
        "--html",
        str(html),
    ]
    assert main(argv) == 0
    return _render(html, tmp / "shot.png"), tmp / "shot.png"


def test_scene_tree_names(outside_page) -> None:  # type: ignore[no-untyped-def]
    data, _ = outside_page
    expected = {"static_platform", "moving_platform", "spindle", "tool", "label", "workspace"}
    expected |= (
        {f"leg{i}" for i in (1, 2, 3)}
        | {f"joint_A{i}" for i in (1, 2, 3)}
        | {f"joint_B{i}" for i in (1, 2, 3)}
    )
    assert expected <= set(data["names"])


def test_tool_point_equals_kinematics(outside_page) -> None:  # type: ignore[no-untyped-def]
    data, _ = outside_page
    ref = inverse_kinematics(Head(), z_platform=0.7, theta=math.radians(46), psi=0.0).tool_point[0]
    np.testing.assert_allclose(data["tool"], ref, rtol=0, atol=1e-6)


def test_outside_pose_shows_a_red_leg(outside_page) -> None:  # type: ignore[no-untyped-def]
    data, _ = outside_page
    vis = data["visible"]
    assert any(vis[f"leg{i}/red"] for i in (1, 2, 3))
    for i in (1, 2, 3):  # exactly one colour per leg
        assert sum(vis[f"leg{i}/{c}"] for c in ("green", "amber", "red")) == 1


def test_screenshot_has_rendered_pixels(outside_page) -> None:  # type: ignore[no-untyped-def]
    _, shot = outside_page
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    # The head's colours (red leg, green legs) are nowhere in meshcat's blue background.
    red = (img[..., 0] > 0.6) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    green = (img[..., 1] > 0.45) & (img[..., 0] < 0.35) & (img[..., 2] < 0.35)
    # 200 px: a leg at the default camera covers a few thousand; meshcat's background has none.
    assert red.sum() > 200 and green.sum() > 200


def test_inside_pose_has_no_red_leg(tmp_path: Path) -> None:
    html = tmp_path / "in.html"
    assert (
        main(
            [
                "view",
                "--z-tool",
                "1.1687",
                "--theta-deg",
                "30",
                "--psi-deg",
                "0",
                "--html",
                str(html),
            ]
        )
        == 0
    )
    data = _render(html, tmp_path / "in.png")
    assert not any(data["visible"][f"leg{i}/red"] for i in (1, 2, 3))


def _listening(pid: int) -> list[str]:
    """Local addresses the process `pid` listens on (TCP), from `ss`."""
    out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, check=True).stdout
    return [line.split()[3] for line in out.splitlines() if f"pid={pid}," in line]


def _children_of_session(sid: int) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getsid(int(entry.name)) == sid:
                    pids.append(int(entry.name))
            except (ProcessLookupError, PermissionError):
                pass
    return pids


@pytest.mark.skipif(shutil.which("ss") is None, reason="needs ss (iproute2)")
@pytest.mark.parametrize("stop", ["timeout", "sigterm", "sigint", "sigkill", "sighup"])
def test_live_mode_binds_loopback_and_cleans_up(stop: str) -> None:
    cmd = [
        sys.executable,
        "-m",
        "powerhead.app.cli",
        "view",
        "--seconds",
        "30" if stop != "timeout" else "3",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert "http://127.0.0.1:" in line, line
        servers = [
            pid for pid in map(int, filter(str.isdigit, os.listdir("/proc")))
            if _is_meshcat_server(pid) and _parent(pid) == proc.pid
        ]  # fmt: skip
        assert len(servers) == 1
        server = servers[0]
        addresses = _listening(server)
        assert addresses and all(a.startswith("127.0.0.1:") for a in addresses), addresses
        if stop == "sigterm":
            proc.send_signal(signal.SIGTERM)
        elif stop == "sigint":
            proc.send_signal(signal.SIGINT)
        elif stop == "sigkill":  # no handler runs: the server must die with its parent anyway
            proc.send_signal(signal.SIGKILL)
        elif stop == "sighup":
            proc.send_signal(signal.SIGHUP)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 5
        while (
            time.monotonic() < deadline
            and Path(f"/proc/{server}").exists()
            and not _is_zombie(server)
        ):
            time.sleep(0.1)
        assert not Path(f"/proc/{server}").exists() or _is_zombie(server)
        # Dead (a zombie until whoever inherits it reaps it), and nothing left in its session.
        assert not [p for p in _children_of_session(server) if not _is_zombie(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _is_meshcat_server(pid: int) -> bool:
    try:
        return "powerhead.app.browser.meshcat_server" in Path(
            f"/proc/{pid}/cmdline"
        ).read_bytes().decode(errors="replace")
    except OSError:
        return False


def _parent(pid: int) -> int:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return -1
    return int(stat.rsplit(")", 1)[1].split()[1])


def _is_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def test_the_static_page_is_the_one_meshcats_server_writes() -> None:
    """The page written without a server (StaticScene runs meshcat's own server handler in this
    process) is byte for byte the page meshcat's server gives for the same commands: every
    command goes to both."""
    import contextlib
    import io

    import meshcat

    from powerhead.app.browser.meshcat_server import LoopbackServer
    from powerhead.app.browser.static_scene import StaticScene
    from powerhead.app.browser.viewer import build_scene, pose_frames
    from powerhead.exceptions import InternalError

    head = Head()
    frames = pose_frames(head, np.array([0.65, 0.7]), np.radians([10.0, 30.0]), np.zeros(2))
    static = StaticScene()
    with LoopbackServer() as server:
        with contextlib.redirect_stdout(io.StringIO()):
            served = meshcat.Visualizer(zmq_url=server.zmq_url)

        class Both:
            def send(self, command: object) -> None:
                static.send(command)
                served.window.send(command)

        build_scene(meshcat.Visualizer(window=Both()), head, frames)
        page = served.static_html()
    assert static.html() == page and "handle_command_bytearray" in page
    assert page.count("fetch(") > 20  # the scene's commands are in it

    class Unknown:
        def lower(self) -> dict[str, str]:
            return {"type": "not_a_command", "path": "/meshcat"}

    with pytest.raises(InternalError, match="not_a_command"):
        StaticScene().send(Unknown())


def _quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of (N, 4) unit quaternions (w, x, y, z): the textbook formula."""
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def test_the_animated_bodies_sit_where_the_kinematics_put_them() -> None:
    """Over a path of poses, each leg's cylinder and rod lie along its leg axis from B_i and to
    A_i, the spindle from its back end to the tool point, the markers at the joints; each
    quaternion is its transform's rotation; the rotation onto −y (the degenerate case) is a
    rotation too."""
    from powerhead.app.browser.scene_animation import align_y, body_transforms, quaternions
    from powerhead.app.browser.viewer import _poses, pose_frames

    head = Head()
    n = 40
    z, theta, psi = (
        np.linspace(0.62, 0.9, n),
        np.radians(np.linspace(0, 40, n)),
        np.linspace(0, 6, n),
    )
    sol = inverse_kinematics(head, z_platform=z, theta=theta, psi=psi)
    tr = body_transforms(head, _poses(pose_frames(head, z, theta, psi)))
    col = head.collision
    y = np.array([0.0, 1.0, 0.0])
    for i in range(3):
        b, a, w = sol.b_points[:, i], sol.a_points[:, i], sol.leg_axes[:, i]
        cyl, rod = tr[f"leg{i + 1}/cylinder"], tr[f"leg{i + 1}/rod"]
        np.testing.assert_allclose(cyl[:, :3, :3] @ y, w, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rod[:, :3, :3] @ y, w, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cyl[:, :3, 3], b + 0.5 * col.leg_cylinder_length * w, atol=1e-12)
        np.testing.assert_allclose(rod[:, :3, 3], a - 0.5 * col.leg_rod_length * w, atol=1e-12)
        np.testing.assert_allclose(tr[f"joint_B{i + 1}"][:, :3, 3], b, rtol=0, atol=0)
        np.testing.assert_allclose(tr[f"joint_A{i + 1}"][:, :3, 3], a, rtol=0, atol=0)
    np.testing.assert_allclose(tr["spindle"][:, :3, :3] @ y, sol.tool_axis, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr["tool"][:, :3, 3], sol.tool_point, rtol=0, atol=0)
    for path, m in tr.items():
        r = m[:, :3, :3]
        np.testing.assert_allclose(
            r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(r), 1.0, rtol=0, atol=1e-12, err_msg=path)
        np.testing.assert_allclose(
            _quaternion_matrix(quaternions(m)), r, rtol=0, atol=1e-12, err_msg=path
        )
    down = align_y(np.array([[0.0, -2.0, 0.0], [0.0, 3.0, 0.0]]))
    np.testing.assert_allclose(down @ y, [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], atol=0)
    np.testing.assert_allclose(np.linalg.det(down), 1.0, atol=0)


def test_the_animation_command_is_the_one_meshcat_builds() -> None:
    """The animation built at once for every pose is the dictionary meshcat's own
    ``Animation``, fed one frame at a time, lowers to: paths, tracks, times and booleans
    equal, positions and quaternions to 1e-15."""
    import meshcat
    from meshcat.animation import Animation
    from meshcat.commands import SetAnimation

    from powerhead.app.browser.scene_animation import animation_command, body_transforms
    from powerhead.app.browser.static_scene import StaticScene
    from powerhead.app.browser.viewer import ROOT, _poses, _visible, pose_frames

    head = Head()
    z, theta = np.array([0.6, 0.7, 0.7, 0.66]), np.radians([0.0, 20.0, 46.0, 30.0])
    frames = pose_frames(head, z, theta, np.array([0.0, 1.0, 2.0, 3.0]))
    root = meshcat.Visualizer(window=StaticScene())[ROOT]
    transforms, visible = body_transforms(head, _poses(frames)), _visible(frames)
    assert any(not all(v) and any(v) for v in visible.values()), "a colour changes on the path"
    anim = Animation(default_framerate=20)
    for k in range(len(frames)):
        with anim.at_frame(root, k) as frame:
            for path, tr in transforms.items():
                frame[path].set_transform(tr[k])
            for path, flags in visible.items():
                frame[path].set_property("visible", "boolean", flags[k])
    want = SetAnimation(anim, play=True, repetitions=0).lower()
    got = animation_command(root.path, transforms, visible, 20)

    def close(a: object, b: object, where: str) -> None:
        if isinstance(a, dict):
            assert isinstance(b, dict) and list(a) == list(b), where
            for key in a:
                close(a[key], b[key], f"{where}/{key}")
        elif isinstance(a, list):
            assert isinstance(b, list) and len(a) == len(b), where
            for k, (x, y) in enumerate(zip(a, b, strict=True)):
                close(x, y, f"{where}[{k}]")
        elif isinstance(a, bool) or not isinstance(a, float):
            assert a == b and type(a) is type(b), (where, a, b)
        else:
            assert abs(a - float(b)) <= 1e-15, (where, a, b)  # type: ignore[arg-type]

    close(got, want, "")
