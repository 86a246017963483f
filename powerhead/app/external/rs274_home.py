"""A HOME of its own for each run of ``rs274``.

LinuxCNC keeps its tool table in a file mapped into memory, ``$HOME/.tool.mmap``: the standalone
interpreter creates it when it starts and deletes it when it exits, and so does a running
LinuxCNC's task. Two of them with one HOME read and delete each other's table: side by side,
an interpreter stops without a message or finds no tool, and on a controller's computer it
would take the running machine's table away. Each run therefore gets a folder of its own as
HOME.

The folders are slots in the user cache (``rs274-home/<n>``), each held by an ``flock`` on its
lock file for the length of one run, so that runs side by side take different slots and the
lock goes with a process however it ends. Nothing is left in the temporary folder when
powerhead is killed (SIGKILL included); at most a stale ``.tool.mmap`` stays in a slot, and the
next run in that slot replaces it. Where the cache cannot be written, the run falls back to a
temporary folder.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from powerhead.user_cache import cache_dir

#: The most slots tried before falling back to a temporary folder.
MAX_SLOTS = 256


@contextlib.contextmanager
def private_home() -> Iterator[str]:
    """A folder that no other run of the interpreter uses while the ``with`` block lasts."""
    with contextlib.ExitStack() as stack:
        slot = _held_slot(stack)
        if slot is None:
            slot = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="powerhead-rs274-")))
        yield str(slot)


def _held_slot(stack: contextlib.ExitStack) -> Path | None:
    """The first free slot of the cache, its lock held until ``stack`` closes; None when the
    cache cannot be written or every slot is taken."""
    root = cache_dir() / "rs274-home"
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    for n in range(MAX_SLOTS):
        try:
            fd = os.open(root / f"{n}.lock", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        stack.callback(os.close, fd)
        slot = root / str(n)
        try:
            slot.mkdir(exist_ok=True)
        except OSError:
            return None
        return slot
    return None
