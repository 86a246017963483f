"""The smallest margin, one rule for every check, the guard and the exported code.

A margin is a signed distance to a limit (m or rad; ≥ 0 inside). NaN means *unknown*: it is
the smallest of all, so that nothing unknown can look safer than a known margin; the first
NaN is the one taken. Otherwise the smallest value is taken, the first of equal ones. A row a
check did not reach (an earlier test already decided) is left out, or +inf in a kernel's
array: it bounds nothing.

:func:`smallest_index` is in the core subset (numba compiles it, the controller core renders it
as C and Structured Text); :func:`smallest_of` reads its value, :func:`smallest_item` applies
it to a mapping of named margins and :func:`smallest_rows` to arrays of margins (N poses at
once); :func:`ordered` puts an unknown margin below every known one for comparisons.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from powerhead.kernels import kernel
from powerhead.types import FloatArray


@kernel(cache=True, inline="always", error_model="numpy")
def smallest_index(m, count):  # type: ignore[no-untyped-def]
    """The index of the smallest of m[0..count-1] (count ≥ 1) by the rule of this module."""
    best = 0
    for j in range(count):
        if not (m[j] == m[j]):
            return j
        if m[j] < m[best]:
            best = j
    return best


@kernel(cache=True, inline="always", error_model="numpy")
def smallest_of(m, count):  # type: ignore[no-untyped-def]
    """The smallest of m[0..count-1] (count ≥ 1): NaN when one is NaN."""
    return m[smallest_index(m, count)]


def smallest_item(
    margins: Mapping[str, float],
    names: list[str] | None = None,
    values: list[float] | None = None,
) -> tuple[str, float]:
    """(name, value) of the smallest of named margins by the rule; ("", NaN) when there are
    none (nothing is known). ``names`` and ``values`` are the mapping's names and its values
    as floats when the caller has them already (the guard, at every step).

    Without a NaN among the values, the rule's index is the first of the least, which is what
    ``values.index(min(values))`` finds at C speed (a test holds the two to the same index);
    a sum that is NaN (a NaN, or +inf and −inf) leaves the index to :func:`smallest_index`."""
    if not margins:
        return "", math.nan
    if names is None or values is None:
        names = list(margins)
        values = [float(margins[n]) for n in names]
    total = sum(values)
    if total == total:
        j = values.index(min(values))
    else:
        j = int(smallest_index.py_func(values, len(values)))
    return names[j], values[j]


def smallest_rows(values: FloatArray, axis: int = 0) -> tuple[NDArray[np.intp], FloatArray]:
    """The rule over arrays: for margins ``values`` with one row per margin along ``axis``
    (e.g. (R, N) for N poses), the index of each column's smallest and its value, each (N,).
    numpy's ``argmin`` and ``min`` take NaN first and the first of equals: the rule itself."""
    index = np.argmin(values, axis=axis)
    value = np.take_along_axis(values, np.expand_dims(index, axis), axis=axis).squeeze(axis)
    return index, value


def ordered(margin: FloatArray) -> FloatArray:
    """Margins to compare or search by: an unknown (NaN) one below every known one (−inf)."""
    return np.where(np.isnan(margin), -np.inf, margin)
