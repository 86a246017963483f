"""The user cache directory: ``$POWERHEAD_CACHE`` if set, else ``$XDG_CACHE_HOME/powerhead``,
else ``~/.cache/powerhead`` (certified checks, the machine's axis limits)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """The user cache directory (see the module docstring)."""
    if os.environ.get("POWERHEAD_CACHE"):
        return Path(os.environ["POWERHEAD_CACHE"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "powerhead"
    return Path.home() / ".cache" / "powerhead"
