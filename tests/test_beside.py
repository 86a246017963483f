"""Work on the other core (a forked child): its files appear, its failures are raised here
with their words, and a body that fails stops it."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from powerhead.app.files.beside import beside
from powerhead.exceptions import InputError, InternalError


def test_the_child_writes_while_the_body_runs(tmp_path: Path) -> None:
    def write() -> None:
        (tmp_path / "child.txt").write_text(str(os.getpid()))

    with beside("a file", write):
        (tmp_path / "parent.txt").write_text(str(os.getpid()))
    child, parent = (int((tmp_path / n).read_text()) for n in ("child.txt", "parent.txt"))
    assert child != parent == os.getpid()


def test_a_failure_in_the_child_is_raised_here(tmp_path: Path) -> None:
    def disk_full() -> None:
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match=r"the page: .*No space left on device"):
        with beside("the page", disk_full):
            pass

    def bad_value() -> None:
        raise InputError("frames", 0, "must be > 0")

    with pytest.raises(InternalError, match="frames = 0: must be > 0"):
        with beside("the figure", bad_value):
            pass

    def bug() -> None:
        raise ZeroDivisionError("x")

    with pytest.raises(InternalError, match="ZeroDivisionError"):
        with beside("the figure", bug):
            pass


def test_a_body_that_fails_stops_the_child(tmp_path: Path) -> None:
    def slow() -> None:
        time.sleep(30)
        (tmp_path / "late.txt").write_text("written")

    start = time.perf_counter()
    with pytest.raises(KeyError):
        with beside("slow work", slow) as child:
            pid = child.pid
            raise KeyError("body")
    assert time.perf_counter() - start < 10
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # reaped: gone
    assert not (tmp_path / "late.txt").exists()


def test_a_child_that_hangs_is_killed_at_its_time_limit(tmp_path: Path) -> None:
    def hang() -> None:
        time.sleep(60)

    from powerhead.app.files.beside import Beside

    start = time.perf_counter()
    waiting = Beside("a hung child", hang)
    pid = waiting.pid
    with pytest.raises(InternalError, match="did not finish in time"):
        waiting.join(timeout=1.0)
    assert time.perf_counter() - start < 10
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)
