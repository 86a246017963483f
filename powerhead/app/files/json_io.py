"""JSON of numpy-bearing values: conversion to plain Python, and atomic writes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import orjson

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


#: Above this size (characters, compact) a document is written compact: nobody reads megabytes
#: by eye, and an indented copy would be a third larger.
INDENT_UP_TO = 1_000_000

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _numpy_value(value: Any) -> Any:
    """orjson's ``default``, for the numpy values it does not take itself (an array of another
    dtype or layout): as plain values."""
    if isinstance(value, np.ndarray):
        return to_jsonable(value)
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    raise TypeError(f"{type(value).__name__} is not JSON")


def dumps(data: Any, indent: int | None = None) -> str:
    """``data`` as JSON text, numpy values as plain ones and non-finite floats as null;
    compact, or indented by two spaces (``indent=2``, the only indentation offered).

    orjson's compiled encoder writes it: the 10⁵-line program's 7 MB summary in 0.03 s, against
    0.35-0.8 s for Python's (which refuses NaN, so a summary holding one was walked in Python
    first). Floats are the shortest text that reads back to the same double, as Python's."""
    if indent not in (None, 2):
        raise ValueError(f"indent {indent!r}: JSON is written compact (None) or by 2 spaces")
    option = _OPTIONS | (orjson.OPT_INDENT_2 if indent == 2 else 0)
    return orjson.dumps(data, default=_numpy_value, option=option).decode("utf-8")


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path``, atomically: indented, or compact past
    :data:`INDENT_UP_TO` characters."""
    text = dumps(data)
    if len(text) <= INDENT_UP_TO:
        text = dumps(data, indent=2)
    write_text_atomic(Path(path), text + "\n")
