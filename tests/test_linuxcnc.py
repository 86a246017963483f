"""The LinuxCNC kinematics component: exported, built with halcompile against LinuxCNC's real
kinematics.h, called directly (the head is compiled in), and loaded in a userspace HAL session
where this machine allows it."""

from __future__ import annotations

import ctypes
import os
import pwd
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.app.files.output_dir import verify
from powerhead.kinematics.machine_kinematics import machine_forward, machine_inverse
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.controller.linuxcnc import linuxcnc_files
from powerhead.limits.paths.axis_limits import MAX_TOOL_MM, derive_axis_limits
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

HEAD, MACHINE = Head(), Machine()
MODULES = Path("/usr/lib/linuxcnc/modules")


class EmcPose(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("x", "y", "z", "a", "b", "c", "u", "v", "w")]


def _halcompile() -> str:
    exe = shutil.which("halcompile")
    assert exe, "halcompile is needed: make test installs linuxcnc-uspace-dev"
    return exe


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder written by the CLI, with the component built in it."""
    out = tmp_path_factory.mktemp("linuxcnc") / "kins"
    assert main(["export-linuxcnc", "--out", str(out)]) == 0
    assert verify(out)
    run = subprocess.run(
        [_halcompile(), "--compile", "powerhead_kins.comp"],
        cwd=out,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "warning" not in (run.stdout + run.stderr).lower()
    assert (out / "powerhead_kins.so").is_file()
    return out


def test_folder_holds_what_the_readme_lists(built: Path) -> None:
    names = {p.name for p in built.iterdir()}
    assert {"powerhead_core.h", "powerhead_core.c", "powerhead_kins.comp", "powerhead.ini",
            "powerhead_headless.ini", "powerhead.hal", "powerhead_postgui.hal", "tool.tbl",
            "headless.py", "run.sh", "README.md"} <= names  # fmt: skip
    assert os.access(built / "run.sh", os.X_OK) and os.access(built / "headless.py", os.X_OK)
    ini = (built / "powerhead.ini").read_text()
    assert "KINEMATICS = powerhead_kins" in ini and "JOINTS = 5" in ini
    assert "TOOL_TABLE = tool.tbl" in ini and "HALUI = halui" in ini and "DISPLAY = axis" in ini
    assert "DISPLAY = ./headless.py" in (built / "powerhead_headless.ini").read_text()
    # Joint limits from the head: the stroke (mm), the table's travel, the legs' speed.
    assert f"MIN_LIMIT = {1e3 * HEAD.limits.q_min:.6f}" in ini
    assert f"MAX_LIMIT = {1e3 * HEAD.limits.q_max:.6f}" in ini
    assert f"MAX_LIMIT = {1e3 * MACHINE.tx_max:.6f}" in ini
    assert f"MAX_VELOCITY = {1e3 * MACHINE.leg_speed_max:.6g}" in ini
    assert f"MAX_ACCELERATION = {1e3 * MACHINE.leg_accel_max:.6g}" in ini
    # Axis limits derived from the head (the bounding box, speeds from the Jacobian).
    axes = derive_axis_limits(HEAD, MACHINE, tool_length=MAX_TOOL_MM)
    for k, axis in enumerate("XYZAB"):
        block = ini.split(f"[AXIS_{axis}]")[1].split("[")[0]
        assert f"MIN_LIMIT = {axes.lower[k]:.6f}" in block
        assert f"MAX_VELOCITY = {axes.velocity[k]:.6g}" in block
        assert f"MAX_ACCELERATION = {axes.acceleration[k]:.6g}" in block
    home = machine_inverse(HEAD, MACHINE, np.zeros((1, 5))).joints[0]
    assert f"HOME = {home[2]:.6f}" in ini
    hal = (built / "powerhead.hal").read_text()
    for net in ("joint.2.pos-fb => powerhead-kins.0.guard-leg1",
                "powerhead-kins.0.guard-stop => motion.feed-inhibit motion.jog-stop",
                "motion.tooloffset.z => powerhead-kins.tool-length"):  # fmt: skip
        assert net in hal
    assert "=> halui.abort" in (built / "powerhead_postgui.hal").read_text()
    readme = (built / "README.md").read_text()
    assert "halcompile --install powerhead_kins.comp" in readme and "./run.sh --headless" in readme
    assert "RTAPI_UID" in readme and "tool.tbl" in readme


def test_kinematics_called_directly(built: Path) -> None:
    lib = ctypes.CDLL(str(built / "powerhead_kins.so"), mode=os.RTLD_LAZY)
    assert lib.kinematicsType() == 4  # KINEMATICS_BOTH
    flags = ctypes.c_ulong(0)
    fl = (ctypes.byref(flags), ctypes.byref(flags))
    rng = np.random.default_rng(11)
    world = np.column_stack(
        [rng.uniform(-100, 100, 2000), rng.uniform(-100, 100, 2000), rng.uniform(-80, 80, 2000),
         rng.uniform(-30, 30, 2000), rng.uniform(-30, 30, 2000)]
    )  # fmt: skip
    py = machine_inverse(HEAD, MACHINE, world)
    inside = ExactCheck(HEAD).inside(1e-3 * py.joints[:, 2:]) & py.reachable
    assert 0 < inside.sum() < len(world)
    joints = (ctypes.c_double * 9)()
    for k in range(len(world)):
        pose = EmcPose(*world[k][:3], *world[k][3:], 0.0, 0.0, 0.0, 0.0)
        rc = lib.kinematicsInverse(
            ctypes.byref(pose), joints, ctypes.byref(flags), ctypes.byref(flags)
        )
        # 0 inside the protected set, -2 outside it (LinuxCNC refuses), -1 no head pose.
        assert rc == (0 if inside[k] else -2 if py.reachable[k] else -1)
        if rc == 0:
            np.testing.assert_allclose(joints[:5], py.joints[k], rtol=0, atol=1e-9)
            back = EmcPose()
            assert lib.kinematicsForward(joints, ctypes.byref(back), *fl) == 0
            got = [back.x, back.y, back.z, back.a, back.b]
            want, conv = machine_forward(HEAD, MACHINE, py.joints[k : k + 1], reference=True)
            assert conv[0]
            np.testing.assert_allclose(got, want[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(got, world[k], rtol=0, atol=1e-7)
    # Legs no head has: the forward kinematics fails as genhexkins' does, with no pose.
    joints[:5] = [0.0, 0.0, 300.0, 900.0, 400.0]
    assert lib.kinematicsForward(joints, ctypes.byref(EmcPose()), *fl) == -1
    home = EmcPose()
    assert lib.kinematicsHome(ctypes.byref(home), joints, *fl) == 0
    at_home = machine_inverse(HEAD, MACHINE, np.zeros((1, 5))).joints[0]
    np.testing.assert_allclose(joints[:5], at_home, rtol=0, atol=1e-9)


def _can_install() -> str | None:
    if os.geteuid() != 0 or not os.access(MODULES, os.W_OK):
        return "installing a module into LinuxCNC's module directory needs root"
    if shutil.which("halrun") is None:
        return "halrun is missing"
    return None


@pytest.mark.skipif(_can_install() is not None, reason=str(_can_install()))
def test_loads_in_a_userspace_hal_session(tmp_path: Path) -> None:
    name = f"powerhead_kins_t{os.getpid()}"
    hal = name.replace("_", "-")
    for fname, text in linuxcnc_files(HEAD, MACHINE, name=name).files.items():
        (tmp_path / fname).write_text(text)
    installed = MODULES / f"{name}.so"
    home = machine_inverse(HEAD, MACHINE, np.zeros((1, 5))).joints[0]
    script = tmp_path / "session.hal"
    script.write_text(
        "\n".join(
            [
                f"loadrt {name}",
                "loadrt threads name1=servo period1=1000000",
                f"addf {hal}.0.guard servo",
                f"setp {hal}.0.guard-homed 1",
                f"setp {hal}.0.guard-leg1 {float(home[2])!r}",
                f"setp {hal}.0.guard-leg2 {float(home[3])!r}",
                f"setp {hal}.0.guard-leg3 {float(home[4])!r}",
                "start",
                "loadusr -w sleep 0.3",
                f"show pin {hal}",
                "show pin powerhead-kins",
                f"setp {hal}.0.guard-leg1 1200.0",
                "loadusr -w sleep 0.3",
                f"show pin {hal}.0.guard-state",
                "stop",
                "unloadrt all",
                "",
            ]
        )
    )
    fifo = Path(tempfile.mkdtemp(prefix="powerhead-hal-"))
    fifo.chmod(0o1777)
    env = {**os.environ, "RTAPI_UID": str(pwd.getpwnam("nobody").pw_uid),
           "RTAPI_FIFO_PATH": str(fifo / "fifo"), "HOME": str(fifo)}  # fmt: skip
    try:
        run = subprocess.run(
            [_halcompile(), "--install", f"{name}.comp"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, run.stdout + run.stderr
        assert installed.is_file()
        # In namespaces of its own: it sees no other realtime session (halrun refuses to start
        # beside one) and leaves no process or shared memory behind.
        session = subprocess.run(
            ["unshare", "--fork", "--pid", "--mount-proc", "--ipc", "halrun", "-f", str(script)],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        text = session.stdout + session.stderr
        assert session.returncode == 0, text
        assert "powerhead-kins.max-iterations" in text and "powerhead-kins.last-iterations" in text
        lines = {ln.split()[-1]: ln.split() for ln in text.splitlines() if f"{hal}.0.guard-" in ln}
        # At the home pose the guard says OK; a leg of 1.2 m is no physical length: FAULT.
        states = [
            ln.split()[3] for ln in text.splitlines() if ln.strip().endswith(f"{hal}.0.guard-state")
        ]
        assert states[0] == "0" and states[-1] == "3", text
        assert lines[f"{hal}.0.guard-ok"][3] == "TRUE"
    finally:
        installed.unlink(missing_ok=True)
        shutil.rmtree(fifo, ignore_errors=True)


def test_a_component_name_whose_pins_hal_refuses_is_refused() -> None:
    """HAL takes names of at most HAL_NAME_LEN characters (hal.h): a component name that makes
    a longer pin would build and then load nothing, so it is refused, saying how long a name
    may be; the longest allowed one makes pins of exactly that length."""
    import re

    from powerhead.exceptions import InputError
    from powerhead.limits.controller.linuxcnc import HAL_NAME_LEN

    header = Path("/usr/include/linuxcnc/hal.h")
    if header.is_file():
        found = re.search(r"#define HAL_NAME_LEN\s+(\d+)", header.read_text(errors="replace"))
        assert found and int(found.group(1)) == HAL_NAME_LEN
    with pytest.raises(InputError, match=r"use at most 28 characters"):
        linuxcnc_files(Head(), Machine(), name="k" * 29)
    files = linuxcnc_files(Head(), Machine(), name="k" * 28).files["k" * 28 + ".comp"]
    pins = re.findall(r"^pin (?:in|out|io) \w+ (\w+)", files, flags=re.M)
    assert max(len(f"{'k' * 28}.0.{p}") for p in pins) == HAL_NAME_LEN
