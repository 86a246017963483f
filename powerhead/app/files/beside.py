"""Work on the other core: a forked child runs a function while this process goes on.

:func:`beside` forks (on POSIX; elsewhere it runs the function at once) and returns a
:class:`Beside` to :meth:`~Beside.join`. The child runs only the function, with no numba
kernel and no ZeroMQ (the Meshcat page): the caller does what needs them itself, since a forked
child cannot use their threads (numba's pool, ZeroMQ's I/O thread: a child that talked to a
meshcat server waited for ever). The child reports a failure through a pipe, and :meth:`~Beside.join` raises
it here: an ``OSError`` (a full disk, a folder gone) as an ``OSError`` with its words, anything
else as an :class:`~powerhead.exceptions.InternalError`. The child ends with ``os._exit``, so
no exit handler of this process runs twice; a parent that stops early kills it.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator

from powerhead.exceptions import InternalError, PowerheadError

#: The longest a child may take, s.
TIMEOUT = 600.0


class Beside:
    """A function running in a forked child (or already run, where there is no fork)."""

    def __init__(self, what: str, fn: Callable[[], None]) -> None:
        self.what = what
        self.pid = 0
        self._read = -1
        if not hasattr(os, "fork"):
            fn()
            return
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            stream.flush()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child; its outcome is what join() reports
            os.close(read)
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


@contextlib.contextmanager
def beside(what: str, fn: Callable[[], None]) -> Iterator[Beside]:
    """Run ``fn`` in a forked child while the body runs; at its end wait for the child and
    raise its failure (the body's own exception wins, and the child is then killed)."""
    child = Beside(what, fn)
    try:
        yield child
    except BaseException:
        child.kill()
        raise
    child.join()
