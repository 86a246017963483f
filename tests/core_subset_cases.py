# ruff: noqa: B007, F821  (deliberately outside the core subset, one construct each)
"""Functions outside the core subset, one per construct the translator refuses, each with the
words of its refusal (tests/test_core_subset.py); and two functions named as in
core_subset_twin.py."""

from __future__ import annotations

import math

import numpy as np
from core_subset_twin import _twin as _other_twin
from core_subset_twin import powerhead_twin as _other_public_twin

from powerhead.kernels import kernel

NAME = "not a number"


@kernel
def string_constant_global(p, q1):  # type: ignore[no-untyped-def]
    return q1 + NAME


@kernel
def array_of_unknown_length(p, q1):  # type: ignore[no-untyped-def]
    a = np.empty(int(q1))
    a[0] = q1
    return a[0]


@kernel
def boolean_literal(p, q1):  # type: ignore[no-untyped-def]
    x = True
    return q1 if x else 0.0


@kernel
def string_literal(p, q1):  # type: ignore[no-untyped-def]
    return q1 + "a"


@kernel
def list_value(p, q1):  # type: ignore[no-untyped-def]
    x = [q1]
    return x


@kernel
def two_targets(p, q1):  # type: ignore[no-untyped-def]
    a = b = q1
    return a + b


@kernel
def boolean_variable(p, q1):  # type: ignore[no-untyped-def]
    x = q1 > 0.0
    return 1 if x else 0


@kernel
def update_before_assign(p, q1):  # type: ignore[no-untyped-def]
    x += q1
    return x


@kernel
def loop_over_pairs(p, q1):  # type: ignore[no-untyped-def]
    s = 0.0
    for i, j in range(3):
        s += q1
    return s


@kernel
def for_else(p, q1):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in range(3):
        s += q1
    else:
        s = 1.0
    return s


@kernel
def bare_return(p, q1):  # type: ignore[no-untyped-def]
    p[0] = q1
    return


@kernel
def returns_a_boolean(p, q1):  # type: ignore[no-untyped-def]
    return q1 > 0.0


@kernel
def returns_nothing(p, q1):  # type: ignore[no-untyped-def]
    p[0] = q1


@kernel
def _takes_array(a, q1):  # type: ignore[no-untyped-def]
    return a[0] + q1


@kernel
def passes_an_expression_as_array(p, q1):  # type: ignore[no-untyped-def]
    return _takes_array(q1 + 0.0, q1)


@kernel
def numpy_attribute(p, q1):  # type: ignore[no-untyped-def]
    return q1 + np.pi


@kernel
def power_operator(p, q1):  # type: ignore[no-untyped-def]
    return q1**2


@kernel
def unary_plus(p, q1):  # type: ignore[no-untyped-def]
    return +q1


@kernel
def chained_comparison(p, q1):  # type: ignore[no-untyped-def]
    return 1 if 0.0 < q1 < 1.0 else 0


@kernel
def nested_index(p, q1):  # type: ignore[no-untyped-def]
    return p[0][0] + q1


@kernel
def index_a_scalar(p, q1):  # type: ignore[no-untyped-def]
    x = 1.0
    return x[0] + q1


@kernel
def builtin_min(p, q1):  # type: ignore[no-untyped-def]
    return min(q1, 0.0)


@kernel
def expression_statement(p, q1):  # type: ignore[no-untyped-def]
    q1 + 1.0
    return q1


@kernel
def divide_in_place(p, q1):  # type: ignore[no-untyped-def]
    x = q1
    x /= 2.0
    return x


@kernel
def while_loop(p, q1):  # type: ignore[no-untyped-def]
    x = q1
    while x > 1.0:
        x = x - 1.0
    return x


@kernel
def loop_over_a_list(p, q1):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in [1, 2]:
        s += q1
    return s


@kernel
def math_floor(p, q1):  # type: ignore[no-untyped-def]
    return math.floor(q1)


@kernel
def returns_a_tuple(p, q1):  # type: ignore[no-untyped-def]
    return q1, q1


def not_a_kernel(p, q1):  # type: ignore[no-untyped-def]
    return q1


@kernel
def _twin(p, q1):  # type: ignore[no-untyped-def]
    """This module's _twin: q1 + 1."""
    return q1 + 1.0


@kernel
def powerhead_twins(p, q1):  # type: ignore[no-untyped-def]
    """(q1 + 1) · 10 + (q1 + 2): both _twin functions, each itself."""
    return _twin(p, q1) * 10.0 + _other_twin(p, q1)


@kernel
def powerhead_twin(p, q1):  # type: ignore[no-untyped-def]
    """A public name core_subset_twin.py uses too."""
    return q1 + _other_public_twin(p, q1)


#: Each refused function and the words of its refusal.
REFUSED = {
    string_constant_global: "NAME is not a numeric constant",
    array_of_unknown_length: "is not a constant expression",
    boolean_literal: "booleans are not in the core subset",
    string_literal: "constant 'a' is not a number",
    list_value: "List is not in the core subset",
    two_targets: "assign one name or one element at a time",
    boolean_variable: "boolean variables are not in the subset",
    update_before_assign: "x is updated before it is assigned",
    loop_over_pairs: "loop over one name",
    for_else: "for ... else is not in the subset",
    bare_return: "return a value",
    returns_a_boolean: "return 0 or 1, not a boolean",
    returns_nothing: "a core function returns a value",
    passes_an_expression_as_array: "pass a named array to",
    numpy_attribute: "attribute np.pi is not in the core subset",
    power_operator: "operator Pow is not in the core subset",
    unary_plus: "unary operator not in the core subset",
    chained_comparison: "chain comparisons with 'and'",
    nested_index: "index a named array",
    index_a_scalar: "x is not an array",
    builtin_min: "call min is not in the core subset",
    expression_statement: "an expression statement must call a core function",
    divide_in_place: "augmented operator not in the core subset",
    while_loop: "While is not in the core subset",
    loop_over_a_list: "loop over range(n) or range(a, b)",
    math_floor: "call math.floor is not in the core subset",
    returns_a_tuple: "Tuple is not in the core subset",
    not_a_kernel: "must be a numba-compiled core function",
    powerhead_twin: "has the public name powerhead_twin too",
}
