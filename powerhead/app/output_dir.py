"""An output folder a reader can trust: MANIFEST.json, written last, lists every file of a
complete run with its size and SHA-256; a run over an existing folder first removes the old
manifest (and the temporary files a killed run left), so an interrupted run never leaves a
folder that claims to be complete."""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from powerhead._atomic import TEMP_PREFIX, remove_stale_temporaries, write_text_atomic

MANIFEST = "MANIFEST.json"


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def manifest_of(folder: Path) -> dict[str, Any]:
    """The manifest of the files now under ``folder``."""
    files = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.name != MANIFEST and not path.name.startswith(TEMP_PREFIX):
            rel = path.relative_to(folder).as_posix()
            files[rel] = {"bytes": path.stat().st_size, "sha256": _digest(path)}
    return {"complete": True, "files": files}


def verify(folder: Path) -> bool:
    """True when ``folder`` holds a manifest and every file it lists, as listed."""
    try:
        listed = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return bool(listed.get("complete")) and listed["files"] == manifest_of(folder)["files"]


@contextlib.contextmanager
def output_directory(folder: Path) -> Iterator[Path]:
    """Write a run's files into ``folder``; the manifest goes last, on success only."""
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(FileNotFoundError):
        (folder / MANIFEST).unlink()
    remove_stale_temporaries(folder)
    yield folder
    write_text_atomic(folder / MANIFEST, json.dumps(manifest_of(folder), indent=1))
