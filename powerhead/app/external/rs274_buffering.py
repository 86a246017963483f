"""Full buffering for ``rs274``'s output: a one-function preload library, built once.

LinuxCNC's standalone interpreter makes its standard output unbuffered (``setvbuf(stdout, ...,
_IONBF, 0)``), so each canonical call it prints costs about nine ``write`` system calls: on
this machine a 10⁵-line program spends 1.5 s of its 2.5 s in them. The library below replaces
``setvbuf`` for ``stdout`` only (every other stream is passed to the C library's own), so the
interpreter's output keeps the C library's default full buffering for a file and is flushed
when it exits. What it prints is unchanged byte for byte (a test compares both); stderr stays
unbuffered, so an error message is never held back.

The library is compiled with the system's C compiler into the user cache the first time it is
needed (about 0.1 s); without a compiler, or if it fails to build, the interpreter runs as it
is, only slower.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

from powerhead._atomic import atomic_path
from powerhead.user_cache import cache_dir

#: The preload library's source (C99, POSIX ``dlsym``).
SOURCE = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>

typedef int (*setvbuf_fn)(FILE *, char *, int, size_t);

/* rs274 makes stdout unbuffered; keep the default (full) buffering for it alone. */
int setvbuf(FILE *stream, char *buf, int mode, size_t size)
{
    static setvbuf_fn real = NULL;
    if (stream == stdout && mode == _IONBF)
        return 0;
    if (real == NULL)
        real = (setvbuf_fn)dlsym(RTLD_NEXT, "setvbuf");
    return real == NULL ? -1 : real(stream, buf, mode, size);
}
"""

#: The compile's time limit, s.
COMPILE_TIMEOUT = 60.0


def library_path() -> Path:
    """Where the library for this source lives in the user cache."""
    digest = hashlib.sha256(SOURCE.encode("utf-8")).hexdigest()[:16]
    return cache_dir() / f"rs274_buffered_{digest}.so"


def buffering_library() -> Path | None:
    """The preload library's path, compiled first if it is not in the cache; None when no C
    compiler is found or the compile fails (the interpreter then runs unbuffered)."""
    path = library_path()
    if path.is_file():
        return path
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        return None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, ".so") as tmp:
            source = tmp.with_suffix(".c")
            source.write_text(SOURCE, encoding="utf-8")
            try:
                subprocess.run(
                    [compiler, "-shared", "-fPIC", "-O2", "-o", str(tmp), str(source), "-ldl"],
                    check=True,
                    capture_output=True,
                    timeout=COMPILE_TIMEOUT,
                    stdin=subprocess.DEVNULL,
                )
            finally:
                source.unlink(missing_ok=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return path if path.is_file() else None
