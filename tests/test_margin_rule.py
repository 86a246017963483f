"""The one rule of the smallest margin: NaN (unknown) first, else the least, the first of
equals; the same in Python, under numba, through every check and in the guard."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powerhead.limits.stores.check_store import certified_check_for
from powerhead.margin_rule import smallest_index, smallest_item, smallest_of
from powerhead.robot.head import Head

CASES = [
    ([3.0, 1.0, 2.0], 1),
    ([1.0, -1.0, -1.0], 1),  # the first of equals
    ([1.0, math.nan, -5.0], 1),  # unknown is the smallest of all
    ([math.nan, math.nan], 0),  # the first NaN
    ([math.inf, 2.0], 1),  # +inf (not reached) bounds nothing
    ([-math.inf, math.nan], 1),
    ([7.0], 0),
]


@pytest.mark.parametrize(("values", "index"), CASES)
def test_the_rule_in_python_and_under_numba(values: list[float], index: int) -> None:
    m = np.array(values)
    assert smallest_index.py_func(values, len(values)) == index
    assert smallest_index(m, m.size) == index  # numba
    got = smallest_of(m, m.size)
    assert (math.isnan(got) and math.isnan(values[index])) or got == values[index]
    name, value = smallest_item({f"r{i}": v for i, v in enumerate(values)})
    assert (math.isnan(value) and math.isnan(values[index])) or value == values[index]
    assert name == f"r{index}"


def test_the_fast_smallest_item_is_the_rule() -> None:
    """smallest_item's C-speed path (the first of the least, without a NaN) picks the rule's
    index on 20 000 random lists of margins drawn from few values (ties), ±0, ±inf and NaN."""
    rng = np.random.default_rng(8)
    pool = [0.0, -0.0, 1.0, -1.0, 0.5, math.inf, -math.inf, math.nan, 1e-300, -2.5]
    for _ in range(20_000):
        values = [pool[k] for k in rng.integers(0, len(pool), rng.integers(1, 30))]
        if rng.random() < 0.5:  # half of them without a NaN: the fast path
            values = [v if v == v else 0.25 for v in values]
        names = [f"r{i}" for i in range(len(values))]
        index = smallest_index.py_func(values, len(values))
        for given in ((), (names, values)):
            name, value = smallest_item(dict(zip(names, values, strict=True)), *given)
            assert name == f"r{index}", (values, name, index)
            assert value == values[index] or (math.isnan(value) and math.isnan(values[index]))
            assert math.copysign(1.0, value) == math.copysign(1.0, values[index])


def test_no_margin_is_unknown() -> None:
    name, value = smallest_item({})
    assert name == "" and math.isnan(value)


def test_certified_margins_leave_out_the_rows_not_reached() -> None:
    """A leg 200 mm short of the stroke: the certified check reports the stroke margin as the
    smallest (the rows its decision never reached are left out, not NaN); a NaN leg has every
    row unknown (NaN), and the smallest is NaN."""
    check = certified_check_for(Head())
    short = check.evaluate(0.2, 0.6, 0.6)
    assert not short.inside and set(short.margins) == {"stroke"}
    name, value = short.smallest() or ("", 0.0)
    assert name == "stroke" and value == pytest.approx(0.2 - check.q_min, abs=1e-12)
    inside = check.evaluate(0.6, 0.6, 0.6)
    assert inside.inside and {"stroke", "s_range", "outer"} <= set(inside.margins)
    assert all(math.isfinite(v) for v in inside.margins.values())
    unknown = check.evaluate(math.nan, 0.6, 0.6)
    assert not unknown.inside and all(math.isnan(v) for v in unknown.margins.values())
    assert math.isnan((unknown.smallest() or ("", 0.0))[1])
