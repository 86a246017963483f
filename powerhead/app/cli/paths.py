"""Command-line paths, checked before any work starts: inputs must be regular files of a bounded
size (a FIFO or a device would block or never end), outputs must be writable where they are to
be written (not a directory where a file goes, not under a file, not on a pseudo filesystem)."""

from __future__ import annotations

import argparse
import contextlib
import os
import stat
import tempfile
from pathlib import Path

#: The largest input file read, bytes.
MAX_INPUT_BYTES = 128 * 2**20
#: Free space an output directory's filesystem must have, bytes.
MIN_FREE_BYTES = 64 * 2**20
#: Filesystems that hold no user files.
_PSEUDO = ("/proc", "/sys", "/dev")


def _fail(text: str, problem: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"{text!r}: {problem}")


def input_file(text: str) -> Path:
    """An existing, readable, regular file of at most MAX_INPUT_BYTES."""
    path = Path(text)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise _fail(text, "does not exist, so it cannot be read") from None
    except OSError as exc:
        raise _fail(text, f"cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a directory"
            if stat.S_ISDIR(st.st_mode)
            else "not a regular file (a FIFO, socket or device)"
        )
        raise _fail(text, f"is {kind}; give a file")
    if st.st_size > MAX_INPUT_BYTES:
        raise _fail(text, f"is {st.st_size} bytes, over the {MAX_INPUT_BYTES} powerhead reads")
    if not os.access(path, os.R_OK):
        raise _fail(text, "is not readable")
    return path


def input_dir(text: str) -> Path:
    """An existing directory."""
    path = Path(text)
    if not path.is_dir():
        raise _fail(text, "is not a directory")
    return path


def _writable_ancestor(path: Path, text: str) -> Path:
    """The nearest existing ancestor of ``path``, checked to be a writable directory on a
    real filesystem with room."""
    resolved = path.absolute()
    if any(str(resolved) == p or str(resolved).startswith(p + "/") for p in _PSEUDO):
        raise _fail(text, "is on a pseudo filesystem (/proc, /sys, /dev); choose a real folder")
    ancestor = resolved.parent if not resolved.exists() else resolved
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise _fail(text, f"lies under {str(ancestor)!r}, which is a file")
    try:
        fd, probe = tempfile.mkstemp(prefix=".powerhead-probe.", dir=ancestor)
    except OSError as exc:
        raise _fail(text, f"cannot be written in {str(ancestor)!r} ({exc.strerror})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    free = os.statvfs(ancestor)
    if free.f_bavail * free.f_frsize < MIN_FREE_BYTES:
        raise _fail(text, f"has under {MIN_FREE_BYTES // 2**20} MB free on its filesystem")
    return ancestor


def output_file(text: str) -> Path:
    """A file that can be written: not a directory, not under a file, in a writable folder."""
    path = Path(text)
    if not text or text.endswith("/"):
        raise _fail(text, "is not a file name")
    if path.is_dir():
        raise _fail(text, "is a directory; give a file name")
    if path.exists() and not path.is_file():
        raise _fail(text, "is not a regular file")
    _writable_ancestor(path.parent if path.parent != Path("") else Path("."), text)
    return path


def output_dir(text: str) -> Path:
    """A directory that exists or can be made, and can be written."""
    path = Path(text)
    if not text:
        raise _fail(text, "is not a folder name")
    if path.exists() and not path.is_dir():
        raise _fail(text, "is a file; give a folder")
    _writable_ancestor(path, text)
    return path
