"""The interpreter's output, its motion calls scanned and their numbers parsed by a compiled kernel.

A 10⁵-line program makes 8 MB of output. Its regular expression, the call texts and their
numbers cost about half a second of Python. :func:`scan` finds and parses the motion calls
(``STRAIGHT_TRAVERSE``, ``STRAIGHT_FEED``, ``ARC_FEED``) in one compiled pass over the bytes.
It answers only for the lines it can read completely. Each is a call line of the adapter's
pattern (:data:`~powerhead.app.external.rs274._CALLS`), all printable ASCII, with a block number
of digits or none (``N.....``), and its arguments are plain decimals (a sign, digits, a point).
Every other line is left to the regular expression, so the calls are the same either way; a
test holds the two to the same calls and numbers on every program of the test suite.

A decimal of at most :data:`MAX_DIGITS` digits is its integer digits divided by a power of ten.
Both are exact doubles and the division is correctly rounded, so the number is the one Python's
``float`` reads from the same text.
"""

from __future__ import annotations

import numpy as np

from powerhead.kernels import kernel

#: The motion calls the kernel parses, by code (0, 1, 2).
MOTION_NAMES = ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED", "ARC_FEED")
#: A line the kernel leaves to the regular expression.
OTHER = -1
#: The most numbers a parsed call has.
MAX_NUMBERS = 12
#: The most digits of a parsed number (below 2^53, and 10^k exact for k up to 22).
MAX_DIGITS = 15
#: The most digits of a parsed block number.
MAX_BLOCK_DIGITS = 18
#: The motion names as one byte string with their starts (the kernel compares bytes).
_NAME_BYTES = np.frombuffer("".join(MOTION_NAMES).encode("ascii"), dtype=np.uint8)
_NAME_STARTS = np.cumsum([0, *map(len, MOTION_NAMES)]).astype(np.int64)


@kernel(cache=True, inline="always")
def _is_blank(c):  # type: ignore[no-untyped-def]
    """Whether the byte ``c`` is a space or a tab."""
    return c == 32 or c == 9


@kernel(cache=True, inline="always")
def _number_at(buf, a, e, p10, out, r, slot):  # type: ignore[no-untyped-def]
    """Parse the decimal in ``buf[a:e]`` (spaces around it) into ``out[r, slot]``; False when
    it is not a plain decimal of at most MAX_DIGITS digits."""
    while a < e and buf[a] == 32:
        a += 1
    while e > a and buf[e - 1] == 32:
        e -= 1
    negative = False
    if a < e and buf[a] == 45:  # "-"
        negative = True
        a += 1
    mantissa = np.int64(0)
    digits = 0
    decimals = 0
    point = False
    for i in range(a, e):
        c = buf[i]
        if c == 46 and not point:  # "."
            point = True
        elif 48 <= c <= 57:
            digits += 1
            if digits > MAX_DIGITS:
                return False
            mantissa = mantissa * 10 + np.int64(c - 48)
            if point:
                decimals += 1
        else:
            return False
    if digits == 0:
        return False
    value = np.float64(mantissa) / p10[decimals]
    out[r, slot] = -value if negative else value
    return True


