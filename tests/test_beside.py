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


def _write_pid_and_modules(path: Path, names: tuple[str, ...]) -> None:
    import sys

    path.write_text(f"{os.getpid()} {all(n in sys.modules for n in names)}")


def _fail_with_disk_full() -> None:
    raise OSError(28, "No space left on device")


def test_a_child_forked_ahead_imports_then_runs_the_work_it_is_given(tmp_path: Path) -> None:
    """The child imports its modules before the work is known, then runs the work (sent by
    pickle) with them already loaded; a child given no work ends; failures come back here."""
    from powerhead.app.files.beside import ahead

    name = "xml.dom.minidom"
    with ahead("the work", (name, "json")) as child:
        pid = child.pid
        assert pid and pid != os.getpid()
        child.start(_write_pid_and_modules, tmp_path / "out.txt", (name, "json"))
    got_pid, imported = (tmp_path / "out.txt").read_text().split()
    assert int(got_pid) == pid and imported == "True"
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # reaped

    start = time.perf_counter()
    with ahead("no work", ("json",)) as idle:
        idle_pid = idle.pid
    assert time.perf_counter() - start < 10
    with pytest.raises(ChildProcessError):
        os.waitpid(idle_pid, os.WNOHANG)

    with pytest.raises(OSError, match=r"the page: .*No space left on device"):
        with ahead("the page", ("json",)) as failing:
            failing.start(_fail_with_disk_full)
    with pytest.raises(InternalError, match="ModuleNotFoundError"):
        with ahead("the figure", ("powerhead_no_such_module",)) as broken:
            broken.start(_write_pid_and_modules, tmp_path / "never.txt", ())
    assert not (tmp_path / "never.txt").exists()


def test_a_child_forked_ahead_runs_its_job_while_a_later_one_still_waits(tmp_path: Path) -> None:
    """Two children forked ahead, the first given its work: it runs it at once, while the
    second, given none yet, still waits (the second holds no copy of the first's job pipe);
    then the second gets its own."""
    from powerhead.app.files.beside import ahead

    first_out, second_out = tmp_path / "first.txt", tmp_path / "second.txt"
    with ahead("the figure", ("json",)) as first, ahead("the page", ("json",)) as second:
        first.start(_write_pid_and_modules, first_out, ("json",))
        deadline = time.monotonic() + 20.0
        while not first_out.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first_out.exists(), "the first child waited for the second"
        second_pid = second.pid
        assert os.waitpid(second_pid, os.WNOHANG) == (0, 0)  # still waiting for its work
        second.start(_write_pid_and_modules, second_out, ("json",))
    assert int(second_out.read_text().split()[0]) == second_pid


def _write_size(path: Path, payload: bytes) -> None:
    path.write_text(str(len(payload)))


def test_a_child_forked_ahead_takes_a_large_job_whole(tmp_path: Path) -> None:
    """A job of 0.9 MB (the figure's reduced samples are about 0.5 MB) goes down to the child
    whole."""
    from powerhead.app.files.beside import ahead

    with ahead("the figure", ("json",)) as child:
        child.start(_write_size, tmp_path / "out.txt", b"x" * 900_000)
    assert (tmp_path / "out.txt").read_text() == "900000"


def test_a_body_that_fails_stops_a_child_forked_ahead(tmp_path: Path) -> None:
    from powerhead.app.files.beside import ahead

    with pytest.raises(KeyError):
        with ahead("the figure", ("json",)) as child:
            pid = child.pid
            raise KeyError("body")
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)
