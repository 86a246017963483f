"""LinuxCNC's own sample programs (Debian's ``linuxcnc-uspace``, ``/usr/share/linuxcnc/ncfiles``)
through ``powerhead nc``: where LinuxCNC's ``rs274`` interprets a program (with the exported
machine's tool table), powerhead gives a verdict, with joints equal to its machine model at
every sample; where rs274 refuses it, powerhead refuses it as bad input with rs274's message and
line."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli.commands.nc import verdict_of
from powerhead.app.external.nc_check import check_nc_file
from powerhead.app.external.rs274 import parse_tool_table, tool_diameters, tool_table
from powerhead.exceptions import InputError
from powerhead.kinematics.machine_kinematics import machine_inverse
from powerhead.limits.controller.tool_table import TOOL_TABLE
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

SAMPLES = Path("/usr/share/linuxcnc/ncfiles")
PROGRAMS = sorted(SAMPLES.glob("*.ngc")) if SAMPLES.is_dir() else []
HEAD, MACHINE = Head(), Machine()

pytestmark = pytest.mark.skipif(
    not PROGRAMS or shutil.which("rs274") is None,
    reason="LinuxCNC's sample programs and rs274: make test installs linuxcnc-uspace",
)


def _rs274(program: Path, tmp: Path) -> subprocess.CompletedProcess[str]:
    """rs274 on the program as LinuxCNC has it, with the machine's tool table (in the inches
    the standalone interpreter reads)."""
    (tmp / "tool.tbl").write_text(
        tool_table(parse_tool_table(TOOL_TABLE, "t"), tool_diameters(TOOL_TABLE, "t"))
    )
    (tmp / "params.var").write_text("")
    (tmp / "rs274.ini").write_text(f"[RS274NGC]\nSUBROUTINE_PATH = {program.parent}\n")
    return subprocess.run(
        ["rs274", "-i", "rs274.ini", "-t", "tool.tbl", "-v", "params.var", "-g", str(program)],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
        env={**os.environ, "HOME": str(tmp)},  # its tool table's $HOME/.tool.mmap, its own
    )


def test_there_are_sample_programs_of_both_kinds() -> None:
    assert len(PROGRAMS) >= 40


@pytest.mark.parametrize("program", PROGRAMS, ids=[p.name for p in PROGRAMS])
def test_a_sample_program_gets_a_verdict_or_rs274s_error(program: Path, tmp_path: Path) -> None:
    ran = _rs274(program, tmp_path)
    tools = {
        "tool_lengths_mm": parse_tool_table(TOOL_TABLE, "tool.tbl"),
        "tool_diameters_mm": tool_diameters(TOOL_TABLE, "tool.tbl"),
    }
    if ran.returncode != 0:
        said = [
            ln.strip()
            for ln in (ran.stdout + ran.stderr).splitlines()
            if ln.strip() and ln.strip() != "executing" and not re.match(r"^\d+ N", ln.strip())
        ]
        with pytest.raises(InputError) as err:
            check_nc_file(program, HEAD, MACHINE, step_mm=5.0, step_deg=5.0, **tools)
        message = str(err.value)
        assert said[0] in message, (said[0], message)
        assert re.search(r"line \d+", message), message
        return
    res = check_nc_file(program, HEAD, MACHINE, step_mm=5.0, step_deg=5.0, **tools)
    assert verdict_of(res) in ("inside", "leaves", "not judged")
    want = machine_inverse(HEAD, MACHINE, res.samples.world, res.samples.tool_length).joints
    both = np.isfinite(want).all(axis=1)
    assert (np.isfinite(res.joints).all(axis=1) == both).all()
    np.testing.assert_allclose(res.joints[both], want[both], rtol=0, atol=1e-9)
