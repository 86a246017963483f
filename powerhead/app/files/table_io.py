"""CSV tables of numbers: reading with clear errors, writing atomically.

Lines starting with ``#`` are comments (the paper's tables carry their units there). The first
other line is the header. Every value in a required column must be a finite number.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from powerhead._atomic import atomic_path
from powerhead.exceptions import InputError, shown
from powerhead.numbers import parse_float_cells
from powerhead.types import FloatArray

#: The most data rows read from one table: a batch of this size stays well under 2 GB.
MAX_ROWS = 1_000_000


def read_columns(
    path: str | Path,
    required: Sequence[str],
    optional: Sequence[str] = (),
    *,
    any_of: Sequence[Sequence[str]] = (),
) -> dict[str, FloatArray]:
    """Read the named numeric columns of a CSV file into (N,) float arrays, in file order.

    Args:
        path: the file.
        required: columns that must be present.
        optional: columns read when present.
        any_of: groups of which exactly one column must be present (e.g. z_platform/z_tool).

    Raises:
        InputError: missing or unreadable file, missing column, empty table, non-numeric or
            non-finite value (the message names the row, counted from 1 after the header).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InputError("file", str(path), "does not exist") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("file", str(path), f"cannot be read as UTF-8 text ({exc})") from exc
    if text.count("\n") > MAX_ROWS + 1000:  # before any work: the rows' memory is bounded
        raise InputError(
            "file", str(path),
            f"has {text.count(chr(10))} lines; powerhead reads at most {MAX_ROWS} rows a file "
            "(split it)",
        )  # fmt: skip
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("file", str(path), "has no header line")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    try:
        header = [h.strip() for h in next(reader)]
        rows = list(reader)
    except csv.Error as exc:  # e.g. a cell over the csv module's field limit (128 kB)
        raise InputError("file", str(path), f"is not a CSV table of numbers ({exc})") from exc
    if not rows:
        raise InputError("file", str(path), "has a header but no data rows")
    if len(rows) > MAX_ROWS:
        raise InputError(
            "file",
            str(path),
            f"has {len(rows)} rows; powerhead reads at most {MAX_ROWS} (split it)",
        )
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise InputError(f"column {twice[0]}", None, f"appears more than once in {path}")
    wanted = list(required)
    for col in required:
        if col not in header:
            raise InputError(f"column {col}", None, f"is missing from {path} (has {header})")
    for group in any_of:
        present = [c for c in group if c in header]
        if len(present) != 1:
            raise InputError(
                "columns " + "/".join(group),
                present or None,
                f"exactly one must be present in {path} (has {header})",
            )
        wanted.append(present[0])
    wanted += [c for c in optional if c in header]
    wanted.sort(key=header.index)  # keep the file's column order
    out: dict[str, FloatArray] = {}
    for col in wanted:
        j = header.index(col)
        cells = [row[j].strip() if j < len(row) else "" for row in rows]
        values, bad = parse_float_cells(cells)
        if bad is not None:
            raise InputError(
                f"{path.name} row {bad + 1} column {col}",
                shown(cells[bad]),
                "must be a finite decimal number (e.g. 0.6269)",
            )
        out[col] = values
    return out


#: Rows formatted at once: memory O(block), and whole columns of a block at a time.
CSV_BLOCK = 65_536


def csv_chunks(
    columns: Mapping[str, Sequence[object] | FloatArray],
    decimals: Mapping[str, int] | None = None,
) -> Iterator[str]:
    """CSV text of columns of equal length, in pieces of :data:`CSV_BLOCK` rows: floats with
    15 significant digits, or with the fixed number of ``decimals`` given for their column
    (trailing zeros dropped: 12.5, not 12.500000), bools as 1/0, text quoted as the csv module
    quotes it (QUOTE_MINIMAL); NaN and infinities as nan, inf, -inf.

    When every column is integers, bools, text or floats with ``decimals``, a block is built
    as one array of characters (about 30 times faster than formatting each cell).
    """
    names = list(columns)
    places = dict(decimals or {})
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    if len(names) < 2:  # csv quotes a lone empty field: keep its rules for one column
        for value in list(columns[names[0]]) if names else []:
            writer.writerow([_cell(value)])
        yield buf.getvalue()
        return
    yield buf.getvalue()
    n = len(columns[names[0]])
    compiled = _kernel_worth_it(n)
    for start in range(0, n, CSV_BLOCK):
        sl = slice(start, min(start + CSV_BLOCK, n))
        if compiled:
            text = _kernel_block([columns[name][sl] for name in names], names, places)
            if text is not None:
                yield text
                continue
        fast = [_column_chars(columns[name][sl], places.get(name)) for name in names]
        if all(f is not None for f in fast):
            yield _joined_chars(fast)  # type: ignore[arg-type]
            continue
        cells = [
            _column_cells(columns[name][sl]) if f is None else _cells_of(f)
            for name, f in zip(names, fast, strict=True)
        ]
        yield "\n".join(map(",".join, zip(*cells, strict=True))) + "\n"


#: Rows from which the compiled writer is worth numba's start-up when numba is still off.
KERNEL_ROWS_COLD = 2_000_000


