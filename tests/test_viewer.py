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
