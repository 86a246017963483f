"""JSON of numpy-bearing values: conversion to plain Python, and atomic writes."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from powerhead._atomic import write_text_atomic


def to_jsonable(value: Any) -> Any:
    """numpy values → plain Python for json.dumps; non-finite floats → None."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biu":
            return value.tolist()
        if value.dtype.kind == "f":
            if np.isfinite(value).all():
                return value.tolist()
            out = value.astype(object)
            out[~np.isfinite(value)] = None
            return out.tolist()
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


#: Above this size (characters, compact) a document is written compact: Python's JSON encoder
#: indents only in pure Python, ten times slower, and nobody reads megabytes by eye.
INDENT_UP_TO = 1_000_000


def _numpy_value(value: Any) -> Any:
    """json's ``default``: numpy scalars and arrays as plain values (json then refuses a
    non-finite float, and :func:`dumps` takes the careful path)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    raise TypeError(f"{type(value).__name__} is not JSON")


def dumps(data: Any, indent: int | None = None) -> str:
    """``data`` as JSON text, numpy values as plain ones and non-finite floats as null.

    json's encoder runs in C over ``data`` as it is; only when it meets a non-finite float
    does the whole document go through :func:`to_jsonable` first (walking it in Python is ten
    times slower on a large summary)."""
    separators = (",", ":") if indent is None else None
    try:
        return json.dumps(data, default=_numpy_value, allow_nan=False, indent=indent,
                          separators=separators)  # fmt: skip
    except ValueError:
        return json.dumps(to_jsonable(data), indent=indent, separators=separators)


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path``, atomically: indented, or compact past
    :data:`INDENT_UP_TO` characters."""
    text = dumps(data)
    if len(text) <= INDENT_UP_TO:
        text = dumps(data, indent=2)
    write_text_atomic(Path(path), text + "\n")
