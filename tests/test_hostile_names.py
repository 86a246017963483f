"""A head name is a user's text: in every generated controller file (C, Structured Text, the
LinuxCNC component, INI, HAL, run script) it appears only as a safe label, never as code.

The files of a head with a hostile name, its label replaced by the plain head's name, are the
plain head's files byte for byte: nothing of the name reaches code. The C builds with gcc
-Wall -Werror and the component with halcompile."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import build_core_library

from powerhead.limits.controller.core import LABEL_LENGTH, label
from powerhead.limits.controller.core_files import (
    core_files,
    core_st,
    exact_check_c,
    exact_check_st,
)
from powerhead.limits.controller.linuxcnc import linuxcnc_files
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

PLAIN = Head(name="plain")
HOSTILE = [
    'x */ int evil = 1; /* *) evil := 1; (* " \\" \\\\ $(touch /tmp/pwn) `id`; exit 1',
    "[EMCMOT] # ; setp x 1 %s {name} {{0}} loadrt y; net y z <<EOF",
    "Kopf München 头 " + "long" * 40,
]


def _files(head: Head) -> dict[str, str]:
    files = dict(linuxcnc_files(head, Machine()).files)
    core = core_files(head)
    files |= {"core.h": core.header, "core.c": core.source, "core.st": core_st(head)}
    files |= {"exact.c": exact_check_c(head), "exact.st": exact_check_st(head)}
    return files


@pytest.fixture(scope="module")
def plain() -> dict[str, str]:
    return _files(PLAIN)


def test_a_label_holds_no_character_that_ends_a_comment_string_or_line() -> None:
    for name in HOSTILE:
        safe = label(name)
        assert len(safe) <= LABEL_LENGTH
        for bad in ("*/", "*)", "(*", '"', "'", "\\", "$", "`", ";", "\n", "\r", "\u2028", "*"):
            assert bad not in safe, (name, safe)


@pytest.mark.parametrize("name", HOSTILE, ids=["c-st-shell", "lines", "unicode-long"])
def test_no_user_text_reaches_code(name: str, plain: dict[str, str]) -> None:
    files = _files(dataclasses.replace(PLAIN, name=name))
    assert files.keys() == plain.keys()
    for fname, text in files.items():
        assert name not in text or name == label(name), fname
        assert text.replace(label(name), label(PLAIN.name)) == plain[fname], fname


def test_the_files_of_a_hostile_name_build(tmp_path: Path) -> None:
    files = _files(dataclasses.replace(PLAIN, name=HOSTILE[0]))
    build_core_library(tmp_path, files["core.h"], files["core.c"])
    halcompile = shutil.which("halcompile")
    if halcompile is None:
        pytest.skip("halcompile: make test installs linuxcnc-uspace-dev")
    comp = next(f for f in files if f.endswith(".comp"))
    for fname, text in files.items():
        (tmp_path / fname).write_text(text)
    run = subprocess.run(
        [halcompile, "--compile", comp], cwd=tmp_path, capture_output=True, text=True
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "warning" not in (run.stdout + run.stderr).lower()
    assert (tmp_path / comp.replace(".comp", ".so")).is_file()
