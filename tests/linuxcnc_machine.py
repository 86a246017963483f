"""Running an exported LinuxCNC machine for real, headless, from a test.

:func:`run_machine` exports the machine of a head (under a component name of its own), builds
and installs the component with ``halcompile --install``, starts ``run.sh --headless`` (the
exported ``headless.py`` is the display: LinuxCNC's ``milltask`` and ``motmod`` run in
userspace) inside ``unshare --fork --pid --mount-proc --ipc``, so that no process and no shared
memory outlives it, feeds it the commands, and returns what it reported (one record per
command) and what it recorded every servo period (``halsampler``). The component is removed
again afterwards.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from powerhead.limits.controller.linuxcnc import SERVO_PERIOD_NS, LinuxcncFiles, linuxcnc_files
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

MODULES = Path("/usr/lib/linuxcnc/modules")


def component_name(tag: str) -> str:
    """The component's name for the run ``tag``: unique to this process and run."""
    return f"phk_t{os.getpid()}{tag}"


def unavailable() -> str | None:
    """Why the real machine cannot run here, or None."""
    for exe in ("linuxcnc", "halcompile", "milltask", "halsampler", "unshare"):
        if shutil.which(exe) is None:
            return f"{exe} is missing: make test installs linuxcnc-uspace and linuxcnc-uspace-dev"
    if os.geteuid() != 0 or not os.access(MODULES, os.W_OK):
        return "installing a component into LinuxCNC's module directory needs root"
    return None


@dataclass(frozen=True)
class Run:
    """What one run of the machine reported and recorded.

    Attributes:
        results: one dict per command (``headless.py``'s JSON lines).
        samples: the recording, one row per servo period: columns of ``names``.
        names: the recorded signals (``headless.py``'s RECORD).
        log: what ``linuxcnc`` printed.
    """

    results: list[dict[str, object]]
    samples: np.ndarray
    names: tuple[str, ...]
    log: str

    def column(self, name: str) -> np.ndarray:
        return self.samples[:, self.names.index(name)]

    @property
    def period(self) -> float:
        return SERVO_PERIOD_NS * 1e-9


def run_machine(
    head: Head | AsBuiltHead,
    commands: Sequence[str],
    *,
    machine: Machine | None = None,
    files: dict[str, str] | None = None,
    timeout: float = 240.0,
    tag: str = "",
    exported: LinuxcncFiles | None = None,
) -> Run:
    """Run ``commands`` (``headless.py``'s language; a ``record`` is added first) on the
    exported machine of ``head``; ``files`` are written beside the machine (programs)."""
    name = component_name(tag)
    # Outside /tmp, which the run replaces by a private one.
    work = Path(tempfile.mkdtemp(prefix="powerhead-lcnc-", dir="/var/tmp"))
    work.chmod(0o755)
    folder = work / "machine"
    folder.mkdir()
    exported = exported or linuxcnc_files(head, machine or Machine(), name=name)
    for fname, text in exported.files.items():
        (folder / fname).write_text(text, encoding="utf-8")
        if fname in exported.executable:
            (folder / fname).chmod(0o755)
    for fname, text in (files or {}).items():
        (folder / fname).write_text(text, encoding="utf-8")
    record = folder / "samples.csv"
    script = folder / "commands.txt"
    script.write_text("\n".join([f"record {record}", *commands]) + "\n", encoding="utf-8")
    output = folder / "results.jsonl"
    installed = MODULES / f"{name}.so"
    home = work / "run"
    home.mkdir()
    home.chmod(0o1777)
    env = {
        **os.environ,
        "POWERHEAD_OUTPUT": str(output),
        "RTAPI_USER": "nobody",
        "TMPDIR": str(home),
        # The task's tool table is a file mapped into memory, $HOME/.tool.mmap: one of its own
        # for each machine, so that machines and interpreters run side by side.
        "HOME": str(home),
    }
    try:
        build = subprocess.run(
            ["halcompile", "--install", f"{name}.comp"],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert build.returncode == 0, build.stdout + build.stderr
        private_tmp = 'mount -t tmpfs -o mode=1777 tmpfs /tmp && exec "$0" "$@"'
        run = subprocess.run(
            ["unshare", "--fork", "--pid", "--mount-proc", "--ipc", "sh", "-c", private_tmp,
             "./run.sh", "--headless", str(script)],
            cwd=folder,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )  # fmt: skip
        log = run.stdout + run.stderr
        for p in home.glob("powerhead-linuxcnc.*/linuxcnc_print.txt"):
            log += p.read_text(errors="replace")
        assert output.is_file(), log
        results = [json.loads(line) for line in output.read_text().splitlines() if line]
        assert len(results) == len(commands) + 1, log
        header = record.read_text().splitlines()[0].split(",")
        samples = np.loadtxt(record, delimiter=",", skiprows=1, ndmin=2)
        return Run(results[1:], samples, tuple(header), log)
    finally:
        installed.unlink(missing_ok=True)
        shutil.rmtree(work, ignore_errors=True)


#: Machines the test modules plan (tag → head, and a function that fills the programs' files
#: and returns the commands and what the test needs to find its results).
Plan = Callable[[dict[str, str]], tuple[list[str], dict[str, object]]]
_PLANS: dict[str, tuple[Head | AsBuiltHead, Plan]] = {}
_RUNS: dict[str, tuple[Run, dict[str, object]]] = {}


def register(tag: str, head: Head | AsBuiltHead, plan: Plan) -> None:
    """Plan a machine run; every registered run starts at once, the first time one is asked for
    (the test modules register theirs when they are imported, before any test runs)."""
    _PLANS[tag] = (head, plan)


def runs() -> dict[str, tuple[Run, dict[str, object]]]:
    """Every registered machine's run, each in namespaces of its own, all at once: tag → (its
    run, {"where": what its plan returned, "files": its programs})."""
    if not _RUNS:
        made = {}
        for tag, (head, plan) in _PLANS.items():
            files: dict[str, str] = {}
            cmds, where = plan(files)
            # The exports first, here: the threads below only run the machines.
            exported = linuxcnc_files(head, Machine(), name=component_name(tag))
            made[tag] = (head, cmds, where, files, exported)

        def go(tag: str) -> Run:
            head, cmds, _, files, exported = made[tag]
            return run_machine(head, cmds, files=files, tag=tag, exported=exported)

        with ThreadPoolExecutor(max_workers=len(made)) as pool:
            done = dict(zip(made, pool.map(go, made), strict=True))
        for tag, run in done.items():
            _RUNS[tag] = (run, {"where": made[tag][2], "files": made[tag][3]})
    return _RUNS


#: The world axes, in LinuxCNC's order.
AXES = "XYZAB"


def g0(world: tuple[float, ...] | list[float]) -> str:
    return "G0 " + " ".join(f"{a}{v:.4f}" for a, v in zip(AXES, world, strict=True))


def homed_rows(run: Run) -> slice:
    q = run.column("q1")
    first = int(np.flatnonzero(q > 0)[0])
    return slice(first + 1, len(q))


def refused(result: dict, line: int | None = None) -> None:
    """Refused before it started, naming its line; the machine still on."""
    errors = " ".join(result["errors"])
    assert "fails kinematicsInverse" in errors, result
    if line is not None:
        assert f"on line {line} fails kinematicsInverse" in errors, result
    assert result["enabled"] and result["guard_stops"] == 0, result


def stopped(result: dict) -> None:
    """Stopped by the guard, in a controlled stop: no motion error, the machine on."""
    assert result["guard_stops"] >= 1, result
    assert not any("kinematicsInverse failed" in e for e in result["errors"]), result
    assert result["enabled"], result
