"""A scratch folder that is removed however its owner ends, SIGKILL included.

:class:`Scratch` makes a temporary folder and starts this file as a small watcher process
(standard library only, Python's isolated mode) holding the read end of a pipe. When the owner
closes the folder it removes it itself and the watcher exits; when the owner dies, the pipe
reaches end of file and the watcher removes the folder once every process still working in it
has let go: Dask's workers hold an ``flock`` on each ``*.dirlock`` beside their folders, and
they exit when their parent's pipe closes. The watcher ignores SIGINT, SIGTERM and SIGHUP, so a
Ctrl-C or a signal to the whole process group does not stop the clean-up.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: How long the watcher waits for the folder's locks after its owner died, s.
WAIT_SECONDS = 60.0


class Scratch:
    """A temporary folder, ``path``, removed by :meth:`close` or, failing that, by its watcher."""

    def __init__(self, prefix: str) -> None:
        self.path = Path(tempfile.mkdtemp(prefix=prefix))
        try:
            self._watcher = subprocess.Popen(
                [sys.executable, "-I", __file__, str(self.path)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )  # fmt: skip
        except BaseException:
            shutil.rmtree(self.path, ignore_errors=True)
            raise

    def close(self) -> None:
        """Remove the folder and let the watcher go."""
        shutil.rmtree(self.path, ignore_errors=True)
        if self._watcher.stdin is not None:
            self._watcher.stdin.close()
        try:
            self._watcher.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._watcher.kill()
            self._watcher.wait()


def _wait_for_locks(folder: Path, deadline: float) -> None:
    """Block until no process holds an ``flock`` on a ``*.dirlock`` under ``folder``."""
    import fcntl

    for lock in sorted(folder.rglob("*.dirlock")):
        try:
            fd = os.open(lock, os.O_RDONLY)
        except OSError:
            continue
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() > deadline:
                        return
                    time.sleep(0.1)
        finally:
            os.close(fd)


def _watch(folder: Path) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    while sys.stdin.buffer.read(4096):
        pass
    if folder.exists():
        _wait_for_locks(folder, time.monotonic() + WAIT_SECONDS)
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    _watch(Path(sys.argv[1]))
