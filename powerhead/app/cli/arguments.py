"""Numeric command-line arguments with their ranges: checked when parsed, before any work, so
that a NaN, a negative seed or an absurd sample count is one line, not a traceback later."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from powerhead.numbers import parse_float, parse_int


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = parse_int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} must lie in [{low}, {high}]")
        return value

    return parse


def float_in(low: float, high: float, *, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in [low, high] (or (low, high] with ``low_open``)."""

    def parse(text: str) -> float:
        try:
            value = parse_float(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if value > high or value < low or (low_open and value == low):
            bracket = "(" if low_open else "["
            raise argparse.ArgumentTypeError(f"{value:g} must lie in {bracket}{low:g}, {high:g}]")
        return value

    return parse


#: Any finite number, in decimal (see :mod:`powerhead.numbers`).
NUMBER = float_in(-math.inf, math.inf)
#: Random seeds numpy accepts.
SEED = int_in(0, 2**32 - 1)
#: Random poses of an evaluation: bounded so that its arrays stay within 2 GB.
SAMPLES = int_in(1000, 5_000_000)
