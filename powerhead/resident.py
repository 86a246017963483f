"""This process's resident memory, in MB (2²⁰ bytes), as the system reports it cheaply."""

from __future__ import annotations

import os
import resource
import sys

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def resident_mb() -> float | None:
    """The resident memory now (MB), from ``/proc/self/statm`` (a read of a few bytes); None
    where the system has no such file."""
    try:
        with open("/proc/self/statm", "rb") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return pages * _PAGE / 2**20


def peak_resident_mb() -> float:
    """The process's peak resident memory so far (MB): ``ru_maxrss``, in kB on Linux and in
    bytes on macOS."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024.0