def _kernel_worth_it(n: int) -> bool:
    """Whether to write a table of ``n`` rows with the compiled writer (:mod:`~powerhead.app.
    files.csv_kernel`): once numba is on (its start-up paid), or for a table large enough to
    pay for it."""
    from powerhead import kernels
    from powerhead.app.files.csv_kernel import KERNEL_ROWS

    return n >= KERNEL_ROWS and (kernels.is_on() or n >= KERNEL_ROWS_COLD)


def _kernel_block(
    values: list[Sequence[object] | FloatArray], names: list[str], places: Mapping[str, int]
) -> str | None:
    """One block's CSV text from the compiled writer, or None when a column is not of its
    kinds (floats without fixed decimals, objects, values too large)."""
    from powerhead.app.files.csv_kernel import NUMBER, WORD, rows_text

    k = len(values)
    n = len(values[0])
    kinds = np.full(k, NUMBER, np.int64)
    decimals = np.zeros(k, np.int64)
    scaled = np.zeros((n, k), np.int64)
    special = np.zeros((n, k), np.int8)
    codes = np.zeros((n, k), np.int64)
    words: list[bytes] = []
    for c, (name, col) in enumerate(zip(names, values, strict=True)):
        if not isinstance(col, np.ndarray) or col.ndim != 1:
            return None
        kind = col.dtype.kind
        if kind == "b":
            scaled[:, c] = col
        elif kind in "iu":
            if n and int(np.max(np.abs(col.astype(np.int64)))) >= _FIXED_LIMIT:
                return None
            scaled[:, c] = col
        elif kind == "f" and name in places:
            v = col.astype(float)
            finite = np.isfinite(v)
            s = np.rint(np.where(finite, v, 0.0) * 10.0 ** places[name])
            if np.any(np.abs(s) >= _FIXED_LIMIT):
                return None
            scaled[:, c] = s
            decimals[c] = places[name]
            special[:, c] = np.where(finite, 0, np.where(np.isnan(v), 1, np.where(v > 0, 2, 3)))
        elif kind == "U":
            distinct, inverse = np.unique(col, return_inverse=True)
            kinds[c] = WORD
            codes[:, c] = inverse.ravel() + len(words)
            words += [_quoted(str(w)).encode("utf-8") for w in distinct.tolist()]
        else:
            return None
    return rows_text(kinds, decimals, scaled, special, codes, words)


#: Characters of one column of a block: (rows, width) bytes and which of them are written.
_Chars = tuple[np.ndarray, np.ndarray]


def _joined_chars(columns: list[_Chars]) -> str:
    """One block's CSV text from its columns' characters: commas between, a newline after."""
    n = columns[0][0].shape[0]
    comma = (np.full((n, 1), ord(","), np.uint8), np.ones((n, 1), bool))
    newline = (np.full((n, 1), ord("\n"), np.uint8), np.ones((n, 1), bool))
    parts = [comma] * (2 * len(columns) - 1)
    parts[::2] = columns
    parts.append(newline)
    chars = np.concatenate([c for c, _ in parts], axis=1)
    keep = np.concatenate([k for _, k in parts], axis=1)
    return chars[keep].tobytes().decode("utf-8")


#: The largest magnitude written as fixed decimals: scaled values stay exact in int64.
_FIXED_LIMIT = float(2**62)


def _column_chars(values: Sequence[object] | FloatArray, decimals: int | None) -> _Chars | None:
    """A column's characters (see :func:`_joined_chars`), or None when it must be formatted
    cell by cell (floats without ``decimals``, mixed objects, values too large)."""
    if not isinstance(values, np.ndarray) or values.ndim != 1:
        return None
    kind = values.dtype.kind
    if kind == "b":
        return np.where(values, ord("1"), ord("0")).astype(np.uint8)[:, None], np.ones(
            (values.size, 1), bool
        )
    if kind in "iu":
        if values.size and int(np.max(np.abs(values.astype(np.int64)))) >= _FIXED_LIMIT:
            return None
        return _fixed_chars(values.astype(np.int64), 0)
    if kind == "f" and decimals is not None:
        v = values.astype(float)
        finite = np.isfinite(v)
        scaled = np.rint(np.where(finite, v, 0.0) * 10.0**decimals)
        if np.any(np.abs(scaled) >= _FIXED_LIMIT):
            return None
        chars, keep = _fixed_chars(scaled.astype(np.int64), decimals)
        if not finite.all():
            chars, keep = _widened(chars, keep, 4)
            for text, rows in (("nan", np.isnan(v)), ("inf", v == np.inf), ("-inf", v == -np.inf)):
                word = np.frombuffer(text.encode(), np.uint8)
                chars[rows, : word.size] = word
                keep[rows] = False
                keep[rows, : word.size] = True
        return chars, keep
    if kind == "U":
        distinct, inverse = np.unique(values, return_inverse=True)
        encoded = [_quoted(str(v)).encode("utf-8") for v in distinct.tolist()]
        width = max((len(e) for e in encoded), default=0) or 1
        table = np.zeros((len(encoded), width), np.uint8)
        used = np.zeros((len(encoded), width), bool)
        for k, e in enumerate(encoded):
            table[k, : len(e)] = np.frombuffer(e, np.uint8)
            used[k, : len(e)] = True
        return table[inverse.ravel()], used[inverse.ravel()]
    return None