@kernel(cache=True, inline="always")
def _scan_line(  # type: ignore[no-untyped-def]
    buf, a, e, names, starts, p10, values, counts, numbers, arg_begin, arg_end, r
):
    """The motion code of the line ``buf[a:e]`` (row ``r``), its block number (−1 for none),
    its arguments' span and numbers; OTHER when the line is not one the kernel reads (the
    caller has found it all printable ASCII or tabs)."""
    j = a
    while j < e and _is_blank(buf[j]):
        j += 1
    d0 = j
    while j < e and 48 <= buf[j] <= 57:
        j += 1
    if j == d0 or j == e or not _is_blank(buf[j]):
        return OTHER
    while j < e and _is_blank(buf[j]):
        j += 1
    if j == e or buf[j] != 78:  # "N"
        return OTHER
    j += 1
    f0 = j
    digits_only = True
    while j < e and not _is_blank(buf[j]):
        if not (48 <= buf[j] <= 57):
            digits_only = False
        j += 1
    if j == f0 or j == e:
        return OTHER
    if digits_only:
        if j - f0 > MAX_BLOCK_DIGITS:
            return OTHER
        block = np.int64(0)
        for i in range(f0, j):
            block = block * 10 + np.int64(buf[i] - 48)
        numbers[r] = block
    else:
        numbers[r] = -1
    while j < e and _is_blank(buf[j]):
        j += 1
    n0 = j
    while j < e and (48 <= buf[j] <= 57 or 65 <= buf[j] <= 90 or buf[j] == 95):
        j += 1
    if j == n0 or j == e or buf[j] != 40:  # "("
        return OTHER
    code = OTHER
    for k in range(starts.shape[0] - 1):
        if starts[k + 1] - starts[k] == j - n0:
            same = True
            for i in range(j - n0):
                if buf[n0 + i] != names[starts[k] + i]:
                    same = False
                    break
            if same:
                code = k
    if code == OTHER:
        return OTHER
    t = e
    while t > j and _is_blank(buf[t - 1]):
        t -= 1
    if t == j + 1 or buf[t - 1] != 41:  # ")" after the "("
        return OTHER
    a0, a1 = j + 1, t - 1
    arg_begin[r] = a0
    arg_end[r] = a1
    count = 0
    piece = a0
    for i in range(a0, a1 + 1):
        if i == a1 or buf[i] == 44:  # ","
            if count == MAX_NUMBERS or not _number_at(buf, piece, i, p10, values, r, count):
                return OTHER
            count += 1
            piece = i + 1
    counts[r] = count
    return code


@kernel(cache=True, nogil=True)
def _scan_lines(  # type: ignore[no-untyped-def]
    buf, names, starts, p10, kinds, begins, ends, numbers, arg_begin, arg_end, values, counts
):
    """Every line of ``buf`` (split at newlines; row r the r-th): its span, its motion code or
    OTHER, and what :func:`_scan_line` reads of a motion call (``counts`` comes in zero)."""
    n = buf.shape[0]
    a = 0
    for r in range(kinds.shape[0]):
        e = a
        plain = True  # printable ASCII and tabs only
        while e < n:
            c = buf[e]
            if c == 10:
                break
            if (c < 32 and c != 9) or c > 126:
                plain = False
            e += 1
        begins[r] = a
        ends[r] = e
        kinds[r] = OTHER
        if plain:
            kinds[r] = _scan_line(
                buf, a, e, names, starts, p10, values, counts, numbers, arg_begin, arg_end, r
            )
        a = e + 1


def _powers_of_ten() -> np.ndarray:
    """10^0 … 10^MAX_DIGITS, each exact (built by exact products)."""
    out = np.empty(MAX_DIGITS + 1)
    p = 1.0
    for k in range(MAX_DIGITS + 1):
        out[k] = p
        p *= 10.0
    return out


_P10 = _powers_of_ten()


def scan(raw: bytes) -> dict[str, np.ndarray]:
    """What the kernel reads of the interpreter's output ``raw``, one row per line (split at
    newlines): ``kind`` (the motion code into :data:`MOTION_NAMES`, or :data:`OTHER` for a line
    left to the regular expression), ``begin`` and ``end`` (the line's byte span), and for the
    motion rows ``number`` (the block number, −1 for ``N.....`` or another non-number),
    ``arg_begin`` and ``arg_end`` (the arguments' byte span), ``count`` and ``values`` (R, 12)
    (its numbers; NaN past the count)."""
    buf = np.frombuffer(raw, dtype=np.uint8)
    rows = int(np.count_nonzero(buf == 10)) + 1
    out = {
        "kind": np.empty(rows, dtype=np.int64),
        "begin": np.empty(rows, dtype=np.int64),
        "end": np.empty(rows, dtype=np.int64),
        "number": np.full(rows, -1, dtype=np.int64),
        "arg_begin": np.zeros(rows, dtype=np.int64),
        "arg_end": np.zeros(rows, dtype=np.int64),
        "values": np.full((rows, MAX_NUMBERS), np.nan),
        "count": np.zeros(rows, dtype=np.int64),
    }
    _scan_lines(buf, _NAME_BYTES, _NAME_STARTS, _P10, out["kind"], out["begin"], out["end"],
                out["number"], out["arg_begin"], out["arg_end"], out["values"], out["count"])  # fmt: skip
    return out
