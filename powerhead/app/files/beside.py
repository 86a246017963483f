"""Work on the other core: a forked child runs a function while this process goes on.

:func:`beside` forks (on POSIX; elsewhere it runs the function at once) and returns a
:class:`Beside` to :meth:`~Beside.join`. The child runs only the function, with no numba
kernel and no ZeroMQ (the Meshcat page): the caller does what needs them itself, since a forked
child cannot use their threads (numba's pool, ZeroMQ's I/O thread: a child that talked to a
meshcat server waited for ever). The child reports a failure through a pipe, and :meth:`~Beside.join` raises
it here: an ``OSError`` (a full disk, a folder gone) as an ``OSError`` with its words, anything
else as an :class:`~powerhead.exceptions.InternalError`. The child ends with ``os._exit``, so
no exit handler of this process runs twice; a parent that stops early kills it.

:func:`ahead` forks an :class:`Ahead` child before its work is known: it imports the modules
the work needs (matplotlib, meshcat) at a low priority while this process computes what the
work will draw, and then gets a module-level function and its arguments by a pipe.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn, TypeVar

from powerhead.exceptions import InternalError, PowerheadError

#: The longest a child may take, s.
TIMEOUT = 600.0


def _run_and_report(write: int, fn: Callable[[], None]) -> NoReturn:  # pragma: no cover
    """In a child: run ``fn``, write its failure (if any) to the pipe ``write`` and end."""
    status, message = 0, b""
    try:
        fn()
    except BaseException as exc:  # everything: the child must end here, reported
        kind = "oserror" if isinstance(exc, OSError) else "error"
        words = (
            str(exc)
            if isinstance(exc, PowerheadError | OSError)
            else ("".join(traceback.format_exception(exc)))
        )
        status, message = 1, f"{kind}\n{words}".encode("utf-8", "replace")
    with contextlib.suppress(OSError):
        os.write(write, message)
    os._exit(status)


class Beside:
    """A function running in a forked child (or already run, where there is no fork)."""

    def __init__(self, what: str, fn: Callable[[], None]) -> None:
        self.what = what
        self.pid = 0
        self._read = -1
        if not hasattr(os, "fork"):
            fn()
            return
        self._fork(lambda write: _run_and_report(write, fn))

    def _fork(self, in_child: Callable[[int], NoReturn]) -> None:
        """Fork; the child runs ``in_child`` on the write end of the pipe it reports by."""
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            stream.flush()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child; its outcome is what join() reports
            os.close(read)
            for job in list(_JOB_ENDS):  # other children's jobs: theirs to end, not ours
                with contextlib.suppress(OSError):
                    os.close(job)
            in_child(write)
        os.close(write)
        self.pid, self._read = pid, read

    def join(self, timeout: float = TIMEOUT) -> None:
        """Wait for the child (at most ``timeout`` s, then it is killed); raise its failure
        here."""
        if not self.pid:
            return
        chunks = []
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            ready = select.select([self._read], [], [], max(0.0, left))[0] if left > 0 else []
            if not ready:
                self.kill()
                raise InternalError(self.what, f"{timeout:g} s", "did not finish in time")
            chunk = os.read(self._read, 65536)
            if not chunk:
                break
            chunks.append(chunk)
        os.close(self._read)
        _, status = os.waitpid(self.pid, 0)
        self.pid = 0
        if status == 0:
            return
        kind, _, words = b"".join(chunks).decode("utf-8", "replace").partition("\n")
        if kind == "oserror":
            raise OSError(f"{self.what}: {words}")
        raise InternalError(self.what, os.waitstatus_to_exitcode(status), words or "failed")

    def kill(self) -> None:
        """Stop the child (the caller is ending early)."""
        if self.pid:
            with contextlib.suppress(OSError):
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
            with contextlib.suppress(OSError):
                os.close(self._read)
            self.pid = 0


_Child = TypeVar("_Child", bound=Beside)


@contextlib.contextmanager
def _joined(child: _Child) -> Iterator[_Child]:
    """``child`` for the body: at its end wait for it and raise its failure (the body's own
    exception wins, and the child is then killed)."""
    try:
        yield child
    except BaseException:
        child.kill()
        raise
    child.join()


def beside(what: str, fn: Callable[[], None]) -> contextlib.AbstractContextManager[Beside]:
    """Run ``fn`` in a forked child while the body runs; at its end wait for the child and
    raise its failure (the body's own exception wins, and the child is then killed)."""
    return _joined(Beside(what, fn))


#: The niceness of a child forked ahead: it imports on what the machine leaves idle.
AHEAD_NICE = 10


class Ahead(Beside):
    """A child forked before its work is known, so that it imports ``modules`` (matplotlib,
    meshcat: a second or more) while this process does the work that the child's will need;
    :meth:`start` then hands it a module-level function and its arguments (pickled), and
    :meth:`~Beside.join` waits for it as for a :class:`Beside`. Fork it before this process
    starts a thread. Without fork, :meth:`start` runs the function at once."""

    def __init__(self, what: str, modules: Sequence[str]) -> None:
        self.what = what
        self.pid, self._read, self._job = 0, -1, -1
        self._sender: threading.Thread | None = None
        if not hasattr(os, "fork"):
            return
        job_read, job_write = os.pipe()
        _widen(job_write)
        _JOB_ENDS.add(job_write)  # the child closes it, and so does any child forked later

        def in_child(write: int) -> NoReturn:  # pragma: no cover - the child
            _wait_for_work(write, job_read, modules)

        self._fork(in_child)
        os.close(job_read)
        self._job = job_write

    def start(self, fn: Callable[..., None], *args: Any) -> None:
        """Give the child ``fn(*args)`` to run. The arguments go down the pipe from a thread,
        so this process goes on while the child is still importing."""
        if not self.pid:
            fn(*args)
            return
        data = pickle.dumps((fn, args), protocol=5)
        job, self._job = self._job, -1
        self._sender = threading.Thread(
            target=_send, args=(job, data), name="powerhead-ahead", daemon=True
        )
        self._sender.start()

    def join(self, timeout: float = TIMEOUT) -> None:
        """Wait for the child's work (see :meth:`Beside.join`); a child given none ends."""
        self._close_job()
        super().join(timeout)
        if self._sender is not None:
            self._sender.join()

    def kill(self) -> None:
        self._close_job()
        super().kill()
        if self._sender is not None:
            self._sender.join()

    def _close_job(self) -> None:
        if self._job >= 0:
            _JOB_ENDS.discard(self._job)
            with contextlib.suppress(OSError):
                os.close(self._job)
            self._job = -1


#: The write ends of the job pipes that this process holds for its children forked ahead. A
#: child forked after one closes them all: a child forked ahead reads its job to the pipe's
#: end, which comes only when every copy of the write end is closed, so a copy held by another
#: child (the page's, say) would keep it waiting until that child ended.
_JOB_ENDS: set[int] = set()


#: The job pipe's buffer, bytes: a figure's reduced samples (about 0.5 MB) go down it in one
#: write, not in 64 KB pieces that each wait for the sending thread to get the GIL again.
JOB_PIPE_BYTES = 1 << 20


def _widen(pipe: int) -> None:
    """Give ``pipe`` a buffer of JOB_PIPE_BYTES where the system allows it (Linux's
    F_SETPIPE_SZ, up to /proc/sys/fs/pipe-max-size); elsewhere it keeps its own. Called
    only where there is fork, so on POSIX, which has fcntl."""
    import fcntl

    setpipe = getattr(fcntl, "F_SETPIPE_SZ", None)
    if setpipe is not None:
        with contextlib.suppress(OSError):
            fcntl.fcntl(pipe, setpipe, JOB_PIPE_BYTES)


def _send(job: int, data: bytes) -> None:
    """Write ``data`` to the pipe ``job`` and close it (the child reads to its end)."""
    view = memoryview(data)
    try:
        while view:
            view = view[os.write(job, view) :]
    except OSError:  # the child is gone: join() reports why
        pass
    finally:
        _JOB_ENDS.discard(job)
        with contextlib.suppress(OSError):
            os.close(job)


def _wait_for_work(write: int, job: int, modules: Sequence[str]) -> NoReturn:  # pragma: no cover
    """In a child forked ahead: import ``modules`` at a low priority, read the job to the
    pipe's end (none: end at once) and run it."""
    with contextlib.suppress(OSError):
        os.nice(AHEAD_NICE)
    failure: BaseException | None = None
    try:
        for name in modules:
            importlib.import_module(name)
    except BaseException as exc:  # reported when the work comes, as the work's failure
        failure = exc
    chunks = []
    while chunk := os.read(job, 1 << 20):
        chunks.append(chunk)
    if not chunks:
        os._exit(0)

    def work() -> None:
        if failure is not None:
            raise failure
        fn, args = pickle.loads(b"".join(chunks))
        fn(*args)

    _run_and_report(write, work)


def ahead(what: str, modules: Sequence[str]) -> contextlib.AbstractContextManager[Ahead]:
    """An :class:`Ahead` child for the body: at its end wait for the child's work (a child
    given none ends at once), or kill it when the body raised."""
    return _joined(Ahead(what, modules))