def _widened(chars: np.ndarray, keep: np.ndarray, width: int) -> _Chars:
    """The characters padded on the right to at least ``width`` (the padding not written)."""
    extra = width - chars.shape[1]
    if extra <= 0:
        return chars.copy(), keep.copy()
    n = chars.shape[0]
    return (
        np.concatenate([chars, np.zeros((n, extra), np.uint8)], axis=1),
        np.concatenate([keep, np.zeros((n, extra), bool)], axis=1),
    )


def _fixed_chars(scaled: np.ndarray, decimals: int) -> _Chars:
    """The characters of integers ``scaled`` = value·10^decimals written with ``decimals``
    fixed decimals: a sign only when negative, no leading zeros but the units digit, no
    trailing zeros after the point, no point when nothing follows it."""
    n = scaled.size
    magnitude = np.abs(scaled)
    largest = int(magnitude.max()) if n else 0
    ndigits = max(len(str(largest)), decimals + 1)
    whole = ndigits - decimals
    powers = 10 ** np.arange(ndigits - 1, -1, -1, dtype=np.int64)
    digits = (magnitude[:, None] // powers) % 10
    # Each row's text is chars[start:stop] less the point column when no decimal is written:
    # [sign][whole digits][.][decimals].
    width = 1 + whole + (1 + decimals if decimals else 0)
    chars = np.empty((n, width), np.uint8)
    chars[:, 0] = ord("-")
    chars[:, 1 : 1 + whole] = digits[:, :whole] + ord("0")
    # The integer part's digit count (at least 1) and the decimals written (trailing zeros
    # dropped).
    units = magnitude // 10**decimals
    int_digits = 1 + np.count_nonzero(
        units[:, None] >= 10 ** np.arange(1, whole, dtype=np.int64), axis=1
    )
    col = np.arange(width)[None, :]
    first = (1 + whole - int_digits)[:, None]
    keep = (col >= first) & (col < 1 + whole)
    keep[:, 0] = scaled < 0
    if decimals:
        fraction = magnitude % 10**decimals
        zeros = np.count_nonzero(
            fraction[:, None] % (10 ** np.arange(1, decimals + 1, dtype=np.int64)) == 0, axis=1
        )
        written = np.where(fraction == 0, 0, decimals - zeros)[:, None]
        chars[:, 1 + whole] = ord(".")
        chars[:, 2 + whole :] = digits[:, whole:] + ord("0")
        keep |= (col >= 2 + whole) & (col < 2 + whole + written)
        keep[:, 1 + whole] = written[:, 0] > 0
    return chars, keep


def format_csv(
    columns: Mapping[str, Sequence[object] | FloatArray],
    decimals: Mapping[str, int] | None = None,
) -> str:
    """Render columns of equal length as CSV text (see :func:`csv_chunks`)."""
    return "".join(csv_chunks(columns, decimals))


_FLOAT = "{:.15g}".format
_SPECIAL = re.compile(r'[,"\n]')  # what csv's QUOTE_MINIMAL quotes with lineterminator \n


def _cells_of(chars: _Chars) -> list[str]:
    """A column's cells as text from its characters (see :func:`_column_chars`)."""
    return [bytes(c[k]).decode("utf-8") for c, k in zip(*chars, strict=True)]


def _column_cells(values: Sequence[object] | FloatArray) -> list[str]:
    """One column's cells as text, cell by cell (see :func:`format_csv`)."""
    if isinstance(values, np.ndarray) and values.ndim == 1:
        kind = values.dtype.kind
        if kind == "b":
            return np.where(values, "1", "0").tolist()
        if kind == "f":
            return list(map(_FLOAT, values.tolist()))
        if kind in "iu":
            return list(map(str, values.tolist()))
        if kind == "U":  # text: each distinct value quoted once (a column of names repeats)
            distinct, inverse = np.unique(values, return_inverse=True)
            cells = np.array([_quoted(str(v)) for v in distinct.tolist()], dtype=object)
            return cells[inverse].tolist()
    return [_quoted(_cell(v)) for v in values]


def _cell(value: object) -> str:
    if isinstance(value, bool | np.bool_):
        return "1" if value else "0"
    if isinstance(value, float | np.floating):
        return format(float(value), ".15g")
    return str(value)


def _quoted(text: str) -> str:
    if _SPECIAL.search(text):
        return '"' + text.replace('"', '""') + '"'
    return text


def write_columns(
    path: str | Path,
    columns: Mapping[str, Sequence[object] | FloatArray],
    decimals: Mapping[str, int] | None = None,
) -> None:
    """Write columns to a CSV file atomically, a block of rows at a time (see
    :func:`csv_chunks`; ``decimals``: fixed decimals of float columns, by name)."""
    with atomic_path(Path(path)) as tmp, tmp.open("w", encoding="utf-8", newline="") as f:
        for chunk in csv_chunks(columns, decimals):
            f.write(chunk)
