"""CSV rows of fixed-decimal numbers and words, written byte by byte by a compiled kernel.

:func:`~powerhead.app.files.table_io.csv_chunks` builds a block's text from numpy arrays of
characters; for large tables (:data:`KERNEL_ROWS` rows and more, e.g. ``powerhead nc``'s
samples.csv) :func:`rows_text` writes the same bytes in one compiled pass instead, about ten
times faster. A test holds the two to the same text.

A table is given as columns of three kinds (:data:`NUMBER`, :data:`WORD`): numbers as int64
``scaled`` = value·10^decimals (already rounded) with a ``special`` code per cell (0 finite,
1 nan, 2 inf, 3 −inf), and words as indices into one byte string of the distinct words (each
already quoted as the csv module quotes it).
"""

from __future__ import annotations

import numpy as np

from powerhead.kernels import kernel

#: Rows from which a table's text is written by the kernel.
KERNEL_ROWS = 20_000
#: Column kinds.
NUMBER = 0
WORD = 1
#: The widest number written: a sign, 19 digits and a point.
NUMBER_WIDTH = 21


@kernel(cache=True)
def _write_number(out, at, value, places, unit):  # type: ignore[no-untyped-def]
    """Write the integer ``value`` (the number times ``unit`` = 10^``places``) with ``places``
    fixed decimals, as :func:`~powerhead.app.files.table_io._fixed_chars` does: a sign when
    negative, trailing zeros and a bare point dropped; returns the next free index. The digits
    are taken by unsigned division by constants (no sign to correct)."""
    ten = np.uint64(10)
    if value < 0:
        out[at] = 45  # "-"
        at += 1
        m = np.uint64(-value)
    else:
        m = np.uint64(value)
    whole = m // unit
    frac = m - whole * unit
    shown = places
    while shown > 0 and frac % ten == np.uint64(0):
        frac //= ten
        shown -= 1
    count = 1
    probe = whole
    while probe >= ten:
        probe //= ten
        count += 1
    for k in range(count - 1, -1, -1):
        out[at + k] = np.uint8(np.uint64(48) + whole % ten)
        whole //= ten
    at += count
    if shown > 0:
        out[at] = 46  # "."
        for k in range(shown, 0, -1):
            out[at + k] = np.uint8(np.uint64(48) + frac % ten)
            frac //= ten
        at += shown + 1
    return at


@kernel(cache=True)
def _write_rows(kinds, places, units, scaled, special, codes, words, starts, out):  # type: ignore[no-untyped-def]
    """Write every row (comma-separated cells, a newline after each) into ``out``; returns
    the number of bytes written."""
    n, k = scaled.shape
    at = 0
    for r in range(n):
        for c in range(k):
            if c > 0:
                out[at] = 44  # ","
                at += 1
            if kinds[c] == WORD:
                w = codes[r, c]
                for b in range(starts[w], starts[w + 1]):
                    out[at] = words[b]
                    at += 1
                continue
            s = special[r, c]
            if s == 1:
                out[at] = 110  # nan
                out[at + 1] = 97
                out[at + 2] = 110
                at += 3
            elif s == 2 or s == 3:
                if s == 3:
                    out[at] = 45
                    at += 1
                out[at] = 105  # inf
                out[at + 1] = 110
                out[at + 2] = 102
                at += 3
            else:
                at = _write_number(out, at, scaled[r, c], places[c], units[c])
        out[at] = 10  # "\n"
        at += 1
    return at


def rows_text(
    kinds: np.ndarray,
    places: np.ndarray,
    scaled: np.ndarray,
    special: np.ndarray,
    codes: np.ndarray,
    words: list[bytes],
) -> str:
    """The rows' CSV text (see the module docstring; ``kinds``, ``places`` per column,
    ``scaled``, ``special``, ``codes`` (rows, columns), ``words`` the distinct words)."""
    n, k = scaled.shape
    starts = np.zeros(len(words) + 1, np.int64)
    starts[1:] = np.cumsum([len(w) for w in words])
    table = np.frombuffer(b"".join(words) or b"\0", np.uint8)
    widest_word = max((len(w) for w in words), default=0)
    out = np.empty(n * (k * (max(NUMBER_WIDTH, widest_word) + 1) + 1), np.uint8)
    units = (10 ** places.astype(np.uint64)).astype(np.uint64)
    size = _write_rows(
        kinds.astype(np.int64), places.astype(np.int64), units, scaled, special, codes, table,
        starts, out,
    )  # fmt: skip
    return out[:size].tobytes().decode("utf-8")
