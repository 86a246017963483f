"""SIGKILL at random moments of `workspace` and `report`, then a rerun: no truncated file, no
stray temporary file after the rerun, and no folder that claims to be complete when it is not.
SIGTERM and SIGKILL of `nc` while LinuxCNC's interpreter runs a program that never ends: no
interpreter left running, no temporary file left."""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from powerhead._atomic import TEMP_PREFIX
from powerhead.app.files.output_dir import MANIFEST, verify

COMMANDS = {
    "workspace": ["workspace", "--resolution", "coarse", "--quiet"],
    "report": ["report", "--resolution", "coarse", "--samples", "20000", "--quiet"],
}


def _cli(argv: list[str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "powerhead.app.cli", *argv],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip


def _files_are_whole(folder: Path) -> None:
    """Every file that is not a temporary one is a complete file of its kind."""
    for path in folder.rglob("*"):
        if not path.is_file() or path.name.startswith(TEMP_PREFIX):
            continue
        data = path.read_bytes()
        assert data, f"{path} is empty"
        if path.suffix == ".png":
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and data.rstrip().endswith(b"IEND\xaeB`\x82"), (
                path
            )
        elif path.suffix == ".json":
            json.loads(data)
        elif path.suffix in (".csv", ".md", ".html", ".urdf", ".xml", ".c", ".st"):
            assert data.endswith(b"\n") or path.suffix == ".html", path


@pytest.mark.parametrize("name", list(COMMANDS))
def test_killed_runs_leave_no_lie(tmp_path: Path, name: str) -> None:
    rng = random.Random(7 if name == "workspace" else 11)
    out = tmp_path / name
    argv = [*COMMANDS[name], "--out", str(out)]
    # Workspace: a complete run first, then runs killed at random moments over the same folder.
    # Report (a 35 s run): killed over an empty folder, so the suite runs it twice, not three
    # times; the rerun below completes both.
    if name == "workspace":
        assert (
            subprocess.run(
                [sys.executable, "-m", "powerhead.app.cli", *argv], capture_output=True
            ).returncode
            == 0
        )
        assert verify(out)
    for delay in (rng.uniform(0.5, 3.0), rng.uniform(3.0, 9.0)):
        proc = _cli(argv)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        _files_are_whole(out)
        # Either the run finished (and its manifest holds) or the folder makes no claim.
        assert verify(out) or not (out / MANIFEST).exists()
    rerun = subprocess.run([sys.executable, "-m", "powerhead.app.cli", *argv], capture_output=True)
    assert rerun.returncode == 0, rerun.stderr[-400:]
    assert verify(out)
    assert not list(out.rglob(f"{TEMP_PREFIX}*")), "temporary files left after the rerun"
    _files_are_whole(out)


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


@pytest.mark.skipif(shutil.which("rs274") is None, reason="make test installs linuxcnc-uspace")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "sigkill"])
def test_killing_nc_leaves_no_interpreter_and_no_file(tmp_path: Path, sig: int) -> None:
    program = tmp_path / "forever.ngc"
    program.write_text("G21\no100 while [1]\n#1 = [#1 + 1]\no100 endwhile\nM2\n")
    temp = tmp_path / "temp"  # its own temporary folder: other tests run beside this one
    temp.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "powerhead.app.cli", "nc", str(program)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "TMPDIR": str(temp)},
    )  # fmt: skip
    deadline = time.monotonic() + 60
    interpreters: list[int] = []
    while not interpreters and time.monotonic() < deadline:
        time.sleep(0.1)
        interpreters = [c for c in _children(proc.pid) if "rs274" in _cmdline(c)]
    assert interpreters, "rs274 never started"
    proc.send_signal(sig)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(Path(f"/proc/{c}").exists() for c in interpreters):
        time.sleep(0.1)
    assert not any(_alive(c) for c in interpreters), "rs274 outlived powerhead nc"
    assert not os.listdir(temp), "a temporary file was left"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_the_cli_leaves_with_its_status_output_and_exit_handlers_once_numba_is_on(
    tmp_path: Path,
) -> None:
    """`leave` skips the interpreter's teardown once numba is on: the status stands, what was
    printed (unflushed) arrives whole, and the exit handlers (a temporary folder's cleanup, a
    handler of the caller's) run first; with a thread still running it waits for it."""
    marker, folder_file = tmp_path / "handler.txt", tmp_path / "folder.txt"
    code = f"""
import atexit, sys, tempfile, threading, time
from pathlib import Path
from powerhead import kernels
from powerhead.app.cli import leave
kernels.switch_on()
atexit.register(lambda: Path({str(marker)!r}).write_text("ran"))
folder = tempfile.TemporaryDirectory()
Path({str(folder_file)!r}).write_text(folder.name)
if sys.argv[1] == "thread":
    threading.Thread(target=lambda: (time.sleep(0.5), Path({str(marker)!r} + ".t").write_text("t"))).start()
sys.stdout.write("x" * 200000)
leave(3)
"""
    for how in ("plain", "thread"):
        done = subprocess.run(
            [sys.executable, "-c", code, how], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 3, done.stderr
        assert done.stdout == "x" * 200000
        assert marker.read_text() == "ran"
        assert not Path(folder_file.read_text()).exists()  # removed by its exit handler
        marker.unlink()
    assert Path(str(marker) + ".t").read_text() == "t"  # the thread was waited for
