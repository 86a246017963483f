"""The checks every number of a head description gets, with the one wording of their errors."""

from __future__ import annotations

import math

from powerhead.exceptions import HeadDescriptionError


def check_finite(key: str, value: object) -> float:
    """``value`` as a float; HeadDescriptionError naming ``key`` unless it is a finite number
    (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HeadDescriptionError(key, value, "must be a number")
    if not math.isfinite(value):
        raise HeadDescriptionError(key, value, "must be finite")
    return float(value)


def check_positive(key: str, value: object, what: str = "length > 0 m") -> None:
    """:func:`check_finite`, and above 0: "must be a finite ``what``" otherwise."""
    if check_finite(key, value) <= 0.0:
        raise HeadDescriptionError(key, value, f"must be a finite {what}")
