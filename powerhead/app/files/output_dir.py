"""An output folder a reader can trust: MANIFEST.json, written last, lists every file the run
wrote (no file that was there before and that it left alone), with its size and SHA-256. A
run over an existing folder first removes the old manifest (and the temporary files a killed
run left), so an interrupted run never leaves a folder that claims to be complete; a run holds
the folder's lock meanwhile, so two runs into one folder cannot mix their files: the second is
refused at once."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from powerhead._atomic import TEMP_PREFIX, remove_stale_temporaries, write_text_atomic
from powerhead.exceptions import InputError

MANIFEST = "MANIFEST.json"


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _files(folder: Path) -> dict[str, tuple[int, int, int]]:
    """Every file under ``folder`` but the manifest and temporaries: relative path →
    (inode, modification time in ns, size)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        name = path.name
        if name == MANIFEST or name.startswith(TEMP_PREFIX) or not path.is_file():
            continue
        st = path.stat()
        out[path.relative_to(folder).as_posix()] = (st.st_ino, st.st_mtime_ns, st.st_size)
    return out


def manifest_of(folder: Path, names: list[str] | None = None) -> dict[str, Any]:
    """The manifest of the files ``names`` under ``folder`` (default: all of them)."""
    listed = sorted(_files(folder)) if names is None else sorted(names)
    files = {}
    for rel in listed:
        path = folder / rel
        files[rel] = {"bytes": path.stat().st_size, "sha256": _digest(path)}
    return {"complete": True, "files": files}


def verify(folder: Path) -> bool:
    """True when ``folder`` holds a manifest and every file it lists, as listed."""
    try:
        listed = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        files = listed["files"]
        return bool(listed.get("complete")) and files == manifest_of(folder, list(files))["files"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False


@contextlib.contextmanager
def output_directory(folder: Path) -> Iterator[Path]:
    """Write a run's files into ``folder``; the manifest goes last, on success only, and lists
    the files the run wrote."""
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)  # the lock is on the folder itself
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(
                "--out", str(folder), "is being written by another powerhead run: wait for it"
            ) from None
        with contextlib.suppress(FileNotFoundError):
            (folder / MANIFEST).unlink()
        remove_stale_temporaries(folder)
        before = _files(folder)
        yield folder
        written = [rel for rel, sig in _files(folder).items() if before.get(rel) != sig]
        write_text_atomic(folder / MANIFEST, json.dumps(manifest_of(folder, written), indent=1))
    finally:
        os.close(fd)
