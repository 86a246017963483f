"""The one reader of the numbers users write, in files and on the command line.

A number is written in decimal: an optional sign, digits with at most one decimal point, and
an optional exponent (``-0.25``, ``1e-3``, ``.5``). Python's own ``float()`` also takes
``0_6269`` (as 6269), ``inf``, ``nan`` and surrounding spaces; none of these is a length or an
angle a user meant, so every reader of numbers goes through here. Values already parsed by a
file format (TOML, JSON) are checked by :func:`finite_value`: a bool is not a number, and an
integer too large for a float (400 digits) is not finite.
"""

from __future__ import annotations

import math
import re

import numpy as np

from powerhead.exceptions import shown
from powerhead.types import FloatArray

_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z", re.ASCII)
_INTEGER = re.compile(r"[+-]?\d+\Z", re.ASCII)
#: The characters a decimal number may hold (a fast test over many cells).
_DIGITS = frozenset("0123456789+-.eE")
#: The longest number text read (a 400-digit number is not a measurement).
MAX_DIGITS = 64


def parse_float(text: str) -> float:
    """The finite number ``text`` spells in decimal; ValueError saying why not."""
    body = text.strip()
    if len(body) > MAX_DIGITS or not _DECIMAL.match(body):
        raise ValueError(f"{_shown(text)} is not a decimal number")
    value = float(body)
    if not math.isfinite(value):
        raise ValueError(f"{_shown(text)} is too large to be a finite number")
    return value


def parse_int(text: str) -> int:
    """The whole number ``text`` spells in decimal digits; ValueError saying why not."""
    body = text.strip()
    if len(body) > MAX_DIGITS or not _INTEGER.match(body):
        raise ValueError(f"{_shown(text)} is not a whole number")
    return int(body)


def finite_value(value: object) -> float | None:
    """``value`` (from TOML or JSON) as a finite float, or None when it is not one (a bool, a
    string, an integer or float beyond the float range, NaN)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        out = float(value)
    except OverflowError:
        return None
    return out if math.isfinite(out) else None


def parse_float_cells(cells: list[str]) -> tuple[FloatArray, int | None]:
    """Many cells at once: (their values, the index of the first that is not a finite decimal
    number, or None)."""
    stripped = [c.strip() for c in cells]
    joined = "".join(stripped)
    if (
        set(joined) <= _DIGITS
        and all(stripped)
        and max(map(len, stripped), default=0) <= MAX_DIGITS
    ):
        try:
            values = np.asarray(stripped, dtype=float)
        except ValueError:
            values = None
        if values is not None and np.isfinite(values).all():
            # Every cell is made of number characters and float() took it: check the syntax
            # where a character set alone could let a non-number through ("1e5e3" fails above).
            return values, None
    for i, cell in enumerate(cells):
        try:
            parse_float(cell)
        except ValueError:
            return np.empty(0), i
    return np.asarray(stripped, dtype=float), None


def _shown(text: str) -> str:
    """``text`` for a message: quoted, and cut when long."""
    return repr(shown(text))
