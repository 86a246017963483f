"""Progress bars for long work: shown on a terminal, silent under --quiet or when piped."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from typing import Any

from tqdm import tqdm


@contextlib.contextmanager
def progress_bar(
    total: int, desc: str, *, quiet: bool = False, unit: str = "pose"
) -> Iterator[Any]:
    """A tqdm bar on stderr counting ``unit``, disabled when ``quiet`` or when stderr is not a
    TTY."""
    disable = quiet or not sys.stderr.isatty()
    bar = tqdm(total=total, desc=desc, unit=unit, disable=disable, leave=False, file=sys.stderr)
    try:
        yield bar
    finally:
        bar.close()
